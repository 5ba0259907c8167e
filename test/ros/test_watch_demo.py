"""pitchstab_watch and pitchstab_demo over real DDS (loopback, the run's own domain from conftest).

- The watcher's state: the timeline records a warning when it is raised (level or reason change),
  not on every periodic re-publication; vectors are read by label.
- ``pitchstab_watch --once`` started AFTER a test node latched a warning (late joiner) prints it.
- ``pitchstab_demo`` end to end: simulator and monitor node as separate processes, summary, PNG.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pitchstab_ros.monitor.types import FORECAST_LABELS, Level
from pitchstab_ros.ros.watch import WatchState, labelled, level_from_msg

REPO = Path(__file__).resolve().parents[2]


def _status(state: WatchState, level: int, reason: str, now: float, **values: str) -> None:
    state.on_warning(
        level, "pitchstab_monitor: stability", f"{reason} sentence", {"reason": reason, **values}, now
    )


def test_timeline_records_each_raise_once_with_altitude():
    state = WatchState()
    state.on_clock(0.0)
    state.on_altitude(60000.0)
    _status(state, Level.OK, "damped", 0.5)
    _status(state, Level.OK, "damped", 1.5)  # periodic re-publication: not a new event
    state.on_altitude(50000.0)
    _status(state, Level.WARN, "critical_altitude_ahead", 2.0)
    _status(state, Level.WARN, "critical_altitude_ahead", 3.0)
    _status(state, Level.WARN, "low_effective_damping", 3.5)  # same level, new reason: an event
    state.on_altitude(40000.0)
    _status(state, Level.ERROR, "envelope_growing", 4.0)
    assert state.warnings_received == 6
    assert [(e.t, e.level, e.reason) for e in state.timeline] == [
        (0.5, Level.OK, "damped"),
        (2.0, Level.WARN, "critical_altitude_ahead"),
        (3.5, Level.WARN, "low_effective_damping"),
        (4.0, Level.ERROR, "envelope_growing"),
    ]
    assert [e.altitude for e in state.timeline] == [60000.0, 50000.0, 50000.0, 40000.0]
    assert [e.level for e in state.raised()] == [Level.WARN, Level.WARN, Level.ERROR]
    assert state.time_source == "sim"


def test_vectors_are_read_by_label_not_position():
    labels = list(reversed(FORECAST_LABELS)) + ["added_later"]
    data = [float(i) for i in range(len(labels))]
    got = labelled(",".join(labels), data)
    assert got["critical_altitude_m"] == data[labels.index("critical_altitude_m")]
    assert got["added_later"] == data[-1]
    state = WatchState()
    state.on_forecast(",".join(labels), data)
    assert state.value("time_to_critical_s") == data[labels.index("time_to_critical_s")]
    assert math.isnan(state.value("not_a_label"))
    with pytest.raises(ValueError, match="1 byte"):
        level_from_msg(b"\x01\x02")


@pytest.mark.ros
def test_watch_once_gets_the_latched_warning_as_a_late_joiner():
    import rclpy
    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    monitor = f"watch_probe_{os.getpid()}"
    latched = QoSProfile(
        depth=1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
    rclpy.init()
    node = rclpy.create_node(monitor)
    try:
        pub = node.create_publisher(DiagnosticStatus, f"/{monitor}/warning", latched)
        fpub = node.create_publisher(Float64MultiArray, f"/{monitor}/forecast", latched)
        first = DiagnosticStatus(level=DiagnosticStatus.OK, name=f"{monitor}: stability")
        first.message = "Pitch oscillation damped."
        pub.publish(first)
        latest = DiagnosticStatus(level=DiagnosticStatus.WARN, name=f"{monitor}: stability")
        latest.message = "Critical altitude 31.2 km in 6.5 s: the pitch oscillation will grow."
        latest.values = [
            KeyValue(key="regime", value="coasting_descent"),
            KeyValue(key="reason", value="critical_altitude_ahead"),
        ]
        pub.publish(latest)  # depth 1: a late joiner must get this one, not the first
        labels = list(reversed(FORECAST_LABELS))
        values = {"critical_altitude_m": 31234.0, "time_to_critical_s": 6.5}
        fc = Float64MultiArray(data=[values.get(k, math.nan) for k in labels])
        fc.layout.dim = [MultiArrayDimension(label=",".join(labels), size=len(labels), stride=1)]
        fpub.publish(fc)

        # Only now the watcher starts: it must get the current state from the latched topics.
        t0 = time.monotonic()
        proc = subprocess.run(
            [sys.executable, "-m", "pitchstab_ros.ros.watch", "--monitor", monitor, "--once"]
            + ["--timeout", "20"],
            capture_output=True,
            text=True,
            timeout=40,
            cwd=REPO,
            env=os.environ.copy(),
            check=False,
        )
        elapsed = time.monotonic() - t0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    print(proc.stdout, proc.stderr, f"({elapsed:.1f} s)")
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert f"{monitor}: stability  WARN" in out
    assert latest.message in out
    assert "reason: critical_altitude_ahead" in out
    assert "damped" not in out
    assert "critical altitude 31.23 km in 6.5 s" in out
