"""Cost of the monitor core: push() per sample and the forecast tick, per regime (printed).

    ./run shell python bench/bench_monitor.py [--repeat N] [--before REV]

Synthetic telemetry (test/monitor/monitor_flights.py) at 50-100 Hz per input is pushed through
Monitor.push(); every push is timed with perf_counter_ns (wall) and thread_time_ns (CPU).
"sample" is a push that completed no tick; "tick" is a push that completed exactly one tick (the
push plus the whole forecast tick: fits, coefficients, atmosphere refit when due, regime,
critical altitudes, the 200-point envelope, the level), every tick of the flight counted, so the
refit ticks are in the p99. Each line prints its input shape (inputs x rate, ticks at
forecast.rate_hz). Two baselines in the same run say how fast the machine is at that moment:
np.exp on 200 points, and the whole pitchstab_ros package as it was at git revision ``--before``
(default 56941ec, before this round's faster tick; extracted with git archive and run in a child
process, skipped when git or the revision is missing) on the same samples: the "x before"
columns are its tick CPU median and p99 / this one's. "numpy CPU" is this package on its numpy
path (PITCHSTAB_NATIVE=0, a child process, same samples), "x numpy" its median and p99 / this
run's (the compiled kernel of pitchstab_ros.physics.native when active, as printed).
Targets (issue 10 point 3): the forecast tick median <= 30 µs, p99 <= 100 µs.
``--band``: the coasting flights with and without the critical altitude's tolerance band
(``vehicle.tolerance.*``, issue 12: <= +30 µs median over the plain tick), runs interleaved.
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import os
import subprocess
import sys
import tempfile
import time
import types
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test" / "monitor"))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))  # flights, vehicles

from monitor_flights import (
    LIGHT_DAMPED,
    RATES,
    Signal,
    config_for,
    constant_acceleration_flight,
    pressure_temperature_samples,
    samples,
    straight_flight,
)

from pitchstab_ros.monitor import Level, Monitor, config_from_parameters

LIGHT = LIGHT_DAMPED


def scenarios():
    fast = {k: 100.0 for k in RATES}
    cfg = config_for("finned_missile", **{"inputs.thrust.required": False})
    fl = straight_flight(cfg.vehicle, 1500.0, 10000.0, math.radians(60.0), 40.0)
    yield (
        "coasting ascent (finned)",
        cfg,
        samples(fl, signals=("velocity", "altitude", "density")),
    )
    cfg = config_for("reentry_probe", **{"inputs.filter_window_s": 0.2})
    fl = straight_flight(cfg.vehicle, 6000.0, 60000.0, math.radians(-45.0), 20.0, dt=0.001)
    yield "coasting descent (probe)", cfg, samples(fl, rates=fast)
    cfg = config_for("slender_reentry", **{"inputs.filter_window_s": 0.3})
    fl = straight_flight(cfg.vehicle, 5000.0, 50000.0, math.radians(-60.0), 11.0, dt=0.001)
    yield "coasting descent (slender)", cfg, samples(fl, rates=fast)
    cfg = config_from_parameters(LIGHT)
    fl = constant_acceleration_flight(cfg.vehicle, 300.0, 20.0, 3000.0, 40.0)
    yield "constant acceleration", cfg, samples(fl)
    fl = straight_flight(cfg.vehicle, 400.0, 2000.0, math.radians(30.0), 40.0, thrust=2500.0)
    yield "general, powered climb", cfg, samples(fl)
    cfg = config_from_parameters({**LIGHT, "atmosphere.source": "standard"})
    yield (
        "general, standard atmosphere",
        cfg,
        [s for s in samples(fl) if s.signal is not Signal.DENSITY],
    )
    cfg = config_from_parameters({**LIGHT, "atmosphere.source": "pressure_temperature"})
    ss = [s for s in samples(fl) if s.signal is not Signal.DENSITY]
    ss += pressure_temperature_samples(fl)
    ss.sort(key=lambda s: s.t)
    yield "general, pressure + temperature", cfg, ss


REPO = Path(__file__).resolve().parents[1]


def before_tree(rev: str, into: str) -> bool:
    """Extract the whole ``pitchstab_ros`` package at git revision ``rev`` into ``into``; False
    when git or the revision is not there."""
    try:
        tar = subprocess.run(
            ["git", "-C", str(REPO), "archive", rev, "pitchstab_ros"],
            capture_output=True, check=True, timeout=60,
        ).stdout  # fmt: skip
        subprocess.run(["tar", "-x", "-C", into], input=tar, check=True, timeout=60)
    except (OSError, subprocess.SubprocessError):
        return False
    return True


def measure_before(tree: str | None, name: str, repeat: int, **env_extra: str) -> np.ndarray:
    """The tick CPU times (µs) of scenario ``name`` in a child process: with the package in
    ``tree`` (so that every module is the old one: monitor, filter, forecast, kernels, ...), or
    this one (``tree`` None) with the environment ``env_extra`` (PITCHSTAB_NATIVE=0)."""
    env = dict(os.environ, **env_extra)
    if tree is not None:
        env["PYTHONPATH"] = tree + os.pathsep + os.environ.get("PYTHONPATH", "")
    out = subprocess.run(
        [sys.executable, __file__, "--child", name, "--repeat", str(repeat)],
        capture_output=True, text=True, check=True, env=env, timeout=1800,
    ).stdout  # fmt: skip
    return np.array(json.loads(out.splitlines()[-1]))


def shape(cfg, ss) -> str:
    """Inputs x their sample rate (Hz) and the tick rate: the input shape of a line."""
    first: dict[str, float] = {}
    count: dict[str, int] = {}
    last: dict[str, float] = {}
    for s in ss:
        k = s.signal.value
        first.setdefault(k, s.t)
        last[k] = s.t
        count[k] = count.get(k, 0) + 1
    rates = sorted({round((count[k] - 1) / (last[k] - first[k])) for k in count})
    r = "/".join(str(x) for x in rates)
    return f"{len(count)} x {r} Hz, tick {cfg.rate_hz:g} Hz"


def measure(monitor_cls, cfg, ss, repeat):
    per_sample, per_tick, cpu_tick = [], [], []
    regimes: dict[str, int] = {}
    for _ in range(repeat):
        mon = monitor_cls(cfg)
        push = mon.push
        clock = time.perf_counter_ns
        cpu = time.thread_time_ns
        gc.collect()
        for s in ss:
            c0 = cpu()
            t0 = clock()
            out = push(s)
            dt = clock() - t0
            dc = cpu() - c0
            if not out:
                per_sample.append(dt)
            elif len(out) == 1 and out[0].level is not Level.STALE:
                per_tick.append(dt)
                cpu_tick.append(dc)
                regimes[out[0].regime.value] = regimes.get(out[0].regime.value, 0) + 1
    return (
        np.array(per_sample) / 1e3,
        np.array(per_tick) / 1e3,
        np.array(cpu_tick) / 1e3,
        regimes,
    )


def baseline() -> float:
    x = np.linspace(0.0, 1.0, 200)
    n = 20000
    t0 = time.perf_counter_ns()
    for _ in range(n):
        np.exp(x)
    return (time.perf_counter_ns() - t0) / n / 1e3


# The tolerance band (issue 12): relative 1σ of the coefficients, as sim/validate_band's defaults.
BAND = {
    "vehicle.tolerance.CL_alpha": 0.1,
    "vehicle.tolerance.CD": 0.1,
    "vehicle.tolerance.Cm_alpha": 0.1,
    "vehicle.tolerance.Cm_alphadot": 0.5,
    "vehicle.tolerance.Cm_q": 0.5,
}


def band_cost(repeat: int, exp200: float) -> None:
    """The forecast tick with and without the tolerance band, same samples, runs interleaved:
    the band's cost is the difference of the CPU medians (budget: <= +30 µs)."""
    import timeit

    from pitchstab_ros.monitor.forecast import coasting_band
    from pitchstab_ros.monitor.types import Regime

    print(
        f"{'scenario (band: vehicle.tolerance.*)':40s} {'input shape':26s} "
        f"{'tick CPU µs median':>20s} {'band - plain':>12s} {'band call':>10s} {'':>9s}"
    )
    print(
        f"{'':40s} {'':26s} {'plain':>10s} {'band':>9s} {'µs':>12s} {'µs (min)':>10s}"
        f" {'x np.exp':>9s}"
    )
    for name, cfg, ss in list(scenarios())[:3]:  # the coasting ones: the band is computed there
        banded = config_from_parameters({**cfg.values, **BAND})
        plain, band = [], []
        for _ in range(repeat):  # interleaved, so that the machine's load hits both alike
            plain.append(measure(Monitor, cfg, ss, 1)[2])
            band.append(measure(Monitor, banded, ss, 1)[2])
        mp, mb = np.median(np.concatenate(plain)), np.median(np.concatenate(band))
        # The band's own call at a tick of the flight (min of repeats: the machine's best).
        mon = Monitor(banded)
        last = [a for s in ss for a in mon.push(s) if a.regime.value.startswith("coasting")][-1]
        st = types.SimpleNamespace(y=last.altitude, y_d=last.climb_rate)
        args = (mon._band, Regime(last.regime), st, last.rho0, last.beta, last.gamma0)
        call = min(timeit.repeat(lambda a=args: coasting_band(*a), number=2000, repeat=7))
        print(
            f"{name:40s} {shape(cfg, ss):26s} {mp:10.1f} {mb:9.1f} {mb - mp:+12.1f}"
            f" {call / 2000 * 1e6:10.1f} {call / 2000 * 1e6 / exp200:9.2f}"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs of each flight (default 3)")
    ap.add_argument("--before", default="56941ec", help="git revision of the baseline monitor")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument(
        "--band",
        action="store_true",
        help="only the tolerance band's cost: the coasting flights with and without it",
    )
    args = ap.parse_args()
    if args.band:
        exp200 = baseline()
        print(f"numpy baseline: np.exp on 200 points {exp200:.2f} µs")
        band_cost(args.repeat, exp200)
        return
    if args.child:  # in the child of measure_before: the tick CPU times of one scenario
        for name, cfg, ss in scenarios():
            if name == args.child:
                print(json.dumps(measure(Monitor, cfg, ss, args.repeat)[2].tolist()))
                return
        raise SystemExit(f"no scenario {args.child!r}")
    tmp = tempfile.TemporaryDirectory()
    before = tmp.name if before_tree(args.before, tmp.name) else None
    print(f"numpy baseline: np.exp on 200 points {baseline():.2f} µs")
    if before is None:
        print(f"(no baseline monitor: git revision {args.before} not available)")
    from pitchstab_ros.physics import native  # (not in the --before child: older trees lack it)

    print(f"compiled kernel (pitchstab_ros.physics.native): {native.status()}")
    print(
        f"{'scenario':32s} {'input shape':26s} {'regime seen':22s} {'sample wall µs':>17s}"
        f" {'tick wall µs':>17s} {'tick CPU µs':>17s} {'numpy CPU µs':>17s} {'x numpy':>13s}"
        f" {'x before':>13s}"
    )
    print(f"{'':32s} {'':26s} {'':22s}" + f" {'median':>8s} {'p99':>8s}" * 4 + "  median   p99" * 2)
    for name, cfg, ss in scenarios():
        ps, pt, ct, regimes = measure(Monitor, cfg, ss, args.repeat)
        # the same flight on the numpy path (PITCHSTAB_NATIVE=0, a child process)
        cn = measure_before(None, name, args.repeat, PITCHSTAB_NATIVE="0")
        vs_numpy = f"{np.median(cn) / np.median(ct):.2f}"
        vs_numpy += f" {np.percentile(cn, 99) / np.percentile(ct, 99):5.2f}"
        ratio = "-"
        if before is not None:
            cb = measure_before(before, name, args.repeat)
            ratio = (
                f"{np.median(cb) / np.median(ct):.2f}"
                f" {np.percentile(cb, 99) / np.percentile(ct, 99):5.2f}"
            )
        seen = ",".join(f"{k}" for k, _v in sorted(regimes.items(), key=lambda kv: -kv[1]))
        print(
            f"{name:32s} {shape(cfg, ss):26s} {seen[:22]:22s}"
            f" {np.median(ps):8.2f} {np.percentile(ps, 99):8.2f}"
            f" {np.median(pt):8.1f} {np.percentile(pt, 99):8.1f}"
            f" {np.median(ct):8.1f} {np.percentile(ct, 99):8.1f}"
            f" {np.median(cn):8.1f} {np.percentile(cn, 99):8.1f} {vs_numpy:>13s} {ratio:>13s}"
        )
    print(
        f"(forecast.points = {cfg.points}; {args.repeat} runs each; wall = perf_counter, "
        "CPU = thread_time: the CPU column is less affected by other processes on the machine)"
    )


if __name__ == "__main__":
    main()
