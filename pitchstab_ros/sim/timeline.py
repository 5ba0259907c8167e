"""What the simulator publishes, in which order, and how it records it (no rclpy here).

The sample streams of a scenario are merged into *steps*: one per distinct sample time, in time
order. A step is published as ``/clock`` at its time first, then every sample of that time, so a
subscriber that stamps messages with its (sim-time) clock on arrival sees the right time.

Topics (relative names, resolved in the node's namespace; types and QoS of docs/interface.md):

=============== ========================= ============================================
key             topic                     type, QoS
=============== ========================= ============================================
velocity        ``velocity``              std_msgs/msg/Float64, sensor data (best effort)
altitude        ``altitude``              std_msgs/msg/Float64, sensor data
density         ``density``               std_msgs/msg/Float64, sensor data
thrust          ``thrust``                std_msgs/msg/Float64, sensor data
alpha           ``alpha``                 std_msgs/msg/Float64, sensor data (optional)
truth_alpha     ``truth/alpha``           std_msgs/msg/Float64, reliable
clock           ``/clock``                rosgraph_msgs/msg/Clock, reliable
=============== ========================= ============================================

Recording goes through :mod:`pitchstab_ros.bag` with the same QoS the node offers and log time =
sim time (+ the start offset).
"""

from __future__ import annotations

import struct
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pitchstab_ros.bag import QOS_RELIABLE, QOS_SENSOR_DATA, BagWriter, QosProfile

from .sensors import SampleStream

FLOAT64 = "std_msgs/msg/Float64"
CLOCK = "rosgraph_msgs/msg/Clock"


@dataclass(frozen=True)
class TopicSpec:
    """A published topic: relative ``name``, message type, QoS (``sensor`` or ``reliable``)."""

    key: str
    name: str
    msgtype: str
    qos: str

    @property
    def bag_qos(self) -> QosProfile:
        return QOS_SENSOR_DATA if self.qos == "sensor" else QOS_RELIABLE


TOPICS: dict[str, TopicSpec] = {
    t.key: t
    for t in (
        TopicSpec("clock", "/clock", CLOCK, "reliable"),
        TopicSpec("velocity", "velocity", FLOAT64, "sensor"),
        TopicSpec("altitude", "altitude", FLOAT64, "sensor"),
        TopicSpec("density", "density", FLOAT64, "sensor"),
        TopicSpec("thrust", "thrust", FLOAT64, "sensor"),
        TopicSpec("alpha", "alpha", FLOAT64, "sensor"),
        TopicSpec("truth_alpha", "truth/alpha", FLOAT64, "reliable"),
        TopicSpec("pitch_rate", "pitch_rate", FLOAT64, "sensor"),
    )
}
# Publication order within a step (after the clock).
SAMPLE_ORDER = ("velocity", "altitude", "density", "thrust", "alpha", "truth_alpha", "pitch_rate")


@dataclass(frozen=True)
class Step:
    """All samples of one sim time ``t_ns`` (ns from the start): ``(key, value)`` in order."""

    t_ns: int
    samples: tuple[tuple[str, float], ...]


def build_steps(streams: Mapping[str, SampleStream]) -> list[Step]:
    """Merge the sample streams into time-ordered steps (ties in :data:`SAMPLE_ORDER`)."""
    keys = [k for k in SAMPLE_ORDER if k in streams]
    unknown = set(streams) - set(keys)
    if unknown:
        raise ValueError(f"no topic for signal(s) {sorted(unknown)}; known: {SAMPLE_ORDER}")
    if not keys:
        return []
    t_all = np.concatenate([streams[k].t_ns for k in keys])
    rank = np.concatenate([np.full(len(streams[k]), i) for i, k in enumerate(keys)])
    vals = np.concatenate([streams[k].value for k in keys])
    order = np.lexsort((rank, t_all))
    t_sorted, rank_sorted, val_sorted = t_all[order], rank[order], vals[order]
    cuts = np.flatnonzero(np.diff(t_sorted)) + 1
    steps: list[Step] = []
    for lo, hi in zip(np.r_[0, cuts], np.r_[cuts, t_sorted.size], strict=True):
        steps.append(
            Step(
                t_ns=int(t_sorted[lo]),
                samples=tuple(
                    (keys[int(rank_sorted[j])], float(val_sorted[j])) for j in range(lo, hi)
                ),
            )
        )
    return steps


def topic_names(namespace: str = "/") -> dict[str, str]:
    """Fully qualified topic names for ``namespace`` (key -> name)."""
    ns = "/" + namespace.strip("/")
    out = {}
    for k, t in TOPICS.items():
        out[k] = t.name if t.name.startswith("/") else (ns.rstrip("/") + "/" + t.name)
    return out


# CDR (little endian, encapsulation 00 01 00 00) of the two message types published.
def float64_cdr(value: float) -> bytes:
    """std_msgs/msg/Float64 as CDR bytes."""
    return b"\x00\x01\x00\x00" + struct.pack("<d", value)


def clock_cdr(t_ns: int) -> bytes:
    """rosgraph_msgs/msg/Clock (builtin_interfaces/Time sec, nanosec) as CDR bytes."""
    return b"\x00\x01\x00\x00" + struct.pack("<iI", t_ns // 1_000_000_000, t_ns % 1_000_000_000)


class Recorder:
    """Records published steps into a rosbag2 bag (``pitchstab_ros.bag.BagWriter``).

    ``names`` maps topic keys to their fully qualified names; ``keys`` are the topics present.
    Only topics that get messages are declared. ``start_ns`` is added to every log time.
    """

    def __init__(
        self,
        path: str | Path,
        keys: Iterable[str],
        names: Mapping[str, str] | None = None,
        start_ns: int = 0,
        overwrite: bool = False,
        custom_data: dict[str, str] | None = None,
    ) -> None:
        self.names = dict(names) if names is not None else topic_names()
        self.start_ns = int(start_ns)
        self.writer = BagWriter(path, overwrite=overwrite, custom_data=custom_data)
        for k in ("clock", *keys):
            spec = TOPICS[k]
            self.writer.add_topic(self.names[k], spec.msgtype, spec.bag_qos)

    def write_step(self, step: Step) -> None:
        t = self.start_ns + step.t_ns
        self.writer.write_serialized(self.names["clock"], t, clock_cdr(t))
        for key, value in step.samples:
            self.writer.write_serialized(self.names[key], t, float64_cdr(value))

    def close(self) -> Path:
        return self.writer.close()

    def abort(self) -> None:
        self.writer.abort()


def record_steps(
    path: str | Path,
    steps: Sequence[Step],
    keys: Iterable[str],
    start_ns: int = 0,
    overwrite: bool = False,
    custom_data: dict[str, str] | None = None,
) -> Path:
    """Write every step into a new bag at ``path`` (no DDS); returns the bag directory."""
    rec = Recorder(path, keys, start_ns=start_ns, overwrite=overwrite, custom_data=custom_data)
    try:
        for s in steps:
            rec.write_step(s)
    except BaseException:
        rec.abort()
        raise
    return rec.close()
