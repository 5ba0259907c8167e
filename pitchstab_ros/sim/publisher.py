"""The rclpy node of ``pitchstab_sim``: plays precomputed steps out on a steady-clock timer.

Only :func:`pitchstab_ros.sim.cli.main` imports this (and so rclpy), and only when publishing.
"""

from __future__ import annotations

import argparse
import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Float64

from pitchstab_ros.bag import QosProfile

from .timeline import TOPICS, Recorder, Step, topic_names

NODE_NAME = "pitchstab_sim"


def rclpy_qos(p: QosProfile) -> QoSProfile:
    """The rclpy profile of a bag QoS profile (history, depth, reliability, durability), so the
    node offers exactly what the bag records (docs/interface.md: inputs are sensor data, best
    effort, keep last 10; truth and /clock reliable)."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL if p.history == "keep_all" else HistoryPolicy.KEEP_LAST,
        depth=p.depth,
        reliability=(
            ReliabilityPolicy.BEST_EFFORT
            if p.reliability == "best_effort"
            else ReliabilityPolicy.RELIABLE
        ),
        durability=(
            DurabilityPolicy.TRANSIENT_LOCAL
            if p.durability == "transient_local"
            else DurabilityPolicy.VOLATILE
        ),
    )


class SimNode(Node):
    """Publishes ``steps`` (clock first, then that time's samples); ``done`` completes at the end.

    Pacing per timer tick (steady clock, every 2 ms): steps whose sim time is due at the
    real-time factor (none with ``as_fast_as_possible``), and never more than
    ``max_step_rate`` steps per wall second since the start.
    """

    TICK_S = 0.002

    def __init__(
        self,
        args: argparse.Namespace,
        scenario_name: str,
        steps: list[Step],
        keys: list[str],
        start_ns: int,
    ) -> None:
        super().__init__(NODE_NAME)
        self.steps = steps
        self.start_ns = start_ns
        self.rate_factor = None if args.as_fast_as_possible else float(args.rate_factor)
        self.max_step_rate = float(args.max_step_rate)
        self.wait_n = int(args.wait_for_subscribers)
        self.wait_timeout = float(args.wait_timeout)
        self.linger = max(0.0, float(args.linger))
        self.recorder: Recorder | None = None
        self.done = Future()
        self.pubs = {
            k: self.create_publisher(
                ClockMsg if k == "clock" else Float64, TOPICS[k].name, rclpy_qos(TOPICS[k].bag_qos)
            )
            for k in ("clock", *keys)
        }
        self.topic_names = topic_names(self.get_namespace())
        self.topic_names.update({k: p.topic_name for k, p in self.pubs.items()})
        self._next = 0
        self._t_wait0 = time.monotonic()
        self._t0: float | None = None
        self._t_last: float | None = None
        pace = (
            "as fast as possible"
            if self.rate_factor is None
            else f"real-time factor {self.rate_factor:g}"
        )
        dur = steps[-1].t_ns * 1e-9 if steps else 0.0
        self.get_logger().info(
            f"scenario {scenario_name}: {len(steps)} steps, {dur:.2f} s of flight, {pace}, "
            f"at most {self.max_step_rate:g} steps/s"
        )
        if self.wait_n > 0:
            self.get_logger().info(
                f"waiting for {self.wait_n} subscriber(s) on {self.pubs['velocity'].topic_name} "
                f"and {self.pubs['clock'].topic_name}"
            )
        self.timer = self.create_timer(
            self.TICK_S, self._tick, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )

    def _ready(self) -> bool:
        if self.wait_n <= 0:
            return True
        counts = [self.pubs[k].get_subscription_count() for k in ("velocity", "clock")]
        if min(counts) >= self.wait_n:
            return True
        waited = time.monotonic() - self._t_wait0
        if self.wait_timeout > 0.0 and waited > self.wait_timeout:
            self.get_logger().warning(
                f"starting without {self.wait_n} subscribers after {waited:.0f} s "
                f"(velocity: {counts[0]}, /clock: {counts[1]})"
            )
            return True
        return False

    def _tick(self) -> None:
        now = time.monotonic()
        if self._t0 is None:
            if not self._ready():
                return
            self._t0 = now
        if self._next >= len(self.steps):
            if self._t_last is None:
                self._t_last = now
                self.get_logger().info("flight published")
            if now - self._t_last >= self.linger and not self.done.done():
                self.done.set_result(True)
            return
        elapsed = now - self._t0
        due = min(len(self.steps), int(elapsed * self.max_step_rate) + 1)  # step-rate cap
        if self.rate_factor is not None:
            sim_due = elapsed * self.rate_factor * 1e9
            n = self._next
            while n < due and self.steps[n].t_ns <= sim_due:
                n += 1
            due = n
        while self._next < due:
            self._publish(self.steps[self._next])
            self._next += 1

    def _publish(self, step: Step) -> None:
        t = self.start_ns + step.t_ns
        clk = ClockMsg()
        clk.clock.sec, clk.clock.nanosec = divmod(t, 1_000_000_000)
        self.pubs["clock"].publish(clk)
        for key, value in step.samples:
            m = Float64()
            m.data = value
            self.pubs[key].publish(m)
        if self.recorder is not None:
            self.recorder.write_step(step)
