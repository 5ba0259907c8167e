"""Message -> :class:`Sample`, written once for every shell (the node, the replay, the simulator).

Fields are read by name, so rclpy messages and rosbags dataclasses work alike. The value is not
judged here (NaN, negative density, ...): :meth:`Monitor.push` judges and counts it.

Inputs, default type first (then the others accepted), and the value read:

- velocity: std_msgs/msg/Float64; geometry_msgs/msg/TwistStamped, geometry_msgs/msg/Vector3Stamped,
  nav_msgs/msg/Odometry (the norm of the linear velocity), m/s.
- altitude: std_msgs/msg/Float64; geometry_msgs/msg/PointStamped (z), sensor_msgs/msg/NavSatFix
  (altitude), nav_msgs/msg/Odometry (pose.pose.position.z), m.
- density: std_msgs/msg/Float64, kg/m^3.
- pressure: sensor_msgs/msg/FluidPressure (``fluid_pressure``); std_msgs/msg/Float64, static Pa.
- temperature: sensor_msgs/msg/Temperature (``temperature``); std_msgs/msg/Float64, static deg C.
- thrust: std_msgs/msg/Float64; geometry_msgs/msg/WrenchStamped (wrench.force.x), N.
- alpha: std_msgs/msg/Float64, rad.
- pitch_rate: std_msgs/msg/Float64 (q, positive nose up); sensor_msgs/msg/Imu (q =
  -angular_velocity.y: the IMU body frame of REP 103 is x forward, y left, z up), rad/s.

Stamped types are timed by ``header.stamp``; ``std_msgs/msg/Float64`` by the receive time (the
node clock on arrival, sim time honoured; the log time in a replay).
"""

from __future__ import annotations

import math
from typing import Any

from .types import Sample, Signal

__all__ = [
    "INPUT_NAMES",
    "INPUT_SIGNAL",
    "INPUT_TYPES",
    "InputError",
    "check_input_type",
    "sample_from_message",
    "stamp_to_seconds",
]

INPUT_NAMES: tuple[str, ...] = (
    "velocity",
    "altitude",
    "density",
    "pressure",
    "temperature",
    "thrust",
    "alpha",
    "pitch_rate",
)

_F64 = "std_msgs/msg/Float64"
INPUT_TYPES: dict[str, tuple[str, ...]] = {
    "velocity": (
        _F64,
        "geometry_msgs/msg/TwistStamped",
        "geometry_msgs/msg/Vector3Stamped",
        "nav_msgs/msg/Odometry",
    ),
    "altitude": (
        _F64,
        "geometry_msgs/msg/PointStamped",
        "sensor_msgs/msg/NavSatFix",
        "nav_msgs/msg/Odometry",
    ),
    "density": (_F64,),
    "pressure": ("sensor_msgs/msg/FluidPressure", _F64),
    "temperature": ("sensor_msgs/msg/Temperature", _F64),
    "thrust": (_F64, "geometry_msgs/msg/WrenchStamped"),
    "alpha": (_F64,),
    "pitch_rate": (_F64, "sensor_msgs/msg/Imu"),
}

INPUT_SIGNAL: dict[str, Signal] = {name: Signal(name) for name in INPUT_NAMES}


class InputError(ValueError):
    """An input name or message type the monitor does not support."""


def _normalise(msgtype: str) -> str:
    """Accept "pkg/msg/Type" and the short "pkg/Type" form."""
    parts = msgtype.split("/")
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    return msgtype


def check_input_type(input_name: str, msgtype: str) -> None:
    """Raise :class:`InputError` unless ``msgtype`` is accepted on input ``input_name``.

    Parameters
    ----------
    input_name : str
        One of :data:`INPUT_NAMES`.
    msgtype : str
        "pkg/msg/Type" (or "pkg/Type").
    """
    if input_name not in INPUT_TYPES:
        raise InputError(f"unknown input {input_name!r}; the inputs are {list(INPUT_NAMES)}")
    if _normalise(msgtype) not in INPUT_TYPES[input_name]:
        raise InputError(
            f"input {input_name!r} does not accept type {msgtype!r}; "
            f"accepted: {list(INPUT_TYPES[input_name])}"
        )


def stamp_to_seconds(stamp: Any) -> float:
    """builtin_interfaces/Time -> seconds: ``sec + nanosec * 1e-9``."""
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9


def _norm3(v: Any) -> float:
    return math.hypot(float(v.x), float(v.y), float(v.z))  # inf, not OverflowError, if huge


_STAMPED_VALUE = {
    "geometry_msgs/msg/TwistStamped": lambda m: _norm3(m.twist.linear),
    "geometry_msgs/msg/Vector3Stamped": lambda m: _norm3(m.vector),
    "geometry_msgs/msg/PointStamped": lambda m: float(m.point.z),
    "sensor_msgs/msg/NavSatFix": lambda m: float(m.altitude),
    "geometry_msgs/msg/WrenchStamped": lambda m: float(m.wrench.force.x),
    "sensor_msgs/msg/FluidPressure": lambda m: float(m.fluid_pressure),
    "sensor_msgs/msg/Temperature": lambda m: float(m.temperature),
    # pitch rate, positive nose up, from a REP 103 body frame (x forward, y left, z up)
    "sensor_msgs/msg/Imu": lambda m: -float(m.angular_velocity.y),
}


def _odometry_value(input_name: str, msg: Any) -> float:
    if input_name == "velocity":
        return _norm3(msg.twist.twist.linear)
    return float(msg.pose.pose.position.z)


def sample_from_message(input_name: str, msgtype: str, msg: object, receive_time: float) -> Sample:
    """The :class:`Sample` of one message on input ``input_name``.

    Parameters
    ----------
    input_name : str
        One of :data:`INPUT_NAMES`.
    msgtype : str
        The message type, "pkg/msg/Type" (must be accepted for the input).
    msg : object
        An rclpy message or a rosbags dataclass of that type.
    receive_time : float
        Arrival time, s (node clock, or the bag's log time); the stamp of Float64 messages.

    Returns
    -------
    Sample
        Stamped types: ``header.stamp``; Float64: ``receive_time``. The value per the module
        table, in SI units (temperature in deg C, as the message carries it).

    Raises
    ------
    InputError
        Unsupported input or type, or a message without the expected fields.
    """
    check_input_type(input_name, msgtype)
    mt = _normalise(msgtype)
    signal = INPUT_SIGNAL[input_name]
    try:
        if mt == _F64:
            return Sample(float(receive_time), signal, float(msg.data))  # type: ignore[attr-defined]
        t = stamp_to_seconds(msg.header.stamp)  # type: ignore[attr-defined]
        if mt == "nav_msgs/msg/Odometry":
            return Sample(t, signal, _odometry_value(input_name, msg))
        return Sample(t, signal, _STAMPED_VALUE[mt](msg))
    except AttributeError as exc:
        raise InputError(
            f"message on input {input_name!r} lacks a field of {msgtype!r} ({exc}); "
            "check that the publisher sends that type"
        ) from exc
