"""The demo's child processes: the simulator and the monitor node, with their logs."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pitchstab_ros import paths

from .scenario import START_TIMEOUT_S, DemoScenario


def _die_with_parent() -> None:  # pragma: no cover - runs in the forked child
    """Linux: the child gets SIGTERM if the demo dies (even by SIGKILL), so none is orphaned."""
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


@dataclass
class Child:
    """A child process with its output in a log file."""

    name: str
    cmd: list[str]
    log_path: Path
    proc: subprocess.Popen[bytes] | None = None
    _log: Any = None

    def start(self, env: dict[str, str]) -> None:
        """Start it (``sys.executable -m ...``), stdout and stderr into ``log_path``."""
        self._log = self.log_path.open("wb")
        self.proc = subprocess.Popen(
            self.cmd,
            stdin=subprocess.DEVNULL,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            env=env,
            start_new_session=True,  # Ctrl-C reaches the demo only; it stops the children in order
            preexec_fn=_die_with_parent if sys.platform == "linux" else None,  # noqa: PLW1509
        )

    def poll(self) -> int | None:
        """Exit code, or None while running (or never started)."""
        return None if self.proc is None else self.proc.poll()

    def last_line(self) -> str:
        """The last non-empty line of its output (the one-line reason of a failure)."""
        tail = self.tail(5).strip().splitlines()
        return tail[-1].strip() if tail else "no output"

    def tail(self, lines: int = 15) -> str:
        """The last ``lines`` lines of its output."""
        try:
            text = self.log_path.read_text(errors="replace")
        except OSError:
            return ""
        return "\n".join(text.rstrip().splitlines()[-lines:])

    def stop(self, timeout_s: float = 5.0) -> int | None:
        """SIGINT, wait up to ``timeout_s``, then kill. Returns the exit code."""
        p = self.proc
        if p is not None and p.poll() is None:
            try:
                p.send_signal(signal.SIGINT)
                p.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=timeout_s)
        if self._log is not None:
            self._log.close()
            self._log = None
        return None if p is None else p.returncode


def child_env() -> dict[str, str]:
    """The demo's environment (inherited, LD_LIBRARY_PATH included) confined to one host/domain."""
    env = dict(os.environ)
    env.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault("PYTHONUNBUFFERED", "1")
    return env


def monitor_command(sc: DemoScenario) -> list[str]:
    """``python -m pitchstab_ros.ros.node`` with the default and the vehicle params, sim time."""
    return [
        sys.executable,
        "-m",
        "pitchstab_ros.ros.node",
        "--ros-args",
        "--params-file",
        str(paths.config_file("pitchstab.yaml")),
        "--params-file",
        str(sc.vehicle_params),
        "-p",
        "use_sim_time:=true",
    ]


def sim_command(sc: DemoScenario, rate_factor: float, bag: Path, subscribers: int) -> list[str]:
    """``python -m pitchstab_ros.sim.cli --scenario ... --rate-factor ... --record BAG``: it
    starts when ``subscribers`` nodes (the monitor, the demo) listen to velocity and /clock."""
    return [
        sys.executable,
        "-m",
        "pitchstab_ros.sim.cli",
        "--scenario",
        str(sc.path),
        "--rate-factor",
        f"{rate_factor:g}",
        "--record",
        str(bag),
        "--overwrite",
        "--wait-for-subscribers",
        str(subscribers),
        "--wait-timeout",
        f"{START_TIMEOUT_S:g}",
    ]
