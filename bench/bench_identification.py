"""Cost of the in-flight identification per forecast tick (printed).

    ./run shell python bench/bench_identification.py [--repeat N] [--before REV] [SCENARIO ...]

Each scenario is flown once by the simulator with a measured α and q at 100 Hz (the noise of
pitchstab_ros.sim.validate_identification); the same samples are pushed through three monitors:
``alpha`` (inputs.alpha.enabled, no identification: the baseline), ``ident`` (plus
identification.enabled) and ``ident+q`` (plus inputs.pitch_rate.enabled). A tick's cost is the
thread CPU time of a push that completed exactly one tick (the push plus the whole tick); the
three are run interleaved, ``--repeat`` times, and the medians compared in the same run (the
machine is shared: only the differences and ratios of one run mean something). np.exp on 200
points is timed beside them as the machine's speed at that moment. Each line prints its input
shape. Target (issue 13): identification adds at most 20 µs to the median tick.

The ticks of the identifying monitors are also split into those where the estimator updated (every
quarter of the file's pitch period, 1 to 5 ticks: its sums and fit, the spikes) and the ticks
between (which keep its estimate). ``--before REV``: the same flights, in the same run, through
the ``pitchstab_ros`` package (and its config/) at git revision REV too (extracted with ``git
archive``, timed in a child process, interleaved with this tree's repeats), printed below this
tree's figures.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from pitchstab_ros.monitor import Monitor
from pitchstab_ros.sim.scenario import load_scenario
from pitchstab_ros.sim.sensors import SensorSpec, monitor_samples, sample_sensors
from pitchstab_ros.sim.validate import monitor_config_for
from pitchstab_ros.sim.validate_identification import (
    ALPHA_NOISE_RAD,
    ALPHA_RATE_HZ,
    GYRO_NOISE_RAD_S,
)

MODES = {
    "alpha": {"inputs.alpha.enabled": True, "inputs.pitch_rate.enabled": False},
    "ident": {"inputs.alpha.enabled": True, "identification.enabled": True},
    "ident+q": {
        "inputs.alpha.enabled": True,
        "identification.enabled": True,
        "inputs.pitch_rate.enabled": True,
    },
}


REPO = Path(__file__).resolve().parents[1]


def tick_costs(cfg, ss) -> tuple[list[int], list[bool]]:
    """Thread CPU ns of every push that completed exactly one tick, and whether the estimator
    updated at it."""
    mon = Monitor(cfg)
    push = mon.push
    cpu = time.thread_time_ns
    out, upd = [], []
    idf = mon._ident.identifier if cfg.ident_enabled else None
    gc.collect()
    gc.disable()
    try:
        for s in ss:
            c0 = cpu()
            n = len(push(s))
            c1 = cpu()
            if n == 1:
                out.append(c1 - c0)
                upd.append(idf is not None and idf._pending == 0)
    finally:
        gc.enable()
    return out, upd


def flight(name: str):
    """The samples of ``name`` flown once with the measured α and q, and the three configs."""
    sc = load_scenario(name)
    traj = sc.simulate()
    specs = dict(sc.sensors)
    specs["alpha"] = SensorSpec(ALPHA_RATE_HZ, ALPHA_NOISE_RAD)
    specs["pitch_rate"] = SensorSpec(ALPHA_RATE_HZ, GYRO_NOISE_RAD_S)
    ss = list(monitor_samples(sample_sensors(traj, specs, 1)))
    cfgs = {m: monitor_config_for(sc, o) for m, o in MODES.items()}
    return specs, ss, cfgs


def child(name: str) -> None:
    """One repeat of every mode on ``name`` (in the --before child): JSON on stdout."""
    _specs, ss, cfgs = flight(name)
    print(json.dumps({m: tick_costs(cfg, ss) for m, cfg in cfgs.items()}))


def stats(label: str, costs: list[int], base: float, e: float) -> str:
    med = float(np.median(costs)) / 1e3
    p99 = float(np.percentile(costs, 99)) / 1e3
    return (
        f"  {label:16s} tick median {med:7.1f} µs  p99 {p99:7.1f} µs  "
        f"+{med - base:6.1f} µs over alpha  ({med / e:5.1f} x np.exp)  n={len(costs)}"
    )


def report(costs, upds, e: float) -> None:
    base = float(np.median(costs["alpha"])) / 1e3
    alpha_p99 = float(np.percentile(costs["alpha"], 99)) / 1e3
    for m in MODES:
        print(stats(m, costs[m], base, e))
        if m != "alpha":
            c, u = np.array(costs[m]), np.array(upds[m], dtype=bool)
            for label, sel in ((" updated", u), (" between", ~u)):
                if sel.any():
                    print(stats(m + label, list(c[sel]), base, e))
            p99 = float(np.percentile(costs[m], 99)) / 1e3
            print(f"  {'':16s} p99 - alpha p99 = {p99 - alpha_p99:+.1f} µs")


def exp_baseline(n: int = 2000) -> float:
    x = np.linspace(0.0, 1.0, 200)
    cpu = time.thread_time_ns
    best = []
    for _ in range(n):
        c0 = cpu()
        np.exp(x)
        best.append(cpu() - c0)
    return float(np.median(best))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("scenarios", nargs="*", default=["reentry_probe", "constant_speed"])
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--before", help="git revision to time in the same run (package only)")
    p.add_argument("--child", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.child:
        child(args.child)
        return 0
    with tempfile.TemporaryDirectory() as old:
        if args.before:
            tar = subprocess.run(
                ["git", "-C", str(REPO), "archive", args.before, "pitchstab_ros", "config",
                 "package.xml"],
                capture_output=True, check=True,
            ).stdout  # fmt: skip
            subprocess.run(["tar", "-x", "-C", old], input=tar, check=True)
        for name in args.scenarios:
            specs, ss, cfgs = flight(name)
            sides = ["now", "before"] if args.before else ["now"]
            costs = {k: {m: [] for m in MODES} for k in sides}
            upds = {k: {m: [] for m in MODES} for k in sides}
            exp_ns = []
            for _ in range(args.repeat):
                exp_ns.append(exp_baseline())
                for m, cfg in cfgs.items():
                    c, u = tick_costs(cfg, ss)
                    costs["now"][m].extend(c)
                    upds["now"][m].extend(u)
                if args.before:
                    env = dict(
                        os.environ, PYTHONPATH=old + os.pathsep + os.environ.get("PYTHONPATH", "")
                    )
                    out = subprocess.run(
                        [sys.executable, __file__, "--child", name],
                        capture_output=True, text=True, check=True, env=env,
                    ).stdout  # fmt: skip
                    for m, (c, u) in json.loads(out.splitlines()[-1]).items():
                        costs["before"][m].extend(c)
                        upds["before"][m].extend(u)
            rates = sorted({s.rate_hz for s in specs.values()})
            shape = (
                f"{len({s.signal for s in ss})} inputs x {'/'.join(f'{r:g}' for r in rates)} Hz, "
                f"tick {cfgs['alpha'].rate_hz:g} Hz, "
                f"{len(costs['now']['alpha']) // args.repeat} ticks"
            )
            e = float(np.median(exp_ns)) / 1e3
            print(f"{name} ({shape}); np.exp(200 points) {e:.1f} µs")
            for k in sides:
                if args.before:
                    print(f" {'this tree' if k == 'now' else args.before}:")
                report(costs[k], upds[k], e)
    return 0


if __name__ == "__main__":
    sys.exit(main())
