"""``pitchstab_ros.ros.process.run``: an exception out of the executor's spin at a signal.

A SIGINT under load (seen in the soak test, round 6): rclpy's EventsExecutor raised
``RuntimeError: Unable to convert call argument '0' to Python object`` out of spin before rclpy's
signal handler thread had shut the context down, so ``run`` took it for a failure (exit 1 with a
traceback) instead of the shutdown that was asked for. ``run`` now waits (bounded) for the
context to go down before it calls an exception a failure.

Each case runs ``run`` in a child process (it initializes rclpy's default context) with an
executor whose spin raises that RuntimeError: once with the context shut down by another thread
after the exception (as the signal handler's thread does) — status 0, no traceback; once with
no shutdown at all — the exception still comes out (status 1, its traceback).
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.timeout(120)]

CHILD = r"""
import sys, threading, time
import rclpy
from pitchstab_ros.ros import process

SHUT_DOWN_LATER = sys.argv[1] == "shutdown"
process.SIGNAL_SHUTDOWN_WAIT_S = 60.0 if SHUT_DOWN_LATER else 0.5


# The context goes down only once run() is waiting for it (its first sleep in that wait): the
# order a loaded machine can give, made certain here.
waiting = threading.Event()


class _Time:
    monotonic = staticmethod(time.monotonic)

    @staticmethod
    def sleep(s):
        waiting.set()
        time.sleep(s)


process.time = _Time


def shut_down():
    waiting.wait(60.0)
    rclpy.try_shutdown()


class Node:
    finalized = False

    def destroy_node(self):
        pass


class Executor:
    def __init__(self):
        self.context = rclpy.get_default_context()

    def add_node(self, node):
        pass

    def spin_until_future_complete(self, future, timeout_sec=None):
        if SHUT_DOWN_LATER:
            threading.Thread(target=shut_down, daemon=True).start()
        raise RuntimeError("Unable to convert call argument '0' to Python object")

    def shutdown(self, timeout_sec=None):
        pass


process._make_executor = Executor
sys.exit(process.run(["pitchstab_monitor"], lambda managed, files_error: Node()))
"""


def _run(mode: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", CHILD, mode],
        check=False,
        capture_output=True,
        text=True,
        timeout=90,
        env=os.environ.copy(),
    )


def test_an_exception_out_of_spin_while_a_signal_shuts_the_context_down_exits_0():
    r = _run("shutdown")
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr, r.stderr


def test_an_exception_out_of_spin_without_a_shutdown_is_a_failure():
    r = _run("no-shutdown")
    assert r.returncode == 1, (r.returncode, r.stderr)
    assert "Unable to convert call argument" in r.stderr, r.stderr
