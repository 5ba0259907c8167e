"""Flight bags for the replay tests, written with the bag library (no simulator, no DDS).

The flight is a ballistic entry of the reentry_probe vehicle (Allen-Eggers velocity law in an
exponential atmosphere, 120 km, 6500 m/s, 20 deg down), with seeded sensor noise: it reaches
WARN (critical altitude ahead) early and ERROR (envelope growing) near 26 km.
"""

from __future__ import annotations

import math
import struct
import subprocess
from pathlib import Path

import numpy as np
from commands import run_module

from pitchstab_ros.bag import QOS_SENSOR_DATA, BagWriter, make_message

REPO = Path(__file__).resolve().parents[2]
VEHICLE = REPO / "config" / "vehicles" / "reentry_probe.yaml"
INTEROP = REPO / "test" / "data" / "rosbag2"  # see test/data/rosbag2/PROVENANCE.md
T0_NS = 1_700_000_000_000_000_000


def entry_flight(duration_s: float, rate_hz: float, seed: int = 3) -> dict[str, np.ndarray]:
    m, S, CD = 300.0, 0.785, 1.6
    rho0, beta = 1.225, 1.0 / 7000.0
    V_E, y_E, gamma = 6500.0, 120_000.0, math.radians(-20.0)
    y = np.linspace(y_E, 5_000.0, 200_001)
    k = CD * S * rho0 / (2.0 * m * beta * math.sin(gamma))
    V = V_E * np.exp(k * (np.exp(-beta * y) - math.exp(-beta * y_E)))
    dt_dy = 1.0 / (V * math.sin(gamma))
    t_of_y = np.concatenate(([0.0], np.cumsum(0.5 * (dt_dy[1:] + dt_dy[:-1]) * np.diff(y))))
    t = np.arange(0.0, duration_s, 1.0 / rate_hz)
    alt = np.interp(t, t_of_y, y)
    rng = np.random.default_rng(seed)
    return {
        "t": t,
        "velocity": np.interp(t, t_of_y, V) + rng.normal(0.0, 0.5, t.size),
        "altitude": alt + rng.normal(0.0, 2.0, t.size),
        "density": rho0 * np.exp(-beta * alt) * (1.0 + rng.normal(0.0, 0.005, t.size)),
        "thrust": np.zeros(t.size),
    }


def write_float64_bag(
    path: Path,
    duration_s: float = 60.0,
    rate_hz: float = 50.0,
    names: dict[str, str] | None = None,
    with_clock: bool = True,
    t0_ns: int = T0_NS,
) -> Path:
    """The flight on std_msgs/msg/Float64 topics (``names``: input -> topic), log time = the
    sample time + ``t0_ns``, and /clock, as the simulator records."""
    f = entry_flight(duration_s, rate_hz)
    names = names or {k: f"/{k}" for k in ("velocity", "altitude", "density", "thrust")}
    pack = struct.Struct("<4sd").pack
    with BagWriter(path) as w:
        if with_clock:
            w.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        for topic in names.values():
            w.add_topic(topic, "std_msgs/msg/Float64", QOS_SENSOR_DATA)
        for i, t in enumerate(f["t"].tolist()):
            t_ns = t0_ns + round(t * 1e9)
            if with_clock:
                sec, nsec = divmod(t_ns, 1_000_000_000)
                w.write(
                    "/clock",
                    t_ns,
                    make_message("rosgraph_msgs/msg/Clock", clock={"sec": sec, "nanosec": nsec}),
                )
            for key, topic in names.items():
                w.write_serialized(topic, t_ns, pack(b"\x00\x01\x00\x00", float(f[key][i])))
    return path


def run_cli(*args: str, timeout: float = 240.0) -> subprocess.CompletedProcess[str]:
    """``python -m pitchstab_ros.replay.cli ARGS`` in a child process (real exit codes)."""
    return run_module("pitchstab_ros.replay.cli", *args, timeout=timeout)
