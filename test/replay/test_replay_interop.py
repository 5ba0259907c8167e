"""pitchstab_replay over the bags rosbag2 itself wrote (test/data/rosbag2/PROVENANCE.md).

None carries flight telemetry: each topic bag must be read without error and the replay must
exit 3 with one line naming the missing inputs and listing the bag's topics and types (taken
here from the mcap library's summary, not from our reader); wrong_rmw_test and the service-event
bags fail with a clear reason.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap.reader import make_reader
from replay_helpers import INTEROP, run_cli

TOPIC_BAGS = [
    "bag_with_topics_and_service_events",
    "cdr_test",
    "convert_a",
    "talker",
    "test_bag_for_seek",
    "wbag",
    "rosbag2_cpp_bags/only_topics.mcap",
    "rosbag2_cpp_bags/only_services.mcap",
    "rosbag2_cpp_bags/topics_and_services.mcap",
]


def _bag(rel: str) -> Path:
    p = INTEROP / rel
    if not p.exists():
        pytest.skip(f"interop bag {p} not present")
    return p


def _channels(bag: Path) -> set[str]:
    files = [bag] if bag.is_file() else sorted(bag.glob("*.mcap"))
    out = set()
    for f in files:
        with f.open("rb") as fh:
            out |= {c.topic for c in make_reader(fh).get_summary().channels.values()}
    return out


@pytest.mark.parametrize("rel", TOPIC_BAGS)
def test_topic_bags_report_missing_inputs(rel: str, tmp_path: Path) -> None:
    bag = _bag(rel)
    r = run_cli(str(bag), "-o", str(tmp_path / "out"), "--no-progress")
    assert r.returncode == 3, (r.stdout, r.stderr)
    err = r.stderr.strip()
    assert err.count("\n") == 0 and "Traceback" not in err
    assert "missing required input(s) velocity, altitude, density" in err
    for topic in _channels(bag):
        assert f"{topic} (" in err  # every topic is listed with its type
    if "service" in rel:
        assert "2365" in err  # the undecodable service-event topics say why
    assert not (tmp_path / "out").exists() and not (tmp_path / "out.partial").exists()


def test_wrong_rmw_fails_cleanly(tmp_path: Path) -> None:
    r = run_cli(str(_bag("wrong_rmw_test")), "-o", str(tmp_path / "out"))
    assert r.returncode == 3
    assert "wrong_format" in r.stderr and r.stderr.strip().count("\n") == 0
    assert "Traceback" not in r.stderr
