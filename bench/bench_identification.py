"""Cost of the in-flight identification per forecast tick (printed).

    ./run shell python bench/bench_identification.py [--repeat N] [SCENARIO ...]

Each scenario is flown once by the simulator with a measured α and q at 100 Hz (the noise of
pitchstab_ros.sim.validate_identification); the same samples are pushed through three monitors:
``alpha`` (inputs.alpha.enabled, no identification: the baseline), ``ident`` (plus
identification.enabled) and ``ident+q`` (plus inputs.pitch_rate.enabled). A tick's cost is the
thread CPU time of a push that completed exactly one tick (the push plus the whole tick); the
three are run interleaved, ``--repeat`` times, and the medians compared in the same run (the
machine is shared: only the differences and ratios of one run mean something). np.exp on 200
points is timed beside them as the machine's speed at that moment. Each line prints its input
shape. Target (issue 13): identification adds at most 20 µs to the median tick.
"""

from __future__ import annotations

import argparse
import gc
import sys
import time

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


def tick_costs(cfg, ss) -> list[int]:
    """Thread CPU ns of every push that completed exactly one tick."""
    mon = Monitor(cfg)
    push = mon.push
    cpu = time.thread_time_ns
    out = []
    gc.collect()
    gc.disable()
    try:
        for s in ss:
            c0 = cpu()
            n = len(push(s))
            c1 = cpu()
            if n == 1:
                out.append(c1 - c0)
    finally:
        gc.enable()
    return out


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
    args = p.parse_args(argv)
    for name in args.scenarios:
        sc = load_scenario(name)
        traj = sc.simulate()
        specs = dict(sc.sensors)
        specs["alpha"] = SensorSpec(ALPHA_RATE_HZ, ALPHA_NOISE_RAD)
        specs["pitch_rate"] = SensorSpec(ALPHA_RATE_HZ, GYRO_NOISE_RAD_S)
        ss = list(monitor_samples(sample_sensors(traj, specs, 1)))
        cfgs = {m: monitor_config_for(sc, o) for m, o in MODES.items()}
        costs: dict[str, list[int]] = {m: [] for m in MODES}
        exp_ns = []
        for _ in range(args.repeat):
            exp_ns.append(exp_baseline())
            for m, cfg in cfgs.items():
                costs[m].extend(tick_costs(cfg, ss))
        rates = sorted({s.rate_hz for s in specs.values()})
        shape = (
            f"{len({s.signal for s in ss})} inputs x {'/'.join(f'{r:g}' for r in rates)} Hz, "
            f"tick {cfgs['alpha'].rate_hz:g} Hz, {len(costs['alpha']) // args.repeat} ticks"
        )
        base = float(np.median(costs["alpha"])) / 1e3
        e = float(np.median(exp_ns)) / 1e3
        print(f"{name} ({shape}); np.exp(200 points) {e:.1f} µs")
        for m in MODES:
            med = float(np.median(costs[m])) / 1e3
            p99 = float(np.percentile(costs[m], 99)) / 1e3
            print(
                f"  {m:8s} tick median {med:7.1f} µs  p99 {p99:7.1f} µs  "
                f"+{med - base:6.1f} µs over alpha  ({med / e:5.1f} x np.exp)"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
