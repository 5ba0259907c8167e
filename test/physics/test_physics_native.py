"""The kernel selector (pitchstab_ros.physics.native) and its fallback: PITCHSTAB_NATIVE=0 runs
the numpy path (a child process: the status says so, the outputs are the kernel's), a stale
build (another ABI) and a missing one fall back, an install without a C compiler still builds
and runs on numpy; the kernel leaks nothing (RSS flat over 5 x 10^4 rounds of every function)."""

from __future__ import annotations

import contextlib
import os
import pickle
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import pitchstab_ros.physics as physics_pkg
from pitchstab_ros.physics import native

ROOT = Path(__file__).resolve().parents[2]
built = pytest.mark.skipif(not native.ACTIVE, reason=f"no compiled kernel: {native.REASON}")

# One flight through the monitor; prints the kernel's status and pickles every assessment.
CHILD = textwrap.dedent(
    """
    import math, pickle, sys
    sys.path[:0] = [sys.argv[2], sys.argv[3]]
    from monitor_flights import RATES, config_for, samples, straight_flight
    from pitchstab_ros.monitor import Monitor
    from pitchstab_ros.physics import native
    cfg = config_for("reentry_probe", **{"inputs.filter_window_s": 0.2})
    fl = straight_flight(cfg.vehicle, 6000.0, 60000.0, math.radians(-45.0), 8.0, dt=0.001)
    mon = Monitor(cfg)
    out = [
        {k: getattr(v, "value", v) for k, v in a.__dict__.items()}
        for s in samples(fl, rates={k: 100.0 for k in RATES})
        for a in mon.push(s)
    ]
    pickle.dump((native.status(), out), open(sys.argv[1], "wb"))
    """
)


def _child(tmp_path: Path, **env: str) -> tuple[str, list[dict]]:
    out = tmp_path / f"out{len(env)}{sorted(env.items())}.pickle"
    test = ROOT / "test"
    subprocess.run(
        [sys.executable, "-c", CHILD, str(out), str(test / "monitor"), str(test)],
        env={**os.environ, **env},
        check=True,
        timeout=300,
    )
    return pickle.loads(out.read_bytes())


def _same(a: object, b: object) -> bool:
    if isinstance(b, np.ndarray | float):
        x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        return x.shape == y.shape and np.array_equal(x.view(np.int64), y.view(np.int64))
    return a == b


@built
def test_pitchstab_native_0_runs_the_numpy_path_with_the_same_outputs(tmp_path):
    status_on, on = _child(tmp_path, PITCHSTAB_NATIVE="1")
    status_off, off = _child(tmp_path, PITCHSTAB_NATIVE="0")
    assert status_on == "true"
    assert status_off == "false (PITCHSTAB_NATIVE=0)"
    assert len(on) == len(off) > 20
    assert sum(a["envelope"].size > 0 for a in off) > 20
    for a, b in zip(on, off, strict=True):
        assert a.keys() == b.keys()
        for key in b:
            assert _same(a[key], b[key]), (b["t"], key)


def test_select_falls_back_on_a_stale_or_missing_build(monkeypatch):
    assert native.select("0") == (None, "PITCHSTAB_NATIVE=0")
    assert native.select(" 0 ")[0] is None
    if native.ACTIVE:
        assert native.select(None)[0] is native.KERNEL
        assert native.select("1")[0] is native.KERNEL
        # a build from another checkout: its ABI is not this Python side's
        kernel, why = native.select(None, abi=native.ABI + 1)
        assert kernel is None and why == f"stale build: ABI {native.ABI}, expected {native.ABI + 1}"
    stale = type(sys)("pitchstab_ros.physics._native")  # an old build without the constant
    monkeypatch.setattr(physics_pkg, "_native", stale, raising=False)
    monkeypatch.setitem(sys.modules, "pitchstab_ros.physics._native", stale)
    assert native.select(None) == (None, f"stale build: ABI None, expected {native.ABI}")
    monkeypatch.delattr(physics_pkg, "_native")
    monkeypatch.setitem(sys.modules, "pitchstab_ros.physics._native", None)  # import fails
    kernel, why = native.select(None)
    assert kernel is None and why.startswith("not built (")
    assert native.status() == ("true" if native.ACTIVE else f"false ({native.REASON})")


def test_without_a_compiler_the_install_runs_on_numpy(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    for name in ("setup.py", "package.xml", "resource"):
        (shutil.copytree if (ROOT / name).is_dir() else shutil.copy)(ROOT / name, src / name)
    shutil.copytree(
        ROOT / "pitchstab_ros",
        src / "pitchstab_ros",
        ignore=shutil.ignore_patterns("*.so", "__pycache__"),
    )

    def python(*args: str, **env: str) -> subprocess.CompletedProcess:
        return subprocess.run(
            [sys.executable, *args], cwd=src, env={**os.environ, **env}, capture_output=True,
            text=True, check=False, timeout=300,
        )  # fmt: skip

    r = python("setup.py", "build_ext", "--inplace", CC="false", LDSHARED="false")  # no compiler
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert not list((src / "pitchstab_ros" / "physics").glob("_native*.so"))
    probe = (
        "from pitchstab_ros.physics import native; from pitchstab_ros.monitor import forecast;"
        "print(native.status(), native.__file__, forecast._kernel, sep='|')"
    )
    r = python("-c", probe, PYTHONPATH=str(src))
    assert r.returncode == 0, r.stderr[-2000:]
    status, where, kernel = r.stdout.strip().split("|")
    assert status.startswith("false (not built (") and kernel == "None", r.stdout
    assert Path(where).is_relative_to(src)


@built
def test_the_kernel_leaks_nothing():
    from pitchstab_ros.monitor.forecast import ForecastGrid

    k = native.KERNEL
    xt = np.vstack((np.linspace(0.0, 1.0, 300), np.linspace(0.0, 3.0, 300)))
    g = ForecastGrid(10.0, 200)
    x = np.empty(200)
    p = (-0.5, -0.3, 0.01, 1.0, 1.0, 1.0, -0.1, 5.0, 0.1, 2.0)
    args = (g.unit, g.tau, g.b_e, g.b_f, g.b_t, x, g.b_q, *p)
    rows = np.ones((5, 200))
    channels = [SimpleNamespace(name=n, xtb=xt, ts=[0.0] * 300) for n in ("a", "b", "c")]
    b, c = np.full(200, 0.1), np.linspace(2.0, -1.0, 200)  # c <= 0 ahead: the NaN tail too

    def rss_kb() -> int:
        return (
            int(Path("/proc/self/statm").read_text().split()[1]) * os.sysconf("SC_PAGESIZE") // 1024
        )

    def loop(n: int) -> None:
        for _ in range(n):
            k.window_fit(xt, 300, 2.9, 0.5, 2)
            k.window_fits(channels, 2.9, 0.5, 2)
            k.moment_sums(xt, 10, 250, 2.9, 2.0)
            k.coasting_path(*args)
            k.bc_rows(g.tau, rows, -0.01, 3.0)
            k.wkb_general(b, c, x, g.b_e, g.b_f, g.dt, 0.5 / g.dt, -0.25 * g.dt)
            with contextlib.suppress(ValueError):  # the error path releases its buffer too
                k.moment_sums(xt, 5, 5, 2.9, 2.0)

    loop(20000)  # warm: allocator pools, caches
    before = sys.getrefcount(xt), sys.getrefcount(x), rss_kb()
    loop(50000)
    after = sys.getrefcount(xt), sys.getrefcount(x), rss_kb()
    assert after[:2] == before[:2]
    assert after[2] - before[2] < 1024, (before, after)  # a tuple a call would be ~10 MB
