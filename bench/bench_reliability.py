"""Reliability figures of the monitor: core soak, a 10x burst and a flood through the node, a 1 h
flight.

Prints figures (the README's reliability section); never collected by pytest. Run:

    .venv/bin/python bench/bench_reliability.py [--quick] [--only core|burst|flood|flight]

1. Core soak. :class:`~pitchstab_ros.monitor.Monitor` alone, 1 h of sim time of a varied flight
   (speed and altitude wander, the regime changes between general and coasting, the atmosphere
   is refitted) at the nominal 4 inputs x 100 Hz: 1.44 M samples, 36,000 ticks. VmRSS of this
   process (from /proc/self/status) and the memory traced by tracemalloc every 10 min of sim
   time, after a gc.
2. Burst. The node (``pitchstab_monitor``; 4 stamped inputs, TwistStamped velocity, PointStamped
   altitude, FluidPressure, Temperature; the shipped best-effort input QoS) gets 5 s at the
   nominal 4 x 100 Hz, 30 s at 10x (4 x 1 kHz), then 5 s nominal, from a publisher process paced
   on absolute deadlines. The flight holds, decelerates, holds, accelerates (0.1 s each), so the
   level crosses a threshold (OK <-> ERROR "envelope growing") about 10 times a second (50 Hz
   ticks, 0.05 s filter, no debounce). Figures: messages sent (publisher) vs received and
   accepted (the node's own counts on /diagnostics), so drops are counted, not guessed; VmRSS
   of the node before, at the end of, and after the burst; and the warning latency, from the
   send of the message that completed the tick (the first round stamped >= t_k, its velocity
   sent last) to the arrival of the warning at a subscriber process (CLOCK_MONOTONIC is system
   wide), p50/p99/max over the level changes and over every warning, for the burst and for
   the nominal rate.
3. Flood. The node with all seven inputs as std_msgs/Float64 (the shipped best-effort input QoS)
   gets malformed values (NaN, ±inf, 0, negative, 1e300, in turn) on every input as fast as a
   publisher process can send them. Figures: the offered rate, what the node received and
   rejected (its own counts), and the longest silence of its /diagnostics (1 Hz of the node
   clock), at a subscriber process (arrival times) and by the header stamps (when the node did
   the work), during the flood and the 2 s after it.
4. Long flight. The node on sim time (``use_sim_time``; /clock at 10 Hz of sim time), >= 1 h of
   sim time of the flight of part 1 at 4 x 50 Hz, as fast as the node keeps up (this process
   publishes and stays at most 2 s of sim time ahead of the node's latest tick; reliable
   inputs with 1000-deep queues, so nothing is dropped). VmRSS of the node every 10 min of sim
   time; the margin stated is +5 MB from 10 to 60 min.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import itertools
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _common import (
    CONFIG,
    LAT_TICK_HZ,
    LAT_Y,
    TEMPERATURE_C,
    bench_env,
    lat_speed,
    pct,
    spawn,
)

VEHICLE = CONFIG / "vehicles" / "finned_missile.yaml"
T0 = 1000.0  # s, sim time of the first sample (parts 1 and 3)
RSS_MARGIN_MB = 5.0  # stated: RSS may grow at most this much from minute 10 to minute 60

# Part 2: the latency flight (as bench/bench_node.py): speed hold / decelerate / hold / accelerate.
BURST_INPUTS = ("pressure", "temperature", "altitude", "velocity")  # velocity last: it completes


# ---------------------------------------------------------------------------- common
def rss_mb(pid: int | str = "self") -> float:
    """VmRSS of a process, MB (from /proc/<pid>/status)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return math.nan


def hwm_mb(pid: int | str = "self") -> float:
    """VmHWM (peak RSS) of a process, MB."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024.0
    return math.nan


def soak_state(t: np.ndarray | float) -> dict[str, np.ndarray]:
    """The varied flight of parts 1 and 3 at sim times ``t`` (s): V m/s, y m, rho kg/m^3,
    static pressure Pa (isothermal at 15 deg C), thrust N (on for 100 s of every 300 s)."""
    from pitchstab_ros import physics

    tau = np.asarray(t, dtype=float) - T0
    V = 300.0 + 30.0 * np.sin(2.0 * np.pi * tau / 600.0)
    y = 8000.0 + 2000.0 * np.sin(2.0 * np.pi * tau / 900.0)
    rho = 1.225 * np.exp(-y / 7000.0)
    p = rho * physics.R_AIR * (TEMPERATURE_C + 273.15)
    thrust = np.where((tau % 300.0) < 100.0, 2000.0, 0.0)
    return {"V": V, "y": y, "rho": rho, "p": p, "T": thrust}


def _node_cmd(files: list[Path], extra: tuple[str, ...] = ()) -> list[str]:
    cmd = [sys.executable, "-m", "pitchstab_ros.ros.node", "--ros-args"]
    for f in files:
        cmd += ["--params-file", str(f)]
    return cmd + list(extra)


def _stop(p: subprocess.Popen) -> int:
    if p.poll() is None:
        p.send_signal(2)
        try:
            p.wait(15)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(5)
    return p.returncode


# ---------------------------------------------------------------------------- part 1
def core_soak(hours: float) -> None:
    import tracemalloc

    from pitchstab_ros.monitor import Level, Monitor, Sample, Signal, config_from_parameters

    rate = 100.0
    cfg = config_from_parameters({})
    mon = Monitor(cfg)
    n_total = round(hours * 3600.0 * rate)
    chunk = round(10.0 * rate)  # samples are made 10 s of sim time at a time
    mark = round(600.0 * rate)  # a reading every 10 min of sim time
    sigs = (Signal.VELOCITY, Signal.ALTITUDE, Signal.DENSITY, Signal.THRUST)
    gc.collect()
    tracemalloc.start()
    curve = [(0.0, rss_mb(), tracemalloc.get_traced_memory()[0] / 1e6)]
    levels: dict[str, int] = {}
    ticks = 0
    t_wall = time.perf_counter()
    push = mon.push
    for k0 in range(0, n_total, chunk):
        t = T0 + np.arange(k0, min(k0 + chunk, n_total)) / rate
        s = soak_state(t)
        cols = [s["V"].tolist(), s["y"].tolist(), s["rho"].tolist(), s["T"].tolist()]
        for i, ti in enumerate(t.tolist()):
            for sig, col in zip(sigs, cols, strict=True):
                for a in push(Sample(ti, sig, col[i])):
                    ticks += 1
                    levels[a.level.name] = levels.get(a.level.name, 0) + 1
        k1 = k0 + t.size
        if k1 % mark == 0 or k1 == n_total:
            del s, cols
            gc.collect()
            curve.append((k1 / rate / 60.0, rss_mb(), tracemalloc.get_traced_memory()[0] / 1e6))
    dt = time.perf_counter() - t_wall
    tracemalloc.stop()
    n_samples = 4 * n_total
    print(
        f"  {n_samples} samples, {ticks} ticks ({levels}), {dt:.1f} s wall with tracemalloc on "
        f"({n_samples / dt:,.0f} samples/s), internal errors {mon.internal_errors}"
    )
    print("  by sim time: RSS of the process (MB) / memory traced by tracemalloc (MB):")
    print("    " + "  ".join(f"{m:3.0f} min {r:5.1f}/{tr:5.2f}" for m, r, tr in curve))
    ref = next(c for c in curve if c[0] >= 10.0 - 1e-9)
    end = curve[-1]
    after = n_samples - 4 * mark
    for label, i, unit in (("RSS", 1, "MB"), ("traced", 2, "MB")):
        grown = end[i] - ref[i]
        per_100k = grown * 1e3 / (after / 1e5) if after > 0 else math.nan
        verdict = "flat" if grown <= RSS_MARGIN_MB else "GROWS"
        print(
            f"  {label} 10 min -> {end[0]:.0f} min: {ref[i]:.2f} -> {end[i]:.2f} {unit} "
            f"({grown:+.3f} {unit}, {per_100k:+.1f} kB per 100k samples): {verdict} within the "
            f"stated +{RSS_MARGIN_MB:g} MB"
        )
    assert mon.latest is not None and mon.latest.level is not Level.STALE


# ---------------------------------------------------------------------------- part 2
def role_burst_publisher(args) -> None:
    """Child: the 4 stamped inputs, nominal / burst / nominal, on absolute deadlines (wall-clock
    stamps on the round's grid); saves stamps, send times and the phase of every round."""
    import rclpy
    from geometry_msgs.msg import PointStamped, TwistStamped
    from sensor_msgs.msg import FluidPressure, Temperature

    from pitchstab_ros import physics
    from pitchstab_ros.ros.qos import INPUT_QOS

    rclpy.init()
    node = rclpy.create_node("bench_burst_publisher")
    classes = {
        "velocity": TwistStamped,
        "altitude": PointStamped,
        "pressure": FluidPressure,
        "temperature": Temperature,
    }
    pubs = {n: node.create_publisher(classes[n], n, INPUT_QOS) for n in BURST_INPUTS}
    deadline = time.monotonic() + 30
    while any(p.get_subscription_count() < 1 for p in pubs.values()):
        if time.monotonic() > deadline:
            raise SystemExit("burst publisher: the node did not match")
        rclpy.spin_once(node, timeout_sec=0.05)
    time.sleep(1.0)
    msgs = {n: classes[n]() for n in BURST_INPUTS}
    rho = 1.225 * math.exp(-LAT_Y / 7000.0)
    msgs["altitude"].point.z = LAT_Y
    msgs["pressure"].fluid_pressure = rho * physics.R_AIR * (TEMPERATURE_C + 273.15)
    msgs["temperature"].temperature = TEMPERATURE_C
    phases = [("nominal", args.warm, 100.0), ("burst", args.burst, 1000.0),
              ("after", args.cool, 100.0)]  # fmt: skip
    n_rounds = sum(round(d * r) for _, d, r in phases)
    stamps = np.zeros(n_rounds, dtype=np.int64)
    sends = np.zeros(n_rounds, dtype=np.int64)
    phase_of = np.zeros(n_rounds, dtype=np.int8)
    lateness = np.zeros(n_rounds, dtype=np.int64)
    wall0 = (time.time_ns() // 10_000_000 + 20) * 10_000_000  # 0.2 s ahead, on the 10 ms grid
    mono0 = time.monotonic_ns() + (wall0 - time.time_ns())
    i = 0
    t_phase_ns = 0
    bounds = []
    for pi, (_name, dur, rate) in enumerate(phases):
        period_ns = round(1e9 / rate)
        bounds.append(mono0 + t_phase_ns)
        for r in range(round(dur * rate)):
            off = t_phase_ns + r * period_ns
            due = mono0 + off
            while True:
                now = time.monotonic_ns()
                if now >= due:
                    break
                if due - now > 300_000:
                    time.sleep((due - now - 200_000) * 1e-9)
            lateness[i] = now - due
            st_ns = wall0 + off
            sec, nsec = divmod(st_ns, 1_000_000_000)
            msgs["velocity"].twist.linear.x = lat_speed(off * 1e-9)
            for name in BURST_INPUTS:
                m = msgs[name]
                m.header.stamp.sec = sec
                m.header.stamp.nanosec = nsec
                if name == "velocity":
                    sends[i] = time.monotonic_ns()
                pubs[name].publish(m)
            stamps[i] = st_ns
            phase_of[i] = pi
            i += 1
        t_phase_ns += round(dur * 1e9)
    bounds.append(mono0 + t_phase_ns)
    np.savez(args.out, stamps=stamps, sends=sends, phase=phase_of, lateness=lateness,
             bounds=np.array(bounds, dtype=np.int64))  # fmt: skip
    print("DONE", flush=True)
    time.sleep(0.5)
    node.destroy_node()
    rclpy.try_shutdown()


class Watcher:
    """This process's view of one node: warnings, envelopes, /diagnostics, VmRSS samples."""

    def __init__(self, node_fqn: str, node_pid: int, use_events: bool = True) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
        from rclpy.clock import Clock, ClockType
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from trajectory_msgs.msg import JointTrajectory

        rclpy.init()
        self.node = rclpy.create_node("bench_reliability_watcher")
        self.pid = node_pid
        self.name = node_fqn.rsplit("/", 1)[-1]
        self.events: list[tuple] = []  # ("w", mono ns, level, reason) / ("e", mono ns, t_k ns)
        self.diag: list[tuple[int, float, dict[str, dict[str, str]]]] = []  # (mono, stamp, ...)
        self.rss: list[tuple[int, float]] = []
        self.last_tick_ns = 0
        latched = QoSProfile(
            depth=1,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        deep = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(
            DiagnosticStatus, f"{node_fqn}/warning", self._on_warning, latched
        )
        self.node.create_subscription(
            JointTrajectory, f"{node_fqn}/envelope", self._on_envelope, deep
        )
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, deep)
        self.node.create_timer(0.25, self._on_rss, clock=Clock(clock_type=ClockType.STEADY_TIME))
        if use_events:
            from rclpy.experimental import EventsExecutor

            self.ex = EventsExecutor()
        else:
            from rclpy.executors import SingleThreadedExecutor

            self.ex = SingleThreadedExecutor()
        self.ex.add_node(self.node)

    def _on_warning(self, msg) -> None:
        reason = next((kv.value for kv in msg.values if kv.key == "reason"), "")
        self.events.append(("w", time.monotonic_ns(), msg.level[0], reason))

    def _on_envelope(self, msg) -> None:
        st = msg.header.stamp
        t_ns = st.sec * 1_000_000_000 + st.nanosec
        self.last_tick_ns = max(self.last_tick_ns, t_ns)
        self.events.append(("e", time.monotonic_ns(), t_ns))

    def _on_diag(self, arr) -> None:
        tasks = {}
        for st in arr.status:
            node, _, task = st.name.partition(": ")
            if node == self.name:
                tasks[task] = {kv.key: kv.value for kv in st.values}
        if tasks:
            stamp = arr.header.stamp.sec + arr.header.stamp.nanosec * 1e-9
            self.diag.append((time.monotonic_ns(), stamp, tasks))

    def _on_rss(self) -> None:
        with contextlib.suppress(OSError):
            self.rss.append((time.monotonic_ns(), rss_mb(self.pid)))

    def spin(self, seconds: float) -> None:
        from rclpy.task import Future

        end = time.monotonic() + seconds
        never = Future()
        while (left := end - time.monotonic()) > 0:
            self.ex.spin_until_future_complete(never, timeout_sec=min(0.1, left))

    def spin_until(self, pred, timeout: float) -> bool:
        from rclpy.task import Future

        end = time.monotonic() + timeout
        never = Future()
        while not pred():
            if time.monotonic() > end:
                return False
            self.ex.spin_until_future_complete(never, timeout_sec=0.05)
        return True

    def received(self) -> dict[str, int]:
        """The node's latest received.* counts."""
        for _, _, tasks in reversed(self.diag):
            if "node" in tasks:
                return {
                    k[len("received.") :]: int(v)
                    for k, v in tasks["node"].items()
                    if k.startswith("received.")
                }
        return {}

    def close(self) -> None:
        import rclpy

        self.node.destroy_node()
        rclpy.try_shutdown()


def burst(env: dict[str, str], tmp: Path, warm: float, dur: float, cool: float) -> None:
    params = tmp / "burst.yaml"
    params.write_text(
        "/**:\n  ros__parameters:\n"
        "    atmosphere: {source: pressure_temperature, scale_height: 7000.0}\n"
        f"    forecast: {{rate_hz: {LAT_TICK_HZ}}}\n"
        "    warnings: {debounce_s: 0.0}\n"
        "    inputs:\n      filter_window_s: 0.05\n"
        "      thrust: {required: false}\n"
        "      velocity: {type: geometry_msgs/msg/TwistStamped}\n"
        "      altitude: {type: geometry_msgs/msg/PointStamped}\n"
    )
    node = spawn(_node_cmd([CONFIG / "pitchstab.yaml", VEHICLE, params]), env, tmp / "burst.log")
    w = Watcher("/pitchstab_monitor", node.pid)
    try:
        if not w.spin_until(lambda: any(e[0] == "w" for e in w.events), 60.0):
            raise SystemExit(f"node did not start:\n{(tmp / 'burst.log').read_text()}")
        w.spin(1.5)
        out = tmp / "burst_sends.npz"
        pub = spawn(
            [sys.executable, str(Path(__file__).resolve()), "--role", "burst_publisher",
             "--warm", str(warm), "--burst", str(dur), "--cool", str(cool), "--out", str(out)],
            env,
            tmp / "burst_pub.log",
        )  # fmt: skip
        w.spin_until(lambda: pub.poll() is not None, warm + dur + cool + 90.0)
        w.spin(2.5)  # the node's last diagnostics
        rc_node = _stop(node)
    finally:
        _stop(node)
        w.close()
    data = np.load(out)
    stamps, sends, phase, bounds = data["stamps"], data["sends"], data["phase"], data["bounds"]
    lateness = data["lateness"]
    sent = {n: int(stamps.size) for n in BURST_INPUTS}
    received = w.received()
    last_inputs = next(tasks for _, _, tasks in reversed(w.diag) if "velocity input" in tasks)
    node_kv = next(tasks["node"] for _, _, tasks in reversed(w.diag) if "node" in tasks)
    print(
        f"  offered: {int((phase == 0).sum())} rounds at 4 x 100 Hz, {int((phase == 1).sum())} "
        f"at 4 x 1 kHz ({4 * int((phase == 1).sum()) / dur:,.0f} msg/s), "
        f"{int((phase == 2).sum())} at 4 x 100 Hz; publisher p99 lateness "
        f"{pct(lateness[phase == 1] * 1e-6, 99):.3f} ms"
    )
    tot_s = tot_r = 0
    for n in BURST_INPUTS:
        kv = last_inputs[f"{n} input"]
        acc, rej = int(kv["accepted"]), int(kv["rejected"])
        r = received.get(n, 0)
        tot_s += sent[n]
        tot_r += r
        print(
            f"    {n:12s}: sent {sent[n]:6d}  received {r:6d}  dropped {sent[n] - r:6d} "
            f"({100.0 * (sent[n] - r) / sent[n]:5.2f} %)  accepted {acc:6d}  rejected {rej:4d}"
            f"  {'(accepted + rejected = received)' if acc + rej == r else '(MISMATCH)'}"
        )

    # Received during the burst: the node's counts at the diagnostics nearest the window.
    def count_at(mono_ns: int, after: bool) -> tuple[int, int]:
        rows = [(m, sum(int(v) for k, v in t["node"].items() if k.startswith("received.")))
                for m, _, t in w.diag if "node" in t]  # fmt: skip
        if after:
            return next(((m, c) for m, c in rows if m >= mono_ns), rows[-1])
        return next(((m, c) for m, c in reversed(rows) if m <= mono_ns), rows[0])

    (m0, c0), (m1, c1) = count_at(int(bounds[1]), False), count_at(int(bounds[2]), True)
    rate_in = (c1 - c0) / ((m1 - m0) * 1e-9)
    print(
        f"  total: sent {tot_s}, received {tot_r}, dropped {tot_s - tot_r} "
        f"({100.0 * (tot_s - tot_r) / tot_s:.2f} %), counted by the node; received during the "
        f"burst window {rate_in:,.0f} msg/s; callback failures {node_kv.get('callback_failures')}"
        f"; ticks published {node_kv.get('ticks_published')}; node exit status {rc_node}"
    )
    rss = np.array([(m, r) for m, r in w.rss])

    def rss_at(mono: int, after: bool) -> float:
        if after:
            sel = rss[rss[:, 0] >= mono]
            return float(sel[0, 1]) if sel.size else math.nan
        sel = rss[rss[:, 0] <= mono]
        return float(sel[-1, 1]) if sel.size else math.nan

    in_burst = rss[(rss[:, 0] >= bounds[1]) & (rss[:, 0] <= bounds[2])]
    print(
        f"  node RSS: before the burst {rss_at(int(bounds[1]), False):.1f} MB, peak during "
        f"{float(in_burst[:, 1].max()) if in_burst.size else math.nan:.1f} MB, at its end "
        f"{rss_at(int(bounds[2]), False):.1f} MB, {cool:g} s after "
        f"{rss_at(int(bounds[3]), False):.1f} MB"
    )
    # Latency: each warning is published, in the same callback, just before the ~/envelope of
    # its tick (header.stamp = t_k); the first round stamped >= t_k completed the tick.
    ts = (stamps // 1_000_000_000).astype(float) + (stamps % 1_000_000_000).astype(float) * 1e-9
    ev = w.events
    lat = {(p, kind): [] for p in (0, 1, 2) for kind in ("changes", "all")}
    last_key = None
    for i, e in enumerate(ev):
        if e[0] != "w":
            continue
        nxt = next((x for x in ev[i + 1 : i + 20] if x[0] == "e"), None)
        if nxt is None:
            continue
        k = round(nxt[2] / (1e9 / LAT_TICK_HZ))
        j = int(np.searchsorted(ts, k / LAT_TICK_HZ, side="left"))
        if j >= stamps.size:
            continue
        ms = (e[1] - sends[j]) * 1e-6
        if not 0.0 <= ms < 5000.0:
            continue
        p = int(phase[j])
        lat[(p, "all")].append(ms)
        key = (e[2], e[3])
        if last_key is not None and key != last_key:
            lat[(p, "changes")].append(ms)
        last_key = key
    print("  warning latency (send of the completing input -> warning at a subscriber), ms:")
    for p, label in ((0, "nominal 4 x 100 Hz"), (1, "burst 4 x 1 kHz"), (2, "after, 4 x 100 Hz")):
        for kind in ("changes", "all"):
            x = np.array(lat[(p, kind)])
            what = "level changes" if kind == "changes" else "every warning"
            print(
                f"    {label:18s} {what:14s}: n={x.size:5d}  p50 {pct(x, 50):7.3f}  "
                f"p99 {pct(x, 99):7.3f}  max {np.max(x) if x.size else math.nan:7.3f}"
            )
    timing = {k: v for k, v in node_kv.items() if k.endswith(("median", "max"))}
    print(f"  inside the node (last 512 ticks), ms: {timing}")


# ---------------------------------------------------------------------------- part 3
FLOOD_VALUES = (math.nan, math.inf, -math.inf, 0.0, -1.0, 1e300)


def role_flood_publisher(args) -> None:
    """Child: malformed std_msgs/Float64 on the seven inputs, as fast as it can, for
    ``args.burst`` s; prints the rounds sent and the monotonic start and end (ns)."""
    import rclpy
    from std_msgs.msg import Float64

    from pitchstab_ros.monitor import INPUT_NAMES
    from pitchstab_ros.ros.qos import INPUT_QOS

    rclpy.init()
    node = rclpy.create_node("bench_flood_publisher")
    pubs = [node.create_publisher(Float64, n, INPUT_QOS) for n in INPUT_NAMES]
    deadline = time.monotonic() + 30
    while any(p.get_subscription_count() < 1 for p in pubs):
        if time.monotonic() > deadline:
            raise SystemExit("flood publisher: the node did not match")
        rclpy.spin_once(node, timeout_sec=0.05)
    msgs = [Float64(data=v) for v in FLOOD_VALUES]
    t0 = time.monotonic_ns()
    end = t0 + round(args.burst * 1e9)
    rounds = 0
    while time.monotonic_ns() < end:
        m = msgs[rounds % len(msgs)]
        for p in pubs:
            p.publish(m)
        rounds += 1
    print(json.dumps({"rounds": rounds, "t0": t0, "t1": time.monotonic_ns()}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


def longest_gap(times: list[float], t0: float, t1: float) -> float:
    """The longest interval (s) between the window's edges and the times inside it."""
    edges = [t0, *sorted(x for x in times if t0 <= x <= t1), t1]
    return max(b - a for a, b in itertools.pairwise(edges))


def flood(env: dict[str, str], tmp: Path, dur: float) -> None:
    from pitchstab_ros.monitor import INPUT_NAMES

    params = tmp / "flood.yaml"
    types = "".join(
        f"      {n}: {{type: std_msgs/msg/Float64}}\n" for n in INPUT_NAMES if n != "alpha"
    )
    params.write_text(
        "/**:\n  ros__parameters:\n"
        "    atmosphere: {source: pressure_temperature}\n"
        "    inputs:\n" + types + "      alpha: {enabled: true, type: std_msgs/msg/Float64}\n"
    )
    node = spawn(_node_cmd([CONFIG / "pitchstab.yaml", VEHICLE, params]), env, tmp / "flood.log")
    w = Watcher("/pitchstab_monitor", node.pid)
    try:
        if not w.spin_until(lambda: len(w.diag) >= 2, 60.0):
            raise SystemExit(f"node did not start:\n{(tmp / 'flood.log').read_text()}")
        log = tmp / "flood_pub.log"
        pub = spawn(
            [sys.executable, str(Path(__file__).resolve()), "--role", "flood_publisher",
             "--burst", str(dur)],
            env,
            log,
        )  # fmt: skip
        w.spin_until(lambda: pub.poll() is not None, dur + 90.0)
        w.spin(3.0)  # the 2 s after the flood, and the node's counts after it
        rc_node = _stop(node)
    finally:
        _stop(node)
        w.close()
    shape = json.loads(log.read_text().strip().splitlines()[-1])
    t0, t1 = shape["t0"], shape["t1"]
    offered = shape["rounds"] * len(INPUT_NAMES) / ((t1 - t0) * 1e-9)
    kv = next(tasks["node"] for _, _, tasks in reversed(w.diag) if "node" in tasks)
    received = sum(int(v) for k, v in kv.items() if k.startswith("received."))
    print(
        f"  flood: {shape['rounds']:,} rounds x {len(INPUT_NAMES)} inputs in "
        f"{(t1 - t0) * 1e-9:.1f} s ({offered:,.0f} msg/s offered; values "
        f"{', '.join(map(str, FLOOD_VALUES))}), "
        f"best effort keep last 10; node received {received:,}, callback failures "
        f"{kv.get('callback_failures')}, exit status {rc_node}"
    )
    # Window: the flood and the 2 s after it; arrival in CLOCK_MONOTONIC (system wide), the
    # stamps in the node's (wall) clock, mapped to monotonic by this process's offset.
    a0, a1 = t0 * 1e-9, t1 * 1e-9 + 2.0
    offset = time.time() - time.monotonic()
    arrivals = [m * 1e-9 for m, _, _ in w.diag]
    stamps = [s - offset for _, s, _ in w.diag]
    n_in = sum(a0 <= x <= a1 for x in arrivals)
    print(
        f"  /diagnostics during the flood + 2 s ({a1 - a0:.1f} s): {n_in} arrived; longest "
        f"silence at the subscriber {longest_gap(arrivals, a0, a1):.2f} s, by the node's stamps "
        f"{longest_gap(stamps, a0, a1):.2f} s (period 1 s)"
    )


# ---------------------------------------------------------------------------- part 4
def long_flight(env: dict[str, str], tmp: Path, hours: float, rate: float) -> None:
    flat = {
        "use_sim_time": True,
        "inputs": {
            "thrust": {"required": False},
            "velocity": {"type": "geometry_msgs/msg/TwistStamped"},
            "altitude": {"type": "geometry_msgs/msg/PointStamped"},
        },
        "atmosphere": {"source": "pressure_temperature"},
        "qos_overrides": {
            f"/{n}": {"subscription": {"reliability": "reliable", "depth": 1000}}
            for n in BURST_INPUTS
        },
    }
    params = tmp / "flight.yaml"
    params.write_text(json.dumps({"/**": {"ros__parameters": flat}}))  # JSON is YAML
    node = spawn(_node_cmd([CONFIG / "pitchstab.yaml", VEHICLE, params]), env, tmp / "fl.log")
    w = Watcher("/pitchstab_monitor", node.pid, use_events=False)
    import rclpy  # noqa: F401 - initialised by Watcher
    from geometry_msgs.msg import PointStamped, TwistStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import FluidPressure, Temperature

    try:
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        classes = {"velocity": TwistStamped, "altitude": PointStamped,
                   "pressure": FluidPressure, "temperature": Temperature}  # fmt: skip
        pubs = {n: w.node.create_publisher(c, f"/{n}", qos) for n, c in classes.items()}
        clock = w.node.create_publisher(Clock, "/clock", 10)
        ok = w.spin_until(
            lambda: (
                all(p.get_subscription_count() >= 1 for p in pubs.values())
                and clock.get_subscription_count() >= 1
                and any(e[0] == "w" for e in w.events)
            ),
            60.0,
        )
        if not ok:
            raise SystemExit(f"node did not start:\n{(tmp / 'fl.log').read_text()}")
        msgs = {n: c() for n, c in classes.items()}
        msgs["temperature"].temperature = TEMPERATURE_C
        cmsg = Clock()
        n_rounds = round(hours * 3600.0 * rate)
        per_s = round(rate)
        clock_every = max(1, round(rate / 10.0))  # /clock at 10 Hz of sim time
        curve: list[tuple[float, float]] = []
        next_mark = 0.0
        sent = 0
        t_wall = time.monotonic()
        waited = 0.0

        def node_sim() -> float:
            """The node's progress: the tick time of the latest ~/envelope, s."""
            return w.last_tick_ns * 1e-9

        for s0 in range(0, n_rounds, per_s):
            t = T0 + np.arange(s0, min(s0 + per_s, n_rounds)) / rate
            st = soak_state(t)
            V, y, p = st["V"].tolist(), st["y"].tolist(), st["p"].tolist()
            for i, ti in enumerate(t.tolist()):
                ns = round(ti * 1e9)
                sec, nsec = divmod(ns, 1_000_000_000)
                if (s0 + i) % clock_every == 0:
                    cmsg.clock.sec, cmsg.clock.nanosec = sec, nsec
                    clock.publish(cmsg)
                msgs["velocity"].twist.linear.x = V[i]
                msgs["altitude"].point.z = y[i]
                msgs["pressure"].fluid_pressure = p[i]
                for name, m in msgs.items():
                    m.header.stamp.sec, m.header.stamp.nanosec = sec, nsec
                    pubs[name].publish(m)
                sent += 4
            # Flow control: stay within 2 s of sim time of the node's ticks (its input queues
            # hold 1000 messages; a reader's keep-last queue drops even a reliable stream).
            t_last = float(t[-1])
            w.ex.spin_once(timeout_sec=0.0)
            w0 = time.monotonic()
            while node_sim() < t_last - 2.0:
                w.ex.spin_once(timeout_sec=0.02)
                # /clock is best effort on the node's side: a burst can lose the last ones, so
                # repeat the latest (a simulator publishes it all the time anyway).
                clock.publish(cmsg)
                if time.monotonic() - w0 > 60.0:
                    raise SystemExit(
                        f"node stopped at sim {node_sim()}:\n{(tmp / 'fl.log').read_text()[-3000:]}"
                    )
            waited += time.monotonic() - w0
            minutes = (t_last - T0) / 60.0
            if minutes >= next_mark - 1e-9:
                curve.append((minutes, rss_mb(node.pid)))
                next_mark += 10.0
        w.spin_until(lambda: node_sim() >= T0 + n_rounds / rate - 0.5, 30.0)
        # The clock moves on 1.5 s past the flight, so that the 1 Hz timer reports the last
        # messages too (if it still runs).
        cmsg.clock.sec, cmsg.clock.nanosec = int(T0 + n_rounds / rate + 1.5), 0
        for _ in range(20):
            clock.publish(cmsg)
            w.spin(0.1)
        w.spin(1.0)
        curve.append(((node_sim() - T0) / 60.0, rss_mb(node.pid)))
        wall = time.monotonic() - t_wall
        peak = hwm_mb(node.pid)
        rc = _stop(node)
    finally:
        _stop(node)
        w.close()
    received = w.received()
    node_kv = next(tasks["node"] for _, _, tasks in reversed(w.diag) if "node" in tasks)
    stab = next(tasks["stability"] for _, _, tasks in reversed(w.diag) if "stability" in tasks)
    sim_s = n_rounds / rate
    print(
        f"  {sim_s / 3600.0:.2f} h of sim time in {wall:.0f} s wall ({sim_s / wall:.1f}x real "
        f"time; {waited:.0f} s waiting for the node), {sent} messages sent, "
        f"{sum(received.values())} received, ticks published {node_kv.get('ticks_published')} "
        f"(expected {sim_s * 10.0:.0f}), callback failures {node_kv.get('callback_failures')}, "
        f"internal errors {stab.get('internal_errors')}, node exit status {rc}"
    )
    last = w.diag[-1][2] if w.diag else {}
    per_input = {
        n: (last[f"{n} input"]["accepted"], last[f"{n} input"]["rejected"])
        for n in BURST_INPUTS
        if f"{n} input" in last
    }
    print(
        f"  last /diagnostics at sim {(w.diag[-1][1] - T0) / 60.0 if w.diag else math.nan:.1f} "
        f"min (of {sim_s / 60.0:.0f}); ~/envelope ticks seen {sum(e[0] == 'e' for e in w.events)}"
        f"; per input (accepted, rejected): {per_input}"
    )
    print("  node RSS (MB) by sim time:")
    print("    " + "  ".join(f"{m:3.0f} min {r:6.1f}" for m, r in curve))
    ref = next((r for m, r in curve if m >= 10.0 - 1e-9), curve[0][1])
    end = curve[-1][1]
    grown = end - ref
    msgs_after = sent * max(0.0, 1.0 - 600.0 / sim_s)
    per_100k = grown * 1024.0 / (msgs_after / 1e5) if msgs_after else math.nan
    verdict = "flat" if grown <= RSS_MARGIN_MB else "GROWS"
    print(
        f"  RSS 10 min -> {curve[-1][0]:.0f} min: {ref:.1f} -> {end:.1f} MB ({grown:+.2f} MB, "
        f"{per_100k:+.1f} kB per 100k messages), peak {peak:.1f} MB: {verdict} within the "
        f"stated +{RSS_MARGIN_MB:g} MB"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--role", default="main")
    ap.add_argument("--warm", type=float, default=5.0)
    ap.add_argument("--burst", type=float, default=30.0)
    ap.add_argument("--cool", type=float, default=5.0)
    ap.add_argument("--out", default="")
    ap.add_argument("--quick", action="store_true", help="short runs (about 1 minute)")
    ap.add_argument("--only", choices=("core", "burst", "flood", "flight"), default=None)
    ap.add_argument("--flood", type=float, default=10.0, help="flood duration, s")
    ap.add_argument("--hours", type=float, default=1.0, help="sim time of parts 1 and 3")
    ap.add_argument("--rate", type=float, default=50.0, help="input rate of part 3, Hz")
    args = ap.parse_args()
    if args.role == "burst_publisher":
        role_burst_publisher(args)
        return
    if args.role == "flood_publisher":
        role_flood_publisher(args)
        return
    hours = 0.2 if args.quick else args.hours
    env = bench_env(151, "pitchstab_bench_rel_log_")
    os.environ.update(env)
    tmp = Path(tempfile.mkdtemp(prefix="pitchstab_bench_rel_"))
    started = time.monotonic()
    print(
        f"bench_reliability: {os.cpu_count()} CPUs, load {os.getloadavg()[0]:.2f}, "
        f"ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}, logs {tmp}"
    )
    if args.only in (None, "core"):
        print(f"\n== core soak: Monitor alone, {hours:g} h of sim time, 4 inputs x 100 Hz ==")
        core_soak(hours)
    if args.only in (None, "burst"):
        d = 5.0 if args.quick else args.burst
        print(
            f"\n== burst: the node, {args.warm:g} s at 4 x 100 Hz, {d:g} s at 4 x 1 kHz (10x), "
            f"{args.cool:g} s at 4 x 100 Hz; best-effort inputs =="
        )
        burst(env, tmp, args.warm, d, args.cool)
    if args.only in (None, "flood"):
        d = 5.0 if args.quick else args.flood
        print(f"\n== flood: the node, malformed Float64 on all seven inputs for {d:g} s ==")
        flood(env, tmp, d)
    if args.only in (None, "flight"):
        print(
            f"\n== long flight: the node on sim time, {hours:g} h of sim time, 4 stamped inputs "
            f"x {args.rate:g} Hz, as fast as the node keeps up =="
        )
        long_flight(env, tmp, hours, args.rate)
    print(f"\nbench_reliability: {time.monotonic() - started:.0f} s")


if __name__ == "__main__":
    main()
