"""Two monitors on one domain, in namespaces ``/v1`` and ``/v2``, over DDS.

Each ``pitchstab_monitor`` process has its own vehicle file and its own inputs (relative names,
so ``/v1/velocity`` ...); a probe in this process drives them in turn on one ``/clock``:

- the inputs of v1 move only v1's outputs (every tick of an offline monitor of v1's vehicle,
  value for value), v2 reports in its own ``/diagnostics`` that it took none of them; then the
  other way round;
- the ``/diagnostics`` status names and ``hardware_id`` carry the namespace
  (``v1/pitchstab_monitor: stability``, ``v1/finned_missile``), as does ``~/warning``;
- ``pitchstab_watch --list`` finds both, with their vehicles; ``pitchstab_watch --once
  --monitor /v2/pitchstab_monitor`` follows one by name.

Plus the pure naming rules: the root namespace keeps the first contract's names.
Every wait is on a future, a matched endpoint or a received message, never a fixed sleep.
"""

from __future__ import annotations

import math
import os
import selectors
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from node_flights import CONFIG_VEHICLES
from node_harness import (
    CONFIG,
    RELIABLE_DEEP,
    REPO,
    NodeProcess,
    Probe,
    key_values,
    reliable_input_overrides,
    stamp_ns,
    write_params,
)
from rosgraph_msgs.msg import Clock
from test_node_lifecycle import Ends, offline_monitor, tick_difference
from test_node_reset import DT_NS, PARAMS, T0_NS, TYPES, messages

from pitchstab_ros.monitor import (
    Level,
    sample_from_message,
)
from pitchstab_ros.monitor.outputs import status_prefix, vehicle_id
from pitchstab_ros.ros.console import StatusSnapshot, WatchState, input_topic
from pitchstab_ros.ros.fleet import Fleet, monitors_from_statuses, monitors_from_topics

TIMEOUT_S = 60.0  # only catches hangs
NAME = "pitchstab_monitor"
VEHICLES = {"v1": "finned_missile", "v2": "reentry_probe"}
PART = 150  # rounds each vehicle is driven (3 s of the 50 Hz flight)


# -- naming, without ROS ---------------------------------------------------------------------
def test_names_carry_the_namespace_and_the_root_keeps_the_old_form():
    assert status_prefix(NAME, "/") == NAME
    assert status_prefix(NAME, "") == NAME
    assert status_prefix(NAME, "/v1") == "v1/pitchstab_monitor"
    assert status_prefix("/range/v2/pitchstab_monitor") == "range/v2/pitchstab_monitor"
    assert vehicle_id("reentry_probe", "/") == "reentry_probe"
    assert vehicle_id("reentry_probe", "/range/v2") == "range/v2/reentry_probe"
    assert input_topic(NAME, "altitude") == "altitude"
    assert input_topic("/v1/pitchstab_monitor", "altitude") == "/v1/altitude"

    # The watcher keeps only its monitor's /diagnostics statuses.
    state = WatchState(monitor="/v1/pitchstab_monitor")
    state.on_diagnostics(
        StatusSnapshot(Level.OK, f"{ns}pitchstab_monitor: {task}", "")
        for ns in ("", "v1/", "v2/")
        for task in ("stability", "velocity input")
    )
    assert sorted(state.diagnostics) == [
        "v1/pitchstab_monitor: stability",
        "v1/pitchstab_monitor: velocity input",
    ]
    topics = [
        ("/v1/pitchstab_monitor/warning", ["diagnostic_msgs/msg/DiagnosticStatus"]),
        ("/v1/pitchstab_monitor/forecast", ["std_msgs/msg/Float64MultiArray"]),
        ("/other/warning", ["std_msgs/msg/String"]),
        ("/pitchstab_monitor/warning", ["diagnostic_msgs/msg/DiagnosticStatus"]),
    ]
    assert monitors_from_topics(topics) == {"/v1/pitchstab_monitor", "/pitchstab_monitor"}
    names = ["v2/pitchstab_monitor: stability", "v2/pitchstab_monitor: node", "x: stability"]
    assert monitors_from_statuses(names) == {"/v2/pitchstab_monitor", "/x"}
    fleet = Fleet()
    assert fleet.add(["/b", "/a"]) == ["/a", "/b"] and fleet.add(["/a"]) == []
    assert fleet.complete() == 0
    # /diagnostics before the latched ~/warning: the monitor gets its first status (and its
    # line) there; the warning with the same level and reason is then no change.
    stab = StatusSnapshot(Level.STALE, "v1/pitchstab_monitor: stability", "m", {"reason": "x"})
    node = StatusSnapshot(Level.OK, "v1/pitchstab_monitor: node", "")
    assert fleet.on_diagnostics([(node, "v1/a"), (stab, "v1/a")]) == ["/v1/pitchstab_monitor"]
    assert fleet.on_diagnostics([(stab, "v1/a")]) == []
    assert not fleet.on_warning("/v1/pitchstab_monitor", stab, "v1/a")
    assert fleet.on_warning("/v2/pitchstab_monitor", stab, "v2/b")  # warning first: new


# -- two monitors over DDS -------------------------------------------------------------------
class Vehicle(Ends):
    """One monitor process in namespace ``ns`` and what the probe receives from it."""

    def __init__(self, tmp: Path, ns: str, probe: Probe) -> None:
        self.ns = ns
        vehicle = CONFIG_VEHICLES / f"{VEHICLES[ns]}.yaml"
        flat = {**PARAMS, **reliable_input_overrides(ns, TYPES)}
        files = [CONFIG / "pitchstab.yaml", vehicle, write_params(tmp / f"{ns}.yaml", flat)]
        super().__init__(probe.node, NodeProcess(NAME, ns, files, tmp / f"{ns}.log"))
        self.offline = offline_monitor(files)
        self.want: list = []

    @property
    def prefix(self) -> str:
        return f"{self.ns}/{NAME}"

    def publish(self, rounds) -> None:
        for i in rounds:
            for name, msg in messages(i).items():
                self.pubs[name].publish(msg)
                s = sample_from_message(name, TYPES[name], msg, math.nan)
                self.want += self.offline.push(s)


class Range:
    def __init__(self, tmp: Path) -> None:
        self.probe = Probe("pitchstab_range_probe")
        self.vehicles = {ns: Vehicle(tmp, ns, self.probe) for ns in VEHICLES}
        node = self.probe.node
        self.clock = node.create_publisher(Clock, "/clock", RELIABLE_DEEP)
        self.diagnostics: list[DiagnosticArray] = []
        node.create_subscription(
            DiagnosticArray, "/diagnostics", self.diagnostics.append, RELIABLE_DEEP
        )

    def wait(self, pred, what: str) -> None:
        procs = [v.proc for v in self.vehicles.values()]
        if not self.probe.spin_until(lambda: pred() or not all(p.alive() for p in procs), 60):
            logs = "\n".join(p.log()[-2000:] for p in procs)
            raise AssertionError(f"timed out waiting for {what}:\n{logs}")
        for p in procs:
            assert p.alive(), f"{p.fqn} exited while waiting for {what}:\n{p.log()}"

    def set_clock(self, t_ns: int) -> None:
        """Publish /clock; wait for a /diagnostics array of each monitor of that time (its
        monitor has then been advanced to it: the offline ones are advanced alike)."""
        clock = Clock(clock=stamp_ns(t_ns))
        self.clock.publish(clock)
        sec = t_ns // 1_000_000_000

        def on_it(v: Vehicle) -> bool:
            self.clock.publish(clock)  # again, as a simulator does: DDS matches each side alone
            return self.latest(v, "node", sec) is not None

        for v in self.vehicles.values():
            self.wait(lambda v=v: on_it(v), f"{v.ns} at {sec} s")
            v.want += v.offline.advance(t_ns * 1e-9)  # the node clock, as the node reads it

    def latest(self, v: Vehicle, task: str, sec: int = 0) -> DiagnosticStatus | None:
        """The latest status ``<v's prefix>: <task>`` of a /diagnostics stamped >= ``sec``."""
        for a in reversed(self.diagnostics):  # the two monitors' arrays interleave
            if a.header.stamp.sec < sec:
                continue
            for st in a.status:
                if st.name == f"{v.prefix}: {task}":
                    return st
        return None

    def accepted(self, v: Vehicle, sec: int) -> dict[str, str]:
        out = {}
        for name in TYPES:
            st = self.latest(v, f"{name} input", sec)
            assert st is not None, (v.ns, name)
            out[name] = key_values(st)["accepted"]
        return out

    def close(self) -> None:
        for v in self.vehicles.values():
            v.proc.stop()
        self.probe.close()


@pytest.fixture(scope="module")
def vehicle_range(tmp_path_factory):
    r = Range(tmp_path_factory.mktemp("many_vehicles"))
    try:
        vs = r.vehicles.values()
        r.wait(
            lambda: all(
                bool(v.warnings) and all(p.get_subscription_count() >= 1 for p in v.pubs.values())
                for v in vs
            ),
            "both monitors",
        )
        r.wait(lambda: r.clock.get_subscription_count() >= 2, "both on /clock")
        yield r
    finally:
        r.close()


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.timeout(300)
def test_outputs_never_cross_and_names_carry_the_vehicle(vehicle_range):
    r = vehicle_range
    v1, v2 = r.vehicles["v1"], r.vehicles["v2"]
    for v in (v1, v2):  # the latched first status names the vehicle
        w = v.warnings[0]
        assert w.name == f"{v.ns}/{NAME}: stability"
        assert w.hardware_id == f"{v.ns}/{VEHICLES[v.ns]}"

    # v1 only: v1 gives every tick of its vehicle; v2 took none of v1's inputs (its ticks are
    # those of a monitor that got no sample: STALE as the clock goes on).
    def ticks_equal(v: Vehicle) -> None:
        r.wait(lambda: len(v.coefficients) >= len(v.want), f"{v.ns}'s {len(v.want)} ticks")
        assert not (d := tick_difference(v.coefficients, v.want)), (v.ns, d)

    first = range(PART + 1)
    r.set_clock(T0_NS)
    v1.publish(first)
    assert len(v1.want) > 20
    ticks_equal(v1)
    t1_ns = T0_NS + first.stop * DT_NS
    r.set_clock(t1_ns)
    sec1 = t1_ns // 1_000_000_000
    assert r.accepted(v1, sec1) == dict.fromkeys(TYPES, str(len(first)))
    assert r.accepted(v2, sec1) == dict.fromkeys(TYPES, "0")
    ticks_equal(v2)
    assert all(math.isnan(x) for c in v2.coefficients for x in c)
    assert {key_values(w)["reason"] for w in v2.warnings} == {"stale_input"}

    # v2 only, later in the flight: v2 ticks, v1's outputs stay as they were.
    second = range(first.stop, first.stop + PART)
    n2 = len(v2.want)
    v2.publish(second)
    assert len(v2.want) - n2 > 20
    ticks_equal(v2)
    t2_ns = T0_NS + second.stop * DT_NS
    r.set_clock(t2_ns)
    sec2 = t2_ns // 1_000_000_000
    assert r.accepted(v2, sec2) == dict.fromkeys(TYPES, str(len(second)))
    assert r.accepted(v1, sec2) == dict.fromkeys(TYPES, str(len(first)))
    ticks_equal(v1)
    ticks_equal(v2)

    # /diagnostics: every status of each monitor carries its namespace and vehicle.
    for v in (v1, v2):
        mine = [st for a in r.diagnostics for st in a.status if st.name.startswith(v.prefix)]
        tasks = {st.name.removeprefix(f"{v.prefix}: ") for st in mine}
        assert {"stability", "node", "input types", "velocity input"} <= tasks, tasks
        assert {st.hardware_id for st in mine} == {f"{v.ns}/{VEHICLES[v.ns]}"}
    names = {st.name for a in r.diagnostics for st in a.status}
    assert not any(n.startswith(f"{NAME}:") for n in names), "a status without its namespace"


def _watch_cmd() -> list[str]:
    script = Path(sys.executable).with_name("pitchstab_watch")
    return [str(script)] if script.exists() else [sys.executable, "-m", "pitchstab_ros.ros.watch"]


def _watch(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [*_watch_cmd(), *args],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=REPO,
        env=os.environ.copy(),
        check=False,
    )


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.timeout(300)
def test_the_watch_console_finds_both_and_follows_one(vehicle_range):
    r = vehicle_range
    listed = _watch("--list", "--expect", "2", "--timeout", str(TIMEOUT_S))
    assert listed.returncode == 0, listed.stderr
    lines = listed.stdout.splitlines()
    for ns, vehicle in VEHICLES.items():
        line = next((ln for ln in lines if ln.startswith(f"/{ns}/{NAME}")), None)
        assert line is not None, listed.stdout
        reason = key_values(r.vehicles[ns].warnings[-1])["reason"]  # no input since: the latest
        assert f"[{ns}/{vehicle}]" in line and f"  {reason}: " in line, line

    # --all: a line for each monitor as it is found; Ctrl-C ends it cleanly.
    follow = subprocess.Popen(
        [*_watch_cmd(), "--all"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=REPO,
        env=os.environ.copy(),
    )
    seen: list[str] = []
    try:
        # Read the pipe's bytes as they come (os.read, not readline: a buffered reader would
        # take both lines in one read, and select would then never say the second is there).
        fd = follow.stdout.fileno()
        sel = selectors.DefaultSelector()
        sel.register(fd, selectors.EVENT_READ)
        deadline = time.monotonic() + TIMEOUT_S
        wanted = {f"/{ns}/{NAME}  [{ns}/{vehicle}]" for ns, vehicle in VEHICLES.items()}
        pending = b""
        while not all(any(ln.startswith(w) for ln in seen) for w in wanted):
            left = deadline - time.monotonic()
            exited = follow.poll() is not None  # stderr is read only once it has ended
            assert left > 0 and not exited, (seen, follow.stderr.read() if exited else "")
            if sel.select(timeout=min(left, 1.0)):
                pending += os.read(fd, 65536)
                *lines, pending = pending.split(b"\n")
                seen += [ln.decode() for ln in lines]
    finally:
        follow.send_signal(signal.SIGINT)
        status = follow.wait(TIMEOUT_S)
    assert status == 0, follow.stderr.read()

    one = _watch("--once", "--monitor", f"/v2/{NAME}", "--timeout", str(TIMEOUT_S))
    assert one.returncode == 0, one.stderr
    assert one.stdout.startswith(f"v2/{NAME}: stability  "), one.stdout
    assert f"v1/{NAME}" not in one.stdout
