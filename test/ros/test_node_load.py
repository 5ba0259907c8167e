"""The monitor node under load, short versions of bench/bench_reliability.py (which prints the
figures): memory over a long flight on sim time, a 10x burst, and an overload on sim time.

- Soak: 14 minutes of sim time (/clock) of a varied flight, 4 stamped inputs x 50 Hz
  (168,000 messages), as fast as the node keeps up (the probe stays within 2 s of sim time of
  the node's latest tick; reliable 1000-deep inputs, so nothing is dropped). VmRSS of the node
  after 4 minutes and at the end: the growth per 100,000 messages must stay below 3 MB (the
  bench measures about +0.1 MB per 100,000 over an hour; keeping 32 bytes per message, a float
  in a list, would be +3.2 MB). Every tick is published, every message counted, no callback
  fails.
- Burst: the shipped best-effort inputs, 5 s at 4 x 1 kHz (10x the nominal 4 x 100 Hz) on the
  wall clock, then 3 s nominal: the node drops in a counted way (received <= sent, accepted +
  rejected = received per input), stays alive and assesses again after the burst.
- Overload on sim time: the probe runs 5 s of sim time ahead of the node's /diagnostics, so
  the node's input queues overflow; its 1 Hz timer (/diagnostics, STALE detection, the warning
  republished every second) must keep running.

No timing is asserted: rates and latencies are the bench's business.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, TwistStamped
from node_harness import CONFIG, NodeProcess, Probe, key_values, write_params
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, Temperature
from trajectory_msgs.msg import JointTrajectory

from pitchstab_ros import physics
from pitchstab_ros.ros.qos import INPUT_QOS

pytestmark = [pytest.mark.ros, pytest.mark.slow(100), pytest.mark.timeout(240)]

VEHICLE = CONFIG / "vehicles" / "finned_missile.yaml"
INPUTS = ("pressure", "temperature", "altitude", "velocity")
CLASSES = {
    "velocity": TwistStamped,
    "altitude": PointStamped,
    "pressure": FluidPressure,
    "temperature": Temperature,
}
T0 = 1000.0  # s, sim time of the first sample
RATE_HZ = 50.0
TEMPERATURE_C = 15.0
WARM_S = 240.0
SOAK_S = 840.0
RSS_BOUND_MB_PER_100K = 3.0
DEEP = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    raise AssertionError(f"no VmRSS for process {pid}")


def flight_state(t: np.ndarray) -> dict[str, np.ndarray]:
    """Speed and altitude wander (regime changes, atmosphere refits); isothermal p = rho R T."""
    tau = t - T0
    V = 300.0 + 30.0 * np.sin(2.0 * np.pi * tau / 600.0)
    y = 8000.0 + 2000.0 * np.sin(2.0 * np.pi * tau / 900.0)
    rho = 1.225 * np.exp(-y / 7000.0)
    return {"V": V, "y": y, "p": rho * physics.R_AIR * (TEMPERATURE_C + 273.15)}


class Rig:
    """One node on the inputs of :data:`INPUTS` and a probe publishing them."""

    def __init__(
        self, tmp: Path, name: str, sim_time: bool, reliable: bool, lockstep: bool = False
    ) -> None:
        flat = {
            "atmosphere.source": "pressure_temperature",
            "inputs.thrust.required": False,
            "inputs.velocity.type": "geometry_msgs/msg/TwistStamped",
            "inputs.altitude.type": "geometry_msgs/msg/PointStamped",
            "use_sim_time": sim_time,
        }
        if lockstep:
            # Ticks only from the samples, never STALE ticks from the clock: the node's latest
            # tick then says how far it has read its inputs, whatever the machine's speed, and
            # the probe paced by it never overruns the input queues.
            flat["inputs.stale_timeout_s"] = 3600.0
        if reliable:
            for n in INPUTS:
                flat[f"qos_overrides./{name}/{n}.subscription.reliability"] = "reliable"
                flat[f"qos_overrides./{name}/{n}.subscription.depth"] = 1000
        params = write_params(tmp / f"{name}.yaml", flat)
        self.proc = NodeProcess(
            f"{name}_monitor",
            name,
            [CONFIG / "pitchstab.yaml", VEHICLE, params],
            tmp / f"{name}.log",
        )
        self.probe = Probe(f"pitchstab_load_probe_{name}")
        node = self.probe.node
        qos = DEEP if reliable else INPUT_QOS
        self.pubs = {n: node.create_publisher(CLASSES[n], self.proc.topic(n), qos) for n in INPUTS}
        self.clock = node.create_publisher(Clock, "/clock", 10) if sim_time else None
        self.sent = dict.fromkeys(INPUTS, 0)
        self.last_tick = -math.inf
        self.ticks = 0
        self.diagnostics: list[tuple[float, float, dict[str, dict[str, str]]]] = []
        node.create_subscription(
            JointTrajectory, self.proc.topic("~/envelope"), self._on_envelope, DEEP
        )
        node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, DEEP)
        self.msgs = {n: CLASSES[n]() for n in INPUTS}
        self.msgs["temperature"].temperature = TEMPERATURE_C
        self.cmsg = Clock()

        def ready() -> bool:
            assert self.proc.alive(), self.proc.log()
            if any(p.get_subscription_count() < 1 for p in self.pubs.values()):
                return False
            if self.clock is not None and self.clock.get_subscription_count() < 1:
                return False
            return node.count_publishers(self.proc.topic("~/envelope")) >= 1

        assert self.probe.spin_until(ready, 60.0), self.proc.log()

    def _on_envelope(self, msg: JointTrajectory) -> None:
        st = msg.header.stamp
        self.last_tick = max(self.last_tick, st.sec + st.nanosec * 1e-9)
        self.ticks += 1

    def _on_diagnostics(self, arr: DiagnosticArray) -> None:
        tasks = {}
        for st in arr.status:
            node, _, task = st.name.partition(": ")
            if node == self.proc.status_name:
                tasks[task] = key_values(st)
        if tasks:
            stamp = arr.header.stamp.sec + arr.header.stamp.nanosec * 1e-9
            self.diagnostics.append((time.monotonic(), stamp, tasks))

    def publish_round(self, t: float, V: float, y: float, p: float, clock: bool) -> None:
        ns = round(t * 1e9)
        sec, nsec = divmod(ns, 1_000_000_000)
        if clock and self.clock is not None:
            self.cmsg.clock.sec, self.cmsg.clock.nanosec = sec, nsec
            self.clock.publish(self.cmsg)
        m = self.msgs
        m["velocity"].twist.linear.x = V
        m["altitude"].point.z = y
        m["pressure"].fluid_pressure = p
        for n in INPUTS:
            m[n].header.stamp.sec, m[n].header.stamp.nanosec = sec, nsec
            self.pubs[n].publish(m[n])
            self.sent[n] += 1

    def fly(self, t_from: float, t_to: float, ahead_of) -> None:
        """Sim-time flight from ``t_from`` to ``t_to`` (s), 1 s of sim time per batch, never more
        than the allowance ``ahead_of()`` returns ahead of the node (stalls fail the test)."""
        k0, k1 = round(t_from * RATE_HZ), round(t_to * RATE_HZ)
        for b0 in range(k0, k1, round(RATE_HZ)):
            t = np.arange(b0, min(b0 + round(RATE_HZ), k1)) / RATE_HZ
            s = flight_state(t)
            for i, ti in enumerate(t.tolist()):
                clock = (round(ti * RATE_HZ)) % 5 == 0  # /clock at 10 Hz of sim time
                self.publish_round(ti, float(s["V"][i]), float(s["y"][i]), float(s["p"][i]), clock)
            self.wait_for_node(float(t[-1]), ahead_of)

    def wait_for_node(self, t_last: float, ahead_of, stall_s: float = 20.0) -> None:
        progress, allowance = ahead_of()
        w0 = time.monotonic()
        while progress() < t_last - allowance:
            self.probe.spin_once(0.02)
            if self.clock is not None:
                self.clock.publish(self.cmsg)  # a simulator keeps publishing /clock
            if time.monotonic() - w0 > stall_s:
                last = self.diagnostics[-1][1] if self.diagnostics else None
                raise AssertionError(
                    f"the node stalled: sent up to sim {t_last:.2f} s, its progress "
                    f"{progress():.2f} s, last tick {self.last_tick:.2f} s, last /diagnostics "
                    f"stamp {last}; log:\n{self.proc.log()[-3000:]}"
                )
        self.probe.spin_once(0.0)

    def node_status(self) -> dict[str, str]:
        return next(t["node"] for _, _, t in reversed(self.diagnostics) if "node" in t)

    def close(self) -> int:
        rc = self.proc.stop()
        self.probe.close()
        return rc


@pytest.mark.timeout(900)  # a hang guard: 168,000 paced messages take minutes on a loaded machine
def test_soak_on_sim_time_memory_is_bounded(tmp_path):
    rig = Rig(tmp_path, "soak", sim_time=True, reliable=True, lockstep=True)
    try:
        by_tick = lambda: (lambda: rig.last_tick, 2.0)  # noqa: E731
        rig.fly(T0, T0 + WARM_S, by_tick)
        rss0, sent0 = rss_mb(rig.proc.proc.pid), sum(rig.sent.values())
        rig.fly(T0 + WARM_S, T0 + SOAK_S, by_tick)
        # The last tick is at the last multiple of 0.1 s (10 Hz) the samples reach.
        rig.wait_for_node(T0 + SOAK_S - 0.1 - 1e-6, lambda: (lambda: rig.last_tick, 0.0))
        rss1, sent1 = rss_mb(rig.proc.proc.pid), sum(rig.sent.values())
        # The last /diagnostics: every message received and counted (the clock moves on 1.5 s
        # after the flight, so that the 1 Hz timer fires after the last messages).
        end = T0 + SOAK_S + 0.5
        rig.cmsg.clock.sec = int(T0 + SOAK_S + 1.5)
        rig.cmsg.clock.nanosec = 0

        def counted() -> bool:
            rig.clock.publish(rig.cmsg)
            if not rig.diagnostics or rig.diagnostics[-1][1] < end:
                return False
            kv = rig.node_status()
            return sum(int(kv[f"received.{n}"]) for n in INPUTS) == sum(rig.sent.values())

        rig.probe.spin_until(counted, 20.0)
        assert rig.proc.alive(), rig.proc.log()[-3000:]
        tasks = rig.diagnostics[-1][2]
        kv = tasks["node"]
        growth = (rss1 - rss0) / ((sent1 - sent0) / 1e5)
        print(
            f"soak: {SOAK_S / 60:.0f} min of sim time, {sent1} messages, {rig.ticks} ticks; node "
            f"RSS {rss0:.1f} -> {rss1:.1f} MB over {sent1 - sent0} messages = {growth:+.2f} MB "
            "per 100k"
        )
        assert kv["callback_failures"] == "0", kv
        # Lockstep (a tick's outputs arrive before the next samples go): never a tick behind.
        assert (kv["output_thread"], kv["output_ticks_dropped"]) == ("true", "0"), kv
        for n in INPUTS:
            assert int(kv[f"received.{n}"]) == rig.sent[n], (n, kv, rig.sent)
            st = tasks[f"{n} input"]
            assert int(st["accepted"]) == rig.sent[n] and st["rejected"] == "0", (n, st)
        want = round((SOAK_S - 1.0) * 10.0)  # 10 Hz ticks from the first complete one
        assert rig.ticks >= want, (rig.ticks, want)
        assert tasks["stability"]["internal_errors"] == "0"
        assert growth < RSS_BOUND_MB_PER_100K, f"node RSS grows {growth:.2f} MB per 100k messages"
    finally:
        rc = rig.close()
    assert rc == 0, rig.proc.log()[-3000:]


def test_burst_at_ten_times_the_nominal_rate_is_counted_and_survived(tmp_path):
    rig = Rig(tmp_path, "burst", sim_time=False, reliable=False)
    try:
        rho = 1.225 * math.exp(-8000.0 / 7000.0)
        p = rho * physics.R_AIR * (TEMPERATURE_C + 273.15)

        def run(seconds: float, rate: float) -> None:
            t0 = time.monotonic()
            n = round(seconds * rate)
            for i in range(n):
                due = t0 + i / rate
                while time.monotonic() < due:
                    pass
                self_t = time.time()
                rig.publish_round(self_t, 300.0 + 10.0 * (self_t % 1.0), 8000.0, p, False)
                if i % 100 == 99:
                    rig.probe.spin_once(0.0)

        run(2.0, 100.0)
        run(5.0, 1000.0)
        ticks_before = rig.ticks
        run(3.0, 100.0)
        # The node assessed again after the burst, and a /diagnostics stamped after the last
        # message came (the node's wall clock): events, with a timeout that only catches a hang.
        t_end = time.time()
        rig.probe.spin_until(
            lambda: (
                rig.ticks > ticks_before + 10
                and bool(rig.diagnostics)
                and rig.diagnostics[-1][1] > t_end
            ),
            30.0,
        )
        assert rig.proc.alive(), rig.proc.log()[-3000:]
        tasks = rig.diagnostics[-1][2]
        kv = tasks["node"]
        print(f"burst: sent {rig.sent}, node {kv}")
        assert kv["callback_failures"] == "0", kv
        for n in INPUTS:
            received = int(kv[f"received.{n}"])
            st = tasks[f"{n} input"]
            assert 0 < received <= rig.sent[n], (n, received, rig.sent[n])
            assert int(st["accepted"]) + int(st["rejected"]) == received, (n, st, received)
        assert rig.ticks > ticks_before + 10, "no assessment after the burst"
    finally:
        rc = rig.close()
    assert rc == 0, rig.proc.log()[-3000:]


def test_overload_on_sim_time_keeps_the_diagnostics_timer_running(tmp_path):
    """The probe runs up to 5 s of sim time ahead of the node's /diagnostics: its input queues
    overflow (a reader's keep-last queue drops even a reliable stream) while /clock goes on.
    The node's 1 Hz timer must go on too: /diagnostics stamps keep up with the sim clock."""
    rig = Rig(tmp_path, "overload", sim_time=True, reliable=True)
    try:

        def by_diagnostics():
            return (lambda: rig.diagnostics[-1][1] if rig.diagnostics else -math.inf), 5.0

        rig.fly(T0, T0 + 300.0, by_diagnostics)
        assert rig.proc.alive()
        kv = rig.node_status()
        print(f"overload: sent {rig.sent}, node {kv}")
        assert kv["callback_failures"] == "0", kv
    finally:
        rc = rig.close()
    print(f"overload: node exit status {rc}")
    assert rc == 0, rig.proc.log()[-3000:]
