"""Monitor data -> what the node publishes (and message type names -> classes). No physics here.

The node publishes the CDR bytes of :mod:`pitchstab_ros.encode` (the replay writes the same
bytes into its output bags). The rclpy messages built here are those bytes read back by rclpy
(``deserialize_message``), for code and tests that want message objects: one encoder for both.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterable, Sequence

from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from pitchstab_ros.encode import (
    EnvelopeEncoder,
    duration_fields,
    encode_diagnostic_array,
    encode_multiarray,
    encode_status,
    time_fields,
)
from pitchstab_ros.monitor import Assessment, Level, StatusFields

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
    """builtin_interfaces/Time of ``t`` seconds, rounded to the nanosecond.

    Raises
    ------
    pitchstab_ros.encode.EncodeError
        ``t`` is not a Time here (NaN, negative, 2**31 s or later).
    """
    sec, nanosec = time_fields(t, "stamp")
    return Time(sec=sec, nanosec=nanosec)


def duration_msg(dt: float) -> Duration:
    """builtin_interfaces/Duration of ``dt`` seconds, rounded to the nanosecond.

    Raises
    ------
    pitchstab_ros.encode.EncodeError
        ``dt`` is NaN, infinite or beyond the int32 seconds.
    """
    sec, nanosec = duration_fields(dt, "duration")
    return Duration(sec=sec, nanosec=nanosec)


def status_message(f: StatusFields, hardware_id: str = "") -> DiagnosticStatus:
    """diagnostic_msgs/DiagnosticStatus of ``f`` (``hardware_id`` when ``f`` has none)."""
    return deserialize_message(encode_status(f, hardware_id), DiagnosticStatus)


def diagnostic_array(
    statuses: Iterable[StatusFields], stamp: Time | float, hardware_id: str = ""
) -> bytes:
    """The CDR bytes of the diagnostic_msgs/DiagnosticArray of the statuses, header stamped
    ``stamp`` (a Time, or s): what the node publishes on ``/diagnostics`` (the publisher takes
    the bytes as they are).

    Raises
    ------
    pitchstab_ros.encode.EncodeError
        The stamp is not a Time here, or a string cannot be written (names the field).
    """
    t = (stamp.sec, stamp.nanosec) if isinstance(stamp, Time) else stamp
    return encode_diagnostic_array(statuses, t, hardware_id)


def multiarray_message(label: str, data: Sequence[float]) -> Float64MultiArray:
    """std_msgs/Float64MultiArray with one dimension labelled ``label`` (comma-joined names)."""
    return deserialize_message(encode_multiarray(label, data), Float64MultiArray)


def envelope_message(a: Assessment) -> JointTrajectory:
    """trajectory_msgs/JointTrajectory of the predicted |alpha| envelope of ``a``.

    header.stamp = the forecast time ``a.t``; one joint
    :data:`pitchstab_ros.monitor.outputs.ENVELOPE_JOINT`; a point per horizon sample
    (time_from_start, position) where the envelope is defined. No points without a forecast.
    """
    return deserialize_message(EnvelopeEncoder().encode(a), JointTrajectory)


class EnvelopeMessages:
    """Builds ``~/envelope`` messages like :func:`envelope_message`, with one reused encoder
    (the node itself publishes the encoder's bytes; this is for code that wants messages)."""

    def __init__(self) -> None:
        self._encoder = EnvelopeEncoder()

    def build(self, a: Assessment) -> JointTrajectory:
        """The envelope message of ``a`` (header.stamp = ``a.t``)."""
        return deserialize_message(self._encoder.encode(a), JointTrajectory)
