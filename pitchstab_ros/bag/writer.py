"""Writing rosbag2 bags (metadata.yaml version 9 + one MCAP file) that ``ros2 bag`` accepts.

Why not ``rosbags.rosbag2.Writer``: it writes ``ros_distro: rosbags`` (into metadata.yaml and the
MCAP metadata record), names the MCAP file after the bag directory (so a bag written as
``out.partial`` and renamed keeps ``out.partial.mcap`` in its metadata), leaves out the
``topic_type_hash`` channel metadata rosbag2 Jazzy writes, and has no chunk compression or
CRCs. The container is therefore written with the ``mcap`` library's Writer (chunks, message
indexes, Statistics, summary offsets, CRCs), the schema text and RIHS01 hash come from the
rosbags typestore (``generate_msgdef`` concatenates dependencies exactly as rosbag2 does) and the
CDR from rosbags' serializer.

Crash safety: the bag is written into ``<path>.partial`` and renamed to ``<path>`` only by a
clean :meth:`BagWriter.close`; an exception inside ``with`` removes the partial directory, and a
killed process leaves only ``<path>.partial`` (never a directory that looks complete).
"""

from __future__ import annotations

import contextlib
import os
import shutil
from collections.abc import Callable
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from types import TracebackType
from typing import IO, Self

from ._mcap import McapFileWriter
from .errors import BagError
from .metadata import (
    BagInfo,
    FileRecord,
    TopicRecord,
    metadata_yaml_text,
    serialized_metadata_text,
)
from .qos import QOS_RELIABLE, QosProfile, as_profiles, profiles_to_yaml
from .types import jazzy_typestore, msgdef_and_hash, normalize_msgtype

_COMPRESSION = {"": "", "none": "", "zstd": "zstd", "lz4": "lz4"}
_MAX_TIME = 2**64 - 1


def _library_id() -> str:
    try:
        ours = version("pitchstab_ros")
    except PackageNotFoundError:
        ours = "dev"
    try:
        theirs = version("mcap")
    except PackageNotFoundError:
        theirs = "?"
    return f"pitchstab_ros {ours}; mcap-python {theirs}"


def _as_time(value: object) -> int:
    """An integral ns value given as another number type (numpy int, integral float)."""
    if isinstance(value, bool):
        msg = f"log_time_ns must be an integer (ns), got {value!r}"
        raise BagError(msg)
    try:
        as_int = int(value)  # type: ignore[call-overload]
        if as_int != value:
            raise ValueError
    except (TypeError, ValueError, OverflowError):
        msg = f"log_time_ns must be an integer (ns), got {value!r}"
        raise BagError(msg) from None
    return as_int


class _Topic:
    __slots__ = ("channel_id", "hash", "msgtype", "name", "qos")

    def __init__(
        self, name: str, msgtype: str, qos: tuple[QosProfile, ...], channel_id: int, rihs: str
    ) -> None:
        self.name = name
        self.msgtype = msgtype
        self.qos = qos
        self.channel_id = channel_id
        self.hash = rihs


class BagWriter:
    """Write a rosbag2 directory: ``metadata.yaml`` (version 9) and ``<name>_0.mcap``.

    Parameters
    ----------
    path
        Output rosbag2 directory. Must not exist unless ``overwrite``.
    overwrite
        Replace an existing bag at ``path`` (only on a clean close).
    compression
        MCAP chunk compression: ``"zstd"`` (default), ``"lz4"`` or ``""`` (none, rosbag2's
        default). ``ros2 bag`` reads all three.
    chunk_size
        Uncompressed chunk size in bytes before a chunk is closed (default 1 MiB).
    custom_data
        String key-values stored in metadata.yaml ``custom_data``.

    Use as a context manager; :meth:`close` finalises and returns the bag's path.

    Raises
    ------
    BagError
        If ``path`` exists (and not ``overwrite``), is a file, or cannot be created.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        overwrite: bool = False,
        compression: str = "zstd",
        chunk_size: int = 1024 * 1024,
        custom_data: dict[str, str] | None = None,
    ) -> None:
        self.path = Path(path)
        if self.path.name in ("", ".", ".."):
            msg = f"{path}: not a usable bag directory name"
            raise BagError(msg)
        if compression not in _COMPRESSION:
            msg = f"compression must be one of 'zstd', 'lz4', '' (none), got {compression!r}"
            raise BagError(msg)
        if custom_data is not None and not all(
            isinstance(k, str) and isinstance(v, str) for k, v in custom_data.items()
        ):
            msg = f"custom_data must map str to str, got {custom_data!r}"
            raise BagError(msg)
        if self.path.exists() or self.path.is_symlink():
            if not overwrite:
                msg = f"{self.path} exists already; pass overwrite=True (--overwrite) to replace it"
                raise BagError(msg)
            if not self.path.is_dir():
                msg = f"{self.path} exists and is not a directory; will not replace a file"
                raise BagError(msg)
        self.partial_path = self.path.with_name(self.path.name + ".partial")
        self._overwrite = overwrite
        self._custom_data = dict(custom_data) if custom_data else None
        self._compression = compression if compression != "none" else ""
        self._file_name = f"{self.path.name}_0.mcap"
        self._topics: dict[str, _Topic] = {}
        self._schemas: dict[str, int] = {}
        self._closed = False
        try:
            if self.partial_path.exists():
                shutil.rmtree(self.partial_path)  # left by a killed writer
            self.partial_path.mkdir(parents=True)
            self._stream: IO[bytes] = (self.partial_path / self._file_name).open("xb")
        except OSError as exc:
            msg = f"{self.partial_path}: cannot create the bag directory ({exc.strerror or exc})"
            raise BagError(msg) from None
        self._mcap = McapFileWriter(
            self._stream,
            profile="ros2",
            library=_library_id(),
            chunk_size=int(chunk_size),
            compression=_COMPRESSION[compression],
        )
        self._typestore = jazzy_typestore()

    # -- context manager ------------------------------------------------------------------
    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    # -- topics ---------------------------------------------------------------------------
    def add_topic(
        self,
        name: str,
        msgtype: str,
        qos: QosProfile | tuple[QosProfile, ...] | list[QosProfile] = QOS_RELIABLE,
    ) -> None:
        """Declare a topic (before writing to it).

        ``qos`` is one profile (e.g. :data:`QOS_LATCHED` for a latched topic, so that
        ``ros2 bag play`` replays it latched) or a sequence of offered profiles (as copied from
        another bag). Adding the same topic again with the same type is a no-op.

        Raises
        ------
        BagError
            For an empty name, an unknown type, or a second type on the same topic.
        """
        self._check_open()
        if not isinstance(name, str) or not name or any(c.isspace() for c in name):
            msg = f"topic name must be a non-empty string without spaces, got {name!r}"
            raise BagError(msg)
        msgtype = normalize_msgtype(msgtype)
        profiles = as_profiles(qos)
        if name in self._topics:
            have = self._topics[name]
            if have.msgtype != msgtype:
                msg = f"{self.path}: topic {name} already has type {have.msgtype}, not {msgtype}"
                raise BagError(msg)
            return
        text, rihs = msgdef_and_hash(msgtype, self._typestore)
        if msgtype not in self._schemas:
            self._schemas[msgtype] = self._mcap.add_schema(msgtype, "ros2msg", text.encode())
        channel_id = self._mcap.add_channel(
            name,
            "cdr",
            self._schemas[msgtype],
            {"offered_qos_profiles": profiles_to_yaml(profiles), "topic_type_hash": rihs},
        )
        self._topics[name] = _Topic(name, msgtype, profiles, channel_id, rihs)

    @property
    def topics(self) -> dict[str, str]:
        """Declared topics: name -> message type."""
        return {n: t.msgtype for n, t in self._topics.items()}

    # -- messages -------------------------------------------------------------------------
    def write(self, topic: str, log_time_ns: int, msg: object) -> None:
        """Serialize and write a :func:`make_message` / rosbags message at ``log_time_ns``.

        Raises
        ------
        BagError
            Unknown topic, a message of another type, or a time outside [0, 2**64).
        """
        t = self._get_topic(topic)
        got = getattr(msg, "__msgtype__", None)
        if got != t.msgtype:
            have = got or type(msg).__name__
            msg_ = f"{self.path}: topic {topic} has type {t.msgtype}, got a {have} message"
            raise BagError(msg_)
        try:
            data = self._typestore.serialize_cdr(msg, t.msgtype)
        except Exception as exc:  # rosbags raises struct.error, AttributeError, SerdeError ...
            msg_ = f"{self.path}: cannot serialize {t.msgtype} for {topic} ({exc})"
            raise BagError(msg_) from None
        self._add(t, log_time_ns, bytes(data))

    def write_serialized(self, topic: str, log_time_ns: int, data: bytes | memoryview) -> None:
        """Write raw CDR (encapsulation header included), e.g. from rclpy's serialize_message.

        Raises
        ------
        BagError
            Unknown topic, data that is not CDR, or a time outside [0, 2**64).
        """
        t = self._get_topic(topic)
        if len(data) < 4 or data[0] != 0 or data[1] > 1:
            msg = (
                f"{self.path}: data for {topic} is not CDR (needs a 4-byte encapsulation "
                f"header 00 00/00 01), got {bytes(data[:4])!r}"
            )
            raise BagError(msg)
        self._add(t, log_time_ns, data)

    def _add(self, t: _Topic, log_time_ns: int, data: bytes | memoryview) -> None:
        if type(log_time_ns) is not int:
            log_time_ns = _as_time(log_time_ns)
        if not 0 <= log_time_ns <= _MAX_TIME:
            msg = f"log_time_ns must be in [0, 2**64) ns, got {log_time_ns}"
            raise BagError(msg)
        self._mcap.add_message(t.channel_id, log_time_ns, data)

    def serialized_writer(self, topic: str) -> Callable[[int, bytes | memoryview], None]:
        """A function ``(log_time_ns, cdr) -> None`` writing to ``topic`` with the checks done
        once here: for copying many messages known to be CDR (e.g. from a BagSource with
        ``decode=False``). Times must be ints in [0, 2**64); the data is not checked.

        Raises
        ------
        BagError
            If the topic was not added.
        """
        channel = self._get_topic(topic).channel_id
        return self._mcap.message_writer(channel)  # raises BagError once the writer is closed

    def _get_topic(self, topic: str) -> _Topic:
        self._check_open()
        try:
            return self._topics[topic]
        except KeyError:
            msg = f"{self.path}: topic {topic!r} was not added; call add_topic first"
            raise BagError(msg) from None

    def _check_open(self) -> None:
        if self._closed:
            msg = f"{self.path}: the bag writer is closed"
            raise BagError(msg)

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return self._mcap.message_count

    # -- finishing ------------------------------------------------------------------------
    def info(self) -> BagInfo:
        """The metadata as it would be written now."""
        count = self._mcap.message_count
        lo, hi = self._mcap.time_range or (0, 0)
        start, duration = lo, hi - lo
        return BagInfo(
            duration_ns=duration,
            starting_time_ns=start,
            message_count=count,
            topics=[
                TopicRecord(
                    name=t.name,
                    msgtype=t.msgtype,
                    serialization_format="cdr",
                    qos=t.qos,
                    type_description_hash=t.hash,
                    message_count=self._mcap.channel_count(t.channel_id),
                )
                for t in self._topics.values()
            ],
            relative_file_paths=[self._file_name],
            files=[FileRecord(self._file_name, start, duration, count)],
            custom_data=self._custom_data,
        )

    def close(self) -> Path:
        """Finish the MCAP file, write metadata.yaml, rename ``<path>.partial`` to ``<path>``.

        Returns
        -------
        Path
            The finished bag directory.

        Raises
        ------
        BagError
            If finishing fails (the partial directory is then removed).
        """
        if self._closed:
            return self.path
        self._closed = True
        self._mcap.closed_reason = f"{self.path}: the bag writer is closed"
        info = self.info()
        try:
            serialized = serialized_metadata_text(info)
            self._mcap.add_metadata("rosbag2", {"serialized_metadata": serialized})
            self._mcap.finish()
            self._stream.flush()
            os.fsync(self._stream.fileno())
            self._stream.close()
            meta = self.partial_path / "metadata.yaml"
            tmp = meta.with_suffix(".yaml.tmp")
            tmp.write_text(metadata_yaml_text(info, serialized), encoding="utf-8")
            tmp.replace(meta)
            self._install()
        except OSError as exc:
            self._remove_partial()
            msg = f"{self.path}: could not finish the bag ({exc.strerror or exc})"
            raise BagError(msg) from None
        return self.path

    def _install(self) -> None:
        old = None
        if self.path.exists():
            if not self._overwrite:  # appeared while writing
                msg = f"{self.path} appeared while writing; the bag stays at {self.partial_path}"
                raise BagError(msg)
            old = self.path.with_name(self.path.name + ".old")
            if old.exists():
                shutil.rmtree(old)
            self.path.rename(old)
        self.partial_path.rename(self.path)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)

    def abort(self) -> None:
        """Stop without finishing: remove ``<path>.partial``; ``<path>`` is never created."""
        if self._closed:
            return
        self._closed = True
        self._mcap.closed_reason = f"{self.path}: the bag writer is closed"
        with contextlib.suppress(OSError):
            self._stream.close()
        self._remove_partial()

    def _remove_partial(self) -> None:
        shutil.rmtree(self.partial_path, ignore_errors=True)
