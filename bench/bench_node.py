"""Benchmark of the monitor node over DDS (loopback): input throughput and warning latency.

Prints figures; never collected by pytest. Each part runs real processes:

1. Throughput. A publisher process sends std_msgs/Float64 on the 4 inputs of the default
   configuration (velocity, altitude, density, thrust), round robin, (a) at offered rates in
   steps from 4 x 1 kHz to 4 x 10 kHz, and (b) as fast as it can. The subscriber is, in turn, a
   bare rclpy process (4 subscriptions with the node's input QoS, EventsExecutor spun the same
   way, a callback that only counts) and the monitor node (shipped config + finned missile). Both
   report their received counts on /diagnostics once a second; the delivered rate is the count
   increase over the publisher's window. The figure is the ratio node / bare of the delivered
   rates at each offered rate (target >= 0.8); the machine's noise is seen in the spread.
2. Warning latency. The node runs the 4 stamped inputs of a pressure/temperature configuration
   (TwistStamped velocity, PointStamped altitude, FluidPressure, Temperature; thrust not used) at
   4 x 100 Hz and 4 x 1 kHz, paced on absolute deadlines, in a flight whose speed alternates
   hold, decelerate, hold, accelerate every 0.1 s, so the level changes (OK <-> ERROR "envelope
   growing") about 10 times a second (50 Hz ticks, 0.05 s filter, no debounce). A receiver
   process records the arrival of every ~/warning and of the ~/envelope that follows it (its
   header.stamp is the tick time t_k). Tick k is completed by the round of the first stamp >=
   t_k, whose last message (velocity) the publisher timestamped just before publishing it;
   latency = warning arrival - that send time, on CLOCK_MONOTONIC (system wide). Reported:
   p50/p99/max over the level changes (target p99 <= 2 ms), and over every warning published.
   Baseline in the same run: a bare rclpy relay on the same path (same inputs, QoS and executor;
   publishes a warning-sized status and a header-only envelope on every tick, no monitor), which
   is the floor of the machine for two DDS hops. The node's own processing times (callback entry
   -> warning published; whole tick callback: the monitor's tick and every output published or,
   with the output thread, queued; target median <= 0.3 ms) come from its diagnostics status.
   The node runs twice: as shipped (the bulk outputs written by its output thread), then with
   ``PITCHSTAB_OUTPUT_THREAD=0`` (every output published in the tick callback, the node before
   the output thread), in the same run.

Run:  .venv/bin/python bench/bench_node.py [--quick] [--only throughput|latency] [--runs N]
      (full: about 5 minutes; --quick: about 1.5 minutes)
"""

from __future__ import annotations

import argparse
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

INPUTS4 = ("velocity", "altitude", "density", "thrust")
LAT_INPUTS = ("pressure", "temperature", "altitude", "velocity")  # velocity last: it completes
LAT_RATE_HZ = 1000.0
PUBLICATION_MODE = ""  # --publication-mode: RMW_FASTRTPS_PUBLICATION_MODE of the node and relay


# ---------------------------------------------------------------------------- common helpers
def _me(role: str, *extra: str) -> list[str]:
    return [sys.executable, str(Path(__file__).resolve()), "--role", role, *extra]


def _node_cmd(files: list[Path], extra: list[str] = ()) -> list[str]:
    prof = os.environ.get("PITCHSTAB_BENCH_PROFILE")
    pre = ["-m", "cProfile", "-o", prof] if prof else []
    cmd = [sys.executable, *pre, "-m", "pitchstab_ros.ros.node", "--ros-args"]
    for f in files:
        cmd += ["--params-file", str(f)]
    return cmd + list(extra)


def _stop(p: subprocess.Popen) -> None:
    if p.poll() is None:
        p.send_signal(2)
        try:
            p.wait(10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(5)


def _wait_matched(node, pubs, timeout: float = 30.0) -> None:
    import rclpy

    deadline = time.monotonic() + timeout
    while any(p.get_subscription_count() < 1 for p in pubs):
        if time.monotonic() > deadline:
            raise SystemExit("publisher: no subscriber matched")
        rclpy.spin_once(node, timeout_sec=0.05)


def role_blast(args) -> None:
    """Publish Float64 round robin on the 4 inputs, as fast as possible or at --rate per topic."""
    import rclpy
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64

    from pitchstab_ros.ros.qos import INPUT_QOS

    rclpy.init()
    node = rclpy.create_node("bench_blaster")
    pubs = [node.create_publisher(Float64, n, INPUT_QOS) for n in INPUTS4]
    values = {"velocity": 600.0, "altitude": 30000.0, "density": 0.0168, "thrust": 0.0}
    raw = [serialize_message(Float64(data=values[n])) for n in INPUTS4]
    _wait_matched(node, pubs)
    time.sleep(1.0)  # let the subscriber's first diagnostics go out (baseline count)
    n = 0
    t0 = time.monotonic()
    print(f"START {time.monotonic_ns()}", flush=True)
    end = t0 + args.duration
    if args.rate > 0:
        period = 1.0 / args.rate
        k = 0
        while True:
            deadline = t0 + k * period
            now = time.monotonic()
            if now >= end:
                break
            if deadline > now:
                time.sleep(deadline - now)
            for p, m in zip(pubs, raw, strict=True):
                p.publish(m)
            n += 4
            k += 1
    else:
        while time.monotonic() < end:
            for _ in range(100):
                for p, m in zip(pubs, raw, strict=True):
                    p.publish(m)
            n += 400
    dt = time.monotonic() - t0
    print(f"END {time.monotonic_ns()} {json.dumps({'sent': n, 'seconds': dt})}", flush=True)
    time.sleep(1.5)  # the subscriber's last diagnostics
    node.destroy_node()
    rclpy.try_shutdown()


def role_bare(args) -> None:
    """The baseline: 4 subscriptions with the node's input QoS, EventsExecutor, count only; the
    counts go to /diagnostics once a second like the node's own status."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor
    from std_msgs.msg import Float64

    from pitchstab_ros.ros.node import spin_until_shutdown
    from pitchstab_ros.ros.qos import INPUT_QOS

    rclpy.init()
    node = rclpy.create_node("bare_subscriber")
    counts = dict.fromkeys(INPUTS4, 0)

    def make(name):
        def cb(_msg):
            counts[name] += 1

        return cb

    for n in INPUTS4:
        node.create_subscription(Float64, n, make(n), INPUT_QOS)
    pub = node.create_publisher(DiagnosticArray, "/diagnostics", 10)

    def report():
        st = DiagnosticStatus(level=DiagnosticStatus.OK, name="bare_subscriber: node")
        st.values = [KeyValue(key=f"received.{k}", value=str(v)) for k, v in counts.items()]
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = node.get_clock().now().to_msg()
        pub.publish(arr)

    node.create_timer(1.0, report)
    ex = EventsExecutor()
    ex.add_node(node)
    try:
        spin_until_shutdown(ex)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def role_flight(args) -> None:
    """Publish the latency flight at 4 x ``--rate`` Hz (default 1 kHz) on absolute deadlines;
    save send times."""
    import rclpy
    from geometry_msgs.msg import PointStamped, TwistStamped
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import FluidPressure, Temperature

    from pitchstab_ros import physics
    from pitchstab_ros.ros.qos import INPUT_QOS

    rclpy.init()
    node = rclpy.create_node("bench_flight")
    classes = {
        "velocity": TwistStamped,
        "altitude": PointStamped,
        "pressure": FluidPressure,
        "temperature": Temperature,
    }
    qos = QoSProfile(
        history=INPUT_QOS.history, depth=INPUT_QOS.depth, reliability=INPUT_QOS.reliability
    )
    pubs = {n: node.create_publisher(classes[n], n, qos) for n in LAT_INPUTS}
    _wait_matched(node, list(pubs.values()))
    rho = 1.225 * math.exp(-LAT_Y / 7000.0)
    p_static = rho * physics.R_AIR * (TEMPERATURE_C + 273.15)
    rate = args.rate or LAT_RATE_HZ
    n_rounds = int(args.duration * rate)
    stamps = np.zeros(n_rounds, dtype=np.int64)
    sends = np.zeros(n_rounds, dtype=np.int64)
    lateness = np.zeros(n_rounds, dtype=np.int64)
    msgs = {n: classes[n]() for n in LAT_INPUTS}
    msgs["altitude"].point.z = LAT_Y
    msgs["pressure"].fluid_pressure = p_static
    msgs["temperature"].temperature = TEMPERATURE_C
    period_ns = round(1e9 / rate)
    wall0 = (time.time_ns() // period_ns + 200) * period_ns  # 0.2 s ahead, on the ms grid
    mono0 = time.monotonic_ns() + (wall0 - time.time_ns())
    print(f"START {mono0}", flush=True)
    for i in range(n_rounds):
        due = mono0 + i * period_ns
        now = time.monotonic_ns()
        if due > now:
            time.sleep((due - now) * 1e-9)  # no busy wait: the machine has 2 cores
            now = time.monotonic_ns()
        lateness[i] = now - due
        st_ns = wall0 + i * period_ns
        sec, nsec = divmod(st_ns, 1_000_000_000)
        msgs["velocity"].twist.linear.x = lat_speed(i / rate)
        for name in LAT_INPUTS:
            m = msgs[name]
            m.header.stamp.sec = sec
            m.header.stamp.nanosec = nsec
            if name == "velocity":
                sends[i] = time.monotonic_ns()
            pubs[name].publish(m)
        stamps[i] = st_ns
    print(f"END {time.monotonic_ns()}", flush=True)
    np.savez(args.out, stamps=stamps, sends=sends, lateness=lateness)
    time.sleep(1.0)
    node.destroy_node()
    rclpy.try_shutdown()


def role_relay(args) -> None:
    """The latency baseline: the node's path without the monitor. Subscribes the 4 stamped
    inputs (same QoS, EventsExecutor); when a round completes a tick (its stamp reaches the
    next t_k), publishes a warning-sized DiagnosticStatus (16 key-values) on the node's latched
    ~/warning, then a header-only ~/envelope stamped t_k."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
    from geometry_msgs.msg import PointStamped, TwistStamped
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor
    from sensor_msgs.msg import FluidPressure, Temperature
    from trajectory_msgs.msg import JointTrajectory

    from pitchstab_ros.monitor import OUTPUT_TOPICS
    from pitchstab_ros.ros.convert import time_msg
    from pitchstab_ros.ros.node import spin_until_shutdown
    from pitchstab_ros.ros.qos import INPUT_QOS, output_qos

    rclpy.init()
    node = rclpy.create_node("pitchstab_monitor")
    pw = node.create_publisher(DiagnosticStatus, "~/warning", output_qos(OUTPUT_TOPICS["warning"]))
    pe = node.create_publisher(JointTrajectory, "~/envelope", output_qos(OUTPUT_TOPICS["envelope"]))
    status = DiagnosticStatus(
        level=DiagnosticStatus.OK,
        name="pitchstab_monitor: stability",
        message="Pitch oscillation damped: effective damping ratio 0.180.",
        values=[KeyValue(key=f"key{i}", value="0.123456789") for i in range(16)],
    )
    nxt = [0]

    def on_velocity(msg):
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        k = math.floor(t * LAT_TICK_HZ)
        while (k + 1) / LAT_TICK_HZ <= t:
            k += 1
        if k >= nxt[0]:
            pw.publish(status)
            env = JointTrajectory()
            env.header.stamp = time_msg(k / LAT_TICK_HZ)
            pe.publish(env)
            nxt[0] = k + 1

    classes = {"pressure": FluidPressure, "temperature": Temperature, "altitude": PointStamped}
    for name, cls in classes.items():
        node.create_subscription(cls, name, lambda _m: None, INPUT_QOS)
    node.create_subscription(TwistStamped, "velocity", on_velocity, INPUT_QOS)
    ex = EventsExecutor()
    ex.add_node(node)
    try:
        spin_until_shutdown(ex)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def role_receiver(args) -> None:
    """Record the arrival of ~/warning and ~/envelope of the node (monotonic ns)."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticStatus
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from trajectory_msgs.msg import JointTrajectory

    from pitchstab_ros.ros.node import spin_until_shutdown

    rclpy.init()
    node = rclpy.create_node("bench_receiver")
    events: list[tuple] = []
    latched = QoSProfile(
        depth=1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
    reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)

    def on_warning(msg):
        now = time.monotonic_ns()
        kv = {kv.key: kv.value for kv in msg.values}
        t = float(kv["t"]) if "t" in kv else None  # the node's tick time, s
        events.append(("w", now, msg.level[0], kv.get("reason", ""), t))

    def on_envelope(raw: bytes):
        # Serialized (raw=True): read header.stamp from the CDR bytes (4-byte encapsulation,
        # then int32 sec, uint32 nanosec, little endian) instead of deserializing 200 points.
        now = time.monotonic_ns()
        sec = int.from_bytes(raw[4:8], "little", signed=True)
        nsec = int.from_bytes(raw[8:12], "little")
        events.append(("e", now, sec * 1_000_000_000 + nsec))

    def on_diagnostics(arr):
        for st in arr.status:
            if st.name == "pitchstab_monitor: node":
                events.append(("d", {kv.key: kv.value for kv in st.values}))

    from diagnostic_msgs.msg import DiagnosticArray

    node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, 10)
    node.create_subscription(DiagnosticStatus, "/pitchstab_monitor/warning", on_warning, latched)
    node.create_subscription(
        JointTrajectory, "/pitchstab_monitor/envelope", on_envelope, reliable, raw=True
    )
    ex = EventsExecutor()
    ex.add_node(node)
    deadline = time.monotonic() + 30
    while node.count_publishers("/pitchstab_monitor/warning") < 1:
        ex.spin_once(timeout_sec=0.05)
        if time.monotonic() > deadline:
            raise SystemExit("receiver: node not found")
    print("READY", flush=True)
    try:
        spin_until_shutdown(ex)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        Path(args.out).write_text(json.dumps(events))
        node.destroy_node()
        rclpy.try_shutdown()


# ---------------------------------------------------------------------------- orchestration
class DiagnosticsTap:
    """An rclpy node in this process that records the received counts on /diagnostics."""

    def __init__(self) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor

        rclpy.init()
        self.node = rclpy.create_node("bench_tap")
        self.samples: list[tuple[int, str, float, int]] = []  # (mono ns, who, stamp s, count)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on, 50)
        self.ex = SingleThreadedExecutor()
        self.ex.add_node(self.node)

    def _on(self, arr) -> None:
        now = time.monotonic_ns()
        for st in arr.status:
            if st.name.endswith(": node"):
                total = sum(int(kv.value) for kv in st.values if kv.key.startswith("received."))
                stamp = arr.header.stamp.sec + arr.header.stamp.nanosec * 1e-9
                self.samples.append((now, st.name.split(":")[0], stamp, total))

    def spin_while(self, proc: subprocess.Popen, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while proc.poll() is None and time.monotonic() < deadline:
            self.ex.spin_once(timeout_sec=0.1)

    def rate(self, who: str, t_from: int, t_to: int) -> float:
        s = [x for x in self.samples if x[1] == who and t_from <= x[0] <= t_to]
        if len(s) < 2:
            return math.nan
        return (s[-1][3] - s[0][3]) / (s[-1][2] - s[0][2])


def _parse_window(log: Path) -> tuple[int, int, dict]:
    start = end = 0
    info: dict = {}
    for line in log.read_text().splitlines():
        if line.startswith("START "):
            start = int(line.split()[1])
        elif line.startswith("END "):
            parts = line.split(maxsplit=2)
            end = int(parts[1])
            if len(parts) > 2:
                info = json.loads(parts[2])
    return start, end, info


def throughput(env, tmp: Path, tap: DiagnosticsTap, duration: float, rate: float, runs: int):
    node_files = [CONFIG / "pitchstab.yaml", CONFIG / "vehicles" / "finned_missile.yaml"]
    results: dict[str, list[float]] = {"bare": [], "node": []}
    offered: list[float] = []
    for r in range(runs):
        for kind in ("bare", "node"):
            if kind == "bare":
                sub = spawn(_me("bare"), env, tmp / f"bare{r}.log")
                who = "bare_subscriber"
            else:
                sub = spawn(_node_cmd(node_files), env, tmp / f"node{r}.log")
                who = "pitchstab_monitor"
            log = tmp / f"blast_{kind}{r}_{rate:g}.log"
            pub = spawn(_me("blast", "--duration", str(duration), "--rate", str(rate)), env, log)
            tap.spin_while(pub, duration + 60)
            _stop(sub)
            start, end, info = _parse_window(log)
            got = tap.rate(who, start + 500_000_000, end + 50_000_000)
            results[kind].append(got)
            if info:
                offered.append(info["sent"] / info["seconds"])
    return results, offered


def latency(env, tmp: Path, duration: float, subject: str = "node", rate: float = LAT_RATE_HZ):
    """Warning latency of ``subject``: "node" (the monitor), "node_sync" (the monitor without its
    output thread) or "relay" (the bare baseline), with the 4 stamped inputs at ``rate`` Hz
    each."""
    params = tmp / "latency.yaml"
    vehicle_file = CONFIG / "vehicles" / "finned_missile.yaml"
    params.write_text(
        "/**:\n  ros__parameters:\n"
        "    atmosphere: {source: pressure_temperature, scale_height: 7000.0}\n"
        f"    forecast: {{rate_hz: {LAT_TICK_HZ}}}\n"
        "    warnings: {debounce_s: 0.0, hold_s: 0.0}\n"
        "    inputs:\n      filter_window_s: 0.05\n"
        "      thrust: {required: false}\n"
        "      velocity: {type: geometry_msgs/msg/TwistStamped}\n"
        "      altitude: {type: geometry_msgs/msg/PointStamped}\n"
    )
    subject_rate = f"{subject}_{rate:g}hz"
    node_log = tmp / f"lat_{subject_rate}.log"
    subject_env = dict(env)  # the node's or the relay's: its publication mode, if one is given
    if PUBLICATION_MODE:
        subject_env["RMW_FASTRTPS_PUBLICATION_MODE"] = PUBLICATION_MODE
    if subject == "node_sync":
        subject_env["PITCHSTAB_OUTPUT_THREAD"] = "0"
    if subject != "relay":
        cmd = _node_cmd([CONFIG / "pitchstab.yaml", vehicle_file, params])
        node = spawn(cmd, subject_env, node_log)
    else:
        node = spawn(_me("relay"), subject_env, node_log)
    rec_out = tmp / f"events_{subject_rate}.json"
    rec_log = tmp / f"receiver_{subject_rate}.log"
    rec = spawn(_me("receiver", "--out", str(rec_out)), env, rec_log)
    deadline = time.monotonic() + 60
    while "READY" not in rec_log.read_text():
        if time.monotonic() > deadline or rec.poll() is not None:
            raise SystemExit(f"receiver not ready:\n{rec_log.read_text()}")
        time.sleep(0.05)
    sends_file = tmp / f"sends_{subject_rate}.npz"
    pub = spawn(
        _me("flight", "--duration", str(duration), "--rate", str(rate), "--out", str(sends_file)),
        env,
        tmp / f"flight_{subject_rate}.log",
    )
    pub.wait(duration + 120)
    _stop(rec)
    _stop(node)
    data = np.load(sends_file)
    stamps, sends, lateness = data["stamps"], data["sends"], data["lateness"]
    # Sample times as the node computes them (sec + nanosec * 1e-9, in float).
    ts = (stamps // 1_000_000_000).astype(float) + (stamps % 1_000_000_000).astype(float) * 1e-9
    events = json.loads(rec_out.read_text())

    def since_send(arrival_ns: int, t_k_ns: float) -> float:
        """ms from the send of the round that completed tick t_k to ``arrival_ns`` (NaN if
        none): the node's tick t_k = k / rate (float s), completed by the first round stamped
        >= t_k."""
        k = round(t_k_ns / tick_ns)
        j = int(np.searchsorted(ts, k / LAT_TICK_HZ, side="left"))  # first ts[j] >= t_k
        lat = (arrival_ns - sends[j]) * 1e-6 if j < stamps.size else math.nan
        return lat if 0.0 <= lat < 1000.0 else math.nan

    # A warning's tick: its "t" key-value (the node's), else (the relay's) the tick time of the
    # envelope that follows it.
    lat_all, lat_change, lat_envelope = [], [], []
    last_key = None
    tick_ns = 1e9 / LAT_TICK_HZ
    for i, ev in enumerate(events):
        if ev[0] == "e":
            lat_envelope.append(since_send(ev[1], ev[2]))
            continue
        if ev[0] != "w":
            continue
        t_k = ev[4] * 1e9 if len(ev) > 4 and ev[4] is not None else None
        if t_k is None:
            nxt = next((e for e in events[i + 1 : i + 20] if e[0] == "e"), None)
            if nxt is None:
                continue
            t_k = nxt[2]
        lat = since_send(ev[1], t_k)
        if math.isnan(lat):
            continue
        lat_all.append(lat)
        key = (ev[2], ev[3])
        if last_key is not None and key != last_key:
            lat_change.append(lat)
        last_key = key
    node_timing = next((e[1] for e in reversed(events) if e[0] == "d"), {})
    return {
        "node_timing": {
            k: v
            for k, v in node_timing.items()
            if k.endswith(("median", "max")) or k.startswith("output_")
        },
        "all": np.array(lat_all),
        "envelope": np.array([x for x in lat_envelope if not math.isnan(x)]),
        "changes": np.array(lat_change),
        "pub_late_p99_ms": pct(lateness * 1e-6, 99),
        "rounds": int(stamps.size),
        "node_log": node_log.read_text()[-2000:],
    }


def _latency_table(env, tmp: Path, lat_s: float, rate: float) -> None:
    """Warning latency and the node's tick callback at 4 stamped inputs x ``rate`` Hz, beside the
    bare relay's latency in the same run."""
    print(
        f"\n== warning latency, 4 stamped inputs x {rate:g} Hz, {LAT_TICK_HZ:g} Hz ticks, "
        f"{lat_s:g} s =="
    )
    p99 = {}
    for subject, what in (
        ("relay", "bare rclpy relay (no monitor)"),
        ("node", "monitor node (bulk outputs from its output thread)"),
        ("node_sync", "monitor node, PITCHSTAB_OUTPUT_THREAD=0 (every output in the callback)"),
    ):
        lat = latency(env, tmp, lat_s, subject, rate)
        print(f"  {what}:")
        rows = (
            ("changes", "level changes (threshold crossings)"),
            ("all", "every warning"),
            ("envelope", "every ~/envelope"),
        )
        for key, label in rows if subject != "relay" else rows[1:]:
            x = lat[key]
            print(
                f"    {label:36s}: n={x.size:5d}  p50 {pct(x, 50):6.3f} ms  "
                f"p99 {pct(x, 99):6.3f} ms  max {np.max(x) if x.size else math.nan:6.3f} ms"
            )
        p99[subject] = pct(lat["all"], 99)
        if subject != "relay":
            timing = lat["node_timing"]
            print(f"    inside the node, ms (last 512 ticks): {timing}")
            print(
                f"    tick_callback median {timing.get('tick_callback_ms.median', '?')} ms "
                f"(target <= 0.3); warning p99 {p99[subject]:.3f} ms (target <= 2), "
                f"{p99[subject] / p99['relay']:.2f} x the relay's (target <= 1.5)"
            )
            if lat["changes"].size == 0:
                print("    (no level changes seen; node log tail:)\n" + lat["node_log"])
        print(
            f"    publisher pacing: p99 lateness {lat['pub_late_p99_ms']:.3f} ms over "
            f"{lat['rounds']} rounds"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--role", default="main")
    ap.add_argument("--duration", type=float, default=6.0)
    ap.add_argument("--rate", type=float, default=0.0)
    ap.add_argument("--out", default="")
    ap.add_argument("--quick", action="store_true", help="shorter runs (about 1 minute)")
    ap.add_argument("--only", choices=("throughput", "latency"), default=None)
    ap.add_argument("--runs", type=int, default=0, help="throughput runs per subscriber")
    ap.add_argument(
        "--publication-mode",
        choices=("SYNCHRONOUS", "ASYNCHRONOUS"),
        default="",
        help="RMW_FASTRTPS_PUBLICATION_MODE of the node and the relay in the latency runs "
        "(default: as the environment says)",
    )
    args = ap.parse_args()
    global PUBLICATION_MODE  # noqa: PLW0603 - a run-wide setting of the latency part
    PUBLICATION_MODE = args.publication_mode
    if args.role != "main":
        {
            "blast": role_blast,
            "bare": role_bare,
            "flight": role_flight,
            "receiver": role_receiver,
            "relay": role_relay,
        }[args.role](args)
        return

    env = bench_env(101, "pitchstab_bench_log_")
    os.environ.update(env)
    tmp = Path(tempfile.mkdtemp(prefix="pitchstab_bench_node_"))
    runs = args.runs or (1 if args.quick else 2)
    blast_s = 4.0 if args.quick else 6.0
    lat_s = 20.0 if args.quick else 40.0
    print(f"bench_node: ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}, {os.cpu_count()} CPUs, logs {tmp}")
    tap = DiagnosticsTap()

    print("\n== input throughput, 4 x Float64, best effort keep last 10, EventsExecutor ==")
    if args.only != "latency":
        # (a) Offered rates in steps, delivered rate of each subscriber. (b) Saturation: the
        # publisher as fast as it can; on 2 cores the subscriber's DDS receive thread then
        # shares a core with its executor, so this figure says more about the machine than
        # about the callback.
        steps = (1000.0, 2500.0, 5000.0, 7500.0, 10000.0) if not args.quick else (1000.0, 5000.0)
        ratios = []
        for rate in steps:
            res, offered = throughput(env, tmp, tap, blast_s, rate, 1)
            off = float(np.median(offered))
            bare, node = res["bare"][0], res["node"][0]
            ratios.append(node / bare)
            print(
                f"  4 x {rate:5.0f} Hz offered {off:8.0f} msg/s | bare subscriber {bare:8.0f} "
                f"({bare / off:4.0%}) | monitor node {node:8.0f} ({node / off:4.0%}) "
                f"| node/bare {node / bare:5.2f}"
            )
        print(
            f"  node/bare over the offered rates: median {np.median(ratios):.2f}, "
            f"min {np.min(ratios):.2f}"
        )
        res, offered = throughput(env, tmp, tap, blast_s, 0.0, runs)
        bare = float(np.nanmedian(res["bare"]))
        node = float(np.nanmedian(res["node"]))
        print(
            f"  saturation (publisher flat out, {np.median(offered):.0f} msg/s offered): bare "
            f"{bare:.0f} msg/s, node {node:.0f} msg/s, node/bare {node / bare:.2f} "
            f"(runs: bare {[round(x) for x in res['bare']]}, "
            f"node {[round(x) for x in res['node']]})"
        )

    if args.only == "throughput":
        tap.node.destroy_node()
        return
    for rate in (100.0, LAT_RATE_HZ):
        _latency_table(env, tmp, lat_s, rate)
    tap.node.destroy_node()


if __name__ == "__main__":
    main()
