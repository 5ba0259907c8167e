"""Killing the replay: SIGINT finishes cleanly with what was done; SIGKILL leaves no bag that
looks complete (only ``<out>.partial``)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from replay_helpers import REPO, VEHICLE, write_float64_bag

from pitchstab_ros.bag import open_bag
from pitchstab_ros.bag._mcap import McapFileWriter
from pitchstab_ros.replay import ReplayOptions, replay_bag


@pytest.fixture(scope="module")
def long_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    # 400 s at 250 Hz per input: a replay of several seconds
    return write_float64_bag(
        tmp_path_factory.mktemp("long") / "long", duration_s=400.0, rate_hz=250.0, with_clock=False
    )


_FIRST_CHUNK_BYTES = 64 * 1024  # header, schemas and channels are a few kB; a chunk is more


def _start(bag: Path, out: Path) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "pitchstab_ros.replay.cli",
            str(bag),
            "--params",
            str(VEHICLE),
            "-o",
            str(out),
            "--no-progress",
            "-q",
        ],
        cwd=REPO,
        env=os.environ,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _wait_for_partial(out: Path, proc: subprocess.Popen[str]) -> None:
    """Until the replay has written its first chunk (the file grows past its header and
    schemas): the replay is then well under way — the bag holds hundreds of chunks — and its
    first ticks are in the file. A wait on the replay's own progress, not on the clock."""
    mcap = out.with_name(out.name + ".partial") / f"{out.name}_0.mcap"
    deadline = time.monotonic() + 120
    while not (mcap.exists() and mcap.stat().st_size > _FIRST_CHUNK_BYTES):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the replay wrote no chunk in 120 s"
        time.sleep(0.01)


def test_sigint_finishes_the_output_bag(long_bag: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    proc = _start(long_bag, out)
    _wait_for_partial(out, proc)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and "interrupted" in stderr
    assert "INTERRUPTED" in stdout
    res = open_bag(out)  # a complete bag with what was done
    assert res.damage == []
    n = res.topic("/pitchstab_monitor/coefficients").message_count
    total = open_bag(long_bag).topic("/velocity").message_count
    assert n > 0 and res.topic("/velocity").message_count < total
    assert not out.with_name("out.partial").exists()


def test_sigkill_leaves_only_the_partial_directory(long_bag: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    proc = _start(long_bag, out)
    _wait_for_partial(out, proc)
    proc.kill()
    proc.communicate(timeout=60)
    assert not out.exists()
    partial = out.with_name("out.partial")
    assert partial.is_dir() and not (partial / "metadata.yaml").exists()


def test_a_sigint_during_a_chunk_flush_finishes_a_consistent_bag(
    long_bag: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The SIGINT lands while the output writer finishes its first chunk: the chunk written, its
    buffer not yet cleared (near where the test above once caught it, under load: the bag
    finished with a metadata.yaml counting the messages twice). The writer
    sends it itself, at that point, so the case is the same every run: the replay stops at the
    next message, and the bag holds each message it read once, its metadata counting what the
    MCAP file holds."""
    real_new_chunk = McapFileWriter._new_chunk
    sent = []

    def new_chunk(self: McapFileWriter) -> None:
        if self._buf and not sent:  # the end of the first chunk's flush
            sent.append(True)
            signal.raise_signal(signal.SIGINT)
        real_new_chunk(self)

    monkeypatch.setattr(McapFileWriter, "_new_chunk", new_chunk)
    out = tmp_path / "out"
    options = ReplayOptions(params_files=(str(VEHICLE),), output=str(out), progress=False)
    old = signal.signal(signal.SIGINT, signal.default_int_handler)  # as under a terminal
    try:
        summary = replay_bag(long_bag, options)
    finally:
        signal.signal(signal.SIGINT, old)
    assert sent, "the writer never finished a chunk"
    assert summary.interrupted
    res = open_bag(out)
    assert res.damage == []
    inputs = [t.name for t in open_bag(long_bag).topics]
    assert sum(res.topic(t).message_count for t in inputs) == summary.messages_read
    meta = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts = {
        t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]
    }
    for name, n in counts.items():
        assert n == res.topic(name).message_count, (name, n)
    assert meta["message_count"] == sum(counts.values())
