"""The node's ``~/reset`` service over DDS: a new flight without restarting the node.

One ``pitchstab_monitor`` process on sim time, stamped inputs (so the assessments follow the
stamps, not the arrival), driven from a probe node in this process. A reset before any data, then
part of a flight, a reset at the node clock's now: each answers success with what was cleared
(the same words as an offline :class:`Monitor` fed the same samples), ``~/warning`` says STALE
``reset`` at once (also to a late transient-local reader), stragglers stamped before the reset are
rejected (``before_reset``), the rest of the flight is assessed again from a fresh start (a
non-STALE level after the warm-up, as offline), and ``/diagnostics`` counts the resets.
Every wait is on a future, a matched endpoint or a received message.
"""

from __future__ import annotations

import math

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PointStamped, TwistStamped
from node_flights import CONFIG_VEHICLES, TEMPERATURE_C, flights
from node_harness import (
    CONFIG,
    LATCHED,
    RELIABLE_DEEP,
    NodeProcess,
    Probe,
    as_float,
    key_values,
    reliable_input_overrides,
    stamp_ns,
    write_params,
)
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, Temperature
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from pitchstab_ros.monitor import (
    Level,
    Monitor,
    config_from_parameters,
    load_params_files,
    sample_from_message,
    stamp_to_seconds,
)

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(300)]

T0_NS = 1000 * 1_000_000_000  # sim time of the first sample, ns
DT_NS = 20_000_000  # 50 Hz
FIRST_S = 4.0  # the part of the flight before the reset, s
REST_S = 6.0  # after it, s
STRAGGLERS = 10  # rounds re-sent late, stamped before the reset
TIMEOUT_S = 60.0  # only catches hangs
NAME = "monitor_reset"
REASON = "~/reset service"
TYPES = {
    "velocity": "geometry_msgs/msg/TwistStamped",
    "altitude": "geometry_msgs/msg/PointStamped",
    "pressure": "sensor_msgs/msg/FluidPressure",
    "temperature": "sensor_msgs/msg/Temperature",
}
CLASSES = {
    "velocity": TwistStamped,
    "altitude": PointStamped,
    "pressure": FluidPressure,
    "temperature": Temperature,
}
PARAMS = {
    "use_sim_time": True,
    "inputs.filter_window_s": 0.25,
    "atmosphere.source": "pressure_temperature",
    "inputs.thrust.required": False,
    **{f"inputs.{n}.type": t for n, t in TYPES.items()},
}
VEHICLE = "finned_missile"
FLIGHT = flights()["coasting_ascent"]  # a finned_missile flight


def messages(i: int) -> dict[str, object]:
    """Round ``i`` of the coasting ascent (stamped T0 + i * DT): one message per input."""
    fl = FLIGHT
    s = fl.truth(i * DT_NS * 1e-9)
    V, y, p = float(s.V[0]), float(s.y[0]), float(s.pressure[0])
    stamp = stamp_ns(T0_NS + i * DT_NS)
    out: dict[str, object] = {}
    for name, cls in CLASSES.items():
        msg = cls()
        msg.header.stamp = stamp
        out[name] = msg
    out["velocity"].twist.linear.x = V * math.cos(fl.gamma0)
    out["velocity"].twist.linear.z = V * math.sin(fl.gamma0)
    out["altitude"].point.z = y
    out["pressure"].fluid_pressure = p
    out["temperature"].temperature = TEMPERATURE_C
    return out


class Rig:
    def __init__(self, tmp) -> None:
        files = [
            CONFIG / "pitchstab.yaml",
            CONFIG_VEHICLES / f"{VEHICLE}.yaml",
            write_params(tmp / "reset.yaml", {**PARAMS, **reliable_input_overrides("", TYPES)}),
        ]
        self.proc = NodeProcess(NAME, "", files, tmp / "reset.log")
        self.probe = Probe("pitchstab_reset_probe")
        node = self.probe.node
        # The ~/reset client before every subscription: Fast DDS announces a participant's
        # endpoints in the order they are made, and the node matches them in that order, so the
        # latched ~/warning received in discover() means the node has matched this client's
        # reply reader too (a reset has no request of no effect for Probe.ready to send).
        self.client = node.create_client(Trigger, self.proc.topic("~/reset"))
        self.clock = node.create_publisher(Clock, "/clock", RELIABLE_DEEP)
        self.pubs = {
            n: node.create_publisher(c, self.proc.topic(n), RELIABLE_DEEP)
            for n, c in CLASSES.items()
        }
        self.warnings: list[DiagnosticStatus] = []
        node.create_subscription(
            DiagnosticStatus, self.proc.topic("~/warning"), self.warnings.append, LATCHED
        )
        self.coefficients = 0
        node.create_subscription(
            Float64MultiArray,
            self.proc.topic("~/coefficients"),
            self._on_coefficients,
            RELIABLE_DEEP,
        )
        self.diagnostics: list[DiagnosticArray] = []
        node.create_subscription(
            DiagnosticArray, "/diagnostics", self.diagnostics.append, RELIABLE_DEEP
        )
        params = load_params_files(files[:2])
        params.update({k: v for k, v in PARAMS.items() if k != "use_sim_time"})
        self.offline = Monitor(config_from_parameters(params))
        self.offline_out: list = []
        self.resets_called = 0

    def _on_coefficients(self, _msg) -> None:
        self.coefficients += 1

    def wait(self, pred, what: str) -> None:
        if not self.probe.spin_until(lambda: pred() or not self.proc.alive(), TIMEOUT_S):
            raise AssertionError(f"timed out waiting for {what}:\n{self.proc.log()[-3000:]}")
        assert self.proc.alive(), f"the node exited while waiting for {what}:\n{self.proc.log()}"

    def discover(self) -> None:
        def matched() -> bool:
            return (
                all(p.get_subscription_count() >= 1 for p in self.pubs.values())
                and self.clock.get_subscription_count() >= 1
                and bool(self.warnings)
            )

        self.wait(matched, "discovery")
        assert self.client.wait_for_service(timeout_sec=TIMEOUT_S), "no ~/reset service"

    def set_clock(self, t_ns: int) -> None:
        """Publish /clock and wait until the node runs on it: a /diagnostics received after
        this call, stamped at that time or later (one received before it may be of an earlier
        moment of the same second, published before the node took its latest samples)."""
        n0 = len(self.diagnostics)
        self.clock.publish(Clock(clock=stamp_ns(t_ns)))
        sec = t_ns // 1_000_000_000
        self.wait(
            lambda: any(a.header.stamp.sec >= sec for a in self.diagnostics[n0:]),
            f"/clock {sec} s",
        )

    def publish(self, rounds, offline: bool = True) -> None:
        for i in rounds:
            for name, msg in messages(i).items():
                self.pubs[name].publish(msg)
                if offline:
                    s = sample_from_message(name, TYPES[name], msg, math.nan)
                    self.offline_out += self.offline.push(s)

    def reset(self) -> Trigger.Response:
        self.resets_called += 1
        future = self.client.call_async(Trigger.Request())
        self.probe.executor.spin_until_future_complete(future, timeout_sec=TIMEOUT_S)
        assert future.done(), f"~/reset did not answer:\n{self.proc.log()[-3000:]}"
        return future.result()

    def latest_reason(self) -> str:
        return key_values(self.warnings[-1]).get("reason", "") if self.warnings else ""

    def stability(self) -> dict[str, str]:
        for a in reversed(self.diagnostics):
            for st in a.status:
                if st.name == f"{NAME}: stability":
                    return key_values(st)
        return {}

    def close(self) -> None:
        self.proc.stop()
        self.probe.close()


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    r = Rig(tmp_path_factory.mktemp("node_reset"))
    try:
        r.discover()
        yield r
    finally:
        r.close()


def test_reset_before_any_data(rig):
    """No data yet (sim time 0): success, nothing to clear, STALE reset on ~/warning."""
    resp = rig.reset()
    want = Monitor(rig.offline.config).reset(0.0, REASON)
    assert resp.success and resp.message == want.message
    assert "0 samples cleared" in resp.message
    rig.wait(lambda: rig.latest_reason() == "reset", "the STALE reset warning")
    assert rig.warnings[-1].level == DiagnosticStatus.STALE
    rig.offline.reset(0.0, REASON)


def test_reset_mid_flight_then_the_flight_is_assessed_again(rig, tmp_path):
    # Each part ends on a tick (10 Hz): its last tick needs every input's last sample, so once
    # the node has published it, it has taken every sample of the part.
    first = range(round(FIRST_S * 1e9 / DT_NS) + 1)
    rest = range(first.stop, first.stop + round(REST_S * 1e9 / DT_NS))
    rig.set_clock(T0_NS)
    rig.publish(first)
    n_first = len(rig.offline_out)
    assert n_first > 20 and rig.offline_out[-1].level is not Level.STALE
    assert rig.offline_out[-1].t == stamp_to_seconds(stamp_ns(T0_NS + (first.stop - 1) * DT_NS))
    rig.wait(lambda: rig.coefficients >= n_first, f"the {n_first} ticks of the first part")
    t_reset_ns = T0_NS + first.stop * DT_NS  # the node clock at the reset: the next stamp
    rig.set_clock(t_reset_ns)

    resp = rig.reset()
    t_reset = stamp_to_seconds(stamp_ns(t_reset_ns))  # as the node reads its clock
    want = rig.offline.reset(t_reset, REASON)
    assert resp.success, resp.message
    assert resp.message == want.message
    assert f"{len(first) * len(TYPES)} samples and the forecast cleared" in resp.message
    rig.wait(lambda: rig.latest_reason() == "reset", "the STALE reset warning")
    w = rig.warnings[-1]
    assert w.level == DiagnosticStatus.STALE and w.message == want.message
    assert as_float(key_values(w)["t"]) == pytest.approx(t_reset)

    # A ground tool that joins now gets the reset warning (transient local).
    late = Probe("pitchstab_reset_late")
    try:
        got: list[DiagnosticStatus] = []
        late.node.create_subscription(
            DiagnosticStatus, rig.proc.topic("~/warning"), got.append, LATCHED
        )
        assert late.spin_until(lambda: bool(got), TIMEOUT_S), "no latched warning"
        assert key_values(got[-1])["reason"] == "reset"
    finally:
        late.close()

    # Stragglers of the old flight (stamped before the reset), then the rest of the flight.
    rig.publish(range(first.stop - STRAGGLERS, first.stop))
    rig.publish(rest)
    after = rig.offline_out[n_first:]
    assert after[0].level is Level.STALE and after[-1].level is not Level.STALE
    assert any(a.reason == "warming_up" for a in after)
    by_t = {round(a.t * 10): a for a in after}

    def assessed() -> bool:
        for w in rig.warnings:
            kv = key_values(w)
            if as_float(kv.get("t", "nan")) > t_reset and w.level != DiagnosticStatus.STALE:
                return True
        return False

    rig.wait(assessed, "a non-STALE warning after the reset")
    for w in rig.warnings:
        kv = key_values(w)
        t = as_float(kv.get("t", "nan"))
        if t > t_reset:
            a = by_t[round(t * 10)]
            assert (w.message, kv["reason"]) == (a.message, a.reason), t

    # /diagnostics, once every tick is out: the resets counted, the stragglers rejected.
    total = len(rig.offline_out)
    assert rig.offline_out[-1].t == stamp_to_seconds(stamp_ns(T0_NS + (rest.stop - 1) * DT_NS))
    rig.wait(lambda: rig.coefficients >= total, f"all {total} ticks")
    # A second of node clock past the last stamp: the node's 1 Hz /diagnostics comes due after
    # every sample and tick above (a later STALE tick does not change the counts checked).
    t_end_ns = T0_NS + rest.stop * DT_NS + 1_000_000_000
    rig.set_clock(t_end_ns)
    stab = rig.stability()
    assert stab.get("resets") == str(rig.resets_called), stab
    for a in reversed(rig.diagnostics):
        inputs = {st.name: key_values(st) for st in a.status if st.name.endswith(" input")}
        if inputs:
            break
    for name in TYPES:
        kv = inputs[f"{NAME}: {name} input"]
        assert kv.get("rejected.before_reset") == str(STRAGGLERS), (name, kv)
        assert kv["accepted"] == str(len(first) + len(rest)), (name, kv)
    assert rig.proc.alive()
