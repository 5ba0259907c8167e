"""The output encoders, byte for byte against rosbags' ``serialize_cdr`` (Jazzy typestore) and
rclpy's ``serialize_message``, on randomized assessments.

The references build each message from its fields with the libraries' own message classes
(one object per point, per key-value), as the node and the replay did before the encoders.
rclpy's serializer leaves the alignment padding as its buffer held it (not zero): its bytes are
compared outside the padding, and every byte that differs must be padding (zero in ours, fewer
than 8 in a row, ending where an aligned field starts); the lengths are equal, but where rclpy
(rmw_fastrtps_cpp) sizes its output by the typesupport's estimate, which counts the alignment
of an empty double sequence and the worst-case alignment of each point's four double sequences
(48 bytes a point for 32 written): then its bytes run on past the end of the CDR with whatever
its buffer held.
"""

from __future__ import annotations

import dataclasses
import math
import struct

import numpy as np
import pytest
from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from pitchstab_ros.bag.types import jazzy_typestore
from pitchstab_ros.encode import (
    AssessmentEncoder,
    EncodeError,
    EnvelopeEncoder,
    duration_arrays,
    duration_fields,
    encode_diagnostic_array,
    encode_multiarray,
    encode_status,
    time_fields,
)
from pitchstab_ros.monitor import (
    COEFFICIENT_LABELS,
    FORECAST_LABELS,
    Assessment,
    Level,
    Regime,
    StatusFields,
    warning_status,
)
from pitchstab_ros.monitor.identify import IDENTIFICATION_LABELS
from pitchstab_ros.monitor.outputs import ENVELOPE_JOINT, identification_vector

TS = jazzy_typestore()
_T = TS.types
SEED = 20261217
CASES = 60

# ---------------------------------------------------------------------------- references


def _ns_split(x: float) -> tuple[int, int]:
    """(sec, nanosec) the old way: Python's round to the ns, floor division."""
    ns = round(x * 1e9)
    return ns // 1_000_000_000, ns % 1_000_000_000


def rb_status(f: StatusFields, hw: str):
    return _T["diagnostic_msgs/msg/DiagnosticStatus"](
        level=int(f.level),
        name=f.name,
        message=f.message,
        hardware_id=f.hardware_id or hw,
        values=[_T["diagnostic_msgs/msg/KeyValue"](key=k, value=v) for k, v in f.values],
    )


def rb_header(t: float):
    sec, nsec = _ns_split(t)
    return _T["std_msgs/msg/Header"](
        stamp=_T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec), frame_id=""
    )


def rb_array(statuses, t: float, hw: str):
    return _T["diagnostic_msgs/msg/DiagnosticArray"](
        header=rb_header(t), status=[rb_status(s, hw) for s in statuses]
    )


def rb_multiarray(label: str, data):
    n = len(data)
    return _T["std_msgs/msg/Float64MultiArray"](
        layout=_T["std_msgs/msg/MultiArrayLayout"](
            dim=[_T["std_msgs/msg/MultiArrayDimension"](label=label, size=n, stride=n)],
            data_offset=0,
        ),
        data=np.asarray(data, dtype=np.float64),
    )


def _points(a: Assessment):
    return [
        (float(t), float(e))
        for t, e in zip(a.envelope_time.tolist(), a.envelope.tolist(), strict=True)
        if math.isfinite(e)
    ]


def rb_envelope(a: Assessment):
    empty = np.zeros(0)
    pts = []
    for t, e in _points(a):
        sec, nsec = _ns_split(t)
        pts.append(
            _T["trajectory_msgs/msg/JointTrajectoryPoint"](
                positions=np.array([e]),
                velocities=empty,
                accelerations=empty,
                effort=empty,
                time_from_start=_T["builtin_interfaces/msg/Duration"](sec=sec, nanosec=nsec),
            )
        )
    return _T["trajectory_msgs/msg/JointTrajectory"](
        header=rb_header(a.t), joint_names=[ENVELOPE_JOINT], points=pts
    )


def rc_status(f: StatusFields, hw: str) -> DiagnosticStatus:
    return DiagnosticStatus(
        level=bytes([int(f.level)]),
        name=f.name,
        message=f.message,
        hardware_id=f.hardware_id or hw,
        values=[KeyValue(key=k, value=v) for k, v in f.values],
    )


def rc_array(statuses, t: float, hw: str) -> DiagnosticArray:
    m = DiagnosticArray(status=[rc_status(s, hw) for s in statuses])
    sec, nsec = _ns_split(t)
    m.header.stamp = Time(sec=sec, nanosec=nsec)
    return m


def rc_multiarray(label: str, data) -> Float64MultiArray:
    m = Float64MultiArray()
    m.layout.dim = [MultiArrayDimension(label=label, size=len(data), stride=len(data))]
    m.data = [float(x) for x in data]
    return m


def rc_envelope(a: Assessment) -> JointTrajectory:
    m = JointTrajectory(joint_names=[ENVELOPE_JOINT])
    sec, nsec = _ns_split(a.t)
    m.header.stamp = Time(sec=sec, nanosec=nsec)
    m.points = [
        JointTrajectoryPoint(positions=[e], time_from_start=Duration(sec=s, nanosec=n))
        for t, e in _points(a)
        for s, n in [_ns_split(t)]
    ]
    return m


def rosbags_bytes(msg, msgtype: str) -> bytes:
    return bytes(TS.serialize_cdr(msg, msgtype))


def assert_same_up_to_padding(ours: bytes, theirs: bytes, tail: bool = False) -> None:
    """Equal length (``tail``: ``theirs`` may run on past the end of ``ours``); every differing
    byte is padding: in a run of zeros in ``ours``, shorter than 8, that ends where an aligned
    field starts (a multiple of 4 past the 4-byte header)."""
    if tail:
        assert len(theirs) >= len(ours), (len(ours), len(theirs))
        theirs = theirs[: len(ours)]
    assert len(ours) == len(theirs), (len(ours), len(theirs))
    a = np.frombuffer(ours, np.uint8)
    b = np.frombuffer(theirs, np.uint8)
    diff = np.flatnonzero(a != b)
    if diff.size == 0:
        return
    assert (a[diff] == 0).all(), "a differing byte is not zero padding in ours"
    runs = np.split(diff, np.flatnonzero(np.diff(diff) != 1) + 1)
    for run in runs:
        start, end = int(run[0]), int(run[-1]) + 1
        aligned = end + (-(end - 4)) % 4  # where the padded field starts
        gap = a[start:aligned]
        assert (gap == 0).all() and aligned - start < 8 and aligned < len(ours), (run, len(ours))


def check_rclpy(ours: bytes, reference, cls) -> None:
    # the lengths differ only where rclpy's estimate counts alignment (see the module docstring)
    tail = cls is JointTrajectory or (cls is Float64MultiArray and ours[-4:] == b"\0\0\0\0")
    assert_same_up_to_padding(ours, serialize_message(reference), tail)
    # rclpy reads our bytes back into the same message (serialized again: NaN != NaN)
    assert_same_up_to_padding(ours, serialize_message(deserialize_message(ours, cls)), tail)


# ---------------------------------------------------------------------------- random input

_ALPHABET = [*"abcdefghijklmnopqrstuvwxyz ABC:;.,_-/0123456789", "é", "°", "α", "✈", "\t"]


def rand_text(rng: np.random.Generator, longest: int = 40) -> str:
    n = int(rng.integers(0, longest + 1))
    if rng.random() < 0.1:
        n = int(rng.integers(200, 3000))  # long
    return "".join(rng.choice(_ALPHABET, n))


def rand_float(rng: np.random.Generator) -> float:
    r = rng.random()
    if r < 0.15:
        return math.nan
    if r < 0.2:
        return float(rng.choice([math.inf, -math.inf, -0.0, 0.0, 5e-324, 1.7976931348623157e308]))
    return float(rng.normal() * 10.0 ** rng.integers(-12, 12))


def rand_time(rng: np.random.Generator) -> float:
    r = rng.random()
    if r < 0.2:
        return float(rng.integers(0, 2**31)) + int(rng.integers(0, 10**9)) * 1e-9
    if r < 0.3:
        return float(rng.choice([0.0, 2**31 - 1.0, 1e-9, 0.5e-9, 1.5e-9, 1000.9999999996]))
    return float(rng.uniform(0.0, 2e9))


def rand_status(rng: np.random.Generator) -> StatusFields:
    n = int(rng.integers(0, 40)) if rng.random() < 0.8 else int(rng.integers(100, 400))
    values = tuple((rand_text(rng, 20), rand_text(rng, 25)) for _ in range(n))
    hw = rand_text(rng, 9) if rng.random() < 0.5 else ""
    level = Level(int(rng.integers(0, 4)))
    return StatusFields(level, rand_text(rng), rand_text(rng, 90), hw, values)


def rand_assessment(rng: np.random.Generator) -> Assessment:
    kw = {k: rand_float(rng) for k in (*COEFFICIENT_LABELS, *FORECAST_LABELS)}
    n = int(rng.choice([0, 1, 2, 3, 7, 200, int(rng.integers(0, 600))]))
    if rng.random() < 0.5:
        tau = np.linspace(0.0, float(rng.uniform(0.1, 60.0)), n)
    else:
        tau = np.sort(rng.uniform(0.0, 3600.0, n))
    with np.errstate(over="ignore"):
        env = np.exp(-rng.uniform(-1.0, 1.0) * tau)  # inf where it overflows: left out
    env[rng.random(n) < float(rng.choice([0.0, 0.1, 0.9]))] = math.nan
    if n and rng.random() < 0.2:
        env[rng.integers(0, n)] = math.inf  # left out, as NaN
    return Assessment(
        rand_time(rng),
        Level(int(rng.integers(0, 4))),
        rand_text(rng, 30),
        rand_text(rng, 120),
        Regime.GENERAL,
        envelope_time=tau,
        envelope=env,
        alpha_amplitude=rand_float(rng),
        forecast_score=rand_float(rng),
        **kw,
    )


# ---------------------------------------------------------------------------- the tests


@pytest.mark.parametrize("case", range(CASES))
def test_status_and_array_bytes(case):
    rng = np.random.default_rng([SEED, case])
    hw = rand_text(rng, 11)
    f = rand_status(rng)
    ours = encode_status(f, hw)
    assert ours == rosbags_bytes(rb_status(f, hw), "diagnostic_msgs/msg/DiagnosticStatus")
    check_rclpy(ours, rc_status(f, hw), DiagnosticStatus)

    statuses = [rand_status(rng) for _ in range(int(rng.choice([0, 1, 2, 5, 12])))]
    t = rand_time(rng)
    ours = encode_diagnostic_array(statuses, t, hw)
    want = rosbags_bytes(rb_array(statuses, t, hw), "diagnostic_msgs/msg/DiagnosticArray")
    assert ours == want
    check_rclpy(ours, rc_array(statuses, t, hw), DiagnosticArray)


@pytest.mark.parametrize("case", range(CASES))
def test_assessment_outputs_bytes(case):
    rng = np.random.default_rng([SEED, 1000 + case])
    enc = AssessmentEncoder()
    for _ in range(3):  # the buffers are reused from one assessment to the next
        a = rand_assessment(rng)
        st = warning_status(a, rand_text(rng, 15), rand_text(rng, 5))
        ours = enc.status(st, "hw")
        assert ours == rosbags_bytes(rb_status(st, "hw"), "diagnostic_msgs/msg/DiagnosticStatus")
        check_rclpy(ours, rc_status(st, "hw"), DiagnosticStatus)
        for which, data in (
            ("coefficients", a.coefficient_vector()),
            ("forecast", a.forecast_vector()),
        ):
            label = ",".join(COEFFICIENT_LABELS if which == "coefficients" else FORECAST_LABELS)
            ours = getattr(enc, which)(a)
            want = rosbags_bytes(rb_multiarray(label, data), "std_msgs/msg/Float64MultiArray")
            assert ours == want, which
            check_rclpy(ours, rc_multiarray(label, data), Float64MultiArray)
        ours = enc.envelope(a)
        want = rosbags_bytes(rb_envelope(a), "trajectory_msgs/msg/JointTrajectory")
        assert ours == want
        check_rclpy(ours, rc_envelope(a), JointTrajectory)
        if rng.random() < 0.5:  # identification on (else NaN, flags 0: encoded once)
            ident = tuple(rand_float(rng) for _ in IDENTIFICATION_LABELS)
            a = dataclasses.replace(a, identification=ident)
        label, data = ",".join(IDENTIFICATION_LABELS), identification_vector(a)
        ours = enc.identification(a)
        want = rosbags_bytes(rb_multiarray(label, data), "std_msgs/msg/Float64MultiArray")
        assert ours == want == encode_multiarray(label, data)
        check_rclpy(ours, rc_multiarray(label, data), Float64MultiArray)


@pytest.mark.parametrize("n", [0, 1, 2, 5, 13, 64])
def test_multiarray_of_any_label_and_length(n):
    rng = np.random.default_rng([SEED, 7, n])
    for label in ("", "a", "ab", "abc", "abcd", rand_text(rng, 300)):
        data = [rand_float(rng) for _ in range(n)]
        ours = encode_multiarray(label, data)
        assert ours == rosbags_bytes(rb_multiarray(label, data), "std_msgs/msg/Float64MultiArray")
        check_rclpy(ours, rc_multiarray(label, data), Float64MultiArray)


def test_nan_payload_bits_are_kept():
    quiet = struct.unpack("<d", struct.pack("<Q", 0x7FF8_0000_DEAD_BEEF))[0]
    ours = encode_multiarray("x", [quiet, -math.nan])
    want = rosbags_bytes(rb_multiarray("x", [quiet, -math.nan]), "std_msgs/msg/Float64MultiArray")
    assert ours == want
    assert ours[-16:] == struct.pack("<2d", quiet, -math.nan)


def test_envelope_empty_full_and_regrown():
    enc = EnvelopeEncoder()
    tau = np.linspace(0.0, 10.0, 200)
    cases = [
        Assessment(3.25, Level.OK, "ok", "m"),  # no forecast: no points
        Assessment(3.5, Level.OK, "ok", "m", envelope_time=tau, envelope=np.exp(-tau)),
        Assessment(3.5, Level.OK, "ok", "m", envelope_time=tau, envelope=np.full(200, np.nan)),
        Assessment(  # more points than the buffer holds: it grows
            4.0, Level.OK, "ok", "m", envelope_time=np.arange(1000.0), envelope=np.ones(1000)
        ),
        Assessment(4.1, Level.OK, "ok", "m", envelope_time=tau, envelope=np.exp(-2 * tau)),
    ]
    got = [enc.encode(a) for a in cases]  # each stays valid after the next call
    for a, ours in zip(cases, got, strict=True):
        msg = rb_envelope(a)
        assert ours == rosbags_bytes(msg, "trajectory_msgs/msg/JointTrajectory")
        check_rclpy(ours, rc_envelope(a), JointTrajectory)
    assert len(TS.deserialize_cdr(got[0], "trajectory_msgs/msg/JointTrajectory").points) == 0
    assert len(TS.deserialize_cdr(got[3], "trajectory_msgs/msg/JointTrajectory").points) == 1000


def test_envelope_grid_reused_changed_in_place_and_partly_undefined():
    """The encoder skips the durations when the grid is the same read-only array as before (the
    monitor's horizon grid): every other case is still encoded from its own numbers."""
    enc = EnvelopeEncoder()
    grid = np.linspace(0.0, 5.0, 200)
    grid.flags.writeable = False
    other = np.linspace(0.0, 7.0, 200)
    other.flags.writeable = False
    live = np.linspace(0.0, 5.0, 200)  # writeable: changed in place between two calls
    partial = np.exp(grid)
    partial[150:] = np.nan  # undefined beyond c <= 0: left out
    huge = np.full(200, 1e307)  # finite, but the sum overflows
    huge[7] = np.inf
    cases = [
        (grid, np.exp(-grid)),
        (grid, np.exp(-2.0 * grid)),  # the same grid object again
        (grid, partial),
        (grid, np.exp(-grid)),  # the full grid after a filtered one
        (other, np.ones(200)),
        (grid, np.ones(200)),
        (live, np.ones(200)),
        ("live, shifted in place", np.ones(200)),
        (grid, np.full(200, 1e307)),
        (grid, huge),
        (grid, np.full(200, np.nan)),
    ]
    for i, (tau, env) in enumerate(cases):
        if isinstance(tau, str):
            live += 0.25
            tau = live
        a = Assessment(1.0 + i, Level.OK, "ok", "m", envelope_time=tau, envelope=env)
        ours = enc.encode(a)
        assert ours == rosbags_bytes(rb_envelope(a), "trajectory_msgs/msg/JointTrajectory"), i
        assert ours == EnvelopeEncoder().encode(a), i  # a fresh encoder agrees


# ---------------------------------------------------------------------------- times


def test_time_and_duration_rounding_equal_the_scalar_conversion():
    rng = np.random.default_rng([SEED, 3])
    xs = np.concatenate(
        [
            rng.uniform(-1e6, 1e6, 2000),
            np.arange(-50, 50) * 0.5e-9,  # exact half nanoseconds: round half to even
            [1000.9999999996, 2**31 - 1 + 0.999999, -(2.0**31)],
        ]
    )
    sec, nsec = duration_arrays(xs)
    for x, s, n in zip(xs.tolist(), sec.tolist(), nsec.tolist(), strict=True):
        assert (s, n) == duration_fields(x) == _ns_split(x)
        assert 0 <= n < 1_000_000_000
    assert time_fields(1000.9999999996) == (1001, 0)  # the rounding carries
    assert time_fields(0.0) == (0, 0) and time_fields(2**31 - 1.0) == (2**31 - 1, 0)
    assert duration_fields(-0.25) == (-1, 750_000_000)


@pytest.mark.parametrize(
    ("t", "why"),
    [
        (math.nan, "not a finite time"),
        (math.inf, "not a finite time"),
        (-1e-6, "outside builtin_interfaces/Time"),
        (2.0**31, "outside builtin_interfaces/Time"),
        (1.789e12, "outside builtin_interfaces/Time"),
    ],
)
def test_a_time_out_of_range_is_an_error_naming_the_field(t, why):
    with pytest.raises(EncodeError, match=rf"^header\.stamp: .*{why}"):
        time_fields(t, "header.stamp")
    with pytest.raises(EncodeError, match=r"^header\.stamp: "):
        encode_diagnostic_array([], t)
    a = Assessment(t, Level.OK, "ok", "m")
    with pytest.raises(EncodeError, match=r"^header\.stamp: "):
        EnvelopeEncoder().encode(a)


@pytest.mark.parametrize("dt", [math.nan, -math.inf, 2.0**31, -(2.0**31) - 1.0, 1e300])
def test_a_duration_out_of_range_is_an_error_naming_the_point(dt):
    with pytest.raises(EncodeError, match=r"^d: .*builtin_interfaces/Duration|^d: .*finite"):
        duration_fields(dt, "d")
    tau = np.array([0.0, 1.0, dt, 3.0])
    a = Assessment(1.0, Level.OK, "ok", "m", envelope_time=tau, envelope=np.ones(4))
    with pytest.raises(EncodeError, match=r"^points\[2\]\.time_from_start: "):
        EnvelopeEncoder().encode(a)


def test_bad_strings_are_errors_naming_the_field():
    f = StatusFields(Level.OK, "n", "m", "", (("k", "ok"), ("k2", "a\x00b")))
    with pytest.raises(EncodeError, match=r"^values\[1\]\.value: .*NUL"):
        encode_status(f)
    ok = StatusFields(Level.OK, "a", "b", "", ())
    bad = StatusFields(Level.OK, "a", "\udc80", "", ())
    with pytest.raises(EncodeError, match=r"^status\[1\]\.message: .*UTF-8"):
        encode_diagnostic_array([ok, bad], 1.0)
