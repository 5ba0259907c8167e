"""monitor.cdr_inputs.cdr_sample (the stamped inputs read from their CDR bytes) against the
reference, sample_from_message of the decoded message, number for number, on rclpy's and
rosbags' serialization of randomized messages; and None (decode instead) for what it does not
read."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest
from geometry_msgs.msg import PointStamped, TwistStamped, Vector3Stamped, WrenchStamped
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import FluidPressure, Imu, NavSatFix, Temperature
from std_msgs.msg import Float64

from pitchstab_ros.bag.types import jazzy_typestore
from pitchstab_ros.monitor import InputError, sample_from_message
from pitchstab_ros.monitor.cdr_inputs import cdr_sample, float64_value

TS = jazzy_typestore()
F64 = "std_msgs/msg/Float64"
SEED = 20261218

# input, type, rclpy class, the fields to randomize (dotted paths to doubles)
CASES = [
    ("velocity", "geometry_msgs/msg/TwistStamped", TwistStamped, ("twist.linear", "twist.angular")),
    ("velocity", "geometry_msgs/msg/Vector3Stamped", Vector3Stamped, ("vector",)),
    ("altitude", "geometry_msgs/msg/PointStamped", PointStamped, ("point",)),
    ("thrust", "geometry_msgs/msg/WrenchStamped", WrenchStamped, ("wrench.force", "wrench.torque")),
    ("pressure", "sensor_msgs/msg/FluidPressure", FluidPressure, ("fluid_pressure", "variance")),
    ("temperature", "sensor_msgs/msg/Temperature", Temperature, ("temperature", "variance")),
    (
        "pitch_rate",
        "sensor_msgs/msg/Imu",
        Imu,
        (
            *("orientation", "orientation_covariance", "angular_velocity"),
            *(
                "angular_velocity_covariance",
                "linear_acceleration",
                "linear_acceleration_covariance",
            ),
        ),
    ),
]
FRAMES = ("", "a", "ab", "abc", "base_link", "ünïcode", "x" * 13, "日本")


def _value(rng: np.random.Generator) -> float:
    k = int(rng.integers(0, 10))
    if k == 0:
        return float(rng.choice([math.nan, math.inf, -math.inf, 0.0, -0.0, 1e308, -1e308]))
    return float(rng.normal(0.0, 10.0 ** float(rng.integers(-3, 6))))


def _fill(msg: object, fields: tuple[str, ...], rng: np.random.Generator) -> None:
    for path in fields:
        *parents, leaf = path.split(".")
        obj = msg
        for p in parents:
            obj = getattr(obj, p)
        target = getattr(obj, leaf)
        if isinstance(target, float):
            setattr(obj, leaf, _value(rng))
        elif isinstance(target, np.ndarray):  # a covariance
            setattr(obj, leaf, np.array([_value(rng) for _ in range(target.size)]))
        else:  # a Vector3, Point or Quaternion
            for c in "xyzw" if hasattr(target, "w") else "xyz":
                setattr(target, c, _value(rng))


def _same(a, b) -> bool:
    return (
        a.signal == b.signal
        and struct.pack("<d", a.t) == struct.pack("<d", b.t)
        and (struct.pack("<d", a.value) == struct.pack("<d", b.value))
    )


@pytest.mark.parametrize(("name", "msgtype", "cls", "fields"), CASES)
def test_cdr_sample_equals_the_decoded_message(name, msgtype, cls, fields):
    rng = np.random.default_rng([SEED, CASES.index((name, msgtype, cls, fields))])
    for i in range(200):
        msg = cls()
        msg.header.stamp.sec = int(rng.integers(0, 2**31))
        msg.header.stamp.nanosec = int(rng.integers(0, 10**9))
        msg.header.frame_id = FRAMES[i % len(FRAMES)]
        _fill(msg, fields, rng)
        data = serialize_message(msg)
        want = sample_from_message(name, msgtype, deserialize_message(data, cls), math.nan)
        got = cdr_sample(name, msgtype, data)
        assert got is not None and _same(got, want), (i, got, want)
        # the same message through rosbags (the replay's bags): the same bytes, the same sample
        rb = TS.deserialize_cdr(data, msgtype)
        rb_data = bytes(TS.serialize_cdr(rb, msgtype))
        got = cdr_sample(name, msgtype, rb_data)
        assert got is not None and _same(got, want), (i, got, want)
        assert _same(sample_from_message(name, msgtype, rb, math.nan), want)


def test_what_it_does_not_read_is_none():
    msg = TwistStamped()
    msg.header.frame_id = "base"
    msg.twist.linear.x = 3.0
    data = serialize_message(msg)
    assert cdr_sample("velocity", "geometry_msgs/msg/TwistStamped", data).value == 3.0
    rb = TS.deserialize_cdr(data, "geometry_msgs/msg/TwistStamped")
    big = bytes(TS.serialize_cdr(rb, "geometry_msgs/msg/TwistStamped", little_endian=False))
    assert cdr_sample("velocity", "geometry_msgs/msg/TwistStamped", big) is None  # big-endian
    for cut in (0, 3, 15, 20, len(data) - 1):
        assert cdr_sample("velocity", "geometry_msgs/msg/TwistStamped", data[:cut]) is None
    assert cdr_sample("velocity", "geometry_msgs/msg/TwistStamped", data + bytes(8)) is None
    bad = bytearray(data)
    bad[16] = 0xFF  # the frame_id is not UTF-8
    assert cdr_sample("velocity", "geometry_msgs/msg/TwistStamped", bytes(bad)) is None
    bad = bytearray(data)
    bad[12:16] = struct.pack("<I", 4)  # the length leaves out the NUL
    assert cdr_sample("velocity", "geometry_msgs/msg/TwistStamped", bytes(bad)) is None
    bad[12:16] = struct.pack("<I", 0)  # no NUL at all
    assert cdr_sample("velocity", "geometry_msgs/msg/TwistStamped", bytes(bad)) is None
    fix = serialize_message(NavSatFix())  # not read here: decoded by the caller
    assert cdr_sample("altitude", "sensor_msgs/msg/NavSatFix", fix) is None
    with pytest.raises(InputError):  # as sample_from_message: not a type of that input
        cdr_sample("density", "geometry_msgs/msg/TwistStamped", data)
    with pytest.raises(InputError):
        cdr_sample("density", "sensor_msgs/msg/NavSatFix", fix)


def test_float64_value_equals_the_decoded_message():
    rng = np.random.default_rng([SEED, 99])
    for _ in range(300):
        msg = Float64(data=_value(rng))
        data = serialize_message(msg)
        want = deserialize_message(data, Float64).data
        assert struct.pack("<d", float64_value(data)) == struct.pack("<d", want)
        rb_data = bytes(TS.serialize_cdr(TS.deserialize_cdr(data, F64), F64))
        assert struct.pack("<d", float64_value(rb_data)) == struct.pack("<d", want)
    rb = TS.deserialize_cdr(serialize_message(Float64(data=2.5)), F64)
    big = bytes(TS.serialize_cdr(rb, F64, little_endian=False))
    assert float64_value(big) is None  # big-endian: decoded instead
    assert float64_value(serialize_message(Float64(data=2.5)) + b"\0") is None
    assert float64_value(b"\x00\x01\x00\x00") is None


def test_imu_pitch_rate_is_minus_angular_velocity_y():
    """REP 103 body frame (x forward, y left, z up): a nose-up rotation is about -y."""
    msg = Imu()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 500_000_000
    msg.header.frame_id = "imu_link"
    msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = 0.5, 0.25, -2.0
    data = serialize_message(msg)
    got = cdr_sample("pitch_rate", "sensor_msgs/msg/Imu", data)
    assert (got.t, got.value) == (12.5, -0.25)
    assert sample_from_message("pitch_rate", "sensor_msgs/msg/Imu", msg, 0.0).value == -0.25
    for cut in (len(data) - 8, len(data) - 1):
        assert cdr_sample("pitch_rate", "sensor_msgs/msg/Imu", data[:cut]) is None
    with pytest.raises(InputError):
        cdr_sample("alpha", "sensor_msgs/msg/Imu", data)
