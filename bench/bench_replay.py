"""Replay throughput against a read-only baseline, at 0.1 M and 1 M input messages.

    python bench/bench_replay.py [--messages 1000000] [--rate 2500] [--keep DIR]

Generates a re-entry flight (the reentry_probe vehicle, 120 km, 6500 m/s, 20 deg down; the
Allen-Eggers velocity law, seeded sensor noise) with four std_msgs/msg/Float64 input topics
(velocity, altitude, density, thrust) at ``--rate`` Hz each, written as a rosbag2 MCAP bag;
the 0.1 M bag is the first tenth of the same flight. Then, in this one run:

1. baseline: rosbags (AnyReader) reading and deserializing every message;
2. ``pitchstab_replay`` end to end (read, the monitor at its default forecast rate, write the
   output bag with the node's topics and a copy of the inputs), through the same function the
   CLI calls;
3. for the breakdown: pitchstab_ros.bag reading alone, and the replay without the input copy.

Printed: microseconds per message and messages per second of each, the throughput ratio
replay / baseline (target >= 0.5), and how flat the replay's cost per message is from 0.1 M to
1 M (ratio of the two costs; 1.00 is flat). The machine is shared: figures are the best of
``--repeat`` runs.
"""

from __future__ import annotations

import argparse
import math
import shutil
import struct
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pitchstab_ros.bag import QOS_SENSOR_DATA, BagWriter, open_bag  # noqa: E402
from pitchstab_ros.replay import ReplayOptions, replay_bag  # noqa: E402

VEHICLE = ROOT / "config" / "vehicles" / "reentry_probe.yaml"
TOPICS = ("/velocity", "/altitude", "/density", "/thrust")
T0_NS = 1_700_000_000_000_000_000  # log times in the Unix epoch, as a recorder writes them


def flight(duration_s: float, rate_hz: float, seed: int = 7) -> dict[str, np.ndarray]:
    """Sampled entry flight: t (s from start) and the four sensor values (SI)."""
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
    }


def write_bag(path: Path, data: dict[str, np.ndarray]) -> int:
    pack = struct.Struct("<4sd").pack
    header = b"\x00\x01\x00\x00"
    t_ns = (T0_NS + np.round(data["t"] * 1e9)).astype(np.int64).tolist()
    n = 0
    with BagWriter(path, overwrite=True) as w:
        for topic in TOPICS:
            w.add_topic(topic, "std_msgs/msg/Float64", QOS_SENSOR_DATA)
        columns = [data[topic].tolist() for topic in TOPICS]
        for i, tn in enumerate(t_ns):
            for topic, col in zip(TOPICS, columns, strict=True):
                w.write_serialized(topic, tn, pack(header, col[i]))
                n += 1
    return n


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def rosbags_read(path: Path) -> int:
    from rosbags.highlevel import AnyReader

    n = 0
    with AnyReader([path]) as reader:
        for conn, _, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            n += 1
    return n


def our_read(path: Path) -> int:
    return sum(1 for _ in open_bag(path).messages())


def replay(path: Path, out: Path, inputs: bool) -> None:
    s = replay_bag(
        path,
        ReplayOptions(
            params_files=(str(VEHICLE),),
            output=str(out),
            overwrite=True,
            write_inputs=inputs,
        ),
    )
    assert s.ticks > 0 and not s.damage, (s.ticks, s.damage)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--messages", type=int, default=1_000_000)
    ap.add_argument("--rate", type=float, default=2500.0, help="Hz per input topic")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--keep", type=Path, help="keep the generated bags in this directory")
    args = ap.parse_args()

    work = args.keep or Path(tempfile.mkdtemp(prefix="bench_replay_"))
    work.mkdir(parents=True, exist_ok=True)
    duration = args.messages / len(TOPICS) / args.rate
    full = flight(duration, args.rate)
    rows = []
    try:
        for frac in (0.1, 1.0):
            k = round(full["t"].size * frac)
            label = f"{k * len(TOPICS) / 1e6:.2g} M"
            part = {key: v[:k] for key, v in full.items()}
            bag = work / f"flight_{label.replace(' ', '').replace('.', '_')}"
            t = time.perf_counter()
            n = write_bag(bag, part)
            gen = time.perf_counter() - t
            base = best(lambda b=bag: rosbags_read(b), args.repeat)
            ours = best(lambda b=bag: our_read(b), args.repeat)
            rep = best(lambda b=bag: replay(b, work / "out", True), args.repeat)
            rep_no = best(lambda b=bag: replay(b, work / "out", False), args.repeat)
            rows.append((label, n, gen, base, ours, rep, rep_no))
    finally:
        if args.keep is None:
            shutil.rmtree(work, ignore_errors=True)

    print(
        f"pitchstab_replay benchmark: {len(TOPICS)} Float64 input topics at {args.rate:g} Hz "
        f"each, forecast at the default 10 Hz, best of {args.repeat}"
    )
    print(
        f"{'bag':>6} {'messages':>9} | {'rosbags read':>14} | {'bag.read':>10} | "
        f"{'replay':>14} | {'replay --no-inputs':>18} | replay/baseline throughput"
    )
    for label, n, _gen, base, ours, rep, rep_no in rows:
        us = lambda s, n=n: 1e6 * s / n  # noqa: E731
        print(
            f"{label:>6} {n:>9} | {us(base):6.2f} us/msg  | {us(ours):5.2f} us  | "
            f"{us(rep):6.2f} us/msg  | {us(rep_no):8.2f} us/msg     | {base / rep:.2f}"
        )
        print(
            f"{'':>17}| {n / base:>9,.0f} msg/s | {'':>10} | {n / rep:>9,.0f} msg/s | "
            f"{n / rep_no:>11,.0f} msg/s |"
        )
    (l1, n1, *_r1), (l2, n2, *_r2) = rows
    c1, c2 = rows[0][5] / n1, rows[1][5] / n2
    print(
        f"replay cost per message {1e6 * c1:.2f} us at {l1}, {1e6 * c2:.2f} us at {l2}: "
        f"ratio {c2 / c1:.2f} (1.00 = flat)"
    )
    print(
        f"throughput replay / rosbags read-only baseline at {l2}: {rows[1][3] / rows[1][5]:.2f} "
        f"(target >= 0.5)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
