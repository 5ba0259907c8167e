"""The replay's output bag is byte for byte the one it wrote before the speed-ups of issue 10's
replay path (pitchstab_ros at git revision ecfd0bf, extracted with git archive and run in a
child process on the same input bags, with the same parameter files and output name).

ecfd0bf is round 6's tree just before the replay path's speed-ups were merged. The in-flight
identification's estimator is not the replay path and changes on its own (round 7 changed its
arithmetic on purpose: test/monitor/test_identify_fast.py holds it to its frozen reference), so
the tree before runs today's estimator (``IDENTIFICATION``: its modules copied over ecfd0bf's):
the identification flight below compares the replay path alone.

The bags: bench/bench_replay.py's flights (four Float64 inputs and /truth/alpha at 20, 100 and
200 Hz; at 10 and 50 Hz forecasts; one with /truth/alpha fed as the alpha input, the
identification and the tolerance band on) and the shipped sample bags (bags/). Every file of the
output bag directory (the MCAP file and metadata.yaml) must be the same. Skipped only where the
repository's history is not there.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import pickle
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from revisions import have_revision, package_at

from pitchstab_ros.replay import ReplayOptions, replay_bag

REV = "ecfd0bf"
# The identification estimator's modules (pitchstab_ros/monitor/), today's in the tree before too
IDENTIFICATION = (
    "identified.py",
    "identify.py",
    "identify_block.py",
    "identify_fit.py",
    "identify_signal.py",
)
REPO = Path(__file__).resolve().parents[2]
VEHICLES = REPO / "config" / "vehicles"
SHIPPED = sorted(p.parent for p in (REPO / "bags").glob("*/metadata.yaml"))

CHILD = """
import pickle, sys
from pathlib import Path
import pitchstab_ros
assert Path(pitchstab_ros.__file__).is_relative_to(sys.argv[2]), pitchstab_ros.__file__
from pitchstab_ros.replay import ReplayOptions, replay_bag
for bag, out, params, remaps in pickle.load(open(sys.argv[1], "rb")):
    replay_bag(Path(bag), ReplayOptions(params_files=params, remaps=remaps, output=out))
"""

# (name, input rate Hz or a shipped bag's name, forecast rate Hz, alpha and identification on)
BENCH_CASES = (
    ("bench_20hz", 20.0, 10.0, False),
    ("bench_100hz", 100.0, 10.0, False),
    ("bench_200hz", 200.0, 10.0, False),
    ("bench_20hz_forecast50", 20.0, 50.0, False),
    ("bench_100hz_alpha_ident_band", 100.0, 10.0, True),
)


def _bench_module():
    spec = importlib.util.spec_from_file_location(
        "bench_replay", REPO / "bench" / "bench_replay.py"
    )
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _params(path: Path, forecast_hz: float, alpha: bool) -> Path:
    text = f"/**:\n  ros__parameters:\n    forecast:\n      rate_hz: {forecast_hz!r}\n"
    if alpha:
        text += (
            "    inputs:\n      alpha:\n        enabled: true\n"
            "    identification:\n      enabled: true\n"
            "    vehicle:\n      tolerance:\n        CL_alpha: 0.1\n        Cm_q: 0.2\n"
        )
    path.write_text(text, encoding="utf-8")
    return path


def _jobs(tmp: Path) -> list[tuple[str, tuple[str, ...], tuple[tuple[str, str], ...]]]:
    """(input bag, parameter files, remaps) of every case, the bench bags written under tmp."""
    bench = _bench_module()
    jobs = []
    for name, rate, forecast, alpha in BENCH_CASES:
        bag = tmp / "in" / name
        bench.write_bag(bag, 20_000, rate)
        params = (str(bench.VEHICLE), str(_params(tmp / f"{name}.yaml", forecast, alpha)))
        remaps = (("alpha", "/truth/alpha"),) if alpha else ()
        jobs.append((str(bag), params, remaps))
    for bag in SHIPPED:
        info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        vehicle = (info.get("custom_data") or {}).get("vehicle")
        params = (str(VEHICLES / f"{vehicle}.yaml"),) if vehicle else ()
        jobs.append((str(bag), params, ()))
    return jobs


def _digests(out: Path) -> dict[str, str]:
    return {p.name: hashlib.sha1(p.read_bytes()).hexdigest() for p in sorted(out.iterdir())}


@pytest.mark.skipif(not have_revision(REV), reason=f"git history with {REV} not available")
def test_output_bags_are_the_ones_before_byte_for_byte(tmp_path: Path) -> None:
    old = package_at(REV, tmp_path / "old_tree")
    for name in IDENTIFICATION:
        shutil.copyfile(
            REPO / "pitchstab_ros" / "monitor" / name, old / "pitchstab_ros" / "monitor" / name
        )
    jobs = _jobs(tmp_path)
    # the same output directory name in two places: the names inside the bag are the same
    outs = {
        side: [str(tmp_path / side / str(i) / "out") for i in range(len(jobs))]
        for side in ("before", "now")
    }
    child_jobs = [(b, o, p, r) for (b, p, r), o in zip(jobs, outs["before"], strict=True)]
    (tmp_path / "jobs.pickle").write_bytes(pickle.dumps(child_jobs))
    env = dict(os.environ, PYTHONPATH=str(old))
    subprocess.run(
        [sys.executable, "-c", CHILD, str(tmp_path / "jobs.pickle"), str(old)],
        env=env,
        check=True,
        timeout=900,
        cwd=old,
    )
    for (bag, params, remaps), out in zip(jobs, outs["now"], strict=True):
        s = replay_bag(Path(bag), ReplayOptions(params_files=params, remaps=remaps, output=out))
        assert s.ticks > 0 and not s.damage, (bag, s.damage)
    for (bag, _p, _r), before, now in zip(jobs, outs["before"], outs["now"], strict=True):
        want, got = _digests(Path(before)), _digests(Path(now))
        assert len(want) == 2 and got == want, (bag, got, want)
