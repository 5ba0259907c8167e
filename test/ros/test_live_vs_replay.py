"""The live node over DDS and the offline replay give the same answers for the same flight.

The first 45 s of a shipped bag (``bags/reentry_probe``, recorded by the simulator) are turned
into a flight bag of stamped messages (TwistStamped, PointStamped, WrenchStamped, and the density
as FluidPressure + Temperature at 15 °C, each stamped with the sample's time). Its inputs are
published to a real ``pitchstab_monitor`` process with their original timing on sim time, and
the node's ``~/coefficients`` and ``~/warning`` are recorded by a separate subscriber. Header
stamps make the node's samples independent of how the topics interleave on arrival (a
std_msgs/Float64 sample that overtook its /clock would be stamped one step early).
``pitchstab_replay`` runs the same bag with the same parameter files. The
two must agree: the same warnings (level, reason) at the same times, and the coefficient vectors
of every forecast tick equal to a tight tolerance (decoded messages). And, received raw (CDR),
the same BYTES for the same assessments on every output topic: ``~/coefficients``,
``~/forecast``, ``~/envelope`` and ``~/identification`` (NaN here: no alpha input) of every
tick, and the sequence of distinct ``~/warning``
statuses (the latched repeats of the node's timer aside). Both go through
:mod:`pitchstab_ros.encode`; ``/diagnostics`` differs in content (the node's own status, the
input rates on the node clock), so there both are shown to be the encoder's bytes of what they
hold (decoded and encoded again, identical, zero padding included).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest
from node_harness import (
    RELIABLE_DEEP,
    NodeProcess,
    Probe,
    key_values,
    reliable_input_overrides,
    write_params,
)

from pitchstab_ros import paths
from pitchstab_ros.bag import QOS_SENSOR_DATA, BagWriter, make_message, open_bag
from pitchstab_ros.monitor import OUTPUT_TOPICS
from pitchstab_ros.physics import R_AIR
from pitchstab_ros.replay import ReplayOptions, replay_bag
from pitchstab_ros.ros.convert import import_message

pytestmark = [pytest.mark.ros, pytest.mark.slow(40)]

BAG = paths.share_dir() / "bags" / "reentry_probe"
VEHICLE = paths.vehicle_file("reentry_probe")
INPUTS = ("velocity", "altitude", "pressure", "temperature", "thrust")
TYPES = {
    "velocity": "geometry_msgs/msg/TwistStamped",
    "altitude": "geometry_msgs/msg/PointStamped",
    "pressure": "sensor_msgs/msg/FluidPressure",
    "temperature": "sensor_msgs/msg/Temperature",
    "thrust": "geometry_msgs/msg/WrenchStamped",
}
T_AIR_C = 15.0  # the converted bag's static temperature; p = rho R T
LIVE_UNTIL_S = 45.0  # past the first WARN (8.5 s) and the first ERROR (38.8 s)
RATE_FACTOR = 2.0  # sim time runs at twice real time: 22.5 s of wall time
COEFF_RTOL = 1e-12  # same samples, same code: only the last bits may differ (none expected)


def _level(status) -> int:
    return status.level[0] if isinstance(status.level, bytes | bytearray) else int(status.level)


def _changes(statuses) -> list[tuple[int, str, float]]:
    """(level, reason, t) at every change of level or reason, in order; without the node's
    start-up status ("no assessment yet", latched before any input), which a subscriber that
    joins after the node started may or may not see."""
    out: list[tuple[int, str, float]] = []
    for st in statuses:
        kv = key_values(st)
        if kv.get("reason") == "stale_input" and not out:
            continue
        key = (_level(st), kv.get("reason", ""))
        if not out or out[-1][:2] != key:
            out.append((*key, float(kv.get("t", "nan"))))
    return out


def _stamped_fields(name: str, t_ns: int, value: float) -> dict:
    stamp = {"sec": t_ns // 1_000_000_000, "nanosec": t_ns % 1_000_000_000}
    return {
        "velocity": {"twist": {"linear": {"x": value}}},
        "altitude": {"point": {"z": value}},
        "pressure": {"fluid_pressure": value * R_AIR * (T_AIR_C + 273.15)},
        "temperature": {"temperature": T_AIR_C},
        "thrust": {"wrench": {"force": {"x": value}}},
    }[name] | {"header": {"stamp": stamp}}


@pytest.fixture(scope="module")
def flight(tmp_path_factory) -> tuple[Path, Path, list[tuple[int, str, dict]]]:
    """The converted bag, a params file selecting its types, and its messages in time order."""
    tmp = tmp_path_factory.mktemp("flight")
    events: list[tuple[int, str, dict]] = []
    for m in open_bag(BAG).messages(["/velocity", "/altitude", "/density", "/thrust"]):
        if m.log_time_ns * 1e-9 > LIVE_UNTIL_S:
            break
        name = m.topic[1:]
        for inp in ("pressure", "temperature") if name == "density" else (name,):
            events.append((m.log_time_ns, inp, _stamped_fields(inp, m.log_time_ns, m.msg.data)))
    bag = tmp / "stamped"
    with BagWriter(bag) as w:
        for name in INPUTS:
            w.add_topic(f"/{name}", TYPES[name], QOS_SENSOR_DATA)
        for t_ns, name, fields in events:
            w.write(f"/{name}", t_ns, make_message(TYPES[name], **fields))
    params = write_params(
        tmp / "types.yaml",
        {"atmosphere.source": "pressure_temperature"}
        | {f"inputs.{n}.type": TYPES[n] for n in INPUTS},
    )
    return bag, params, events


OUT = {
    "warning": "/pitchstab_monitor/warning",
    "coefficients": "/pitchstab_monitor/coefficients",
    "forecast": "/pitchstab_monitor/forecast",
    "envelope": "/pitchstab_monitor/envelope",
    "diagnostics": "/diagnostics",
    "identification": "/pitchstab_monitor/identification",
}
MSGTYPES = {k: t.msgtype for k, t in OUTPUT_TOPICS.items()}


@pytest.fixture(scope="module")
def replayed_bag(flight, tmp_path_factory) -> Path:
    bag, params, _events = flight
    out = tmp_path_factory.mktemp("replay") / "out"
    opts = ReplayOptions(
        params_files=(str(paths.config_file("pitchstab.yaml")), str(VEHICLE), str(params)),
        output=str(out),
        write_inputs=False,
    )
    replay_bag(bag, opts)
    return out


@pytest.fixture(scope="module")
def replayed(replayed_bag) -> tuple[list[list[float]], list]:
    src = open_bag(replayed_bag)
    coeffs = [list(m.msg.data) for m in src.messages(["/pitchstab_monitor/coefficients"])]
    warnings = [m.msg for m in src.messages(["/pitchstab_monitor/warning"])]
    return coeffs, warnings


@pytest.fixture(scope="module")
def replayed_raw(replayed_bag) -> dict[str, list[bytes]]:
    """The CDR of each output topic in the replay's output bag, in order."""
    raw: dict[str, list[bytes]] = {k: [] for k in OUT}
    by_topic = {v: k for k, v in OUT.items()}
    for _t, topic, data in open_bag(replayed_bag).raw_messages(list(OUT.values())):
        raw[by_topic[topic]].append(bytes(data))
    return raw


@pytest.fixture(scope="module")
def live_run(flight, tmp_path_factory) -> tuple[list[list[float]], list, dict[str, list[bytes]]]:
    from diagnostic_msgs.msg import DiagnosticStatus
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64MultiArray

    _bag, types_params, events = flight
    tmp = tmp_path_factory.mktemp("live")
    # Reliable inputs with a deep queue: a user's qos_overrides, so no sample is dropped.
    extra = write_params(
        tmp / "live.yaml", {"use_sim_time": True, **reliable_input_overrides("", INPUTS)}
    )
    node = NodeProcess(
        "pitchstab_monitor",
        "",
        [paths.config_file("pitchstab.yaml"), VEHICLE, types_params, extra],
        tmp / "node.log",
    )
    probe = Probe("live_vs_replay_probe")
    try:
        n = probe.node
        clock = n.create_publisher(Clock, "/clock", RELIABLE_DEEP)
        cls = {name: import_message(TYPES[name]) for name in INPUTS}
        pubs = {name: n.create_publisher(cls[name], f"/{name}", RELIABLE_DEEP) for name in INPUTS}
        coeffs: list[list[float]] = []
        warnings: list = []
        n.create_subscription(
            Float64MultiArray,
            "/pitchstab_monitor/coefficients",
            lambda m: coeffs.append(list(m.data)),
            RELIABLE_DEEP,
        )
        n.create_subscription(
            DiagnosticStatus, "/pitchstab_monitor/warning", warnings.append, RELIABLE_DEEP
        )
        # The node's latched start-up status reaches a transient-local reader only once the
        # node has matched the probe's readers: wait for it, or the first ticks may be lost.
        latched: list = []
        n.create_subscription(
            DiagnosticStatus,
            "/pitchstab_monitor/warning",
            latched.append,
            QoSProfile(
                depth=1,
                reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.TRANSIENT_LOCAL,
            ),
        )
        raw: dict[str, list[bytes]] = {k: [] for k in OUT}
        for key, topic in OUT.items():  # the same topics received raw: the bytes published
            n.create_subscription(
                import_message(MSGTYPES[key]), topic, raw[key].append, RELIABLE_DEEP, raw=True
            )
        matched = probe.spin_until(
            lambda: (
                node.alive()
                and clock.get_subscription_count() > 0
                and all(p.get_subscription_count() > 0 for p in pubs.values())
                and all(n.count_publishers(t) > 0 for t in OUT.values())
                and len(latched) > 0
            ),
            timeout=120.0,  # a hang guard
        )
        assert matched, "node did not match the probe's endpoints:\n" + node.log()[-2000:]

        steps: dict[int, list[tuple[str, dict]]] = {}
        for t_ns, name, fields in events:
            steps.setdefault(t_ns, []).append((name, fields))
        # Original timing at RATE_FACTOR: the clock of each step, then its samples.
        times = sorted(steps)
        wall0 = time.monotonic()
        for t_ns in times:
            _sleep_until(wall0 + (t_ns - times[0]) * 1e-9 / RATE_FACTOR)
            clock.publish(Clock(clock=_time(t_ns)))
            for name, fields in steps[t_ns]:
                pubs[name].publish(_rclpy_message(cls[name], fields))
            probe.spin_once(0.0)
        n_ticks = math.floor(LIVE_UNTIL_S * 10.0 + 1e-9)  # ticks 0 .. 44.9 s complete
        done = probe.spin_until(
            lambda: (
                min(len(coeffs), *(len(raw[k]) for k in ("forecast", "envelope", "identification")))
                >= n_ticks
            ),
            timeout=60.0,
        )
        assert done, f"{len(coeffs)} of {n_ticks} ticks arrived:\n" + node.log()[-2000:]
        assert node.alive(), node.log()[-2000:]
        return coeffs[:n_ticks], warnings, raw
    finally:
        probe.close()
        node.stop()


@pytest.fixture(scope="module")
def live(live_run) -> tuple[list[list[float]], list]:
    coeffs, warnings, _raw = live_run
    return coeffs, warnings


def _rclpy_message(cls, fields: dict):
    """An rclpy message of ``cls`` with the nested ``fields``."""
    msg = cls()
    _fill(msg, fields)
    return msg


def _fill(obj, fields: dict) -> None:
    for key, value in fields.items():
        if isinstance(value, dict):
            _fill(getattr(obj, key), value)
        else:
            setattr(obj, key, value)


def _sleep_until(deadline: float) -> None:
    left = deadline - time.monotonic()
    if left > 0.0:
        time.sleep(left)


def _time(t_ns: int):
    from builtin_interfaces.msg import Time

    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


def test_same_coefficients_every_tick(live, replayed):
    lc, _ = live
    rc, _ = replayed
    assert len(rc) >= len(lc) > 400
    a = np.array(lc)
    b = np.array(rc[: len(lc)])
    assert a.shape == b.shape
    same_nan = np.isnan(a) == np.isnan(b)
    assert same_nan.all(), f"NaN pattern differs at ticks {np.flatnonzero(~same_nan.all(1))[:5]}"
    ok = np.isnan(a) | np.isclose(a, b, rtol=COEFF_RTOL, atol=0.0)
    bad = np.flatnonzero(~ok.all(axis=1))
    assert bad.size == 0, f"ticks {bad[:5]} differ: live {a[bad[0]]} vs replay {b[bad[0]]}"


def test_same_warnings_at_the_same_times(live, replayed):
    _, lw = live
    _, rw = replayed
    live_changes = [c for c in _changes(lw) if c[2] <= LIVE_UNTIL_S - 0.1 or math.isnan(c[2])]
    replay_changes = [c for c in _changes(rw) if c[2] <= LIVE_UNTIL_S - 0.1 or math.isnan(c[2])]
    levels = {c[0] for c in live_changes}
    assert {1, 2} <= levels, f"the flight should WARN and ERROR before 45 s: {live_changes}"
    assert [c[:2] for c in live_changes] == [c[:2] for c in replay_changes]
    for lc, rc in zip(live_changes, replay_changes, strict=True):
        assert lc[2] == pytest.approx(rc[2], abs=1e-9, nan_ok=True), (lc, rc)


def _wire(cdr: bytes) -> bytes:
    """``cdr`` as a raw subscription receives it: DDS (Fast-DDS) delivers a payload padded with
    zeros to a multiple of 4 bytes (the RTPS submessage alignment; the encapsulation options say
    nothing of it), so the replay's bag bytes are compared padded so."""
    return cdr + bytes(-len(cdr) % 4)


def _distinct(raw: list[bytes]) -> list[bytes]:
    """Without consecutive repeats (the latched warning again from the 1 Hz timer)."""
    return [b for i, b in enumerate(raw) if i == 0 or b != raw[i - 1]]


def _warning_t(cdr: bytes) -> float:
    from diagnostic_msgs.msg import DiagnosticStatus
    from rclpy.serialization import deserialize_message

    kv = key_values(deserialize_message(cdr, DiagnosticStatus))
    return math.nan if kv.get("reason") == "stale_input" else float(kv.get("t", "nan"))


@pytest.mark.parametrize("key", ["coefficients", "forecast", "envelope", "identification"])
def test_same_bytes_every_tick(live_run, replayed_raw, key):
    """The same CDR, byte for byte, at every forecast tick of the live window."""
    live_raw = live_run[2][key]
    replay_raw = replayed_raw[key]
    n = math.floor(LIVE_UNTIL_S * 10.0 + 1e-9)
    assert len(live_raw) >= n and len(replay_raw) >= n, (len(live_raw), len(replay_raw))
    differ = [i for i in range(n) if live_raw[i] != _wire(replay_raw[i])]
    assert not differ, f"{key}: ticks {differ[:5]} differ in their bytes"
    if key == "envelope":  # full envelopes, not empty ones, were compared
        assert max(len(b) for b in live_raw[:n]) > 32 * 100


def test_same_warning_bytes(live_run, replayed_raw):
    """Every distinct ~/warning status of the window, byte for byte (the start-up status,
    which a subscriber may join too late for, and STALE ones of the node's clock aside)."""

    def window(raw: list[bytes]) -> list[bytes]:
        return [b for b in _distinct(raw) if _warning_t(b) <= LIVE_UNTIL_S - 0.1]

    live_w, replay_w = window(live_run[2]["warning"]), window(replayed_raw["warning"])
    assert len(live_w) > 10, len(live_w)
    assert live_w == [_wire(b) for b in replay_w]


def test_diagnostics_are_the_encoders_bytes(live_run, replayed_raw):
    """/diagnostics of both: decoded and encoded again, the same bytes (padding included)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message

    from pitchstab_ros.encode import encode_diagnostic_array
    from pitchstab_ros.monitor import Level, StatusFields

    for raw in (live_run[2]["diagnostics"], replayed_raw["diagnostics"]):
        assert len(raw) >= 5
        for cdr in raw:
            m = deserialize_message(cdr, DiagnosticArray)
            statuses = [
                StatusFields(
                    Level(s.level[0]),
                    s.name,
                    s.message,
                    s.hardware_id,
                    tuple((kv.key, kv.value) for kv in s.values),
                )
                for s in m.status
            ]
            stamp = (m.header.stamp.sec, m.header.stamp.nanosec)
            ours = encode_diagnostic_array(statuses, stamp)
            assert cdr in (ours, _wire(ours))  # the bag holds the CDR, DDS delivers it padded
