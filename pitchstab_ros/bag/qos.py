"""QoS profiles as rosbag2 records them (``offered_qos_profiles``), without rclpy.

rosbag2 stores, per topic, the list of QoS profiles the publishers offered. Metadata version 9
(Jazzy) writes the policies by name (``reliable``, ``transient_local``) and the list as YAML; in
the MCAP channel metadata the same list is a YAML string. Older bags (versions 4-8) write the
rmw enum integers inside a YAML string. :func:`parse_qos_profiles` reads all of them;
:meth:`QosProfile.to_dict` writes the version 9 form.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import yaml

from ..text import first_line
from .errors import BagError

# RMW_DURATION_INFINITE as rosbag2 writes it (sec, nsec).
DURATION_INFINITE: tuple[int, int] = (9223372036, 854775807)

_FOXY_INFINITE = {(0x7FFFFFFF, 0xFFFFFFFF), (0x7FFFFFFF, 0x7FFFFFFF)}

# rmw enum values (rmw/types.h) -> the names rosbag2 writes from metadata version 9 on.
_HISTORY = {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"}
_RELIABILITY = {
    0: "system_default",
    1: "reliable",
    2: "best_effort",
    3: "unknown",
    4: "best_available",
}
_DURABILITY = {
    0: "system_default",
    1: "transient_local",
    2: "volatile",
    3: "unknown",
    4: "best_available",
}
_LIVELINESS = {
    0: "system_default",
    1: "automatic",
    2: "manual_by_node",
    3: "manual_by_topic",
    4: "unknown",
    5: "best_available",
}


@dataclass(frozen=True)
class QosProfile:
    """One offered QoS profile (rmw_qos_profile_t fields, policies by their rosbag2 v9 names).

    Durations are ``(sec, nsec)``; :data:`DURATION_INFINITE` is what a Jazzy recording shows
    for "no deadline / lifespan / lease".
    """

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline: tuple[int, int] = DURATION_INFINITE
    lifespan: tuple[int, int] = DURATION_INFINITE
    liveliness: str = "automatic"
    liveliness_lease_duration: tuple[int, int] = DURATION_INFINITE
    avoid_ros_namespace_conventions: bool = False

    def to_dict(self) -> dict[str, Any]:
        """The profile as rosbag2 metadata version 9 writes it (key order as rosbag2's)."""
        return {
            "history": self.history,
            "depth": int(self.depth),
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": {"sec": int(self.deadline[0]), "nsec": int(self.deadline[1])},
            "lifespan": {"sec": int(self.lifespan[0]), "nsec": int(self.lifespan[1])},
            "liveliness": self.liveliness,
            "liveliness_lease_duration": {
                "sec": int(self.liveliness_lease_duration[0]),
                "nsec": int(self.liveliness_lease_duration[1]),
            },
            "avoid_ros_namespace_conventions": bool(self.avoid_ros_namespace_conventions),
        }

    def describe(self) -> str:
        """Short human-readable form, e.g. ``"reliable, transient_local, keep_last 1"``."""
        hist = f"keep_last {self.depth}" if self.history == "keep_last" else self.history
        return f"{self.reliability}, {self.durability}, {hist}"

    @classmethod
    def from_dict(cls, item: dict[str, Any]) -> QosProfile:
        """Read one profile written by any rosbag2 version (enum integers or names).

        Raises
        ------
        BagError
            If a key is missing or a value has the wrong type.
        """
        try:
            return cls(
                history=_policy(item["history"], _HISTORY),
                depth=int(item.get("depth", 0)),
                reliability=_policy(item["reliability"], _RELIABILITY),
                durability=_policy(item["durability"], _DURABILITY),
                deadline=_duration(item.get("deadline")),
                lifespan=_duration(item.get("lifespan")),
                liveliness=_policy(item.get("liveliness", 1), _LIVELINESS),
                liveliness_lease_duration=_duration(item.get("liveliness_lease_duration")),
                avoid_ros_namespace_conventions=bool(
                    item.get("avoid_ros_namespace_conventions", False)
                ),
            )
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            msg = f"QoS profile {item!r} is not a rosbag2 offered_qos_profiles entry ({exc!r})"
            raise BagError(msg) from None


def _policy(value: object, names: dict[int, str]) -> str:
    if isinstance(value, bool):
        raise TypeError(value)
    if isinstance(value, int):
        return names.get(value, "unknown")
    text = str(value).strip().lower()
    if text not in names.values():
        raise ValueError(f"unknown policy {value!r}")
    return text


def _duration(value: object) -> tuple[int, int]:
    if value is None:
        return DURATION_INFINITE
    if not isinstance(value, dict):
        raise TypeError(value)
    sec_nsec = int(value["sec"]), int(value["nsec"])
    # Foxy-era "infinite" values of Fast DDS and Connext, read as infinite as rosbag2 does.
    if sec_nsec in _FOXY_INFINITE:
        return DURATION_INFINITE
    return sec_nsec


QOS_SENSOR_DATA = QosProfile(reliability="best_effort", durability="volatile", depth=10)
"""Sensor data: best effort, volatile, keep last 10 (the inputs; autopilots publish so)."""
QOS_RELIABLE = QosProfile(reliability="reliable", durability="volatile", depth=10)
"""Reliable, volatile, keep last 10 (coefficients, diagnostics)."""
QOS_LATCHED = QosProfile(reliability="reliable", durability="transient_local", depth=1)
"""Reliable, transient local, keep last 1: replays latched (warning, forecast)."""


def as_profiles(
    qos: QosProfile | tuple[QosProfile, ...] | list[QosProfile],
) -> tuple[QosProfile, ...]:
    """Normalise a profile or a sequence of profiles to a tuple."""
    if isinstance(qos, QosProfile):
        return (qos,)
    profiles = tuple(qos)
    for p in profiles:
        if not isinstance(p, QosProfile):
            msg = f"qos must be a QosProfile (e.g. QOS_RELIABLE) or a sequence of them, got {p!r}"
            raise BagError(msg)
    return profiles


def profiles_to_list(profiles: tuple[QosProfile, ...]) -> list[dict[str, Any]]:
    """Profiles as the YAML list of metadata.yaml version 9."""
    return [p.to_dict() for p in profiles]


@lru_cache(maxsize=64)  # the same few profiles on every topic of every bag written
def profiles_to_yaml(profiles: tuple[QosProfile, ...]) -> str:
    """Profiles as the YAML string of the MCAP channel metadata ``offered_qos_profiles``.

    The same list as in metadata.yaml, dumped block style without a trailing newline, as
    rosbag2's ``serialize_rclcpp_qos_vector`` does (``""`` for no profile).
    """
    if not profiles:
        return ""
    return yaml.safe_dump(
        profiles_to_list(profiles), sort_keys=False, default_flow_style=False
    ).strip()


def parse_qos_profiles(value: object) -> tuple[QosProfile, ...]:
    """Read ``offered_qos_profiles`` in any form rosbag2 wrote it (YAML string or list).

    Raises
    ------
    BagError
        If the text is not YAML or an entry is malformed.
    """
    if value is None or value == "":
        return ()
    if isinstance(value, str):
        return _parse_qos_text(value)
    return _profiles_from(value)


@lru_cache(maxsize=256)  # the same few texts on every channel of every bag read
def _parse_qos_text(text: str) -> tuple[QosProfile, ...]:
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        msg = f"offered_qos_profiles is not YAML ({first_line(exc)})"
        raise BagError(msg) from None
    if value is None:
        return ()
    return _profiles_from(value)


def _profiles_from(value: object) -> tuple[QosProfile, ...]:
    if not isinstance(value, list):
        msg = f"offered_qos_profiles must be a list of profiles, got {type(value).__name__}"
        raise BagError(msg)
    out = []
    for item in value:
        if not isinstance(item, dict):
            msg = f"offered_qos_profiles entry must be a mapping, got {item!r}"
            raise BagError(msg)
        out.append(QosProfile.from_dict(item))
    return tuple(out)


def describe_profiles(profiles: tuple[QosProfile, ...]) -> str:
    """``"reliable, volatile, keep_last 10"``; several joined by ``"; "``; ``"unknown"`` if none."""
    if not profiles:
        return "unknown"
    return "; ".join(dict.fromkeys(p.describe() for p in profiles))
