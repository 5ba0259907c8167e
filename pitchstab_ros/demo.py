"""``pitchstab_demo``: the main job — watch a flight diverge and be warned in time, over DDS.

``pitchstab_demo [SCENARIO] [--rate-factor X] [--out DIR] [--no-plot]`` starts the simulator
(``pitchstab_ros.sim.node``) and the monitor node (``pitchstab_ros.ros.node``) as separate
processes on sim time, in their own ROS domain (unless ``ROS_DOMAIN_ID`` is set) on loopback,
with the scenario's vehicle parameters. While the flight runs the console shows the monitor live
(the renderer of :mod:`pitchstab_ros.ros.watch`) with a progress bar; at the end it prints when
each warning came, when the true α envelope started to grow (from ``truth/alpha``) and the lead
times, and writes a PNG of α truth with the predicted envelopes and the warning times.

Exit code 0 on success; 1 with a one-line reason when a process fails (its log tail follows);
2 on a bad command line or scenario; 130 on Ctrl-C. Children are always stopped: SIGINT, wait,
then kill.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import yaml

from pitchstab_ros import paths
from pitchstab_ros.monitor.truth import classify_truth, envelope_peaks
from pitchstab_ros.monitor.types import Level
from pitchstab_ros.text import first_line

DEFAULT_SCENARIO = "reentry_probe"
DEFAULT_OUT = "demo_out"
MONITOR_NODE = "pitchstab_monitor"
# The default run lasts about this much wall time (the rate factor is chosen from the duration).
TARGET_WALL_S = 22.0
START_TIMEOUT_S = 60.0


class DemoError(RuntimeError):
    """The demo cannot go on; the message is the one-line reason, ``detail`` a log tail."""

    def __init__(self, reason: str, detail: str = "", code: int = 1) -> None:
        super().__init__(reason)
        self.detail = detail
        self.code = code


# -- scenario --------------------------------------------------------------------------------
@dataclass(frozen=True)
class DemoScenario:
    """What the demo needs of a scenario file: its name, duration (s) and vehicle params file."""

    name: str
    path: Path
    description: str
    duration: float
    vehicle: str
    vehicle_params: Path
    #: The file that states the vehicle: the vehicle file, or the scenario for an inline one.
    vehicle_source: Path | None = None


def load_demo_scenario(name: str, workdir: Path) -> DemoScenario:
    """Resolve a scenario by name or path; find (or write, if inline) its vehicle params file."""
    try:
        path = paths.scenario_file(name)
    except FileNotFoundError as exc:
        raise DemoError(str(exc), code=2) from None
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise DemoError(f"{path}: cannot read the scenario ({exc})", code=2) from None
    if not isinstance(data, dict):
        raise DemoError(f"{path}: a scenario must be a YAML mapping", code=2)
    duration = data.get("duration")
    if not isinstance(duration, int | float) or not duration > 0:
        raise DemoError(f"{path}: duration must be > 0 s, got {duration!r}", code=2)
    vehicle = data.get("vehicle")
    if isinstance(vehicle, str):
        try:
            vparams = paths.vehicle_file(vehicle)
        except FileNotFoundError as exc:
            raise DemoError(f"{path}: {exc}", code=2) from None
        vname = vehicle
        vsource = vparams
    elif isinstance(vehicle, dict):
        # Inline vehicle: give the monitor the same values as a params file (doubles as 7.0).
        values = {k: (float(v) if isinstance(v, int | float) else v) for k, v in vehicle.items()}
        vname = str(values.get("name", path.stem))
        vparams = workdir / f"{path.stem}_vehicle.yaml"
        vparams.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"vehicle": values}}}))
        vsource = path
    else:
        raise DemoError(f"{path}: vehicle must be a vehicle file name or a mapping", code=2)
    return DemoScenario(
        name=str(data.get("name", path.stem)),
        path=path,
        description=str(data.get("description", "")).strip(),
        duration=float(duration),
        vehicle=vname,
        vehicle_params=vparams,
        vehicle_source=vsource,
    )


def check_configuration(sc: DemoScenario) -> None:
    """Check the whole configuration once, before either child starts: the scenario as the
    simulator reads it, then the monitor's parameters (``config/pitchstab.yaml`` and the
    vehicle) as the node validates them. So a bad value is reported once, naming its file and
    key, whichever child would have refused it first.

    Raises
    ------
    DemoError
        (code 2) naming the file and the key.
    """
    from pitchstab_ros.monitor import ConfigError, config_from_parameters, load_params_files
    from pitchstab_ros.sim.scenario import ScenarioError, load_scenario

    try:
        load_scenario(sc.path)
    except ScenarioError as exc:
        raise DemoError(f"bad scenario: {first_line(exc)}", code=2) from None
    defaults = paths.config_file("pitchstab.yaml")
    try:
        config_from_parameters(load_params_files([defaults, sc.vehicle_params], MONITOR_NODE))
    except ConfigError as exc:
        where = sc.vehicle_source or sc.vehicle_params
        raise DemoError(
            f"bad monitor parameters: {where} (over {defaults}): {first_line(exc)}", code=2
        ) from None


def default_rate_factor(duration: float) -> float:
    """Real-time factor that makes a flight of ``duration`` s last about TARGET_WALL_S of wall time
    (at least 1: never slower than real time), rounded to a readable value."""
    x = max(1.0, duration / TARGET_WALL_S)
    return float(f"{x:.2g}")


# -- children ------------------------------------------------------------------------------------
def _die_with_parent() -> None:  # pragma: no cover - runs in the forked child
    """Linux: the child gets SIGTERM if the demo dies (even by SIGKILL), so none is orphaned."""
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


@dataclass
class Child:
    """A child process with its output in a log file."""

    name: str
    cmd: list[str]
    log_path: Path
    proc: subprocess.Popen[bytes] | None = None
    _log: Any = None

    def start(self, env: dict[str, str]) -> None:
        """Start it (``sys.executable -m ...``), stdout and stderr into ``log_path``."""
        self._log = self.log_path.open("wb")
        self.proc = subprocess.Popen(
            self.cmd,
            stdin=subprocess.DEVNULL,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            env=env,
            start_new_session=True,  # Ctrl-C reaches the demo only; it stops the children in order
            preexec_fn=_die_with_parent if sys.platform == "linux" else None,  # noqa: PLW1509
        )

    def poll(self) -> int | None:
        """Exit code, or None while running (or never started)."""
        return None if self.proc is None else self.proc.poll()

    def last_line(self) -> str:
        """The last non-empty line of its output (the one-line reason of a failure)."""
        tail = self.tail(5).strip().splitlines()
        return tail[-1].strip() if tail else "no output"

    def tail(self, lines: int = 15) -> str:
        """The last ``lines`` lines of its output."""
        try:
            text = self.log_path.read_text(errors="replace")
        except OSError:
            return ""
        return "\n".join(text.rstrip().splitlines()[-lines:])

    def stop(self, timeout_s: float = 5.0) -> int | None:
        """SIGINT, wait up to ``timeout_s``, then kill. Returns the exit code."""
        p = self.proc
        if p is not None and p.poll() is None:
            try:
                p.send_signal(signal.SIGINT)
                p.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=timeout_s)
        if self._log is not None:
            self._log.close()
            self._log = None
        return None if p is None else p.returncode


def child_env() -> dict[str, str]:
    """The demo's environment (inherited, LD_LIBRARY_PATH included) confined to one host/domain."""
    env = dict(os.environ)
    env.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault("PYTHONUNBUFFERED", "1")
    return env


def monitor_command(sc: DemoScenario) -> list[str]:
    """``python -m pitchstab_ros.ros.node`` with the default and the vehicle params, sim time."""
    return [
        sys.executable,
        "-m",
        "pitchstab_ros.ros.node",
        "--ros-args",
        "--params-file",
        str(paths.config_file("pitchstab.yaml")),
        "--params-file",
        str(sc.vehicle_params),
        "-p",
        "use_sim_time:=true",
    ]


def sim_command(sc: DemoScenario, rate_factor: float, bag: Path, subscribers: int) -> list[str]:
    """``python -m pitchstab_ros.sim.node --scenario ... --rate-factor ... --record BAG``: it
    starts when ``subscribers`` nodes (the monitor, the demo) listen to velocity and /clock."""
    return [
        sys.executable,
        "-m",
        "pitchstab_ros.sim.node",
        "--scenario",
        str(sc.path),
        "--rate-factor",
        f"{rate_factor:g}",
        "--record",
        str(bag),
        "--overwrite",
        "--wait-for-subscribers",
        str(subscribers),
        "--wait-timeout",
        f"{START_TIMEOUT_S:g}",
    ]


# -- what the demo records -------------------------------------------------------------------
@dataclass
class Envelope:
    """One ``~/envelope``: forecast time t (s) and the predicted |α| over the horizon."""

    t: float
    times: np.ndarray
    values: np.ndarray


@dataclass
class FlightRecord:
    """Time histories seen over DDS (sim time from /clock at receipt for Float64 topics)."""

    alpha_t: list[float] = field(default_factory=list)
    alpha: list[float] = field(default_factory=list)
    altitude_t: list[float] = field(default_factory=list)
    altitude: list[float] = field(default_factory=list)
    forecast_t: list[float] = field(default_factory=list)
    critical_altitude: list[float] = field(default_factory=list)
    envelopes: list[Envelope] = field(default_factory=list)

    def forecast_at(self, t: float) -> float:
        """The forecast critical altitude (m) last received at or before sim time ``t``."""
        ts = np.asarray(self.forecast_t, dtype=float)
        i = int(np.searchsorted(ts, t, side="right")) - 1
        return float(self.critical_altitude[i]) if 0 <= i < ts.size else math.nan

    def altitude_at(self, t: float) -> float:
        """Altitude (m) at sim time ``t`` (linear interpolation; NaN outside the record)."""
        if not self.altitude_t or not math.isfinite(t):
            return math.nan
        ts = np.asarray(self.altitude_t)
        if t < ts[0] or t > ts[-1]:
            return math.nan
        return float(np.interp(t, ts, np.asarray(self.altitude)))


class DemoRecorder:
    """Extra subscriptions of the demo's node (beside the watcher's): truth, altitude, envelope."""

    def __init__(self, watch: Any, record: FlightRecord) -> None:
        from rclpy.qos import (
            DurabilityPolicy,
            QoSProfile,
            ReliabilityPolicy,
            qos_profile_sensor_data,
        )
        from std_msgs.msg import Float64, Float64MultiArray
        from trajectory_msgs.msg import JointTrajectory

        from pitchstab_ros.ros.watch import monitor_topic

        self.watch = watch
        self.record = record
        n = watch.node
        reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self._subs = [
            n.create_subscription(Float64, "truth/alpha", self._on_alpha, reliable),
            n.create_subscription(Float64, "altitude", self._on_altitude, qos_profile_sensor_data),
            n.create_subscription(
                Float64MultiArray,
                monitor_topic(watch.state.monitor, "forecast"),
                self._on_forecast,
                QoSProfile(
                    depth=1,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL,
                ),
            ),
            n.create_subscription(
                JointTrajectory,
                monitor_topic(watch.state.monitor, "envelope"),
                self._on_envelope,
                QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE),
            ),
        ]

    def _now(self) -> float:
        c = self.watch.state.clock
        return math.nan if c is None else c

    def _on_alpha(self, msg: Any) -> None:
        with self.watch.lock:
            self.record.alpha_t.append(self._now())
            self.record.alpha.append(float(msg.data))

    def _on_altitude(self, msg: Any) -> None:
        with self.watch.lock:
            self.record.altitude_t.append(self._now())
            self.record.altitude.append(float(msg.data))

    def _on_envelope(self, msg: Any) -> None:
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        times = [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in msg.points]
        values = [p.positions[0] if len(p.positions) else math.nan for p in msg.points]
        with self.watch.lock:
            self.record.envelopes.append(Envelope(t, np.asarray(times), np.asarray(values)))

    def _on_forecast(self, msg: Any) -> None:
        from pitchstab_ros.ros.watch import labelled

        dims = msg.layout.dim
        fc = labelled(dims[0].label if dims else "", list(msg.data))
        with self.watch.lock:
            self.record.forecast_t.append(self._now())
            self.record.critical_altitude.append(fc.get("critical_altitude_m", math.nan))


def read_bag_truth(bag: Path) -> FlightRecord | None:
    """``truth/alpha`` and ``altitude`` from the simulator's bag (log time = sim time), or None
    if the bag cannot be read (the live record is used then)."""
    from pitchstab_ros.bag.errors import BagError
    from pitchstab_ros.bag.reader import open_bag

    try:
        src = open_bag(bag)
        names = {t.name for t in src.topics}
        alpha_topic = next((n for n in names if n.endswith("/truth/alpha")), None)
        alt_topic = next((n for n in names if n.rsplit("/", 1)[-1] == "altitude"), None)
        if alpha_topic is None:
            return None
        rec = FlightRecord()
        wanted = [alpha_topic] + ([alt_topic] if alt_topic else [])
        for m in src.messages(wanted):
            t = m.log_time_ns * 1e-9
            v = float(m.msg.data)  # type: ignore[attr-defined]
            if m.topic == alpha_topic:
                rec.alpha_t.append(t)
                rec.alpha.append(v)
            else:
                rec.altitude_t.append(t)
                rec.altitude.append(v)
    except (BagError, OSError, ValueError):
        return None
    return rec


# -- summary ---------------------------------------------------------------------------------
# What the truth did, and how the summary and the plot name it.
ONSET_KINDS: dict[str, tuple[str, str, str]] = {
    # kind: (the moment in lead-time lines, "at" phrase, plot label)
    "envelope_turn": ("the onset", "at the onset", "true envelope growth onset"),
    "stops_oscillating": (
        "α stops oscillating",
        "when α stops oscillating",
        "true α stops oscillating",
    ),
    "diverges": ("the divergence", "at its start", "true divergence (no oscillation)"),
    "none": ("", "", ""),
}


@dataclass(frozen=True)
class Onset:
    """What the true α did: ``kind`` (see :data:`ONSET_KINDS`) at sim time ``t`` (s, None if
    nothing happened) and altitude (m), from ``samples`` samples of truth/alpha."""

    t: float | None
    altitude: float
    samples: int
    kind: str = "none"

    @property
    def name(self) -> str:
        """The moment's name in the summary (``the onset`` ...)."""
        return ONSET_KINDS[self.kind][0]

    @property
    def at(self) -> str:
        """``at the onset``, ``when α stops oscillating`` ..."""
        return ONSET_KINDS[self.kind][1]

    @property
    def label(self) -> str:
        """The moment's label in the plot."""
        return ONSET_KINDS[self.kind][2]


def true_onset(record: FlightRecord) -> Onset:
    """What ``truth/alpha`` did, with the altitude there.

    :func:`pitchstab_ros.monitor.truth.classify_truth`: diverges, envelope_turn (the true
    envelope growth onset), stops_oscillating, or none.
    """
    t = np.asarray(record.alpha_t, dtype=float)
    a = np.asarray(record.alpha, dtype=float)
    n = int(np.count_nonzero(np.isfinite(t) & np.isfinite(a)))
    kind, t_event = classify_truth(t, a)
    if t_event is None:
        return Onset(None, math.nan, n)
    return Onset(t_event, record.altitude_at(t_event), n, kind)


def summary_lines(
    sc: DemoScenario,
    timeline: Sequence[Any],
    record: FlightRecord,
    onset: Onset,
    rate_factor: float,
    wall_s: float,
    sim_end: float | None,
    truth_source: str = "received live over DDS",
    measured_rate: float = math.nan,
) -> list[str]:
    """The end-of-run summary: warnings (sim time, altitude), the true onset, lead times."""
    from pitchstab_ros.ros.watch import fmt_altitude

    out = [f"Summary: {sc.name}"]
    if sc.description:
        out += textwrap.wrap(sc.description, 96, initial_indent="  ", subsequent_indent="  ")
    if sim_end is not None and sim_end < sc.duration - 0.05:
        flown = f"{sim_end:.1f} s of {sc.duration:g} s (the flight stopped early)"
    else:
        flown = f"{sc.duration:g} s"
    measured = f" ({measured_rate:.1f}x measured)" if math.isfinite(measured_rate) else ""
    out.append(
        f"  flight: {flown} simulated at {rate_factor:g}x real time{measured}, "
        f"{wall_s:.1f} s wall in all"
    )
    if not timeline:
        out.append("  warnings: none received")
    else:
        n = len(_raises(timeline))
        out.append(
            f"  monitor timeline ({n} WARN/ERROR raised; each change of level or reason, sim time):"
        )
        for e in timeline:
            alt = record.altitude_at(e.t)
            alt = alt if math.isfinite(alt) else e.altitude
            out.append(
                f"    t={e.t:7.2f} s  alt {fmt_altitude(alt):>10}  {e.level_name:<5}  "
                f"{e.reason or '-'}: {e.message}"
            )
    if onset.samples == 0:
        out.append("  true α: no truth/alpha received")
    elif onset.kind == "envelope_turn":
        out.append(
            f"  true α envelope starts to grow at t={onset.t:.2f} s, alt "
            f"{fmt_altitude(onset.altitude)}"
        )
    elif onset.kind == "stops_oscillating":
        out.append(
            f"  true α stops oscillating at t={onset.t:.2f} s, alt {fmt_altitude(onset.altitude)}"
            " (its last zero crossing); its envelope never grows"
        )
    elif onset.kind == "diverges":
        a = np.abs(np.asarray(record.alpha, dtype=float))
        out.append(
            f"  true α diverges without oscillating from the start: |α| "
            f"{math.degrees(a[0]):.2f} deg -> {math.degrees(a[-1]):.2f} deg"
        )
    else:
        out.append("  true α envelope: never started to grow (damped throughout)")
    if onset.samples:
        out.append(f"    (truth/alpha: {onset.samples} samples {truth_source})")
    first_warn = next((e for e in timeline if e.level == Level.WARN), None)
    parts = []
    if first_warn is not None and math.isfinite(record.forecast_at(first_warn.t)):
        parts.append(f"{fmt_altitude(record.forecast_at(first_warn.t))} at the first WARN")
    if onset.t is not None and math.isfinite(record.forecast_at(onset.t)):
        parts.append(f"{fmt_altitude(record.forecast_at(onset.t))} {onset.at}")
    if parts:
        out.append(f"  forecast critical altitude: {', '.join(parts)}")
    for lvl in (Level.WARN, Level.ERROR):
        first = next((e for e in timeline if e.level == lvl), None)
        if first is None:
            out.append(f"  first {lvl.name}: none")
            continue
        alt = record.altitude_at(first.t)
        where = (
            f"t={first.t:.2f} s, alt {fmt_altitude(alt if math.isfinite(alt) else first.altitude)}"
        )
        if onset.t is None:
            out.append(f"  first {lvl.name}: {where}")
        else:
            lead = onset.t - first.t
            when = (
                f"lead time {lead:.2f} s before {onset.name}"
                if lead >= 0
                else f"{-lead:.2f} s AFTER {onset.name} (no lead)"
            )
            out.append(f"  first {lvl.name}: {where}, {when}")
    return out


# -- plot ------------------------------------------------------------------------------------
def amplitude_at(t: float, tp: np.ndarray, ap: np.ndarray, ta: np.ndarray, a: np.ndarray) -> float:
    """The truth's |α| amplitude (rad) at time ``t``: the envelope peaks interpolated; before the
    first peak, the largest |α| between ``t`` and it (the record starts mid half-cycle)."""
    if tp.size == 0 or not math.isfinite(t):
        return math.nan
    if t < tp[0]:
        w = (ta >= t) & (ta <= tp[0])
        return float(np.max(np.abs(a[w]))) if w.any() else float(ap[0])
    if t > tp[-1]:
        return math.nan
    return float(np.interp(t, tp, ap))


def _level_spans(timeline: Sequence[Any], t_end: float) -> list[tuple[float, float, int]]:
    """(start, end, level) of each stretch of the timeline."""
    out = []
    for k, e in enumerate(timeline):
        end = timeline[k + 1].t if k + 1 < len(timeline) else t_end
        if end > e.t:
            out.append((e.t, end, e.level))
    return out


def write_plot(
    path: Path,
    sc: DemoScenario,
    record: FlightRecord,
    timeline: Sequence[Any],
    onset: Onset,
) -> Path:
    """PNG of the run, sharing the sim-time axis:

    1. α truth (deg);
    2. its envelope (|α| peaks, log scale) with the monitor's predicted envelopes over their
       horizon, each scaled to the truth's amplitude at its forecast time;
    3. altitude and the forecast critical altitude.

    Bands show the warning level over time, dashed lines the moments a WARN or ERROR was raised,
    the dotted black line what the truth did (the envelope growth onset, see :func:`true_onset`).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter

    deg = 180.0 / math.pi
    t = np.asarray(record.alpha_t, dtype=float)
    a = np.asarray(record.alpha, dtype=float)
    ok = np.isfinite(t) & np.isfinite(a)
    t, a = t[ok], a[ok]
    tp, ap = envelope_peaks(t, a)
    t_end = float(t[-1]) if t.size else (record.altitude_t[-1] if record.altitude_t else 1.0)
    fig, (ax1, ax2, ax3) = plt.subplots(
        3, 1, figsize=(11, 9.5), sharex=True, gridspec_kw={"height_ratios": [2.2, 2.6, 1.8]}
    )
    title = f"{sc.name}: true α, the monitor's predicted envelope and its warnings"
    fig.suptitle(title, fontsize=13)

    for axis in (ax1, ax2, ax3):
        for t0, t1, lvl in _level_spans(timeline, t_end):
            if lvl in (Level.WARN, Level.ERROR):
                axis.axvspan(t0, t1, color=_level_colour(lvl), alpha=_BAND_ALPHA[lvl], lw=0)
        for e in _raises(timeline):
            axis.axvline(e.t, color=_level_colour(e.level), lw=1.1, ls="--")
        if onset.t is not None:
            axis.axvline(onset.t, color="k", lw=1.5, ls=":")
        axis.grid(alpha=0.3)

    # 1. alpha
    ax1.plot(t, a * deg, color="0.25", lw=0.6)
    ax1.set_ylabel("α truth, deg")
    if a.size:
        lim = float(np.max(np.abs(a))) * deg * 1.1
        ax1.set_ylim(-lim, lim)
    last_x, row = -math.inf, 0
    for e in _raises(timeline):
        row = row + 1 if e.t - last_x < 0.08 * t_end else 0  # stagger labels of close events
        last_x = e.t
        right = e.t > 0.85 * t_end  # labels near the right edge go to the left of their line
        ax1.annotate(
            f"{e.level_name} {e.t:.1f} s",
            (e.t, 1.0),
            xycoords=("data", "axes fraction"),
            xytext=(-3 if right else 3, -12 - 11 * row),
            textcoords="offset points",
            ha="right" if right else "left",
            fontsize=8,
            color=_level_colour(e.level),
            fontweight="bold",
        )

    # 2. envelope, log scale (|α| itself too when it barely oscillates)
    if tp.size < 8 and a.size:
        ax2.semilogy(t, np.abs(a) * deg, color="0.55", lw=0.8, label="|α| truth")
    if tp.size:
        ax2.semilogy(tp, ap * deg, ".", color="0.15", ms=4, label="|α| peaks (truth)")
    for env, colour, label in _pick_envelopes(record.envelopes, timeline, tp, n_regular=5):
        amp0 = amplitude_at(env.t, tp, ap, t, a)
        v = env.values
        if not (math.isfinite(amp0) and v.size and math.isfinite(v[0]) and v[0] > 0):
            continue
        ax2.semilogy(env.t + env.times, v / v[0] * amp0 * deg, color=colour, lw=2.0, label=label)
    ax2.set_ylabel("|α| envelope, deg (log)")
    ax2.yaxis.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v:g}"))
    ax2.yaxis.set_minor_formatter(FuncFormatter(_minor_log_label))
    ax2.tick_params(axis="y", which="minor", labelsize=7)
    if a.size:
        hi = float(np.max(np.abs(a)))
        lo = float(np.min(ap)) if tp.size >= 8 else max(hi * 1e-3, float(np.min(np.abs(a))))
        ax2.set_ylim(lo * deg / 1.4, hi * deg * 1.4)
    raised = {e.level for e in _raises(timeline)}
    banded = {lvl for _, _, lvl in _level_spans(timeline, t_end)}
    for lvl in (Level.WARN, Level.ERROR):
        if lvl in raised:
            ax2.plot([], [], color=_level_colour(lvl), ls="--", label=f"{lvl.name} raised")
    if onset.t is not None:
        ax2.plot([], [], color="k", ls=":", lw=1.5, label=onset.label)
    for lvl in (Level.WARN, Level.ERROR):
        if lvl in banded:
            band = 2 * _BAND_ALPHA[lvl]
            ax2.fill_between(
                [], [], color=_level_colour(lvl), alpha=band, label=f"{lvl.name} level"
            )
    ax2.legend(loc="upper right", fontsize=8, ncol=2, framealpha=0.9)

    # 3. altitude
    if record.altitude_t:
        ax3.plot(
            record.altitude_t,
            np.asarray(record.altitude) / 1000.0,
            color="tab:blue",
            lw=1.4,
            label="altitude",
        )
    if np.isfinite(np.asarray(record.critical_altitude, dtype=float)).any():
        ax3.plot(
            record.forecast_t,
            np.asarray(record.critical_altitude) / 1000.0,
            ".",
            color="tab:purple",
            ms=2.5,
            label="forecast critical altitude",
        )
    if onset.t is not None and math.isfinite(onset.altitude):
        y_km = onset.altitude / 1000.0
        ax3.plot(onset.t, y_km, "ko", ms=5)
        lo, hi = ax3.get_ylim()
        near_top = y_km > lo + 0.8 * (hi - lo)
        ax3.annotate(
            f"{onset.label}: {y_km:.1f} km at {onset.t:.1f} s",
            (onset.t, y_km),
            xytext=(8, -16 if near_top else 10),
            textcoords="offset points",
            fontsize=9,
        )
    ax3.set_xlabel("sim time, s")
    ax3.set_ylabel("altitude, km")
    ax3.legend(loc="upper right", fontsize=8)
    ax3.set_xlim(0.0 if not t.size else min(0.0, float(t[0])), t_end)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _raises(timeline: Sequence[Any]) -> list[Any]:
    """Warnings raised: WARN or ERROR at a level at least the previous one's (a new reason at the
    same level counts; a drop from ERROR to WARN does not)."""
    out = []
    prev = Level.OK
    for e in timeline:
        if e.level in (Level.WARN, Level.ERROR) and e.level >= prev:
            out.append(e)
        prev = e.level if e.level in (Level.WARN, Level.ERROR) else Level.OK
    return out


def _minor_log_label(v: float, _pos: int) -> str:
    """Minor ticks of a log axis: label 2, 3 and 5 times a power of ten only."""
    if v <= 0:
        return ""
    mantissa = round(v / 10 ** math.floor(math.log10(v)), 6)
    return f"{v:g}" if mantissa in (2.0, 3.0, 5.0) else ""


_BAND_ALPHA = {Level.WARN: 0.07, Level.ERROR: 0.10}


def _level_colour(level: int) -> str:
    return {Level.WARN: "tab:orange", Level.ERROR: "tab:red"}.get(level, "0.5")


def _pick_envelopes(
    envelopes: Sequence[Envelope], timeline: Sequence[Any], tp: np.ndarray, n_regular: int
) -> list[tuple[Envelope, str, str]]:
    if not envelopes:
        return []
    times = np.asarray([e.t for e in envelopes])

    def nearest(t: float) -> Envelope:
        return envelopes[int(np.argmin(np.abs(times - t)))]

    out: list[tuple[Envelope, str, str]] = []
    used: set[int] = set()
    for lvl, colour in ((Level.WARN, "tab:orange"), (Level.ERROR, "tab:red")):
        first = next((e for e in timeline if e.level == lvl), None)
        if first is not None:
            env = nearest(first.t)
            if id(env) not in used:
                used.add(id(env))
                out.append((env, colour, f"predicted envelope at first {lvl.name}"))
    if tp.size >= 2:
        lo, hi = float(tp[0]), float(tp[-1])
        for i, tr in enumerate(np.linspace(lo, hi, n_regular + 2)[1:-1]):
            env = nearest(float(tr))
            if id(env) not in used:
                used.add(id(env))
                out.append((env, "tab:green", "predicted envelope" if i == 0 else "_nolegend_"))
    return out


# -- live console ------------------------------------------------------------------------------
class _Pace:
    """The measured real-time factor: sim time over wall time since the first /clock."""

    def __init__(self) -> None:
        self.t0: float | None = None
        self.factor = math.nan

    def update(self, sim_t: float | None) -> None:
        now = time.monotonic()
        if sim_t is None:
            return
        if self.t0 is None:
            self.t0 = now - 1e-9
        elif now - self.t0 > 1.0:
            self.factor = sim_t / (now - self.t0)


def _progress(
    sim_t: float | None, duration: float, rate_factor: float, pace: _Pace, wall_s: float
) -> Any:
    from rich.progress_bar import ProgressBar
    from rich.table import Table

    done = 0.0 if sim_t is None else min(sim_t, duration)
    measured = f", {pace.factor:.1f}x measured" if math.isfinite(pace.factor) else ""
    g = Table.grid(padding=(0, 1), expand=True)
    g.add_column(no_wrap=True)
    g.add_column(ratio=1)
    g.add_column(no_wrap=True)
    g.add_row(
        "flight",
        ProgressBar(total=duration, completed=done),
        f"{done:6.1f} / {duration:g} s sim  ({rate_factor:g}x{measured}; {wall_s:3.0f} s wall)",
    )
    return g


class _PlainProgress:
    """Progress lines every 10 % of the flight when not on a terminal."""

    def __init__(self, out: TextIO, duration: float) -> None:
        self.out = out
        self.duration = duration
        self.next_step = 1

    def tick(self, sim_t: float | None, status: str) -> None:
        if sim_t is None:
            return
        while self.next_step <= 10 and sim_t >= self.duration * self.next_step / 10:
            print(f"[{self.next_step * 10:3d}%] {status}", file=self.out, flush=True)
            self.next_step += 1


# -- orchestration ---------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    """Command-line options of ``pitchstab_demo``."""
    p = argparse.ArgumentParser(
        prog="pitchstab_demo",
        description="Simulated flight -> monitor node over DDS: live console, summary and plot.",
    )
    p.add_argument(
        "scenario",
        nargs="?",
        default=DEFAULT_SCENARIO,
        help="scenario name in config/scenarios/ or a scenario file (default %(default)s)",
    )
    p.add_argument(
        "--rate-factor",
        type=float,
        default=None,
        help=f"sim seconds per wall second (default: the flight lasts ~{TARGET_WALL_S:g} s)",
    )
    p.add_argument("--out", default=DEFAULT_OUT, help="output directory (default ./%(default)s/)")
    p.add_argument("--no-plot", action="store_true", help="do not write the PNG")
    p.add_argument(
        "--plain", action="store_true", help="plain lines even on a terminal (as in CI / pipes)"
    )
    return p


def run(args: argparse.Namespace, out: TextIO) -> int:
    """The demo proper (children, live console, summary, plot). Raises DemoError on failure."""
    from rich.console import Console
    from rich.live import Live

    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    workdir = Path(tempfile.mkdtemp(prefix="pitchstab_demo_"))
    try:
        return _run(args, out, out_dir, workdir, Console(file=out), Live)
    finally:
        shutil.rmtree(workdir, ignore_errors=True)


def _run(
    args: argparse.Namespace,
    out: TextIO,
    out_dir: Path,
    workdir: Path,
    console: Any,
    live_cls: Any,
) -> int:
    sc = load_demo_scenario(args.scenario, workdir)
    check_configuration(sc)
    rate = args.rate_factor if args.rate_factor is not None else default_rate_factor(sc.duration)
    if not (math.isfinite(rate) and rate > 0):
        raise DemoError(f"--rate-factor must be > 0, got {rate}", code=2)
    env = child_env()
    os.environ.update(
        {k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")}
    )  # this process's own node joins the same domain
    log_dir = out_dir / "logs"
    log_dir.mkdir(parents=True, exist_ok=True)
    monitor = Child("monitor", monitor_command(sc), log_dir / "monitor.log")
    bag = out_dir / f"{sc.name}_bag"
    sim = Child("simulator", sim_command(sc, rate, bag, subscribers=2), log_dir / "sim.log")
    interactive = console.is_terminal and not args.plain
    print(
        f"pitchstab demo: {sc.name} — {sc.duration:g} s of flight at {rate:g}x real time "
        f"(ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}; follow it with "
        f"`ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']} pitchstab_watch`)",
        file=out,
        flush=True,
    )

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from pitchstab_ros.ros.watch import (
        PlainReporter,
        WatchNode,
        WatchState,
        render,
        start_spinner,
        status_line,
        stop_spinner,
    )

    context = rclpy.Context()
    # Our own SIGINT/SIGTERM handling stops the children in order; rclpy's would race it.
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    executor = SingleThreadedExecutor(context=context)
    watch = None
    spinner = None
    record = FlightRecord()
    t_wall0 = time.monotonic()
    try:
        node = rclpy.create_node(f"pitchstab_demo_{os.getpid()}", context=context)
        state = WatchState(monitor=MONITOR_NODE)
        watch = WatchNode(state, node=node, follow_inputs=False)
        recorder = DemoRecorder(watch, record)
        # Both start at once (the simulator computes the flight first). It holds the flight until
        # the monitor and this node subscribe to velocity and /clock (--wait-for-subscribers 2);
        # this node does so only once it hears the monitor's outputs, so no status is missed.
        monitor.start(env)
        sim.start(env)
        _wait_for_monitor(watch, monitor, sim, time.monotonic() + START_TIMEOUT_S)
        watch.follow_inputs()
        executor.add_node(node)
        spinner = start_spinner(executor)

        wall_limit = sc.duration / rate + START_TIMEOUT_S + 30.0
        reporter = PlainReporter(state, out, status_period_s=0.0)
        plain = _PlainProgress(out, sc.duration)
        if not interactive:
            state.on_event = reporter.event

        pace = _Pace()

        def frame() -> Any:
            wall_s = time.monotonic() - t_wall0
            return render(
                state,
                progress=_progress(state.clock, sc.duration, rate, pace, wall_s),
                height=console.height,
            )

        def step() -> bool:
            """One poll; False when the flight is over."""
            if monitor.poll() is not None:
                raise DemoError(
                    f"the monitor node exited during the flight (code {monitor.poll()}): "
                    f"{monitor.last_line()}",
                    monitor.tail(),
                )
            with watch.lock:
                pace.update(state.clock)
            code = sim.poll()
            if code is not None:
                if code != 0:
                    raise DemoError(
                        f"the simulator failed (exit code {code}): {sim.last_line()}", sim.tail()
                    )
                return False
            if time.monotonic() - t_wall0 > wall_limit:
                raise DemoError(f"the flight did not finish within {wall_limit:.0f} s wall")
            return True

        if interactive:
            with live_cls(console=console, refresh_per_second=8, transient=False) as live:
                while step():
                    with watch.lock:
                        live.update(frame())
                    time.sleep(0.125)
                _drain(watch, recorder)
                with watch.lock:
                    live.update(frame())
        else:
            while step():
                with watch.lock:
                    plain.tick(state.clock, status_line(state))
                time.sleep(0.1)
            _drain(watch, recorder)
            with watch.lock:
                plain.tick(sc.duration, status_line(state))
        wall = time.monotonic() - t_wall0
        sim.stop()
        monitor.stop()
        if state.warnings_received == 0:
            raise DemoError(
                f"no warning received on /{MONITOR_NODE}/warning during the flight",
                monitor.tail(),
            )
        with watch.lock:
            timeline = list(state.timeline)
            sim_end = state.clock
        live_alpha = len(record.alpha)
        truth = read_bag_truth(bag)
        if truth is not None and truth.alpha:
            truth.forecast_t, truth.critical_altitude = record.forecast_t, record.critical_altitude
            truth.envelopes = record.envelopes
            record = truth
            source = f"recorded by the simulator in {bag}; {live_alpha} received live"
        else:
            source = "received live over DDS"
        onset = true_onset(record)
        lines = summary_lines(sc, timeline, record, onset, rate, wall, sim_end, source, pace.factor)
        for line in lines:
            print(line, file=out)
        if not args.no_plot:
            png = write_plot(out_dir / f"{sc.name}.png", sc, record, timeline, onset)
            print(f"  plot: {png}", file=out)
        print(f"  logs: {log_dir}", file=out, flush=True)
        return 0
    finally:
        sim.stop()
        monitor.stop()
        stop_spinner(executor, spinner)
        if watch is not None:
            watch.destroy()
        rclpy.try_shutdown(context=context)


def _wait_for_monitor(watch: Any, monitor: Child, sim: Child, deadline: float) -> None:
    """Until this node's subscriptions to the monitor's outputs (warning, forecast, envelope...)
    are matched to its publishers, so the first statuses are not missed; fails if the monitor
    or the simulator dies meanwhile."""
    subs = [
        sub for sub in watch.node.subscriptions if sub.topic_name.startswith(f"/{MONITOR_NODE}/")
    ]
    while time.monotonic() < deadline:
        code = monitor.poll()
        if code is not None:
            raise DemoError(
                f"the monitor node failed to start (exit code {code}): {monitor.last_line()}",
                monitor.tail(),
            )
        code = sim.poll()
        if code is not None:
            raise DemoError(
                f"the simulator failed (exit code {code}): {sim.last_line()}", sim.tail()
            )
        if subs and all(sub.get_publisher_count() > 0 for sub in subs):
            return
        time.sleep(0.05)
    raise DemoError(
        f"the monitor node did not come up within {START_TIMEOUT_S:g} s", monitor.tail()
    )


def _drain(watch: Any, recorder: DemoRecorder, quiet_s: float = 0.5, max_s: float = 3.0) -> None:
    """After the simulator ends: until no warning or forecast has arrived for ``quiet_s``."""
    t0 = time.monotonic()
    last_n = -1
    last_change = t0
    while time.monotonic() - t0 < max_s:
        with watch.lock:
            n = watch.state.warnings_received + len(recorder.record.envelopes)
        if n != last_n:
            last_n, last_change = n, time.monotonic()
        elif time.monotonic() - last_change >= quiet_s:
            return
        time.sleep(0.05)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``pitchstab_demo``."""
    args = build_parser().parse_args(argv)

    def _term(signum: int, _frame: Any) -> None:
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, _term)
    signal.signal(signal.SIGINT, signal.default_int_handler)  # also when started in background
    try:
        return run(args, sys.stdout)
    except DemoError as exc:
        print(f"pitchstab_demo: {exc}", file=sys.stderr)
        if exc.detail:
            print(_indent(exc.detail), file=sys.stderr)
        return exc.code
    except KeyboardInterrupt:
        print(
            "pitchstab_demo: interrupted; the simulator and the monitor were stopped",
            file=sys.stderr,
        )
        return 130


def _indent(text: str) -> str:
    return "\n".join("  | " + line for line in text.splitlines())


if __name__ == "__main__":
    sys.exit(main())
