"""The shipped sample bags (bags/, made by the simulator) replay cleanly, and the replay shell
imports neither rclpy nor the other shells."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from replay_helpers import REPO

from pitchstab_ros.replay import ReplayOptions, replay_bag

SHIPPED = sorted(p.parent for p in (REPO / "bags").glob("*/metadata.yaml"))


@pytest.mark.skipif(not SHIPPED, reason="no bags shipped yet in bags/")
@pytest.mark.parametrize("bag", SHIPPED, ids=[p.name for p in SHIPPED])
def test_shipped_bag_replays(bag: Path, tmp_path: Path) -> None:
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    vehicle = (info.get("custom_data") or {}).get("vehicle")
    params = (str(REPO / "config" / "vehicles" / f"{vehicle}.yaml"),) if vehicle else ()
    s = replay_bag(
        bag, ReplayOptions(params_files=params, output=str(tmp_path / "out"), report_dir=None)
    )
    assert s.ticks > 0 and s.damage == [] and not s.interrupted
    assert s.monitor["internal_errors"] == 0


def test_replay_imports_no_rclpy_and_no_other_shell() -> None:
    code = (
        "import sys, pitchstab_ros.replay.cli, pitchstab_ros.replay.report\n"
        "bad = [m for m in sys.modules if m == 'rclpy' or m.startswith(('rclpy.', "
        "'pitchstab_ros.ros', 'pitchstab_ros.sim'))]\n"
        "print(','.join(sorted(bad)))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert out.stdout.strip() == ""
