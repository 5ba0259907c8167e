"""The campaign against a scheduler started separately (``dask scheduler`` and ``dask worker``
processes on loopback), and the one-line errors of the command."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from campaign_helpers import REPO, SMALL, comparable, damaged_copy, run_cli

from pitchstab_ros.replay import ReplayOptions, replay_bag

DASK = Path(sys.executable).with_name("dask")


def _start(args: list[str], log: Path) -> subprocess.Popen[bytes]:
    with log.open("wb") as fh:
        return subprocess.Popen(args, stdout=fh, stderr=subprocess.STDOUT, start_new_session=True)


@pytest.fixture(scope="module")
def scheduler(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """The address of a ``dask scheduler`` on 127.0.0.1 (a free port) with two ``dask worker``
    processes of one thread, once they have registered."""
    from distributed import Client

    tmp = tmp_path_factory.mktemp("dask")
    info = tmp / "scheduler.json"
    procs = [
        _start(
            [
                str(DASK),
                "scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                "0",
                "--no-dashboard",
                "--scheduler-file",
                str(info),
            ],
            tmp / "scheduler.log",
        ),
    ]
    try:
        deadline = time.monotonic() + 120.0  # only catches a hang
        while not info.is_file():
            assert procs[0].poll() is None, (tmp / "scheduler.log").read_text()
            assert time.monotonic() < deadline, "no scheduler file within 120 s"
            time.sleep(0.05)
        procs.append(
            _start(
                [
                    str(DASK),
                    "worker",
                    "--scheduler-file",
                    str(info),
                    "--nworkers",
                    "2",
                    "--nthreads",
                    "1",
                    "--no-dashboard",
                    "--local-directory",
                    str(tmp),
                ],
                tmp / "worker.log",
            )
        )
        address = json.loads(info.read_text())["address"]
        with Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=120)
        yield address
    finally:
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=30)


@pytest.mark.slow
def test_a_campaign_on_a_separate_scheduler(scheduler: str, tmp_path: Path) -> None:
    damaged = damaged_copy(SMALL, tmp_path / "damaged")
    flights = [SMALL, REPO / "bags" / "slender_reentry", damaged]
    out = tmp_path / "out"
    proc = run_cli(
        *(str(b) for b in flights),
        "-o",
        str(out),
        "--scheduler",
        scheduler,
        "--no-bags",
        "--no-reports",
    )
    assert proc.returncode == 0, proc.stderr
    assert f"bags on {scheduler}" in proc.stderr
    assert not (out / "bags").exists() and not (out / "reports").exists()
    for bag in flights:
        result = json.loads((out / "results" / f"{bag.name}.json").read_text())
        expected = replay_bag(bag, ReplayOptions(write_output=False)).to_json()
        assert comparable(result["summary"]) == comparable(expected), bag.name
    lines = (out / "campaign.csv").read_text().splitlines()
    assert len(lines) == 1 + len(flights)
    assert ",damaged," in lines[3]


def _one_line_error(proc: subprocess.CompletedProcess[str], *words: str) -> None:
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pitchstab_campaign: error: "), proc.stderr
    for w in words:
        assert w in lines[0], proc.stderr


def test_no_bags_found(tmp_path: Path) -> None:
    (tmp_path / "empty").mkdir()
    _one_line_error(run_cli(str(tmp_path / "empty"), "-o", str(tmp_path / "o")), "no bags found")
    _one_line_error(run_cli(str(tmp_path / "nothing"), "-o", str(tmp_path / "o")), "no such bag")


def test_out_not_writable(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("")
    out = tmp_path / "file" / "out"  # under a regular file: cannot be made (even as root)
    _one_line_error(run_cli(str(SMALL), "-o", str(out)), "not writable", str(out))


def test_bad_params(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters:\n    warnings:\n      hold_s: -1.0\n")
    _one_line_error(
        run_cli(str(SMALL), "-o", str(tmp_path / "o"), "--params", str(bad)), "--params", "hold_s"
    )


@pytest.mark.parametrize("address", ["nonsense://nowhere", "tcp://127.0.0.1:{port}"])
def test_bad_scheduler_address(tmp_path: Path, address: str) -> None:
    # The port stays bound (not listening) while the command runs: nobody listens there, and no
    # other process (a Dask worker of this module's cluster, say) can take it meanwhile.
    with socket.socket() as held:
        held.bind(("127.0.0.1", 0))
        address = address.format(port=held.getsockname()[1])
        _one_line_error(
            run_cli(str(SMALL), "-o", str(tmp_path / "o"), "--scheduler", address),
            f"--scheduler {address}",
        )
