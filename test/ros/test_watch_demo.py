"""pitchstab_watch and pitchstab_demo over real DDS (loopback, the run's own domain from conftest).

- The watcher's state: the timeline records a warning when it is raised (level or reason change),
  not on every periodic re-publication; vectors are read by label.
- ``pitchstab_watch --once`` started AFTER a test node latched a warning (late joiner) prints it.
- ``pitchstab_demo`` end to end: simulator and monitor node as separate processes, summary, PNG.
"""

from __future__ import annotations

import math
import os
import re
import selectors
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pitchstab_ros.monitor.types import FORECAST_LABELS, Level
from pitchstab_ros.ros.watch import WatchState, labelled, level_from_msg

REPO = Path(__file__).resolve().parents[2]


def _status(state: WatchState, level: int, reason: str, now: float, **values: str) -> None:
    state.on_warning(
        level,
        "pitchstab_monitor: stability",
        f"{reason} sentence",
        {"reason": reason, **values},
        now,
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
    labels = [*reversed(FORECAST_LABELS), "added_later"]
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


def _record(t: np.ndarray, alpha: np.ndarray):
    from pitchstab_ros.demo import FlightRecord

    rec = FlightRecord()
    rec.alpha_t, rec.alpha = list(t), list(alpha)
    rec.altitude_t, rec.altitude = list(t), list(50000.0 - 500.0 * t)  # 500 m/s down
    return rec


def test_true_onset_finds_what_the_truth_did():
    from pitchstab_ros.demo import true_onset

    t = np.linspace(0.0, 60.0, 12001)
    omega = 2.0 * np.pi  # 1 Hz: half cycles of 0.5 s
    # Envelope shrinking to a minimum at t = 25 s, then growing: the onset is the minimum.
    env = np.exp(0.02 * (t - 25.0) ** 2 / 10.0)
    on = true_onset(_record(t, env * np.sin(omega * t + 0.3)))
    assert on.kind == "envelope_turn"
    assert on.t == pytest.approx(25.0, abs=0.6)  # within about one half cycle
    assert on.altitude == pytest.approx(50000.0 - 500.0 * on.t, abs=1.0)
    # Damped throughout: nothing.
    on = true_onset(_record(t, np.exp(-0.05 * t) * np.sin(omega * t + 0.3)))
    assert (on.kind, on.t) == ("none", None)
    # Diverging without oscillating (statically unstable): from the start.
    on = true_onset(_record(t, 1e-3 * np.exp(0.1 * t)))
    assert (on.kind, on.t) == ("diverges", 0.0)
    # Oscillates, then drifts one way for good (coasting ascent above its critical altitude).
    drift = np.where(t < 20.0, np.sin(omega * t + 0.3), 0.0) + np.where(t >= 20.0, -(t - 20.0), 0)
    on = true_onset(_record(t, drift))
    assert on.kind == "stops_oscillating"
    assert 19.0 < on.t <= 20.0


def test_plot_is_a_png_even_with_little_data(tmp_path):
    from pitchstab_ros.demo import DemoScenario, Envelope, true_onset, write_plot
    from pitchstab_ros.ros.watch import WarningEvent

    t = np.linspace(0.0, 30.0, 3001)
    rec = _record(t, np.exp(0.004 * (t - 12.0) ** 2) * np.sin(2.0 * np.pi * t + 0.3))
    rec.envelopes = [Envelope(10.0, np.linspace(0, 5, 50), np.exp(-0.01 * np.linspace(0, 5, 50)))]
    rec.forecast_t, rec.critical_altitude = [1.0, 2.0], [44000.0, 44100.0]
    timeline = [
        WarningEvent(0.5, Level.OK, "ok", "fine"),
        WarningEvent(8.0, Level.WARN, "critical_altitude_ahead", "soon"),
        WarningEvent(13.0, Level.ERROR, "envelope_growing", "now"),
    ]
    sc = DemoScenario("synthetic", tmp_path / "s.yaml", "", 30.0, "v", tmp_path / "v.yaml")
    for i, (r, tl) in enumerate([(rec, timeline), (_record(t[:2], t[:2]), [])]):
        png = write_plot(tmp_path / f"p{i}.png", sc, r, tl, true_onset(r))
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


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
        cmd = [sys.executable, "-m", "pitchstab_ros.ros.watch", "--once", "--timeout", "90"]
        proc = subprocess.run(
            [*cmd, "--monitor", monitor],
            capture_output=True,
            text=True,
            timeout=150,  # a hang guard (the watcher gives up after its own --timeout)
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


# -- pitchstab_demo end to end -----------------------------------------------------------------
def _demo_cmd() -> list[str]:
    script = Path(sys.executable).parent / "pitchstab_demo"
    return [str(script)] if script.is_file() else [sys.executable, "-m", "pitchstab_ros.demo"]


def _field(pattern: str, text: str) -> re.Match[str]:
    m = re.search(pattern, text, re.MULTILINE)
    assert m is not None, f"{pattern!r} not in:\n{text}"
    return m


@pytest.mark.ros
@pytest.mark.slow(40)
def test_demo_runs_the_loop_over_dds_and_reports_the_warnings_and_the_onset(tmp_path):
    out_dir = tmp_path / "out"
    # reentry_probe (the default) at 5x: the simulator's step-rate cap makes it ~20 s of wall.
    proc = subprocess.run(
        [*_demo_cmd(), "reentry_probe", "--rate-factor", "5", "--out", str(out_dir)],
        capture_output=True,
        text=True,
        timeout=150,
        cwd=tmp_path,
        env=os.environ.copy(),
        check=False,
    )
    print(proc.stdout[-6000:], proc.stderr[-3000:])
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert "Summary: reentry_probe" in out
    # The warnings as raised, with sim time and altitude, WARN first and ERROR later.
    warn = _field(
        r"^  first WARN: t=([\d.]+) s, alt ([\d.,]+) km, lead time ([\d.]+) s before", out
    )
    err = _field(r"^  first ERROR: t=([\d.]+) s, alt ([\d.,]+) km, (?:lead time )?([\d.]+) s", out)
    assert re.search(r"^    t=\s*[\d.]+ s  alt\s+[\d.,]+ km  WARN ", out, re.MULTILINE)
    assert re.search(r"^    t=\s*[\d.]+ s  alt\s+[\d.,]+ km  ERROR ", out, re.MULTILINE)
    onset = _field(r"^  true α envelope starts to grow at t=([\d.]+) s, alt ([\d.,]+) km", out)
    t_on, t_warn, t_err = float(onset[1]), float(warn[1]), float(err[1])
    assert t_warn < t_err
    assert t_warn < t_on, "the first WARN must come before the true envelope growth"
    assert float(warn[3]) == pytest.approx(t_on - t_warn, abs=0.011)
    assert float(err[3]) == pytest.approx(abs(t_on - t_err), abs=0.011)
    # Altitudes descend with time in a re-entry.
    assert float(warn[2].replace(",", "")) > float(onset[2].replace(",", ""))

    # The onset is where the true envelope really turns: check it on the recorded truth/alpha
    # independently of the demo's code (peaks a few seconds either side are larger).
    from pitchstab_ros.bag.reader import open_bag
    from pitchstab_ros.monitor.truth import envelope_peaks

    bag = out_dir / "reentry_probe_bag"
    src = open_bag(bag)
    topic = next(t.name for t in src.topics if t.name.endswith("truth/alpha"))
    msgs = list(src.messages([topic]))
    t = np.array([m.log_time_ns * 1e-9 for m in msgs])
    a = np.array([m.msg.data for m in msgs])
    tp, ap = envelope_peaks(t, a)
    at = np.interp([t_on - 5.0, t_on, t_on + 5.0], tp, ap)
    assert at[0] > at[1] < at[2], at
    assert ap.min() == pytest.approx(at[1], rel=0.01)

    png = Path(_field(r"^  plot: (.+\.png)$", out)[1])
    assert png.is_file()
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.image

    img = matplotlib.image.imread(png)
    assert img.ndim == 3 and img.shape[0] > 400 and img.shape[1] > 600


def _children(pid: int) -> list[int]:
    kids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            kids.append(int(stat.parent.name))
    return kids


@pytest.mark.ros
@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc to find the children")
def test_demo_stops_its_children_on_ctrl_c(tmp_path):
    proc = subprocess.Popen(
        [*_demo_cmd(), "--out", str(tmp_path / "out")],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
        env=os.environ.copy(),
    )
    try:
        # Wait (with a timeout) until the flight is under way: the 10 % progress line.
        sel = selectors.DefaultSelector()
        sel.register(proc.stdout, selectors.EVENT_READ)
        seen, deadline = "", time.monotonic() + 60
        while time.monotonic() < deadline and "[ 10%]" not in seen:
            if sel.select(timeout=1.0):
                line = proc.stdout.readline()
                if not line:
                    break
                seen += line
        # stderr is read only once the demo has ended (a read of a live pipe waits for ever)
        assert "[ 10%]" in seen, seen + (proc.stderr.read() if proc.poll() is not None else "")
        kids = _children(proc.pid)
        assert len(kids) == 2, kids  # the simulator and the monitor
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, err
    assert "interrupted" in err
    for k in kids:
        assert not Path(f"/proc/{k}").exists(), f"child {k} still there"


def _demo_with_vehicle(tmp_path: Path, file_name: str, **vehicle: float) -> tuple[Path, Any]:
    """Run the demo on reentry_probe with an inline vehicle changed by ``vehicle``; returns the
    scenario file and the finished process."""
    import yaml

    from pitchstab_ros import paths

    scenario = yaml.safe_load(paths.scenario_file("reentry_probe").read_text())
    values = yaml.safe_load(paths.vehicle_file(scenario["vehicle"]).read_text())
    scenario["vehicle"] = {**values["/**"]["ros__parameters"]["vehicle"], **vehicle}
    bad = tmp_path / file_name
    bad.write_text(yaml.safe_dump(scenario))
    proc = subprocess.run(
        [*_demo_cmd(), str(bad), "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=90,
        cwd=tmp_path,
        env=os.environ.copy(),
        check=False,
    )
    return bad, proc


@pytest.mark.ros
def test_demo_fails_with_a_one_line_reason_when_the_monitor_cannot_start(tmp_path):
    # mass -300: the monitor's parameter validation refuses it at start-up (and the simulator)
    bad, proc = _demo_with_vehicle(tmp_path, "bad_probe.yaml", mass=-300.0)
    # The configuration is checked once, before either child starts: one line naming the file
    # and the key, whichever child would have refused it first (no race between them).
    assert proc.returncode == 2, proc.stdout + proc.stderr
    first = proc.stderr.splitlines()[0]
    assert first.startswith("pitchstab_demo: bad scenario: "), proc.stderr
    assert str(bad) in first and "vehicle.mass" in first, first
    assert not (tmp_path / "out" / "logs").exists(), "a child was started"
    assert not (tmp_path / "out" / "bad_probe.png").exists()


@pytest.mark.ros
def test_demo_names_the_monitor_parameter_it_refuses_before_starting_a_child(tmp_path):
    """A vehicle key the monitor's validation refuses is reported from the same single check,
    naming the scenario file that holds the inline vehicle and the key."""
    bad, proc = _demo_with_vehicle(tmp_path, "odd_probe.yaml", unknown_key_for_the_monitor=1.0)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    first = proc.stderr.splitlines()[0]
    assert first.startswith("pitchstab_demo: bad"), proc.stderr
    assert str(bad) in first and "unknown_key_for_the_monitor" in first, first
    assert not (tmp_path / "out" / "logs").exists(), "a child was started"
