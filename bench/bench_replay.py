"""Replay throughput against rosbags reading the same bag, over input rates and sizes.

    python bench/bench_replay.py [--full] [--rates 20,100,200] [--forecast 10,50] [--repeat 2]
                                 [--cpu] [--breakdown] [--profile RATE] [--keep DIR]

Generates re-entry flights (the reentry_probe vehicle, 120 km, 6500 m/s, 20 deg down; the
Allen-Eggers velocity law, seeded sensor noise) shaped like recorded telemetry: four
std_msgs/msg/Float64 inputs (velocity, altitude, density, thrust) and the truth
``/truth/alpha`` (copied, not fed), each at RATE Hz with its own log time (the topics are
staggered within a period, as a recorder sees them), written as a rosbag2 MCAP bag of 10^5
messages (and 10^6 with ``--full``). Then, in this one run, for each bag:

1. baseline: rosbags (AnyReader) reading and deserializing every message;
2. ``pitchstab_replay`` end to end (read, the monitor, write the output bag with every output
   topic, the envelope included, and a copy of the inputs) through the function the CLI calls,
   at each ``forecast.rate_hz``.

Printed per row: the input shape, µs per message of each, and the ratio replay / baseline
throughput (target >= 1.0 at the default 10 Hz forecast); then how flat the replay's cost per
message is from 10^5 to 10^6 (``--full``; target within 10 %). The machine may be shared:
every figure is the best of ``--repeat`` runs, and the ratio is what to compare (``--cpu``
times both by this process's CPU time, which another process's load disturbs less; the output
bag's fsync is then not counted). ``--breakdown`` adds the replay without an output bag: the
floor that reading the bag and the monitor set.
``--profile RATE`` prints a cProfile of one 10^5-message replay at that input rate.
``--before REV`` adds the replay of the package as it was at git revision REV (``git archive``
into a temporary directory, run in a child process on the same bag, timed the same way, at the
first forecast rate): the "x before" column is its time / this one's.
``--callgrind`` counts instructions instead of timing (valgrind callgrind, every thread, a
figure load does not move), on bags of 2 x 10^4 messages at the first forecast rate: per
message of rosbags' read, of the replay with and without its output bag (and of REV's with
``--before``).
"""

from __future__ import annotations

import argparse
import cProfile
import functools
import math
import os
import pstats
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
# --before: the child imports the package from the old tree
sys.path.insert(0, os.environ.get("BENCH_REPLAY_TREE", str(ROOT)))

from pitchstab_ros.bag import QOS_SENSOR_DATA, BagWriter  # noqa: E402
from pitchstab_ros.replay import ReplayOptions, replay_bag  # noqa: E402

VEHICLE = ROOT / "config" / "vehicles" / "reentry_probe.yaml"
INPUTS = ("/velocity", "/altitude", "/density", "/thrust")
TOPICS = (*INPUTS, "/truth/alpha")
T0_NS = 1_700_000_000_000_000_000  # log times in the Unix epoch, as a recorder writes them


def flight(duration_s: float, rate_hz: float, seed: int = 7) -> dict[str, np.ndarray]:
    """Sampled entry flight: t (s from start) and the five topics' values (SI)."""
    m, S, CD = 300.0, 0.785, 1.6  # reentry_probe
    rho0, beta = 1.225, 1.0 / 7000.0
    V_E, y_E, gamma = 6500.0, 120_000.0, math.radians(-20.0)
    y = np.linspace(y_E, 5_000.0, 400_001)
    k = CD * S * rho0 / (2.0 * m * beta * math.sin(gamma))
    V = V_E * np.exp(k * (np.exp(-beta * y) - math.exp(-beta * y_E)))  # Allen-Eggers
    dt_dy = 1.0 / (V * math.sin(gamma))
    t_of_y = np.concatenate(([0.0], np.cumsum(0.5 * (dt_dy[1:] + dt_dy[:-1]) * np.diff(y))))
    t = np.arange(0.0, duration_s, 1.0 / rate_hz)
    alt = np.interp(t, t_of_y, y)
    vel = np.interp(t, t_of_y, V)
    rng = np.random.default_rng(seed)
    return {
        "t": t,
        "/velocity": vel + rng.normal(0.0, 0.5, t.size),
        "/altitude": alt + rng.normal(0.0, 2.0, t.size),
        "/density": rho0 * np.exp(-beta * alt) * (1.0 + rng.normal(0.0, 0.005, t.size)),
        "/thrust": np.zeros(t.size),
        "/truth/alpha": 0.05 * np.exp(-t / 60.0) * np.sin(2.0 * math.pi * 1.3 * t),
    }


def write_bag(path: Path, messages: int, rate_hz: float) -> int:
    """A bag of ``messages`` messages over the five topics at ``rate_hz`` each; the count."""
    steps = messages // len(TOPICS)
    data = flight(steps / rate_hz, rate_hz)
    pack = struct.Struct("<4sd").pack
    header = b"\x00\x01\x00\x00"
    period_ns = 1e9 / rate_hz
    t_ns = (T0_NS + np.round(data["t"][:steps] * 1e9)).astype(np.int64).tolist()
    stagger = [round(period_ns * j / (2 * len(TOPICS))) for j in range(len(TOPICS))]
    columns = [data[topic].tolist() for topic in TOPICS]
    n = 0
    with BagWriter(path, overwrite=True) as w:
        writers = []
        for topic in TOPICS:
            w.add_topic(topic, "std_msgs/msg/Float64", QOS_SENSOR_DATA)
            writers.append(w.serialized_writer(topic))
        for i, tn in enumerate(t_ns):
            for write, col, dt in zip(writers, columns, stagger, strict=True):
                write(tn + dt, pack(header, col[i]))
                n += 1
    return n


CLOCK = {"clock": time.perf_counter}


def best(fn, repeat: int) -> float:
    clock = CLOCK["clock"]
    times = []
    for _ in range(repeat):
        t = clock()
        fn()
        times.append(clock() - t)
    return min(times)


def rosbags_read(path: Path) -> int:
    from rosbags.highlevel import AnyReader

    n = 0
    with AnyReader([path]) as reader:
        for conn, _, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            n += 1
    return n


def params_file(work: Path, forecast_hz: float) -> Path:
    p = work / f"forecast_{forecast_hz:g}.yaml"
    p.write_text(
        f"/**:\n  ros__parameters:\n    forecast:\n      rate_hz: {float(forecast_hz)!r}\n",
        encoding="utf-8",
    )
    return p


def replay(path: Path, out: Path, params: Path, output: bool = True) -> int:
    s = replay_bag(
        path,
        ReplayOptions(
            params_files=(str(VEHICLE), str(params)),
            output=str(out),
            overwrite=True,
            write_output=output,
        ),
    )
    assert s.ticks > 0 and not s.damage, (s.ticks, s.damage)
    return s.ticks


def before_tree(rev: str, work: Path) -> Path | None:
    """The package at git revision ``rev`` unpacked under ``work`` (None without git or rev)."""
    tree = work / f"before_{rev}"
    try:
        archive = subprocess.run(
            ["git", "-C", str(ROOT), "archive", rev], capture_output=True, check=True, timeout=60
        ).stdout
        tree.mkdir()
        subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True, timeout=60)
    except (OSError, subprocess.SubprocessError):
        return None
    return tree


def replay_before(tree: Path, bag: Path, out: Path, params: Path, repeat: int, cpu: bool) -> float:
    """Best time of ``repeat`` replays of ``bag`` by the package in ``tree`` (a child process;
    the figure is timed inside it, as here)."""
    env = dict(os.environ, BENCH_REPLAY_TREE=str(tree))
    cmd = [sys.executable, str(Path(__file__).resolve()), "--role-replay"]
    cmd += [str(bag), str(out), str(params), str(repeat)] + (["--cpu"] if cpu else [])
    res = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True, cwd=tree)
    return float(res.stdout.split()[-1])


def _list(text: str) -> list[float]:
    return [float(x) for x in text.split(",") if x]


def profile(work: Path, rate: float, params: Path) -> None:
    bag = work / "profile"
    write_bag(bag, 100_000, rate)
    prof = cProfile.Profile()
    prof.runcall(replay, bag, work / "out", params)
    pstats.Stats(prof).sort_stats("tottime").print_stats(25)


def callgrind_child(what: str, bag: str, out: str, params: str) -> None:
    """In the valgrind child: one run (after a warm-up run) inside functools.reduce, the C
    function that callgrind's --toggle-collect follows."""
    if what == "rosbags":
        run = functools.partial(rosbags_read, Path(bag))
    else:
        run = functools.partial(replay, Path(bag), Path(out), Path(params), what == "replay")
    run()
    functools.reduce(lambda _a, _b: run(), (1,), None)


def instructions(what: str, bag: Path, out: Path, params: Path, tree: Path | None) -> int:
    """Instructions of one run of ``what`` ("rosbags", "replay", "no_output") under callgrind."""
    env = dict(os.environ, PYTHONHASHSEED="0", _ROS_WHEELS_BOOTSTRAP_COMPLETE="1")
    if tree is not None:
        env["BENCH_REPLAY_TREE"] = str(tree)
    with tempfile.TemporaryDirectory() as tmp:
        res = subprocess.run(
            ["valgrind", "--tool=callgrind", f"--callgrind-out-file={tmp}/cg.out",
             "--collect-atstart=no", "--toggle-collect=functools_reduce", sys.executable,
             str(Path(__file__).resolve()), "--role-callgrind", what, str(bag), str(out),
             str(params)],
            capture_output=True, text=True, env=env, check=False, timeout=3600,
        )  # fmt: skip
    m = re.search(r"Collected : (\d+)", res.stderr)
    if m is None or res.returncode:
        raise SystemExit(f"valgrind run failed:\n{res.stdout}\n{res.stderr[-2000:]}")
    return int(m.group(1))


def callgrind_table(work: Path, rates: list[float], params: Path, tree: Path | None, rev: str):
    print(
        f"instructions per message (callgrind, every thread): {len(INPUTS)} Float64 inputs + "
        f"/truth/alpha, each at RATE Hz, 20000 messages, forecast at the first rate"
    )
    cols = ["rosbags", "replay", "no_output"]
    head = f"{'RATE':>6} | {'rosbags':>9} | {'replay':>9} ratio | {'no output':>9} ratio"
    if tree is not None:
        head += f" | {rev + ' replay':>14} ratio  x before"
    print(head)
    for rate in rates:
        bag = work / f"cg_{rate:g}hz"
        n = write_bag(bag, 20_000, rate)
        c = {k: instructions(k, bag, work / "out", params, None) / n for k in cols}
        base = c["rosbags"]
        line = f"{rate:>4g}Hz | {base:9.0f} | {c['replay']:9.0f} {base / c['replay']:5.2f}"
        line += f" | {c['no_output']:9.0f} {base / c['no_output']:5.2f}"
        if tree is not None:
            old = instructions("replay", bag, work / "out", params, tree) / n
            line += f" | {old:14.0f} {base / old:5.2f} {old / c['replay']:8.2f}"
        print(line, flush=True)


def main() -> int:
    if len(sys.argv) > 1 and sys.argv[1] == "--role-callgrind":  # the valgrind child
        callgrind_child(*sys.argv[2:6])
        return 0
    if len(sys.argv) > 1 and sys.argv[1] == "--role-replay":  # the --before child
        bag, out, params, repeat = sys.argv[2:6]
        import pitchstab_ros  # the tree's package, not this one

        tree = os.environ["BENCH_REPLAY_TREE"]
        assert Path(pitchstab_ros.__file__).is_relative_to(tree), pitchstab_ros.__file__
        if "--cpu" in sys.argv:
            CLOCK["clock"] = time.process_time
        print(best(lambda: replay(Path(bag), Path(out), Path(params)), int(repeat)))
        return 0
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true", help="also 10^6 messages (minutes)")
    ap.add_argument("--rates", default="20,100,200", help="Hz per topic, comma-separated")
    ap.add_argument("--forecast", default="10,50", help="forecast.rate_hz values, Hz")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--profile", type=float, metavar="RATE", help="cProfile one replay instead")
    ap.add_argument("--keep", type=Path, help="keep the generated bags in this directory")
    ap.add_argument("--before", metavar="REV", help="also the replay at git revision REV")
    ap.add_argument(
        "--cpu", action="store_true", help="time by this process's CPU time (a shared machine)"
    )
    ap.add_argument(
        "--callgrind", action="store_true", help="instructions per message (valgrind) instead"
    )
    ap.add_argument(
        "--breakdown",
        action="store_true",
        help="also the replay without an output bag (reading and the monitor only)",
    )
    args = ap.parse_args()
    if args.cpu:
        CLOCK["clock"] = time.process_time

    work = args.keep or Path(tempfile.mkdtemp(prefix="bench_replay_"))
    work.mkdir(parents=True, exist_ok=True)
    sizes = (100_000, 1_000_000) if args.full else (100_000,)
    forecasts = _list(args.forecast)
    rows: list[tuple[float, int, float, dict[float, float]]] = []
    try:
        if args.profile:
            profile(work, args.profile, params_file(work, forecasts[0]))
            return 0
        params = {f: params_file(work, f) for f in forecasts}
        tree = before_tree(args.before, work) if args.before else None
        if args.before and tree is None:
            print(f"(no --before: git revision {args.before} not available)")
        if args.callgrind:
            callgrind_table(work, _list(args.rates), params[forecasts[0]], tree, args.before)
            return 0
        for rate in _list(args.rates):
            for size in sizes:
                bag = work / f"flight_{rate:g}hz_{size}"
                n = write_bag(bag, size, rate)
                base = best(lambda b=bag: rosbags_read(b), args.repeat)
                reps = {
                    f: best(lambda b=bag, p=params[f]: replay(b, work / "out", p), args.repeat)
                    for f in forecasts
                }
                if args.breakdown:
                    f0 = forecasts[0]
                    reps[-f0] = best(
                        lambda b=bag, p=params[f0]: replay(b, work / "out", p, False), args.repeat
                    )
                if tree is not None:
                    f0 = forecasts[0]
                    old = replay_before(tree, bag, work / "out", params[f0], args.repeat, args.cpu)
                    reps["before"] = old
                rows.append((rate, n, base, reps))
                _print_row(rows[-1], forecasts, header=len(rows) == 1, args=args)
    finally:
        if args.keep is None:
            shutil.rmtree(work, ignore_errors=True)
    if args.full:
        _print_flatness(rows, forecasts)
    return 0


def _print_row(row, forecasts: list[float], header: bool, args) -> None:
    rate, n, base, reps = row
    if header:
        clock = "CPU time of this process" if args.cpu else "wall time"
        print(
            f"pitchstab_replay vs rosbags read+deserialize of the same bag: {len(INPUTS)} "
            f"Float64 inputs + /truth/alpha, each at RATE Hz; best of {args.repeat}, {clock}"
        )
        cols = " | ".join(f"replay @ {f:g} Hz forecast  ratio" for f in forecasts)
        extra = f" | no output bag @ {forecasts[0]:g} Hz  ratio" if args.breakdown else ""
        if args.before:
            extra += f" | {args.before} @ {forecasts[0]:g} Hz  ratio  x before"
        print(f"{'RATE':>6} {'messages':>9} | {'rosbags':>12} | {cols}{extra}")
    us = 1e6 / n
    keys = forecasts + ([-forecasts[0]] if args.breakdown else [])
    cells = " | ".join(f"{reps[f] * us:8.2f} us/msg   {base / reps[f]:5.2f}" for f in keys)
    if "before" in reps:
        old = reps["before"]
        cells += f" | {old * us:8.2f} us/msg   {base / old:5.2f} {old / reps[forecasts[0]]:8.2f}"
    print(f"{rate:>4g}Hz {n:>9} | {base * us:6.2f} us/msg | {cells}", flush=True)


def _print_flatness(rows, forecasts: list[float]) -> None:
    by_rate: dict[float, list[tuple[int, dict[float, float]]]] = {}
    for rate, n, _base, reps in rows:
        by_rate.setdefault(rate, []).append((n, reps))
    for rate, entries in by_rate.items():
        (n1, r1), (n2, r2) = entries[0], entries[-1]
        for f in forecasts:
            c1, c2 = r1[f] / n1, r2[f] / n2
            print(
                f"{rate:g} Hz, forecast {f:g} Hz: {1e6 * c1:.2f} us/msg at {n1}, "
                f"{1e6 * c2:.2f} us/msg at {n2}: ratio {c2 / c1:.2f} (1.00 = flat)"
            )


if __name__ == "__main__":
    sys.exit(main())
