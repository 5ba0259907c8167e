"""``pitchstab_monitor --managed`` over DDS: the lifecycle transitions from another process.

The node runs as a child process (its console script), a probe node in this process is the
lifecycle manager: it calls the standard ``~/change_state`` and ``~/get_state`` services
(lifecycle_msgs), publishes ``/clock`` and stamped inputs, and reads the outputs.

- configure -> activate: the latched first status, then every tick of an offline
  :class:`Monitor` fed the same samples, value for value; deactivate: ``~/warning`` latches STALE
  ``inactive`` and nothing more comes on it, the inputs sent while inactive are counted as dropped,
  ``/diagnostics`` goes on saying "inactive"; activate again: STALE ``reset`` first, then the ticks
  of a monitor reset at that moment (no tick of the inactive part in between); cleanup removes the
  publishers; shutdown ends the process with status 0.
- An integer given to a double in a params file (refused by rclpy at start-up), a bad vehicle
  file, then an invalid set (error_ratio < warn_ratio) each fail ``configure`` with its reason
  logged; the node stays ``unconfigured`` and alive; once the parameters are set right through
  the parameter services, the next ``configure`` succeeds and the node works.

Every wait is on a future, a matched endpoint or a received message, never a fixed sleep.
"""

from __future__ import annotations

import math

import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from node_flights import CONFIG_VEHICLES
from node_harness import (
    CONFIG,
    LATCHED,
    RELIABLE_DEEP,
    NodeProcess,
    Probe,
    key_values,
    reliable_input_overrides,
    stamp_ns,
    write_params,
)
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray
from test_node_reset import CLASSES, DT_NS, PARAMS, T0_NS, TYPES, VEHICLE, messages

from pitchstab_ros.monitor import (
    PARAMETERS_BY_NAME,
    Monitor,
    config_from_parameters,
    load_params_files,
    sample_from_message,
    stamp_to_seconds,
)

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(300)]

TIMEOUT_S = 60.0  # only catches hangs
MANAGED = ["--", "--managed"]  # after the ROS arguments of NodeProcess
PART = 150  # rounds per part (3 s of the 50 Hz flight)
ERROR_RATIO = PARAMETERS_BY_NAME["warnings.error_ratio"].default


class Ends:
    """The probe's ends of one monitor process ``proc``: publishers of its stamped inputs, and
    what comes on its ``~/warning`` and ``~/coefficients``."""

    def __init__(self, node, proc: NodeProcess) -> None:
        self.proc = proc
        self.pubs = {
            n: node.create_publisher(c, proc.topic(n), RELIABLE_DEEP) for n, c in CLASSES.items()
        }
        self.warnings: list[DiagnosticStatus] = []
        node.create_subscription(
            DiagnosticStatus, proc.topic("~/warning"), self.warnings.append, LATCHED
        )
        self.coefficients: list[list[float]] = []
        node.create_subscription(
            Float64MultiArray,
            proc.topic("~/coefficients"),
            lambda m: self.coefficients.append(list(m.data)),
            RELIABLE_DEEP,
        )


class Rig(Ends):
    """A managed monitor process and the probe that manages and drives it."""

    def __init__(self, tmp, name: str, files) -> None:
        self.probe = Probe(f"{name}_manager")
        super().__init__(
            self.probe.node, NodeProcess(name, "", files, tmp / f"{name}.log", MANAGED)
        )
        node = self.probe.node
        self.change = node.create_client(ChangeState, self.proc.topic("~/change_state"))
        self.get = node.create_client(GetState, self.proc.topic("~/get_state"))
        self.set_params = node.create_client(SetParameters, self.proc.topic("~/set_parameters"))
        self.clock = node.create_publisher(Clock, "/clock", RELIABLE_DEEP)
        self.diagnostics: list[DiagnosticArray] = []
        node.create_subscription(
            DiagnosticArray, "/diagnostics", self.diagnostics.append, RELIABLE_DEEP
        )

    def wait(self, pred, what: str) -> None:
        if not self.probe.spin_until(lambda: pred() or not self.proc.alive(), TIMEOUT_S):
            raise AssertionError(f"timed out waiting for {what}:\n{self.proc.log()[-3000:]}")
        assert self.proc.alive(), f"the node exited while waiting for {what}:\n{self.proc.log()}"

    def transition(self, transition_id: int) -> bool:
        req = ChangeState.Request(transition=Transition(id=transition_id))
        return self.probe.call(self.change, req, TIMEOUT_S).success

    def state(self) -> str:
        return self.probe.call(self.get, GetState.Request(), TIMEOUT_S).current_state.label

    def set(self, **values) -> list[bool]:
        params = [
            Parameter(k.replace("__", "."), value=v).to_parameter_msg() for k, v in values.items()
        ]
        req = SetParameters.Request(parameters=params)
        return [r.successful for r in self.probe.call(self.set_params, req, TIMEOUT_S).results]

    def matched(self) -> bool:
        return all(p.get_subscription_count() >= 1 for p in self.pubs.values()) and (
            self.clock.get_subscription_count() >= 1
        )

    def set_clock(self, t_ns: int) -> None:
        """Publish /clock and wait for a /diagnostics array of that time (the node is on it)."""
        self.clock.publish(Clock(clock=stamp_ns(t_ns)))
        sec = t_ns // 1_000_000_000
        self.wait(lambda: any(a.header.stamp.sec >= sec for a in self.diagnostics), f"/clock {sec}")

    def publish(self, rounds, offline: Monitor | None, out: list) -> None:
        for i in rounds:
            for name, msg in messages(i).items():
                self.pubs[name].publish(msg)
                if offline is not None:
                    out += offline.push(sample_from_message(name, TYPES[name], msg, math.nan))

    def status(self, task: str) -> dict[str, str]:
        """Key-values (and the message as ``"message"``) of the latest ``<name>: <task>``."""
        for a in reversed(self.diagnostics):
            for st in a.status:
                if st.name == f"{self.proc.name}: {task}":
                    return {**key_values(st), "message": st.message, "level": st.level}
        return {}

    def reason(self) -> str:
        return key_values(self.warnings[-1]).get("reason", "") if self.warnings else ""

    def close(self) -> None:
        self.proc.stop()
        self.probe.close()


def _files(tmp, vehicle_file, **extra) -> list:
    flat = {**PARAMS, **reliable_input_overrides("", TYPES), **extra}
    return [CONFIG / "pitchstab.yaml", vehicle_file, write_params(tmp / "lifecycle.yaml", flat)]


def offline_monitor(files) -> Monitor:
    """An offline Monitor of the node's parameters (the first two files and PARAMS)."""
    params = load_params_files(files[:2])
    params.update({k: v for k, v in PARAMS.items() if k != "use_sim_time"})
    return Monitor(config_from_parameters(params))


def tick_difference(got: list[list[float]], want) -> str:
    """Where the coefficient vectors ``got`` differ from the assessments ``want`` (value for
    value, NaN equal to NaN): empty when they are the same."""
    for k, (g, a) in enumerate(zip(got, want, strict=False)):
        w = a.coefficient_vector()
        if len(g) != len(w) or any(
            x != y and not (math.isnan(x) and math.isnan(y)) for x, y in zip(g, w, strict=True)
        ):
            return f"tick {k} of {len(want)} (t = {a.t} s, {a.reason}): got {g}, want {list(w)}"
    if len(got) != len(want):
        return f"{len(got)} ticks received, {len(want)} expected"
    return ""


def test_configure_activate_deactivate_activate_cleanup_shutdown(tmp_path):
    files = _files(tmp_path, CONFIG_VEHICLES / f"{VEHICLE}.yaml")
    rig = Rig(tmp_path, "monitor_lifecycle", files)
    try:
        assert rig.state() == "unconfigured"
        warning = rig.proc.topic("~/warning")
        assert rig.probe.node.count_publishers(warning) == 0  # nothing before configure

        assert rig.transition(Transition.TRANSITION_CONFIGURE)
        assert rig.state() == "inactive"
        rig.wait(rig.matched, "the subscriptions of configure")
        rig.wait(lambda: rig.probe.node.count_publishers(warning) == 1, "the ~/warning publisher")
        assert not rig.warnings  # inactive: nothing latched yet

        # Active: the latched first status, then every tick of the offline monitor.
        assert rig.transition(Transition.TRANSITION_ACTIVATE)
        assert rig.state() == "active"
        rig.wait(lambda: bool(rig.warnings), "the first latched status")
        assert rig.warnings[0].level == DiagnosticStatus.STALE
        assert rig.warnings[0].message.startswith("No assessment yet")
        offline, want = offline_monitor(files), []
        rig.set_clock(T0_NS)
        rig.publish(range(PART + 1), offline, want)
        assert len(want) > 20
        rig.wait(lambda: len(rig.coefficients) >= len(want), f"the {len(want)} ticks")
        assert not (d := tick_difference(rig.coefficients, want)), d
        rig.wait(lambda: rig.status("node").get("lifecycle_state") == "active", "active status")

        # Inactive: STALE inactive latched, inputs dropped, /diagnostics says so.
        assert rig.transition(Transition.TRANSITION_DEACTIVATE)
        assert rig.state() == "inactive"
        rig.wait(lambda: rig.reason() == "inactive", "the STALE inactive warning")
        assert rig.warnings[-1].level == DiagnosticStatus.STALE
        n_warnings = len(rig.warnings)
        inactive = range(PART + 1, 2 * PART + 1)
        rig.publish(inactive, None, [])
        # Every message of both parts has arrived, received while active or dropped while
        # inactive (a last input of the first part, not needed by its ticks, may come after the
        # deactivation; one still on its way would reach the next activation). The clock moves
        # on a second at a time, so /diagnostics (1 Hz of the node clock) says it again.
        t_clock_ns = T0_NS + inactive.stop * DT_NS
        rig.set_clock(t_clock_ns)

        def counted(node: dict[str, str], n: str) -> int:
            return int(node.get(f"received.{n}", 0)) + int(
                node.get(f"dropped_while_inactive.{n}", 0)
            )

        for _ in range(60):  # a hang guard only: each step waits for its /diagnostics
            if all(counted(rig.status("node"), n) == inactive.stop for n in TYPES):
                break
            t_clock_ns += 1_000_000_000
            rig.set_clock(t_clock_ns)
        node = rig.status("node")
        assert all(counted(node, n) == inactive.stop for n in TYPES), node
        for n in TYPES:  # all of the inactive part dropped (and what came late of the first)
            assert int(node[f"dropped_while_inactive.{n}"]) >= len(inactive), (n, node)
        assert node["lifecycle_state"] == "inactive" and "inactive" in node["message"]
        stability = rig.status("stability")
        assert stability["level"] == DiagnosticStatus.STALE
        assert stability["reason"] == "inactive", stability
        assert len(rig.warnings) == n_warnings  # nothing after "inactive" on ~/warning

        # Active again: STALE reset first (one writer: in order), then a fresh flight.
        t_react_ns = t_clock_ns  # the node clock now
        assert rig.transition(Transition.TRANSITION_ACTIVATE)
        rig.wait(lambda: len(rig.warnings) > n_warnings, "the status of the new activation")
        assert rig.reason() == "reset" and "activated again" in rig.warnings[n_warnings].message
        assert key_values(rig.warnings[n_warnings])["reason"] == "reset"  # nothing in between
        offline.reset(stamp_to_seconds(stamp_ns(t_react_ns)))
        first = (t_clock_ns - T0_NS) // DT_NS  # the new flight starts at the reset
        rig.publish(range(first, first + PART), offline, want)
        rig.wait(lambda: len(rig.coefficients) >= len(want), f"the {len(want)} ticks")
        # no tick of the inactive part in between
        assert not (d := tick_difference(rig.coefficients, want)), d

        # Cleanup releases the publishers; shutdown ends the process with status 0.
        assert rig.transition(Transition.TRANSITION_DEACTIVATE)
        assert rig.transition(Transition.TRANSITION_CLEANUP)
        assert rig.state() == "unconfigured"
        rig.wait(lambda: rig.probe.node.count_publishers(warning) == 0, "the publishers gone")
        req = ChangeState.Request(
            transition=Transition(id=Transition.TRANSITION_UNCONFIGURED_SHUTDOWN)
        )
        future = rig.change.call_async(req)
        assert rig.probe.spin_until(lambda: future.done() or not rig.proc.alive(), TIMEOUT_S)
        assert not future.done() or future.result().success
        assert rig.proc.proc.wait(TIMEOUT_S) == 0, rig.proc.log()[-3000:]
    finally:
        rig.close()


def test_a_failed_configure_leaves_it_unconfigured_then_a_good_one_works(tmp_path):
    vehicle = yaml.safe_load((CONFIG_VEHICLES / f"{VEHICLE}.yaml").read_text())
    vehicle["/**"]["ros__parameters"]["vehicle"]["mass"] = 0.0  # mass > 0
    bad = tmp_path / "bad_vehicle.yaml"
    bad.write_text(yaml.safe_dump(vehicle))
    good_mass = yaml.safe_load((CONFIG_VEHICLES / f"{VEHICLE}.yaml").read_text())["/**"][
        "ros__parameters"
    ]["vehicle"]["mass"]
    # An integer for a double (refused by rclpy at start-up) and a bad vehicle file.
    files = _files(tmp_path, bad, **{"warnings.warn_time_s": 20})
    rig = Rig(tmp_path, "monitor_lifecycle_bad", files)

    def failed(reason: str) -> None:
        assert not rig.transition(Transition.TRANSITION_CONFIGURE)
        assert rig.state() == "unconfigured" and rig.proc.alive()
        line = f"configure failed: parameter {reason}"
        rig.wait(lambda: line in rig.proc.log(), f"the reason {line!r} logged")

    try:
        assert rig.state() == "unconfigured"
        failed("warnings.warn_time_s")
        assert rig.set(warnings__warn_time_s=20.0) == [True]
        failed("vehicle.mass")  # the bad vehicle file

        # Unconfigured: rclpy still checks each value's type; the whole set waits for configure.
        assert rig.set(vehicle__mass="heavy") == [False]
        assert rig.set(vehicle__mass=float(good_mass), warnings__error_ratio=1.5) == [True, True]
        failed("warnings.error_ratio")  # error_ratio < warn_ratio

        assert rig.set(warnings__error_ratio=ERROR_RATIO) == [True]
        assert rig.transition(Transition.TRANSITION_CONFIGURE)
        assert rig.transition(Transition.TRANSITION_ACTIVATE)
        assert rig.state() == "active"
        rig.wait(lambda: bool(rig.warnings), "the first latched status")
        assert rig.warnings[0].hardware_id == VEHICLE
        # Configured: a set is checked as a whole again (and refused, keeping the old value).
        assert rig.set(warnings__error_ratio=1.5) == [False]

        req = ChangeState.Request(transition=Transition(id=Transition.TRANSITION_ACTIVE_SHUTDOWN))
        future = rig.change.call_async(req)
        assert rig.probe.spin_until(lambda: future.done() or not rig.proc.alive(), TIMEOUT_S)
        assert rig.proc.proc.wait(TIMEOUT_S) == 0, rig.proc.log()[-3000:]
    finally:
        rig.close()
