"""Helpers of the campaign tests: the bags, a damaged copy, a task that kills its worker."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path
from typing import Any

from commands import run_module

from pitchstab_ros.campaign.tasks import Job, replay_task

REPO = Path(__file__).resolve().parents[2]
SHIPPED = sorted(d for d in (REPO / "bags").iterdir() if (d / "metadata.yaml").is_file())
FOREIGN = REPO / "test" / "data" / "rosbag2" / "talker"  # a rosbag2 bag, not a flight
SMALL = REPO / "bags" / "unstable_body"  # the shortest flight (4576 messages)
# What is not compared: where the outputs went, and how long the replay took.
NOT_COMPARED = ("elapsed_s", "output", "report")


def damaged_copy(src: Path, dst: Path) -> Path:
    """A copy of bag ``src`` with its MCAP cut at 60 % (a recording that stopped: no summary
    section, a record cut short), which the replay salvages with damage reports."""
    shutil.copytree(src, dst)
    mcap = next(dst.glob("*.mcap"))
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) * 6 // 10])
    return dst


def comparable(summary: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in summary.items() if k not in NOT_COMPARED}


def killing_task(job: Job) -> dict[str, Any]:
    """The campaign's task, but a bag named ``kill*`` kills its worker process every time, and
    one named ``flaky*`` kills it the first time only (a marker file in OUT remembers)."""
    if job.name.startswith("kill"):
        os._exit(17)
    if job.name.startswith("flaky"):
        marker = Path(job.out) / f".{job.name}.died"
        if not marker.exists():
            marker.touch()
            os._exit(17)
    return replay_task(job)


def run_cli(*args: str, timeout: float = 240.0) -> subprocess.CompletedProcess[str]:
    """``python -m pitchstab_ros.campaign ARGS`` in a child process (real exit codes)."""
    return run_module("pitchstab_ros.campaign", *args, timeout=timeout)
