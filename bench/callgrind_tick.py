"""Instructions per forecast tick (valgrind callgrind): a figure that load on the machine does
not move.

    ./run shell python bench/callgrind_tick.py [--before REV] [--only NAME]

Each flight of bench/bench_monitor.py's scenarios is pushed through Monitor under
``valgrind --tool=callgrind``, counting only the instructions inside the assessment
(``Monitor._assess``: the window fits, coefficients, atmosphere refit, regime, critical
altitudes, envelope, level; called through ``functools.reduce``, whose C function callgrind's
``--toggle-collect`` follows), over the number of assessed ticks.
"numpy": the same with ``PITCHSTAB_NATIVE=0`` (the numpy path instead of the compiled kernel).
``--before REV``: the same for the whole ``pitchstab_ros`` package at git revision REV (extracted
with ``git archive``), side by side. ``--band``: the coasting flights with and without the
tolerance band (``vehicle.tolerance.*`` of bench_monitor.py), and np.exp on 200 points counted
the same way, so that the band's cost reads in units of that ufunc call. Each line prints the
input shape (inputs x rate, tick rate).
Needs valgrind; takes about a minute per flight and revision.
"""

from __future__ import annotations

import argparse
import functools
import os
import pickle
import re
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def child(flight: str) -> None:
    """Run one pickled flight (in the valgrind child): print its assessed ticks. The flight
    ``exp``: np.exp on 200 points, 1000 times (prints TICKS 1000)."""
    if flight == "exp":
        import numpy as np

        x = np.linspace(0.0, 1.0, 200)
        for _ in range(1000):
            functools.reduce(lambda _a, v: np.exp(v), (x,), None)
        print("TICKS 1000")
        return
    import pitchstab_ros.monitor.monitor as M  # noqa: N812
    from pitchstab_ros.monitor import Sample, Signal, config_from_parameters

    with open(flight, "rb") as f:
        values, raw = pickle.load(f)
    ss = [Sample(t, Signal(name), x) for t, name, x in raw]
    assess = M.Monitor._assess

    def counted(self: M.Monitor, tk: float) -> M.Assessment:
        # called through functools.reduce: callgrind collects inside functools_reduce only
        return functools.reduce(lambda _a, t: assess(self, t), (tk,), None)

    M.Monitor._assess = counted
    mon = M.Monitor(config_from_parameters(values))
    n = 0
    for s in ss:
        n += sum(1 for a in mon.push(s) if a.level is not M.Level.STALE or a.reason == "ok")
    print(f"TICKS {n}")


def per_tick(
    flight: str, pythonpath: str | None, keep: str | None = None, **env_extra: str
) -> tuple[float, int]:
    """(instructions per assessed tick, assessed ticks) of one flight; ``keep``: a path for
    callgrind's output (for callgrind_annotate); ``env_extra``: more environment
    (PITCHSTAB_NATIVE=0: the numpy path)."""
    env = dict(os.environ, PYTHONHASHSEED="0", _ROS_WHEELS_BOOTSTRAP_COMPLETE="1", **env_extra)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath + os.pathsep + env.get("PYTHONPATH", "")
    with tempfile.TemporaryDirectory() as tmp:
        out = subprocess.run(
            ["valgrind", "--tool=callgrind", f"--callgrind-out-file={keep or tmp + '/cg.out'}",
             "--collect-atstart=no", "--toggle-collect=functools_reduce",
             sys.executable, __file__, "--child", flight],
            capture_output=True, text=True, env=env, check=False, timeout=1800,
        )  # fmt: skip
    m = re.search(r"Collected : (\d+)", out.stderr)
    t = re.search(r"TICKS (\d+)", out.stdout)
    if m is None or t is None:
        raise SystemExit(f"valgrind run failed:\n{out.stdout}\n{out.stderr[-2000:]}")
    ticks = int(t.group(1))
    return int(m.group(1)) / ticks, ticks


def band_table(scenarios, shape) -> None:
    """Instructions per assessed tick of the coasting flights with and without the band."""
    from bench_monitor import BAND

    exp200, _n = per_tick("exp", None)
    print(f"np.exp on 200 points: {exp200:.0f} instructions a call (same counting)")
    print(
        f"{'scenario (band: vehicle.tolerance.*)':40s} {'input shape':26s} {'plain':>10s} "
        f"{'band':>10s} {'band - plain':>13s} {'x exp(200)':>10s}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        for name, cfg, ss in list(scenarios())[:3]:  # the coasting ones, as bench_monitor
            counts = []
            for values in (cfg.values, {**cfg.values, **BAND}):
                flight = str(Path(tmp) / "flight.pickle")
                with open(flight, "wb") as f:
                    pickle.dump((values, [(s.t, s.signal.value, s.value) for s in ss]), f)
                counts.append(per_tick(flight, None)[0])
            plain, band = counts
            print(
                f"{name:40s} {shape(cfg, ss):26s} {plain:10.0f} {band:10.0f} "
                f"{band - plain:13.0f} {(band - plain) / exp200:10.1f}",
                flush=True,
            )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--before", help="git revision to compare with (whole pitchstab_ros package)")
    ap.add_argument("--only", action="append", help="scenario name (repeatable); default all")
    ap.add_argument("--keep", help="directory for callgrind's output files (callgrind_annotate)")
    ap.add_argument("--band", action="store_true", help="the band's cost (coasting flights)")
    args = ap.parse_args()
    if args.child:
        child(args.child)
        return
    sys.path.insert(0, str(REPO / "bench"))
    from bench_monitor import scenarios, shape

    if args.band:
        band_table(scenarios, shape)
        return

    with tempfile.TemporaryDirectory() as old:
        if args.before:
            tar = subprocess.run(
                ["git", "-C", str(REPO), "archive", args.before, "pitchstab_ros"],
                capture_output=True, check=True,
            ).stdout  # fmt: skip
            subprocess.run(["tar", "-x", "-C", old], input=tar, check=True)
        from pitchstab_ros.physics import native

        print(f"compiled kernel (pitchstab_ros.physics.native): {native.status()}")
        head = f"{'scenario':32s} {'input shape':26s} {'ticks':>6s} {'instr/tick':>12s}"
        head += f" {'numpy':>12s} {'numpy/now':>10s}"
        if args.before:
            head += f" {'before':>12s} {'before/now':>10s}"
        print(head)
        for name, cfg, ss in scenarios():
            if args.only and name not in args.only:
                continue
            flight = str(Path(old) / "flight.pickle")
            with open(flight, "wb") as f:
                pickle.dump((cfg.values, [(s.t, s.signal.value, s.value) for s in ss]), f)
            keep = None
            if args.keep:
                Path(args.keep).mkdir(parents=True, exist_ok=True)
                keep = str(Path(args.keep) / f"{name.split()[0]}-{len(ss)}.callgrind")
            now, ticks = per_tick(flight, None, keep)
            line = f"{name:32s} {shape(cfg, ss):26s} {ticks:6d} {now:12.0f}"
            numpy_path, _t = per_tick(flight, None, PITCHSTAB_NATIVE="0")
            line += f" {numpy_path:12.0f} {numpy_path / now:10.2f}"
            if args.before:
                was, _t = per_tick(flight, old)
                line += f" {was:12.0f} {was / now:10.2f}"
            print(line, flush=True)
    print("(instructions of Monitor._assess per assessed tick, callgrind; forecast.points = 200)")


if __name__ == "__main__":
    main()
