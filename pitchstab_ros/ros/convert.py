"""Monitor data -> rclpy messages (and message type names -> classes). No physics here.

The fields come from :mod:`pitchstab_ros.monitor.outputs` (pure), so the node and the replay's
output bags carry the same content; this module only builds the rclpy objects.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Iterable, Sequence

from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from pitchstab_ros.monitor import Assessment, Level, StatusFields, envelope_points
from pitchstab_ros.monitor.outputs import ENVELOPE_JOINT

__all__ = [
    "LEVEL_BYTES",
    "EnvelopeMessages",
    "diagnostic_array",
    "duration_msg",
    "envelope_message",
    "import_message",
    "multiarray_message",
    "status_message",
    "time_msg",
]

#: Level -> the DiagnosticStatus bytes constants (never an int: rclpy wants bytes).
LEVEL_BYTES: dict[Level, bytes] = {
    Level.OK: DiagnosticStatus.OK,
    Level.WARN: DiagnosticStatus.WARN,
    Level.ERROR: DiagnosticStatus.ERROR,
    Level.STALE: DiagnosticStatus.STALE,
}


def import_message(msgtype: str) -> type:
    """The rclpy message class of ``"pkg/msg/Type"`` (or ``"pkg/Type"``).

    Raises
    ------
    ValueError
        The name is malformed or the package/type is not installed (names both).
    """
    parts = msgtype.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or parts[1] != "msg" or not all(parts):
        raise ValueError(f"message type must be 'pkg/msg/Type', got {msgtype!r}")
    pkg, _, name = parts
    try:
        module = importlib.import_module(f"{pkg}.msg")
        return getattr(module, name)
    except (ImportError, AttributeError) as exc:
        raise ValueError(
            f"message type {msgtype!r} is not available ({exc}); install the package {pkg!r}"
        ) from exc


def time_msg(t: float) -> Time:
    """builtin_interfaces/Time of ``t`` seconds (>= 0; rounded to the nanosecond)."""
    ns = round(t * 1e9) if math.isfinite(t) and t > 0.0 else 0
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def duration_msg(dt: float) -> Duration:
    """builtin_interfaces/Duration of ``dt`` seconds (rounded to the nanosecond)."""
    ns = round(dt * 1e9) if math.isfinite(dt) else 0
    return Duration(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def status_message(f: StatusFields, hardware_id: str = "") -> DiagnosticStatus:
    """diagnostic_msgs/DiagnosticStatus of ``f`` (``hardware_id`` when ``f`` has none)."""
    return DiagnosticStatus(
        level=LEVEL_BYTES[Level(f.level)],
        name=f.name,
        message=f.message,
        hardware_id=f.hardware_id or hardware_id,
        values=[KeyValue(key=k, value=v) for k, v in f.values],
    )


def diagnostic_array(
    statuses: Iterable[StatusFields], stamp: Time, hardware_id: str = ""
) -> DiagnosticArray:
    """diagnostic_msgs/DiagnosticArray of the statuses, header stamped ``stamp``."""
    msg = DiagnosticArray(status=[status_message(s, hardware_id) for s in statuses])
    msg.header.stamp = stamp
    return msg


def multiarray_message(label: str, data: Sequence[float]) -> Float64MultiArray:
    """std_msgs/Float64MultiArray with one dimension labelled ``label`` (comma-joined names)."""
    n = len(data)
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=label, size=n, stride=n)]
    msg.layout.data_offset = 0
    msg.data = [float(x) for x in data]
    return msg


def envelope_message(a: Assessment) -> JointTrajectory:
    """trajectory_msgs/JointTrajectory of the predicted |alpha| envelope of ``a``.

    header.stamp = the forecast time ``a.t``; one joint :data:`ENVELOPE_JOINT`; a point per
    horizon sample (time_from_start, position). No points when there is no forecast.
    """
    msg = JointTrajectory(joint_names=[ENVELOPE_JOINT])
    msg.header.stamp = time_msg(a.t)
    msg.points = [
        JointTrajectoryPoint(positions=[e], time_from_start=duration_msg(t))
        for t, e in envelope_points(a)
    ]
    return msg


class EnvelopeMessages:
    """Builds ``~/envelope`` messages like :func:`envelope_message`, reusing its points.

    A 200-point JointTrajectory costs about 1 ms of Python to build from scratch; the horizon
    grid is the same tick after tick, so the points (and their time_from_start) are kept and
    only the positions are written. A message is serialized when it is published, so reusing the
    points for the next one is safe; do not keep a returned message past the next call.
    """

    def __init__(self) -> None:
        self._pool: list[JointTrajectoryPoint] = []
        self._times: list[float] = []

    def build(self, a: Assessment) -> JointTrajectory:
        """The envelope message of ``a`` (header.stamp = ``a.t``)."""
        pts = envelope_points(a)
        pool, times = self._pool, self._times
        while len(pool) < len(pts):
            pool.append(JointTrajectoryPoint(positions=[0.0]))
            times.append(math.nan)
        for i, (t, e) in enumerate(pts):
            p = pool[i]
            if times[i] != t:
                p.time_from_start = duration_msg(t)
                times[i] = t
            p.positions[0] = e
        msg = JointTrajectory(joint_names=[ENVELOPE_JOINT])
        msg.header.stamp = time_msg(a.t)
        msg.points = pool[: len(pts)]
        return msg
