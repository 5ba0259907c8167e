"""The monitor node over DDS under attack: a flood of malformed messages on every input, publishers
of the wrong type, bad parameters at run time, then a valid flight, then a signal mid-flood.

Two ``pitchstab_monitor`` processes (namespaces /fa and /fb, wall clock) and a probe:

=====  ============================================================================================
node   inputs
=====  ============================================================================================
fa     TwistStamped velocity, PointStamped altitude, Float64 density, WrenchStamped thrust,
       FluidPressure + Temperature (not used: atmosphere.source density), Float64 alpha and
       pitch_rate (not used)
fb     all eight as std_msgs/Float64 (stamped on arrival), atmosphere.source pressure_temperature,
       alpha enabled (density not used)
=====  ============================================================================================

The probe publishes >= 10,000 malformed or extreme messages on EVERY input of both nodes (NaN,
±inf, zero or negative speed, density and pressure, values beyond the documented bounds,
overflowing vectors, and stamps that are zero, negative, far in the past or future, or the
largest a Time can hold), reliable with keep-all queues so that every message is delivered and
the counts can be compared exactly. Meanwhile a second participant publishes std_msgs/String on
/fa/velocity, std_msgs/Int32 on /fa/altitude and std_msgs/Float64 on /fa/thrust (a type the
node accepts, but not the one it subscribes): DDS never delivers them, and the node must say so.

Checks: the nodes stay alive with no callback failure; their /diagnostics and ~/warning keep
coming through the flood; every message is received, and accepted + rejected (by reason) equals
received, per input; the wrong-type publishers are named in the ``input types`` status and the
log, and cleared when they go; bad parameter sets (wrong types, out of range, choices, atomic
sets with one bad value) are refused with a reason and the old values stay in effect; a client
that cannot receive its reply leaves the node unharmed; a valid flight afterwards gives the
core's b, c and μ; SIGTERM and SIGINT in the middle of a flood end the nodes with status 0 and
no traceback.
"""

from __future__ import annotations

import contextlib
import itertools
import math
import signal
import subprocess
import time
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PointStamped, TwistStamped, WrenchStamped
from node_flights import TEMPERATURE_C, Flight
from node_harness import (
    CONFIG,
    LATCHED,
    REPO,
    NodeProcess,
    Probe,
    key_values,
    monitor_command,
    write_params,
)
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import GetParameters, SetParameters, SetParametersAtomically
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import FluidPressure, Temperature
from std_msgs.msg import Float64, Float64MultiArray, Int32, String
from trajectory_msgs.msg import JointTrajectory

from pitchstab_ros.monitor import (
    BOUNDS,
    COEFFICIENT_LABELS,
    INPUT_NAMES,
    config_from_parameters,
    load_params_files,
)
from pitchstab_ros.ros.qos import INPUT_QOS

pytestmark = [pytest.mark.ros, pytest.mark.slow(45), pytest.mark.timeout(300)]

N_PER_INPUT = 10_000
CHUNK = 250  # rounds between drains of the probe's executor
F64 = "std_msgs/msg/Float64"
VEHICLE = CONFIG / "vehicles" / "finned_missile.yaml"
FILTER_WINDOW_S = 0.25
FLIGHT_S = 4.0
FLIGHT_HZ = 50.0
TOL = 1e-6  # relative; the flights are polynomial in time (exact for the degree-2 filter)
KEEP_ALL = QoSProfile(
    history=HistoryPolicy.KEEP_ALL,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
DIAGNOSTICS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=200, reliability=ReliabilityPolicy.RELIABLE
)

NODES: dict[str, dict[str, Any]] = {
    "fa": {
        "types": {
            "velocity": "geometry_msgs/msg/TwistStamped",
            "altitude": "geometry_msgs/msg/PointStamped",
            "density": F64,
            "pressure": "sensor_msgs/msg/FluidPressure",
            "temperature": "sensor_msgs/msg/Temperature",
            "thrust": "geometry_msgs/msg/WrenchStamped",
            "alpha": F64,
            "pitch_rate": F64,
        },
        "params": {},
        "lossless": True,  # reliable keep-all inputs: every message delivered, counts exact
    },
    "fb": {
        "types": dict.fromkeys(INPUT_NAMES, F64),
        "params": {"atmosphere.source": "pressure_temperature", "inputs.alpha.enabled": True},
        "lossless": False,  # the shipped input QoS: best effort, keep last 10
    },
}
CLASSES = {
    F64: Float64,
    "geometry_msgs/msg/TwistStamped": TwistStamped,
    "geometry_msgs/msg/PointStamped": PointStamped,
    "geometry_msgs/msg/WrenchStamped": WrenchStamped,
    "sensor_msgs/msg/FluidPressure": FluidPressure,
    "sensor_msgs/msg/Temperature": Temperature,
}
# The wrong-type publishers of the second participant: topic -> (class, type name).
WRONG = {
    "/fa/velocity": (String, "std_msgs/msg/String"),
    "/fa/altitude": (Int32, "std_msgs/msg/Int32"),
    "/fa/thrust": (Float64, F64),
}

# Extreme values: everything the documented bounds reject, and a few valid ones between them
# (valid values with odd stamps move the state: resets, gaps, stragglers).
ODD = [math.nan, math.inf, -math.inf, 0.0, -0.0, -1.0, -1e308, 1e308, 5e-324, 1e30, -1e30,
       1e12, -1e12, 2.1e4, 1.1e6, -2e3, 3.5, 2.5e5, -250.0, 2500.0, 4.0, -4.0]  # fmt: skip
VALID = {"velocity": 250.0, "altitude": 5000.0, "density": 0.6, "pressure": 54000.0,
         "temperature": 15.0, "thrust": 1000.0, "alpha": 0.01, "pitch_rate": 0.0}  # fmt: skip


def _stamps(now_s: float) -> list[Time]:
    """Zero, negative, far past, far future, the largest Time, nanosec overflow, and now."""
    big = 2**31 - 1
    now = int(now_s)
    return [
        Time(sec=0, nanosec=0),
        Time(sec=-5, nanosec=0),
        Time(sec=-(2**31), nanosec=0),
        Time(sec=now - 1_000_000, nanosec=0),
        Time(sec=now + 1_000_000, nanosec=0),
        Time(sec=big, nanosec=999_999_999),
        Time(sec=now, nanosec=4_294_967_295),
        Time(sec=now, nanosec=0),
        Time(sec=now - 2, nanosec=500_000_000),
    ]


def bad_messages(msgtype: str, input_name: str, rng: np.random.Generator, now_s: float) -> list:
    """A pool of malformed or extreme messages of ``msgtype`` for ``input_name``."""
    cls = CLASSES[msgtype]
    stamps = _stamps(now_s)
    pool = []
    for i in range(120):
        x = float(rng.choice(ODD)) if rng.random() < 0.9 else VALID[input_name]
        m = cls()
        if hasattr(m, "header"):
            m.header.stamp = stamps[i % len(stamps)]
            m.header.frame_id = "x" * int(rng.integers(0, 300))
        if msgtype == F64:
            m.data = x
        elif msgtype == "geometry_msgs/msg/TwistStamped":
            k = i % 3
            if k == 0:
                m.twist.linear.x = x
            elif k == 1:  # an overflowing norm, or a NaN in another component
                m.twist.linear.x = m.twist.linear.y = m.twist.linear.z = 1e200
            else:
                m.twist.linear.x, m.twist.linear.y = VALID["velocity"], x
        elif msgtype == "geometry_msgs/msg/PointStamped":
            m.point.z = x
        elif msgtype == "geometry_msgs/msg/WrenchStamped":
            m.wrench.force.x = x
        elif msgtype == "sensor_msgs/msg/FluidPressure":
            m.fluid_pressure = x
            m.variance = float(rng.choice(ODD))
        elif msgtype == "sensor_msgs/msg/Temperature":
            m.temperature = x
        pool.append(m)
    return pool


def message_value(msgtype: str, m: Any) -> tuple[float | None, float]:
    """(stamp s or None for arrival-stamped Float64, value) as docs/interface.md defines them: the
    norm of the linear velocity, z, force.x, fluid_pressure, temperature, data."""
    if msgtype == F64:
        return None, m.data
    t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
    if msgtype == "geometry_msgs/msg/TwistStamped":
        v = m.twist.linear
        return t, math.hypot(v.x, v.y, v.z)
    if msgtype == "geometry_msgs/msg/PointStamped":
        return t, m.point.z
    if msgtype == "geometry_msgs/msg/WrenchStamped":
        return t, m.wrench.force.x
    if msgtype == "sensor_msgs/msg/FluidPressure":
        return t, m.fluid_pressure
    return t, m.temperature


def expected_reason(input_name: str, stamp: float | None, x: float, used: set[str]) -> str | None:
    """The rejection a sample earns by itself (documented order: bad stamp, NaN, ±inf, V/ρ/p
    <= 0, beyond the documented BOUNDS, input not used); None: only its stamp order decides."""
    if stamp is not None and not (0.0 <= stamp < math.inf):
        return "bad_stamp"
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf"
    lo, hi, lo_exclusive = BOUNDS[input_name]
    if lo_exclusive and x <= lo:
        return "non_positive"
    if x < lo or x > hi:
        return "out_of_range"
    if input_name not in used:
        return "not_used"
    return None


@dataclass
class Target:
    """One node under test and what the probe saw of it."""

    key: str
    proc: NodeProcess
    types: dict[str, str]
    lossless: bool
    used: set[str]  # the inputs its configuration uses
    pubs: dict[str, Any] = field(default_factory=dict)
    sent: dict[str, int] = field(default_factory=dict)
    expected: Counter = field(default_factory=Counter)  # (input, reason) of the sample alone
    diagnostics: list[tuple[float, DiagnosticArray]] = field(default_factory=list)
    warnings: list[tuple[float, DiagnosticStatus]] = field(default_factory=list)
    coefficients: list[tuple[float, list[float]]] = field(default_factory=list)
    envelope_stamps: list[tuple[float, int]] = field(default_factory=list)  # (t_k s, points)

    def latest(self, task: str) -> DiagnosticStatus | None:
        name = f"{self.proc.status_name}: {task}"
        for _, arr in reversed(self.diagnostics):
            for st in arr.status:
                if st.name == name:
                    return st
        return None

    def node_values(self) -> dict[str, str]:
        st = self.latest("node")
        return key_values(st) if st is not None else {}


class Rig:
    def __init__(self, tmp) -> None:
        self.tmp = tmp
        self.probe = Probe("pitchstab_robustness_probe")
        # The ground view (/diagnostics, ~/warning) spins in a thread of its own: the probe's
        # thread is busy publishing the flood and would see the node's outputs only between
        # its chunks, measuring itself rather than the node.
        self.ground = Probe("pitchstab_robustness_ground")
        self.intruder = Probe("pitchstab_wrong_types")  # its own participant
        self.wrong_pubs: dict[str, Any] = {}
        self.targets: dict[str, Target] = {}
        self.rng = np.random.default_rng(20261214)
        for key, spec in NODES.items():
            flat = {
                "inputs.filter_window_s": FILTER_WINDOW_S,
                **spec["params"],
                **{f"inputs.{n}.type": t for n, t in spec["types"].items()},
            }
            for n in INPUT_NAMES if spec["lossless"] else ():
                base = f"qos_overrides./{key}/{n}.subscription"
                flat[f"{base}.reliability"] = "reliable"
                flat[f"{base}.history"] = "keep_all"
            params = write_params(tmp / f"{key}.yaml", flat)
            proc = NodeProcess(
                f"{key}_monitor",
                key,
                [CONFIG / "pitchstab.yaml", VEHICLE, params],
                tmp / f"{key}.log",
            )
            values = load_params_files([CONFIG / "pitchstab.yaml", VEHICLE])
            values.update({k: v for k, v in flat.items() if not k.startswith("qos_overrides.")})
            used = set(config_from_parameters(values).used_inputs)
            t = Target(key, proc, spec["types"], spec["lossless"], used)
            node = self.probe.node
            qos = KEEP_ALL if spec["lossless"] else INPUT_QOS
            for n, msgtype in spec["types"].items():
                t.pubs[n] = node.create_publisher(CLASSES[msgtype], proc.topic(n), qos)
                t.sent[n] = 0
            self.ground.node.create_subscription(
                DiagnosticStatus,
                proc.topic("~/warning"),
                lambda m, t=t: t.warnings.append((time.monotonic(), m)),
                LATCHED,
            )
            self.ground.node.create_subscription(
                Float64MultiArray,
                proc.topic("~/coefficients"),
                lambda m, t=t: t.coefficients.append((time.monotonic(), list(m.data))),
                QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE),
            )
            self.ground.node.create_subscription(
                JointTrajectory,
                proc.topic("~/envelope"),
                lambda m, t=t: t.envelope_stamps.append(
                    (m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, len(m.points))
                ),
                QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE),
            )
            self.targets[key] = t
        self.ground.node.create_subscription(
            DiagnosticArray, "/diagnostics", self._on_diagnostics, DIAGNOSTICS_QOS
        )
        self.ground.spin_in_background()
        self._wait_discovery()

    def _on_diagnostics(self, arr: DiagnosticArray) -> None:
        now = time.monotonic()
        for t in self.targets.values():
            if any(st.name.startswith(f"{t.proc.status_name}: ") for st in arr.status):
                t.diagnostics.append((now, arr))

    def _wait_discovery(self) -> None:
        def ready() -> bool:
            for t in self.targets.values():
                if not t.proc.alive():
                    raise AssertionError(f"node {t.key} exited:\n{t.proc.log()}")
                if any(p.get_subscription_count() < 1 for p in t.pubs.values()):
                    return False
                if not t.diagnostics or not t.warnings:
                    return False
            return True

        assert self.probe.spin_until(ready, 60.0), "nodes not discovered:\n" + "\n".join(
            t.proc.log() for t in self.targets.values()
        )

    def add_wrong_type_publishers(self) -> None:
        for topic, (cls, _name) in WRONG.items():
            self.wrong_pubs[topic] = self.intruder.node.create_publisher(cls, topic, 10)

    def remove_wrong_type_publishers(self) -> None:
        for pub in self.wrong_pubs.values():
            self.intruder.node.destroy_publisher(pub)
        self.wrong_pubs.clear()

    def flood(self, rounds: int, keys=None, on_round=None) -> tuple[float, float]:
        """Publish ``rounds`` malformed messages on every input of the nodes ``keys``; returns the
        (start, end) monotonic times."""
        keys = list(self.targets) if keys is None else keys
        pools = {
            k: {
                n: bad_messages(mt, n, self.rng, time.time())
                for n, mt in self.targets[k].types.items()
            }
            for k in keys
        }
        reasons = {
            k: {
                n: [
                    expected_reason(
                        n, *message_value(self.targets[k].types[n], m), self.targets[k].used
                    )
                    for m in pool
                ]
                for n, pool in pools[k].items()
            }
            for k in keys
        }
        wrong = {
            "/fa/velocity": String(data="NaN"),
            "/fa/altitude": Int32(data=-1),
            "/fa/thrust": Float64(data=1.0),
        }
        t0 = time.monotonic()
        for i in range(rounds):
            for k in keys:
                t = self.targets[k]
                for n, pub in t.pubs.items():
                    pool = pools[k][n]
                    j = (i * 7 + len(n)) % len(pool)
                    pub.publish(pool[j])
                    t.sent[n] += 1
                    t.expected[(n, reasons[k][n][j])] += 1
            if i % CHUNK == CHUNK - 1:
                for topic, pub in self.wrong_pubs.items():
                    pub.publish(wrong[topic])
                self.probe.spin_until(lambda: False, 0.002)
                if on_round is not None:
                    on_round(i)
        return t0, time.monotonic()

    def unset_stamps(self) -> None:
        """The last message of the flood on each stamped input of fa: a valid value with an
        unset header stamp (0 s), as a driver that never fills the header sends."""
        t = self.targets["fa"]
        for n, msgtype in t.types.items():
            if msgtype == F64:
                continue
            m = CLASSES[msgtype]()
            value = VALID[n]
            if msgtype == "geometry_msgs/msg/TwistStamped":
                m.twist.linear.x = value
            elif msgtype == "geometry_msgs/msg/PointStamped":
                m.point.z = value
            elif msgtype == "geometry_msgs/msg/WrenchStamped":
                m.wrench.force.x = value
            elif msgtype == "sensor_msgs/msg/FluidPressure":
                m.fluid_pressure = value
            else:
                m.temperature = value
            t.pubs[n].publish(m)
            t.sent[n] += 1
            t.expected[(n, expected_reason(n, *message_value(msgtype, m), t.used))] += 1

    def settle(self, timeout: float = 30.0) -> None:
        """Wait until every node reports having received everything sent to it."""

        def done() -> bool:
            for t in self.targets.values():
                if not t.proc.alive() or not t.lossless:
                    continue
                kv = t.node_values()
                for n, sent in t.sent.items():
                    if int(kv.get(f"received.{n}", "-1")) < sent:
                        return False
            return True

        self.probe.spin_until(done, timeout)

    def close(self) -> None:
        for t in self.targets.values():
            t.proc.stop()
        self.intruder.close()
        self.ground.close()
        self.probe.close()


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    r = Rig(tmp_path_factory.mktemp("robustness"))
    try:
        r.add_wrong_type_publishers()
        r.window = r.flood(N_PER_INPUT)
        r.unset_stamps()
        r.settle()
        r.settled = time.monotonic()
        # The diagnostics after the last message: until each node was heard past the checked
        # windows (the flood + 2 s, settled + 3 s), an event, not a guess at how long it takes.
        end = max(r.window[1] + 2.0, r.settled + 3.0)
        r.probe.spin_until(
            lambda: all(t.diagnostics and t.diagnostics[-1][0] > end for t in r.targets.values()),
            60.0,
        )
        yield r
    finally:
        r.close()


# ---------------------------------------------------------------------------------- start-up
def _vehicle_text(drop: str | None = None, **replace: str) -> str:
    """config/vehicles/finned_missile.yaml without the line of key ``drop`` and with the values
    of ``replace`` (raw YAML text)."""
    out = []
    for line in VEHICLE.read_text().splitlines():
        key = line.strip().split(":", 1)[0]
        if drop is not None and key == drop:
            continue
        if key in replace:
            line = line.split(":", 1)[0] + ": " + replace[key]
        out.append(line)
    return "\n".join(out) + "\n"


# (id, what to write after config/pitchstab.yaml + the vehicle file (None: only a vehicle file
#  without Cm_alpha; False: no params files), extra args, substrings of the one line on stderr)
STARTUP = [
    # The documented command line: defaults, then the vehicle file, which lacks a key. The
    # placeholder vehicle of config/pitchstab.yaml must not fill it in.
    ("vehicle_missing_key", ["vehicle:Cm_q"], [], ["vehicle.Cm_q", "missing"]),
    ("vehicle_missing_key_alone", None, [], ["vehicle.Cm_alpha", "missing"]),
    ("vehicle_string_for_double", ["vehicle:mass=heavy"], [], ["vehicle.mass"]),
    ("vehicle_nan_mass", ["vehicle:mass=.nan"], [], ["vehicle.mass"]),
    # -p alone: rclpy lets params files win over -p, whatever the order.
    ("override_string_for_double", False, ["-p", "vehicle.mass:=heavy"], ["vehicle.mass"]),
    ("double_for_integer", ["forecast.points=20.5"], [], ["forecast.points"]),
    ("string_for_bool", ["inputs.thrust.required=yes_please"], [], ["inputs.thrust.required"]),
    ("inf_timeout", ["inputs.stale_timeout_s=.inf"], [], ["inputs.stale_timeout_s"]),
]


@pytest.fixture(scope="module")
def startup_outcomes(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("startup_robustness")
    procs = {}
    for name, files, args, _ in STARTUP:
        paths = []
        if files is False:
            pass
        elif files is None:
            f = tmp / f"{name}.yaml"
            f.write_text(_vehicle_text(drop="Cm_alpha"))
            paths = [f]
        else:
            paths = [CONFIG / "pitchstab.yaml", VEHICLE]
            for spec in files:
                f = tmp / f"{name}.yaml"
                if spec.startswith("vehicle:"):
                    what = spec[len("vehicle:") :]
                    if "=" in what:
                        k, v = what.split("=", 1)
                        f.write_text(_vehicle_text(**{k: v}))
                    else:
                        f.write_text(_vehicle_text(drop=what))
                    paths = [CONFIG / "pitchstab.yaml", f]
                else:
                    k, v = spec.split("=", 1)
                    nested = k.split(".")
                    text = "/**:\n  ros__parameters:\n"
                    for depth, part in enumerate(nested[:-1]):
                        text += "    " + "  " * depth + part + ":\n"
                    text += "    " + "  " * (len(nested) - 1) + f"{nested[-1]}: {v}\n"
                    f.write_text(text)
                    paths.append(f)
        cmd = [*monitor_command(), "--ros-args"]
        for f in paths:
            cmd += ["--params-file", str(f)]
        cmd += args
        procs[name] = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO
        )
    out = {}
    # A hang guard only: the nodes start at once and a refused start exits at once, but on a
    # loaded 2-core machine importing rclpy in several processes together takes many seconds.
    deadline = time.monotonic() + 300.0
    for name, p in procs.items():
        try:
            stdout, stderr = p.communicate(timeout=max(1.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.send_signal(signal.SIGINT)
            stdout, stderr = p.communicate(timeout=60)
            stderr += "\n<still running after 300 s: the start was not refused>"
        out[name] = (p.returncode, stdout, stderr)
    return out


@pytest.mark.parametrize(("name", "expected"), [(c[0], c[3]) for c in STARTUP])
def test_bad_start_up_files_fail_with_a_line_naming_the_key(startup_outcomes, name, expected):
    rc, stdout, stderr = startup_outcomes[name]
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert rc == 2, f"exit status {rc}\nstdout:\n{stdout[-2000:]}\nstderr:\n{stderr[-2000:]}"
    assert len(lines) == 1 and lines[0].startswith("pitchstab_monitor: "), stderr
    for s in expected:
        assert s in lines[0], f"{s!r} not in {lines[0]!r}"


# ---------------------------------------------------------------------------------- the tests
@pytest.mark.parametrize("key", sorted(NODES))
def test_fuzz_every_message_is_received_and_counted(rig, key):
    """Every input got >= 10,000 malformed messages; each one the node received was accepted or
    rejected exactly once; fa (lossless) received all, each rejected for the reason the message
    alone earns (exactly, per input and reason); fb (best effort) dropped some, and says how
    many it received."""
    t = rig.targets[key]
    assert t.proc.alive(), t.proc.log()[-3000:]
    node = t.node_values()
    print(f"node {key}: sent {t.sent}")
    for n, sent in t.sent.items():
        assert sent >= N_PER_INPUT
        received = int(node[f"received.{n}"])
        st = t.latest(f"{n} input")
        assert st is not None, f"no status for the {n} input"
        kv = key_values(st)
        rejected = {
            k[len("rejected.") :]: int(v) for k, v in kv.items() if k.startswith("rejected.")
        }
        print(f"  {n}: received {received}, accepted {kv['accepted']}, rejected {rejected}")
        assert int(kv["accepted"]) + int(kv["rejected"]) == received, (n, received, kv)
        assert sum(rejected.values()) == int(kv["rejected"]), kv
        if t.lossless:
            assert received == sent, f"{n}: sent {sent}, received {received}"
            for reason in ("bad_stamp", "nan", "inf", "non_positive", "out_of_range", "not_used"):
                want = t.expected[(n, reason)]
                assert rejected.get(reason, 0) == want, (n, reason, rejected, want)
        else:
            assert 0 < received <= sent
    reasons = {
        k[len("rejected.") :]
        for n in t.types
        for k in key_values(t.latest(f"{n} input"))
        if k.startswith("rejected.")
    }
    assert {"nan", "inf", "non_positive", "out_of_range", "not_used"} <= reasons, reasons
    if key == "fa":  # stamped: the odd stamps are judged too
        assert "bad_stamp" in reasons, reasons


@pytest.mark.parametrize("key", sorted(NODES))
def test_node_stays_alive_and_responsive_through_the_flood(rig, key):
    """No callback failed; /diagnostics and ~/warning kept coming. fb (the shipped best-effort
    inputs: a flood is dropped at the queue) must answer during the flood (and the 2 s after
    it); fa (keep-all inputs, so its executor works through the whole backlog in order) once it
    is through."""
    t = rig.targets[key]
    assert t.proc.alive()
    node = t.node_values()
    assert node["callback_failures"] == "0", node
    assert "Traceback" not in t.proc.log(), t.proc.log()[-3000:]
    t0, t1 = rig.window[0], rig.window[1] + 2.0  # the flood, and 2 s after it
    if t.lossless:
        t0, t1 = rig.settled, rig.settled + 3.0
    print(f"node {key}: checked window {t1 - t0:.1f} s")
    diag = [s for s, _ in t.diagnostics if t0 <= s <= t1]
    warn = [s for s, _ in t.warnings if t0 <= s <= t1]
    # Liveness, not speed: something in every 5 s (the period of both is 1 s).
    for name, times in (("/diagnostics", diag), ("~/warning", warn)):
        assert times, f"no {name} from node {key} in the window"
        edges = [t0, *times, t1]
        worst = max(b - a for a, b in itertools.pairwise(edges))
        print(f"  {name}: {len(times)} in the window, longest silence {worst:.2f} s")
        assert worst < 5.0, f"{name} of node {key} silent for {worst:.1f} s"
    stab = t.latest("stability")
    assert stab is not None and stab.level in (
        DiagnosticStatus.OK,
        DiagnosticStatus.WARN,
        DiagnosticStatus.ERROR,
        DiagnosticStatus.STALE,
    )
    for _, arr in t.diagnostics:
        for st in arr.status:
            for kv in st.values:
                if kv.key in ("effective_damping_ratio", "critical_altitude_m", "b", "c"):
                    assert kv.value not in ("inf", "-inf"), (st.name, kv.key, kv.value)


def test_publishers_of_another_type_are_reported(rig):
    t = rig.targets["fa"]
    st = t.latest("input types")
    assert st is not None, "no 'input types' status in /diagnostics"
    assert st.level == DiagnosticStatus.ERROR, st
    kv = key_values(st)
    found = {
        (kv[f"mismatch.{i}.topic"], kv[f"mismatch.{i}.offered"], kv[f"mismatch.{i}.expected"])
        for i in range(int(kv["mismatched_publishers"]))
    }
    want = {(topic, name, t.types[topic.rsplit("/", 1)[1]]) for topic, (_, name) in WRONG.items()}
    assert found == want, found
    assert all(kv[f"mismatch.{i}.publisher"] == "/pitchstab_wrong_types" for i in range(3))
    log = t.proc.log()
    for topic, (_, name) in WRONG.items():
        line = next((ln for ln in log.splitlines() if name in ln and topic in ln), None)
        assert line is not None and "ERROR" in line, f"no error line for {topic} ({name})"
    assert "set inputs.thrust.type:=std_msgs/msg/Float64" in log  # an accepted type: say how
    # The right types are not reported; node fb has no intruder.
    assert rig.targets["fb"].latest("input types").level == DiagnosticStatus.OK
    # When they go, the status clears and the log says so.
    rig.remove_wrong_type_publishers()
    n = len(t.diagnostics)

    def cleared() -> bool:
        s = t.latest("input types")
        return len(t.diagnostics) > n + 1 and s is not None and s.level == DiagnosticStatus.OK

    assert rig.probe.spin_until(cleared, 30.0), key_values(t.latest("input types"))
    assert rig.probe.spin_until(lambda: " is gone" in t.proc.log(), 30.0), t.proc.log()[-3000:]


# ---------------------------------------------------------------------------------- parameters
def _set(rig: Rig, t: Target, params: list[Parameter], atomic: bool = False) -> list[Any]:
    srv = SetParametersAtomically if atomic else SetParameters
    name = "set_parameters_atomically" if atomic else "set_parameters"
    client = rig.probe.node.create_client(srv, f"{t.proc.fqn}/{name}")
    req = srv.Request(parameters=[p.to_parameter_msg() for p in params])
    res = rig.probe.call(client, req)
    rig.probe.node.destroy_client(client)
    return [res.result] if atomic else list(res.results)


def _get(rig: Rig, t: Target, names: list[str]) -> dict[str, Any]:
    client = rig.probe.node.create_client(GetParameters, f"{t.proc.fqn}/get_parameters")
    res = rig.probe.call(client, GetParameters.Request(names=names))
    rig.probe.node.destroy_client(client)
    out = {}
    for n, v in zip(names, res.values, strict=True):
        out[n] = {
            ParameterType.PARAMETER_DOUBLE: v.double_value,
            ParameterType.PARAMETER_INTEGER: v.integer_value,
            ParameterType.PARAMETER_STRING: v.string_value,
            ParameterType.PARAMETER_BOOL: v.bool_value,
        }.get(v.type)
    return out


P = Parameter
# rclpy refuses a value of the wrong type itself, before the node's callback; the node makes its
# reason name the key (rclpy's own names only the types) and, for an integer given to a double,
# say how to write it.
WRONG_TYPE = "Wrong parameter type"
BAD_SETS = [
    # (parameters, words the reason must contain: the key, and for a wrong type rclpy's words)
    ([P("vehicle.mass", value="heavy")], ["vehicle.mass", WRONG_TYPE]),  # a string for a double
    ([P("vehicle.mass", value=4000)], ["vehicle.mass", WRONG_TYPE, "4000.0"]),  # int for double
    ([P("vehicle.Cm_q", value=True)], ["vehicle.Cm_q", WRONG_TYPE]),  # a bool for a double
    ([P("forecast.points", value=1)], ["forecast.points"]),  # below the integer range
    ([P("forecast.points", value=20.5)], ["forecast.points", WRONG_TYPE]),  # double for integer
    ([P("inputs.thrust.required", value="yes")], ["inputs.thrust.required", WRONG_TYPE]),
    ([P("flight.flight_path_angle", value=3.0)], ["flight.flight_path_angle"]),  # > pi/2
    ([P("flight.flight_path_angle", value="sideways")], ["flight.flight_path_angle"]),
    ([P("atmosphere.source", value="guess")], ["atmosphere.source"]),  # not a choice
    ([P("warnings.debounce_s", value=-1.0)], ["warnings.debounce_s"]),
    ([P("inputs.stale_timeout_s", value=math.nan)], ["inputs.stale_timeout_s"]),
    ([P("vehicle.pitch_inertia", value=math.inf)], ["vehicle.pitch_inertia"]),
]
WATCHED = ["vehicle.mass", "vehicle.Cm_q", "forecast.points", "inputs.thrust.required",
           "flight.flight_path_angle", "atmosphere.source", "warnings.debounce_s",
           "inputs.stale_timeout_s", "vehicle.pitch_inertia"]  # fmt: skip


@pytest.mark.parametrize("key", sorted(NODES))
def test_bad_parameters_at_run_time_are_refused_and_the_old_values_kept(rig, key):
    t = rig.targets[key]
    before = _get(rig, t, WATCHED)
    rejected0 = int(t.node_values().get("parameter_sets_rejected", "0"))
    for params, words in BAD_SETS:
        (r,) = _set(rig, t, params)
        assert not r.successful, f"{params[0].name}={params[0].value!r} accepted"
        for w in words:
            assert w in r.reason, (params[0].name, params[0].value, r.reason)
        assert r.reason.strip(), "a refusal needs a reason"
    # Atomic: one bad value refuses the whole set, the good one included.
    (r,) = _set(
        rig, t, [P("vehicle.mass", value=8000.0), P("forecast.points", value=0)], atomic=True
    )
    assert not r.successful and "forecast.points" in r.reason, r.reason
    # Non-atomic sets apply the good ones only... but a good value here would change the flight
    # check below; so: both bad, each with its own reason.
    r1, r2 = _set(rig, t, [P("vehicle.CD", value=-0.3), P("vehicle.mass", value=-5.0)])
    assert not r1.successful and "vehicle.CD" in r1.reason
    assert not r2.successful and "vehicle.mass" in r2.reason
    assert _get(rig, t, WATCHED) == before
    assert t.proc.alive()
    # The node's own count of refused sets: every one above, rclpy's type refusals included.
    want = rejected0 + len(BAD_SETS) + 3
    rig.probe.spin_until(
        lambda: int(t.node_values().get("parameter_sets_rejected", "0")) >= want, 30.0
    )
    assert int(t.node_values()["parameter_sets_rejected"]) == want


def test_a_client_that_cannot_receive_its_reply_does_not_harm_the_node(rig):
    """A ground tool whose reply reader can never match (it asks for transient-local replies;
    the services offer volatile): the node cannot deliver the reply, says so in its log (Fast
    DDS: "client will not receive response", after waiting 100 ms for the match), and goes on:
    alive, answering the next client, /diagnostics still coming."""
    t = rig.targets[sorted(NODES)[0]]
    bad = rig.probe.node.create_client(
        GetParameters,
        f"{t.proc.fqn}/get_parameters",
        qos_profile=QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL),
    )
    # Its request writer matches the node's request reader (transient local offers more than
    # volatile asks); only its reply reader is incompatible: wait_for_service would never end.
    assert rig.probe.call(
        rig.probe.node.create_client(GetParameters, f"{t.proc.fqn}/get_parameters"),
        GetParameters.Request(),
    )
    n0 = len(t.diagnostics)
    bad.call_async(GetParameters.Request(names=["vehicle.mass"]))
    assert rig.probe.spin_until(
        lambda: "will not receive response" in t.proc.log() or not t.proc.alive(), 60.0
    ), t.proc.log()[-3000:]
    assert t.proc.alive(), t.proc.log()[-3000:]
    assert _get(rig, t, ["vehicle.mass"])["vehicle.mass"] > 0.0
    assert rig.probe.spin_until(lambda: len(t.diagnostics) > n0 + 1, 30.0)
    rig.probe.node.destroy_client(bad)


# ---------------------------------------------------------------------------------- valid flight
def _publish_flight(rig: Rig, seconds: float) -> float:
    """A valid flight to both nodes, on the wall clock (stamps = publish time). fa: the finned
    missile accelerating at 20 m/s^2 in level flight (thrust of Eq 8); fb: the same missile
    cruising at constant speed (all Float64 inputs are then constant, so the arrival stamps do
    not matter). Returns the wall time (s) of flight time 0."""
    accel = Flight("accelerating", "finned_missile", 0.0, 5000.0, 250.0, seconds + 1.0, 20.0)
    cruise = Flight("cruise", "finned_missile", 0.0, 5000.0, 250.0, seconds + 1.0, 0.0)
    rig.accel, rig.cruise = accel, cruise
    fa, fb = rig.targets["fa"], rig.targets["fb"]
    c = cruise.truth(0.0)
    fb_values = {
        "velocity": float(c.V[0]), "altitude": float(c.y[0]), "density": float(c.rho[0]),
        "pressure": float(c.pressure[0]), "temperature": TEMPERATURE_C,
        "thrust": float(c.T[0]), "alpha": 0.01, "pitch_rate": 0.0,
    }  # fmt: skip
    fb_msgs = {n: Float64(data=v) for n, v in fb_values.items()}
    rho_a = float(accel.truth(0.0).rho[0])
    t_start_ns = time.time_ns()
    t_start = t_start_ns * 1e-9
    n = round(seconds * FLIGHT_HZ)
    for i in range(n):
        due = t_start + i / FLIGHT_HZ
        while time.time() < due:
            rig.probe.spin_once(min(0.005, max(0.0, due - time.time())))
        # Stamped on the 50 Hz grid, however late this process sends it: the fit's numbers do
        # not depend on the machine's scheduling (clustered stamps make a worse-conditioned fit).
        now_ns = t_start_ns + round(i * 1e9 / FLIGHT_HZ)
        tau = (now_ns - t_start_ns) * 1e-9
        s = accel.truth(tau)
        stamp = Time(sec=now_ns // 1_000_000_000, nanosec=now_ns % 1_000_000_000)
        tw = TwistStamped()
        tw.header.stamp = stamp
        tw.twist.linear.x = float(s.V[0])
        pt = PointStamped()
        pt.header.stamp = stamp
        pt.point.z = float(s.y[0])
        wr = WrenchStamped()
        wr.header.stamp = stamp
        wr.wrench.force.x = float(s.T[0])
        fa.pubs["velocity"].publish(tw)
        fa.pubs["altitude"].publish(pt)
        fa.pubs["thrust"].publish(wr)
        fa.pubs["density"].publish(Float64(data=rho_a))  # constant in level flight
        for name, msg in fb_msgs.items():
            fb.pubs[name].publish(msg)
    return t_start


def test_a_valid_flight_after_the_flood_gives_the_core_coefficients(rig):
    fa, fb = rig.targets["fa"], rig.targets["fb"]
    na, nb, ne = len(fa.coefficients), len(fb.coefficients), len(fa.envelope_stamps)
    t_start = _publish_flight(rig, FLIGHT_S)
    i_b, i_c, i_mu = (COEFFICIENT_LABELS.index(x) for x in ("b", "c", "mu"))
    need = 0.6 * FLIGHT_S * 10.0  # assessed ticks of each node (10 Hz forecast)

    def flown() -> bool:  # fa's last tick came; fb assessed enough (waits only catch a hang)
        last = max((t_k for t_k, _ in fa.envelope_stamps[ne:]), default=-math.inf)
        fb_ok = sum(math.isfinite(v[i_b]) for _, v in fb.coefficients[nb:]) >= need
        return last >= t_start + FLIGHT_S - 0.3 and fb_ok

    rig.probe.spin_until(flown, 30.0)

    # fb: constant state, every tick after the warm-up equals the core's b, c, mu.
    exp = rig.cruise.expected(0.0)
    vecs = [v for _, v in fb.coefficients[nb:] if math.isfinite(v[i_b])]
    print(f"fb: {len(vecs)} assessed ticks of {len(fb.coefficients) - nb}")
    assert len(vecs) >= 0.6 * FLIGHT_S * 10.0, "too few assessed ticks after the flood"
    for v in vecs:
        assert abs(v[i_b] / exp["b"][0] - 1.0) < TOL, (v[i_b], exp["b"][0])
        assert abs(v[i_c] / exp["c"][0] - 1.0) < TOL, (v[i_c], exp["c"][0])
        assert abs(v[i_mu] / exp["mu"][0] - 1.0) < TOL, (v[i_mu], exp["mu"][0])

    # fa: accelerating. Each tick publishes ~/coefficients then ~/envelope (header.stamp = the
    # tick time t_k, points only for an assessed tick): the i-th assessed coefficients and the
    # i-th envelope with points belong together. (STALE ticks can come in bursts of up to 2000
    # when the clock runs ahead of the stamps: the depth-1 ~/envelope then keeps the last.)
    # Both lists still grow (the probe spins in its own thread, and the last ticks of the flight
    # may still be coming): a tick's coefficients can be in while its envelope is on its way, so
    # the pairs are the common prefix. A lost message on either topic would pair the wrong tick
    # and fail the comparison with the core below.
    stamps = [t_k for t_k, n_points in list(fa.envelope_stamps[ne:]) if n_points > 0]
    assessed = [v for _, v in list(fa.coefficients[na:]) if math.isfinite(v[i_b])]
    n_pairs = min(len(stamps), len(assessed))
    assert max(len(stamps), len(assessed)) - n_pairs <= 3, (
        "~/envelope and ~/coefficients out of step"
    )
    pairs = [
        (t_k - t_start, v) for t_k, v in zip(stamps[:n_pairs], assessed[:n_pairs], strict=True)
    ]
    got = [(tau, v) for tau, v in pairs if math.isfinite(v[i_b])]
    print(f"fa: {len(got)} assessed ticks of {len(fa.coefficients) - na}")
    if not got:
        print("fa stability:", fa.latest("stability").message)
        for n in ("velocity", "altitude", "density", "thrust"):
            print(f"fa {n} input:", key_values(fa.latest(f"{n} input")))
    assert len(got) >= 0.6 * FLIGHT_S * 10.0, "too few assessed ticks after the flood"
    for tau, v in got:
        assert 0.0 < tau < FLIGHT_S + 1.0, tau
        e = rig.accel.expected(tau)
        assert abs(v[i_b] / e["b"][0] - 1.0) < TOL, (tau, v[i_b], e["b"][0])
        assert abs(v[i_c] / e["c"][0] - 1.0) < TOL, (tau, v[i_c], e["c"][0])
        assert abs(v[i_mu] / e["mu"][0] - 1.0) < TOL, (tau, v[i_mu], e["mu"][0])
    # mu = rho S L / (2 m) of config/vehicles/finned_missile.yaml: the refused parameter sets
    # above (mass 8000, -5, ...) did not take effect.


# ---------------------------------------------------------------------------------- shutdown
def test_sigterm_and_sigint_in_the_middle_of_a_flood_exit_cleanly(rig):
    fa, fb = rig.targets["fa"], rig.targets["fb"]
    # Keep-last publishers for this flood: a keep-all one would block on the queue of a node
    # that is shutting down.
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    for t in (fa, fb):
        t.pubs = {
            n: rig.probe.node.create_publisher(CLASSES[mt], t.proc.topic(n), qos)
            for n, mt in t.types.items()
        }
    rig.probe.spin_until(
        lambda: all(p.get_subscription_count() >= 1 for t in (fa, fb) for p in t.pubs.values()),
        15.0,
    )
    sent = {}
    log0 = {t.key: len(t.proc.log()) for t in (fa, fb)}

    def on_round(i: int) -> None:
        if i >= 1000 and not sent:
            fa.proc.proc.send_signal(signal.SIGTERM)
            fb.proc.proc.send_signal(signal.SIGINT)
            sent["at"] = time.monotonic()

    rig.flood(3000, on_round=on_round)
    assert sent
    for t, sig in ((fa, "SIGTERM"), (fb, "SIGINT")):
        with contextlib.suppress(subprocess.TimeoutExpired):
            t.proc.proc.wait(20.0)
        alive = t.proc.alive()
        rc = t.proc.stop(signal.SIGKILL)
        log = t.proc.log()[log0[t.key] :]  # what it wrote from the signal on
        assert not alive, f"node {t.key} still running 20 s after {sig}:\n{log[-3000:]}"
        assert rc == 0, f"node {t.key}: exit status {rc} after {sig}:\n{log[-3000:]}"
        assert "Traceback" not in log, log[-3000:]
