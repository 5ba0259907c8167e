"""What the node benchmarks share: the isolated ROS environment, child processes, the latency
flight (a speed profile that makes the warning level change every 0.1 s), percentiles."""

from __future__ import annotations

import math
import os
import subprocess
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "config"
TEMPERATURE_C = 15.0
LAT_TICK_HZ = 50.0
LAT_V0, LAT_DECEL, LAT_Y = 600.0, 100.0, 30000.0  # m/s, m/s^2, m
LAT_PERIOD = 0.4  # s: hold, decelerate, hold, accelerate, 0.1 s each


def bench_env(domain_base: int, prefix: str) -> dict[str, str]:
    """The environment of a benchmark run: its own ROS domain, loopback discovery, a log dir."""
    env = os.environ.copy()
    env.setdefault("ROS_DOMAIN_ID", str(domain_base + os.getpid() % 80))
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix=prefix))
    return env


def spawn(args: list[str], env: dict[str, str], log: Path) -> subprocess.Popen:
    """A child process with its output in ``log`` (the environment keeps LD_LIBRARY_PATH)."""
    f = open(log, "w")  # noqa: SIM115 - the child owns it
    return subprocess.Popen(args, env=env, stdout=f, stderr=subprocess.STDOUT, cwd=REPO)


def pct(x: np.ndarray, q: float) -> float:
    """The q-th percentile of x (NaN when empty)."""
    return float(np.percentile(x, q)) if x.size else math.nan


def lat_speed(tau: float) -> float:
    """Airspeed (m/s) of the latency flight at time tau (s)."""
    ph = tau % LAT_PERIOD
    q = LAT_PERIOD / 4
    if ph < q:
        return LAT_V0
    if ph < 2 * q:
        return LAT_V0 - LAT_DECEL * (ph - q)
    if ph < 3 * q:
        return LAT_V0 - LAT_DECEL * q
    return LAT_V0 - LAT_DECEL * q + LAT_DECEL * (ph - 3 * q)
