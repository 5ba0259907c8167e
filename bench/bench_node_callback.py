"""Where the node's tick callback spends its time: the callback of the real node, in this
process, fed the CDR of 4 stamped inputs, its outputs sent over DDS to a receiver process.

    ./run shell python bench/bench_node_callback.py [--seconds S] [--repeat N] [--gil]

The node is :class:`pitchstab_ros.ros.node.PitchstabMonitor` built from the shipped configuration,
the finned missile and the latency flight of ``bench_node.py`` (TwistStamped velocity,
PointStamped altitude, FluidPressure, Temperature; pressure/temperature atmosphere, 0.05 s
filter, no debounce, no hold; the speed alternates hold/decelerate/hold/accelerate every 0.1 s so
the level changes ~10 times a second). Its raw input callbacks are called directly with the
bytes rclpy would hand them (serialized once, beforehand), so the input side of DDS is left out
and nothing else competes inside the process (but the output thread, when on); the outputs go
through rclpy's publishers to a matched receiver process, as in flight. For every callback that
completes a tick it records the thread CPU time and the wall time of the whole callback, and the
CPU time of its parts: the monitor's push (the tick: fits, coefficients, forecast, envelope,
level), the encoders (CDR of every output), rclpy's ``publish`` of those bytes, and the cyclic
GC's collections inside the tick callbacks. Each shape runs twice: with the node's output thread
off (``PITCHSTAB_OUTPUT_THREAD=0``: every output published in the callback) and on (as shipped:
the bulk outputs queued in the callback and written by the output thread, whose CPU is shown
apart). ``np.exp`` of 200 points is timed in the same run as the machine's speed at that moment.
Target (issue 10 point 2): callback median <= 0.3 ms. ``--gil`` first measures whether a publish
releases the GIL (:func:`gil_check`).
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _common import CONFIG, LAT_Y, TEMPERATURE_C, bench_env, lat_speed, pct

SHAPES = ((100.0, 10.0), (100.0, 50.0), (1000.0, 50.0))  # (rate per input Hz, ticks Hz)
INPUTS = ("pressure", "temperature", "altitude", "velocity")  # velocity last: it completes


def _params(tmp: Path, tick_hz: float) -> Path:
    p = tmp / f"callback_{tick_hz:g}.yaml"
    p.write_text(
        "/**:\n  ros__parameters:\n"
        "    atmosphere: {source: pressure_temperature, scale_height: 7000.0}\n"
        f"    forecast: {{rate_hz: {tick_hz:.1f}}}\n"
        "    warnings: {debounce_s: 0.0, hold_s: 0.0}\n"
        "    inputs:\n      filter_window_s: 0.05\n"
        "      thrust: {required: false}\n"
        "      velocity: {type: geometry_msgs/msg/TwistStamped}\n"
        "      altitude: {type: geometry_msgs/msg/PointStamped}\n"
    )
    return p


def _flight(rate: float, seconds: float) -> list[tuple[str, bytes]]:
    """The CDR of every input message of the flight, in publishing order (stamps from now)."""
    from geometry_msgs.msg import PointStamped, TwistStamped
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import FluidPressure, Temperature

    from pitchstab_ros import physics

    msgs = {
        "velocity": TwistStamped(),
        "altitude": PointStamped(),
        "pressure": FluidPressure(),
        "temperature": Temperature(),
    }
    rho = 1.225 * math.exp(-LAT_Y / 7000.0)
    msgs["altitude"].point.z = LAT_Y
    msgs["pressure"].fluid_pressure = rho * physics.R_AIR * (TEMPERATURE_C + 273.15)
    msgs["temperature"].temperature = TEMPERATURE_C
    period_ns = round(1e9 / rate)
    t0_ns = (time.time_ns() // period_ns + 1) * period_ns
    out = []
    for i in range(int(seconds * rate)):
        sec, nsec = divmod(t0_ns + i * period_ns, 1_000_000_000)
        msgs["velocity"].twist.linear.x = lat_speed(i / rate)
        for name in INPUTS:
            m = msgs[name]
            m.header.stamp.sec, m.header.stamp.nanosec = sec, nsec
            out.append((name, serialize_message(m)))
    return out


class _Timed:
    """Calls ``fn`` and adds its thread CPU time (ns) to ``self.ns``; counts the calls that
    returned something true in ``self.hits`` (a push that completed a tick)."""

    def __init__(self, fn) -> None:
        self.fn, self.ns, self.hits = fn, 0, 0
        self.samples: list = []  # the first argument of every call

    def __call__(self, *a, **k):
        self.samples.append(a[0])
        c0 = time.thread_time_ns()
        try:
            out = self.fn(*a, **k)
            self.hits += bool(out)
            return out
        finally:
            self.ns += time.thread_time_ns() - c0


class _GcCount:
    """Counts the cyclic GC's collections (and their wall time, ns) while installed."""

    def __init__(self) -> None:
        self.n, self.ns, self._t0 = 0, 0, 0

    def __call__(self, phase: str, info: dict) -> None:
        if phase == "start":
            self._t0 = time.perf_counter_ns()
        else:
            self.n += 1
            self.ns += time.perf_counter_ns() - self._t0


def _receiver(env: dict[str, str], log: Path) -> subprocess.Popen:
    """A process subscribed to every output of the node (raw: it only counts)."""
    code = (
        "import rclpy, sys\n"
        "from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy\n"
        "from diagnostic_msgs.msg import DiagnosticStatus\n"
        "from std_msgs.msg import Float64MultiArray\n"
        "from trajectory_msgs.msg import JointTrajectory\n"
        "from pitchstab_ros.ros.node import spin_until_shutdown\n"
        "rclpy.init(); n = rclpy.create_node('bench_callback_receiver')\n"
        "rel = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)\n"
        "lat = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,"
        " durability=DurabilityPolicy.TRANSIENT_LOCAL)\n"
        "cb = lambda m: None\n"
        "n.create_subscription(DiagnosticStatus, '/pitchstab_monitor/warning', cb, lat, raw=True)\n"
        "for t in ('coefficients', 'forecast', 'identification'):\n"
        "    topic = '/pitchstab_monitor/' + t\n"
        "    n.create_subscription(Float64MultiArray, topic, cb, rel, raw=True)\n"
        "n.create_subscription(JointTrajectory, '/pitchstab_monitor/envelope', cb, rel, raw=True)\n"
        "print('READY', flush=True)\n"
        "ex = rclpy.executors.SingleThreadedExecutor(); ex.add_node(n)\n"
        "try:\n    spin_until_shutdown(ex)\n"
        "except BaseException:\n    pass\n"
    )
    f = open(log, "w")  # noqa: SIM115 - the child owns it
    return subprocess.Popen([sys.executable, "-c", code], env=env, stdout=f, stderr=f)


def run_shape(
    rate: float, tick_hz: float, seconds: float, tmp: Path, thread: bool
) -> dict[str, np.ndarray]:
    """The tick callbacks of one flight shape, timed (µs per tick-completing callback); with
    ``thread`` the node's output thread writes the bulk outputs (as shipped), else every output
    is published in the callback (``PITCHSTAB_OUTPUT_THREAD=0``)."""
    import gc

    import rclpy

    from pitchstab_ros.ros.node import PitchstabMonitor
    from pitchstab_ros.ros.output_thread import ENV_SWITCH

    args = ["--ros-args"]
    for f in (CONFIG / "pitchstab.yaml", CONFIG / "vehicles" / "finned_missile.yaml"):
        args += ["--params-file", str(f)]
    args += ["--params-file", str(_params(tmp, tick_hz))]
    ctx = rclpy.Context()
    rclpy.init(args=args, context=ctx)
    os.environ[ENV_SWITCH] = "1" if thread else "0"
    node = PitchstabMonitor(context=ctx)
    gc_count = _GcCount()
    try:
        deadline = time.monotonic() + 60
        pubs = [node._pub_coefficients, node._pub_forecast, node._pub_envelope]
        while any(p.get_subscription_count() < 1 for p in pubs):
            if time.monotonic() > deadline:
                raise SystemExit("no receiver matched the node's outputs")
            time.sleep(0.05)
        callbacks = {s.topic_name.rsplit("/", 1)[-1]: s.callback for s in node.subscriptions}
        push = node._monitor.push = _Timed(node._monitor.push)
        enc = node._encoder
        encoders = [
            _Timed(getattr(enc, k)) for k in ("status", "coefficients", "forecast", "envelope")
        ]
        enc.status, enc.coefficients, enc.forecast, enc.envelope = encoders
        publishers = [
            node._pub_warning,
            node._pub_coefficients,
            node._pub_forecast,
            node._pub_envelope,
            node._pub_identification,
        ]
        timed_pubs = [_Timed(p.publish) for p in publishers]
        for p, t in zip(publishers, timed_pubs, strict=True):
            p.publish = t
        writes = None  # the output thread's writes (its own thread's CPU)
        if node._outputs is not None:
            writes = node._outputs._publish = _Timed(node._outputs._publish)
        flight = _flight(rate, seconds)
        rows = []
        gc.callbacks.append(gc_count)
        for name, data in flight:
            ticks0, gc0 = push.hits, gc_count.n
            parts0 = (push.ns, sum(e.ns for e in encoders), sum(t.ns for t in timed_pubs))
            c0, w0 = time.thread_time_ns(), time.perf_counter_ns()
            callbacks[name](data)
            c1, w1 = time.thread_time_ns(), time.perf_counter_ns()
            if push.hits == ticks0 + 1:
                parts1 = (push.ns, sum(e.ns for e in encoders), sum(t.ns for t in timed_pubs))
                parts = (b - a for a, b in zip(parts0, parts1, strict=True))
                rows.append((c1 - c0, w1 - w0, *parts, 1e3 * (gc_count.n - gc0)))
        gc.callbacks.remove(gc_count)
        if node._outputs is not None:
            node._outputs.drain()
        a = np.array(rows, dtype=float) / 1e3
        out = dict(zip(("cpu", "wall", "tick", "encode", "publish", "gc"), a.T, strict=True))
        out["bare"] = _bare_ticks(node._config, push.samples)
        n = max(len(rows), 1)
        out["per_topic"] = {  # mean CPU µs of each publish a tick
            k: t.ns / n / 1e3
            for k, t in zip(
                ("warning", "coefficients", "forecast", "envelope", "identification"),
                timed_pubs,
                strict=True,
            )
        }
        if writes is not None:
            out["per_topic"]["output thread (4 writes)"] = writes.ns / n / 1e3
        return out
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def _bare_ticks(config, samples) -> np.ndarray:
    """CPU µs of the ticks of the same samples through a Monitor of the same configuration, in
    a tight loop with nothing else between (the tick as bench_monitor.py times it)."""
    from pitchstab_ros.monitor import Monitor

    m = Monitor(config)
    ticks = []
    for sample in samples:
        c0 = time.thread_time_ns()
        out = m.push(sample)
        c1 = time.thread_time_ns()
        if out:
            ticks.append(c1 - c0)
    return np.array(ticks, dtype=float) / 1e3


def exp_us(repeat: int = 2000) -> float:
    """Median CPU time of np.exp on 200 points (µs): the machine's speed now."""
    x = np.linspace(0.0, 1.0, 200)
    out = []
    for _ in range(repeat):
        c0 = time.thread_time_ns()
        np.exp(x)
        out.append(time.thread_time_ns() - c0)
    return float(np.median(out)) / 1e3


def gil_check(env: dict[str, str], wakes: int = 300) -> None:
    """Does a publish of serialized bytes release the GIL? A thread that sleeps 1 ms and wakes
    needs the GIL back: while another thread loops on a call that holds the GIL it waits for the
    switch interval (5 ms: the holder is asked to drop it), while the other thread is inside a
    call that releases it, it gets the GIL at once. Printed: the median and p90 wait of the waking
    thread (the sleep's overshoot) with the other thread looping on rclpy's ``publish`` of the
    200-point envelope's CDR to the matched receiver, on rcl's publish through ctypes (the output
    thread's), and on two controls: a Python loop (holds it) and a numpy matrix product
    (releases it)."""
    import threading

    import rclpy
    from rclpy.serialization import serialize_message
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from pitchstab_ros.monitor import OUTPUT_TOPICS
    from pitchstab_ros.ros.output_thread import rcl_publish_function
    from pitchstab_ros.ros.qos import output_qos

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("bench_gil", context=ctx)
    topic = OUTPUT_TOPICS["envelope"]
    pub = node.create_publisher(JointTrajectory, topic.resolved, output_qos(topic))
    msg = JointTrajectory(joint_names=["alpha_envelope"])
    for i in range(200):
        msg.points.append(JointTrajectoryPoint(positions=[0.01 * i, 1.0]))
    data = serialize_message(msg)
    deadline = time.monotonic() + 60
    while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.05)
    rcl_publish = rcl_publish_function()
    m = np.random.default_rng(1).random((300, 300))
    ops = {
        "nothing (alone)": None,
        "rclpy Publisher.publish(bytes)": lambda: pub.publish(data),
        "rcl publish via ctypes": (lambda: rcl_publish(pub, data)) if rcl_publish else None,
        "Python loop (control: holds)": lambda: sum(range(2000)),
        "numpy 300x300 @ (control: releases)": lambda: m @ m,
    }
    print(
        f"Does the publish release the GIL? ({len(data)}-byte envelope to a matched receiver; "
        f"switch interval {1e3 * sys.getswitchinterval():g} ms)"
    )
    for name, op in ops.items():
        if op is None and not name.startswith("nothing"):
            print(f"  {name}: not available")
            continue
        stop = threading.Event()
        calls = [0]

        def loop(op=op, stop=stop, calls=calls) -> None:
            while not stop.is_set():
                op()
                calls[0] += 1

        worker = threading.Thread(target=loop) if op is not None else None
        if worker is not None:
            worker.start()
        waits = []
        for _ in range(wakes):
            t0 = time.perf_counter()
            time.sleep(0.001)
            waits.append(time.perf_counter() - t0 - 0.001)
        stop.set()
        if worker is not None:
            worker.join()
        w = np.array(waits) * 1e3
        print(
            f"  other thread looping on {name:38s}: the waking thread waits median "
            f"{np.median(w):.3f} ms, p90 {pct(w, 90):.3f} ms ({calls[0]} calls)",
            flush=True,
        )
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)


def _row(rate: float, tick_hz: float, thread: bool, r: dict) -> str:
    """Print the table row of one run; return its per-topic line."""
    med = {k: float(np.median(r[k])) for k in ("cpu", "wall", "tick", "bare", "encode", "publish")}
    rest = med["cpu"] - med["tick"] - med["encode"] - med["publish"]
    print(
        f"| 4 × {rate:g} Hz stamped | {tick_hz:g} Hz ({r['cpu'].size}) "
        f"| {'on' if thread else 'off'} "
        f"| {med['cpu']:.0f} µs ({pct(r['cpu'], 99):.0f}) "
        f"| {med['wall']:.0f} µs ({pct(r['wall'], 99):.0f}) "
        f"| {med['tick']:.0f} µs | {med['bare']:.0f} µs | {med['encode']:.0f} µs "
        f"| {med['publish']:.0f} µs | {rest:.0f} µs "
        f"| {int(r['gc'].sum())} in {r['gc'].size} |",
        flush=True,
    )
    topics = ", ".join(f"{k} {v:.0f}" for k, v in r["per_topic"].items())
    on = "on" if thread else "off"
    return f"4 × {rate:g} Hz, {tick_hz:g} Hz ticks, output thread {on}: {topics}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=8.0, help="flight seconds per shape")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument(
        "--gil", action="store_true", help="first, whether a publish releases the GIL (gil_check)"
    )
    args = ap.parse_args()
    env = bench_env(160, "pitchstab_bench_callback_")
    os.environ.update(env)
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        rec = _receiver(env, tmp / "receiver.log")
        try:
            deadline = time.monotonic() + 60
            while "READY" not in (tmp / "receiver.log").read_text():
                if rec.poll() is not None or time.monotonic() > deadline:
                    raise SystemExit((tmp / "receiver.log").read_text()[-2000:])
                time.sleep(0.05)
            mode = os.environ.get("RMW_FASTRTPS_PUBLICATION_MODE", "") or "default"
            print(
                f"np.exp(200 points): {exp_us():.2f} µs CPU (the machine's speed now); "
                f"RMW_FASTRTPS_PUBLICATION_MODE {mode}"
            )
            if args.gil:
                gil_check(env)
            print(
                "| inputs | ticks | output thread | callback CPU median (p99) | wall median (p99) "
                "| monitor tick | same ticks, bare Monitor | encoders | rclpy publish | rest "
                "| GC collections in the callbacks |"
            )
            print("|---|---|---|---|---|---|---|---|---|---|---|")
            per_topic = []
            for rate, tick_hz in SHAPES:
                for _ in range(args.repeat):
                    for thread in (False, True):
                        r = run_shape(rate, tick_hz, args.seconds, tmp, thread)
                        per_topic.append(_row(rate, tick_hz, thread, r))
            print("rclpy publish in the callback (output thread: its writes), mean CPU µs a tick:")
            for line in per_topic:
                print(f"  {line}")
            print(f"np.exp(200 points): {exp_us():.2f} µs CPU (after)")
        finally:
            rec.send_signal(2)
            try:
                rec.wait(10)
            except subprocess.TimeoutExpired:
                rec.kill()


if __name__ == "__main__":
    main()
