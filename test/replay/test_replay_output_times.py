"""A time that an output message cannot hold stops the replay with one line, keeping the bag.

builtin_interfaces/Time holds int32 seconds: a flight logged across 2**31 s of Unix time (19
January 2038) reaches a tick whose ``header.stamp`` does not fit. The replay must say which
topic and field, exit 3 without a traceback, and leave a finished output bag with everything
written before that tick (read back with rosbags and with the bag reader).
"""

from __future__ import annotations

from pathlib import Path

from replay_helpers import VEHICLE, run_cli, write_float64_bag
from rosbags.highlevel import AnyReader

from pitchstab_ros.bag import open_bag

LIMIT_S = 2**31  # the first second a Time's int32 sec cannot hold
BEFORE_S = 20.0  # of flight logged before it


def test_a_stamp_beyond_int32_seconds_is_one_line_exit_3_and_the_bag_is_kept(tmp_path: Path):
    bag = write_float64_bag(
        tmp_path / "y2038",
        duration_s=40.0,
        rate_hz=20.0,
        with_clock=False,
        t0_ns=round((LIMIT_S - BEFORE_S) * 1e9),
    )
    out = tmp_path / "out"
    r = run_cli(str(bag), "--params", str(VEHICLE), "-o", str(out), "--no-progress")
    assert r.returncode == 3, (r.returncode, r.stdout, r.stderr)
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    line = lines[0]
    assert line.startswith("pitchstab_replay: error: ")
    assert "header.stamp" in line and "outside builtin_interfaces/Time" in line, line
    assert "/pitchstab_monitor/envelope " in line or "/diagnostics " in line, line
    assert f"output bag {out} keeps the" in line, line

    # the output bag is finished: both readers take it, and it holds the ticks before 2**31 s
    src = open_bag(out)
    assert not src.damage, src.damage
    stamps = {}
    for topic in ("/pitchstab_monitor/envelope", "/diagnostics"):
        stamps[topic] = [
            m.msg.header.stamp.sec + 1e-9 * m.msg.header.stamp.nanosec
            for m in src.messages([topic])
        ]
    envelopes = stamps["/pitchstab_monitor/envelope"]
    assert len(envelopes) > 10 * (BEFORE_S - 5.0), len(envelopes)  # 10 Hz ticks after warm-up
    assert max(envelopes) < LIMIT_S and max(stamps["/diagnostics"]) < LIMIT_S
    assert max(envelopes) > LIMIT_S - 1.0  # written up to the last tick that fits
    inputs = [m.log_time_ns for m in src.messages(["/velocity"])]
    assert inputs and max(inputs) * 1e-9 >= LIMIT_S - 0.1  # the inputs copied up to the stop
    with AnyReader([out]) as reader:
        n = sum(1 for _ in reader.messages())
        assert n == sum(t.message_count for t in src.topics)
