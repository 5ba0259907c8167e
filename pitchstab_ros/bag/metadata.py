"""rosbag2 ``metadata.yaml``: writing version 9, reading versions 1-9.

The layout written is the one rosbag2 Jazzy writes (yaml-cpp): the same key order, sequences
indented under their key, ``custom_data: ~`` when empty, ``offered_qos_profiles`` as a YAML
list (version 9). The MCAP file carries the same mapping, without the top-level key, in a
``rosbag2`` metadata record (``serialized_metadata``), as rosbag2's MCAP plugin writes it.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ..yamlfile import YamlFileError, read_yaml
from .errors import BagError
from .qos import QosProfile, parse_qos_profiles, profiles_to_list

METADATA_VERSION = 9
ROS_DISTRO = "jazzy"
TOP_KEY = "rosbag2_bagfile_information"


@dataclass
class TopicRecord:
    """One ``topics_with_message_count`` entry."""

    name: str
    msgtype: str
    serialization_format: str
    qos: tuple[QosProfile, ...]
    type_description_hash: str
    message_count: int
    qos_error: str = ""  # why offered_qos_profiles could not be read (reading only)


@dataclass
class FileRecord:
    """One ``files`` entry."""

    path: str
    starting_time_ns: int
    duration_ns: int
    message_count: int


@dataclass
class BagInfo:
    """The content of ``rosbag2_bagfile_information``."""

    version: int = METADATA_VERSION
    storage_identifier: str = "mcap"
    duration_ns: int = 0
    starting_time_ns: int = 0
    message_count: int = 0
    topics: list[TopicRecord] = field(default_factory=list)
    compression_format: str = ""
    compression_mode: str = ""
    relative_file_paths: list[str] = field(default_factory=list)
    files: list[FileRecord] = field(default_factory=list)
    custom_data: dict[str, str] | None = None
    ros_distro: str = ROS_DISTRO

    def to_dict(self) -> dict[str, Any]:
        """The mapping rosbag2 writes (version 9), key order as rosbag2's."""
        return {
            "version": self.version,
            "storage_identifier": self.storage_identifier,
            "duration": {"nanoseconds": int(self.duration_ns)},
            "starting_time": {"nanoseconds_since_epoch": int(self.starting_time_ns)},
            "message_count": int(self.message_count),
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": t.name,
                        "type": t.msgtype,
                        "serialization_format": t.serialization_format,
                        "offered_qos_profiles": profiles_to_list(t.qos),
                        "type_description_hash": t.type_description_hash,
                    },
                    "message_count": int(t.message_count),
                }
                for t in self.topics
            ],
            "compression_format": self.compression_format,
            "compression_mode": self.compression_mode,
            "relative_file_paths": list(self.relative_file_paths),
            "files": [
                {
                    "path": f.path,
                    "starting_time": {"nanoseconds_since_epoch": int(f.starting_time_ns)},
                    "duration": {"nanoseconds": int(f.duration_ns)},
                    "message_count": int(f.message_count),
                }
                for f in self.files
            ],
            "custom_data": dict(self.custom_data) if self.custom_data else None,
            "ros_distro": self.ros_distro,
        }


class _Rosbag2Dumper(yaml.SafeDumper):
    """Block style like yaml-cpp: sequences indented under their key, ``~`` for null."""

    def increase_indent(self, flow: bool = False, indentless: bool = False) -> None:
        super().increase_indent(flow, False)


def _represent_none(dumper: yaml.SafeDumper, _value: None) -> yaml.Node:
    return dumper.represent_scalar("tag:yaml.org,2002:null", "~")


_Rosbag2Dumper.add_representer(type(None), _represent_none)


def dump_yaml(data: Any) -> str:
    """YAML text in rosbag2's layout (keys in insertion order)."""
    return yaml.dump(
        data, Dumper=_Rosbag2Dumper, sort_keys=False, default_flow_style=False, width=10**6
    )


def metadata_yaml_text(info: BagInfo, serialized: str | None = None) -> str:
    """The full ``metadata.yaml`` text; given ``serialized`` (:func:`serialized_metadata_text`
    of the same ``info``), it is that text nested under the top key, the same text as dumped."""
    if serialized is not None and _nests_by_indent(serialized):
        return f"{TOP_KEY}:\n" + "".join("  " + line for line in serialized.splitlines(True))
    return dump_yaml({TOP_KEY: info.to_dict()})


# lines of printable ASCII, none blank (unambiguous: the first non-space character anchors it)
_PLAIN_LINES = re.compile(r"(?: *[!-~][ -~]*\n)+")


def _nests_by_indent(text: str) -> bool:
    """Whether YAML block text nests under a key as its lines indented by 2 spaces (the
    dumper's indent): a block mapping (not flow), line breaks only ``\n`` (printable ASCII),
    no blank line (a multi-line quoted scalar's empty line is not indented)."""
    return not text.startswith(("{", "[")) and _PLAIN_LINES.fullmatch(text) is not None


def serialized_metadata_text(info: BagInfo) -> str:
    """The ``serialized_metadata`` value of the MCAP ``rosbag2`` metadata record."""
    return dump_yaml(info.to_dict())


def load_metadata(path: Path) -> BagInfo:
    """Read a ``metadata.yaml`` of any rosbag2 version.

    Raises
    ------
    BagError
        If the file is not YAML or not rosbag2 metadata; the message names the file and key.
    """
    try:
        raw = read_yaml(path, "rosbag2 metadata")
    except YamlFileError as exc:
        raise BagError(str(exc)) from None
    return parse_metadata(raw, str(path))


def parse_metadata(raw: Any, where: str) -> BagInfo:
    """Interpret the mapping under (or without) ``rosbag2_bagfile_information``."""
    if isinstance(raw, dict) and TOP_KEY in raw:
        raw = raw[TOP_KEY]
    if not isinstance(raw, dict) or "topics_with_message_count" not in raw:
        msg = f"{where}: not rosbag2 metadata (no {TOP_KEY}.topics_with_message_count)"
        raise BagError(msg)
    try:
        info = BagInfo(
            version=int(raw.get("version", 1)),
            storage_identifier=str(raw.get("storage_identifier", "")),
            duration_ns=int((raw.get("duration") or {}).get("nanoseconds", 0)),
            starting_time_ns=int(
                (raw.get("starting_time") or {}).get("nanoseconds_since_epoch", 0)
            ),
            message_count=int(raw.get("message_count", 0)),
            compression_format=str(raw.get("compression_format") or ""),
            compression_mode=str(raw.get("compression_mode") or ""),
            relative_file_paths=[str(p) for p in raw.get("relative_file_paths") or []],
            custom_data=dict(raw["custom_data"]) if raw.get("custom_data") else None,
            ros_distro=str(raw.get("ros_distro") or ""),
        )
        for entry in raw.get("topics_with_message_count") or []:
            tm = entry["topic_metadata"]
            qos_error = ""
            try:
                qos = parse_qos_profiles(tm.get("offered_qos_profiles", ""))
            except BagError as exc:
                qos, qos_error = (), str(exc)
            info.topics.append(
                TopicRecord(
                    name=str(tm["name"]),
                    msgtype=str(tm["type"]),
                    serialization_format=str(tm.get("serialization_format", "")),
                    qos=qos,
                    type_description_hash=str(tm.get("type_description_hash") or ""),
                    message_count=int(entry.get("message_count", 0)),
                    qos_error=qos_error,
                )
            )
        for entry in raw.get("files") or []:
            info.files.append(
                FileRecord(
                    path=str(entry["path"]),
                    starting_time_ns=int(entry["starting_time"]["nanoseconds_since_epoch"]),
                    duration_ns=int(entry["duration"]["nanoseconds"]),
                    message_count=int(entry["message_count"]),
                )
            )
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        msg = f"{where}: malformed rosbag2 metadata ({type(exc).__name__}: {exc})"
        raise BagError(msg) from None
    return info
