"""The sample of a stamped input message read straight from its CDR bytes: the per-message path.

:func:`pitchstab_ros.monitor.messages.sample_from_message` is the reference: it reads the fields
of a decoded message. Decoding costs more than the rest of a sample's path (rclpy's
``deserialize_message`` of a TwistStamped builds four message objects, 50-100 µs on the 2-core
test machine under load; rosbags' deserializer ~10 µs), while these types have a fixed layout
after the header: ``Time stamp`` (int32 sec, uint32 nanosec), ``string frame_id`` (uint32
length with the NUL, the bytes), then the doubles aligned to 8 from the end of the 4-byte
encapsulation header. :func:`cdr_sample` unpacks the stamp and the value with ``struct`` and
computes them as the reference does; it returns None for anything else (big-endian CDR, a
frame_id that is not UTF-8 or lacks its NUL, a length that does not fit the type, a type it
does not handle), and the caller then decodes the message. Tested number for number against the
reference on rclpy's and rosbags' serialization of randomized messages.
"""

from __future__ import annotations

import math
import struct

from .messages import INPUT_SIGNAL, check_input_type
from .types import Sample

__all__ = ["CDR_LE", "F64_CDR", "cdr_sample", "float64_value"]

#: std_msgs/msg/Float64 in CDR: the encapsulation kind (:data:`CDR_LE`), the options, the data
F64_CDR = struct.Struct("<H2xd")
CDR_LE = 0x0100  # the little-endian CDR encapsulation 00 01, read as <H

_HEAD = struct.Struct("<H2xiII")  # encapsulation kind, options, stamp sec, nanosec, frame_id length
_D1 = struct.Struct("<d")
_D3 = struct.Struct("<3d")

# sensor_msgs/Imu: orientation and its covariance (13 doubles), then angular_velocity
_IMU = struct.Struct("<104x3d")

# type -> (the doubles read, the index of the value among them or -1 for the norm of three, the
# message's size after them: how many more bytes of fixed fields follow, the value's sign)
_LAYOUT: dict[str, tuple[struct.Struct, int, int, float]] = {
    "geometry_msgs/msg/TwistStamped": (_D3, -1, 24, 1.0),  # twist.linear; then twist.angular
    "geometry_msgs/msg/Vector3Stamped": (_D3, -1, 0, 1.0),  # vector
    "geometry_msgs/msg/PointStamped": (_D3, 2, 0, 1.0),  # point.z
    "geometry_msgs/msg/WrenchStamped": (_D3, 0, 24, 1.0),  # wrench.force.x; then wrench.torque
    "sensor_msgs/msg/FluidPressure": (_D1, 0, 8, 1.0),  # fluid_pressure; then variance
    "sensor_msgs/msg/Temperature": (_D1, 0, 8, 1.0),  # temperature; then variance
    # q = -angular_velocity.y (REP 103 body frame); then its covariance, linear_acceleration and
    # its covariance (9 + 3 + 9 doubles)
    "sensor_msgs/msg/Imu": (_IMU, 1, 168, -1.0),
}


def cdr_sample(input_name: str, msgtype: str, data: bytes | memoryview) -> Sample | None:
    """The :class:`Sample` that ``sample_from_message`` makes of the message whose CDR bytes
    (encapsulation header included) are ``data`` on input ``input_name`` of type ``msgtype``
    ("pkg/msg/Type"), or None when this function does not read it (then decode the message).

    Raises
    ------
    InputError
        As ``sample_from_message``: the input does not accept the type.
    """
    layout = _LAYOUT.get(msgtype)
    if layout is None:
        check_input_type(input_name, msgtype)
        return None
    n = len(data)
    if n < 16:
        return None
    kind, sec, nanosec, flen = _HEAD.unpack_from(data)
    end = 16 + flen  # the frame_id's NUL is at end - 1
    if kind != CDR_LE or flen == 0 or end > n or data[end - 1] != 0:
        return None
    pos = 4 + ((end - 4 + 7) & ~7)  # the doubles: aligned to 8 after the encapsulation header
    doubles, which, rest, sign = layout
    size = pos + doubles.size + rest
    if not size <= n <= size + 3:  # at most the padding to 4 after the last field
        return None
    try:
        bytes(data[16 : end - 1]).decode("utf-8")
    except UnicodeDecodeError:
        return None
    check_input_type(input_name, msgtype)
    t = float(sec) + float(nanosec) * 1e-9  # stamp_to_seconds
    v = doubles.unpack_from(data, pos)
    value = math.hypot(*v) if which < 0 else (-v[which] if sign < 0.0 else v[which])  # _norm3
    return Sample(t, INPUT_SIGNAL[input_name], value)


def float64_value(data: bytes | memoryview) -> float | None:
    """The ``data`` of the std_msgs/msg/Float64 whose CDR is ``data``, or None when it is not
    little-endian CDR of that size (then decode the message)."""
    if len(data) == F64_CDR.size:
        kind, value = F64_CDR.unpack(data)
        if kind == CDR_LE:
            return value
    return None
