"""The ``pitchstab_monitor`` process: arguments, the executor, spinning and an orderly shutdown.

``pitchstab_monitor [--managed] --ros-args ...`` runs :class:`.node.PitchstabMonitor` (the default)
or, with ``--managed``, the lifecycle node :class:`.managed.ManagedMonitor`, in the same executor
and with the same exit statuses (docs/interface.md, "Exit status"). A managed node's process ends,
with status 0, when its ``shutdown`` transition has run.
"""

from __future__ import annotations

import contextlib
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.task import Future

from pitchstab_ros.monitor import ConfigError, InputError, load_params_files
from pitchstab_ros.text import first_line

from .params import (
    NODE_NAME,
    check_ros_types,
    monitor_values,
    node_name_from_args,
    params_files_from_args,
    validate_values,
)

__all__ = ["EXECUTOR_NAME", "MANAGED_OPTION", "StartupError", "run", "spin_until_shutdown"]

EXECUTOR_NAME = "EventsExecutor"
MANAGED_OPTION = "--managed"
_EXIT_CONFIG = 2
#: How long an exception out of spin waits for a signal's shutdown of the context (s).
SIGNAL_SHUTDOWN_WAIT_S = 10.0


class StartupError(RuntimeError):
    """The node cannot start with this configuration (the message is the one line to print)."""


def spin_until_shutdown(
    executor: Any, slice_s: float = 1.0, done: Callable[[], bool] | None = None
) -> None:
    """Spin ``executor`` until the context shuts down (raises ExternalShutdownException or
    KeyboardInterrupt then, as ``Executor.spin`` does), or until ``done()`` is true.

    Spins in slices of ``slice_s`` seconds with ``spin_until_future_complete`` on a future that
    never completes: the EventsExecutor of rclpy 7.1.x busy-waits without dispatching anything
    in its argument-less ``spin()``, while its timed calls dispatch every pending callback.
    """
    never = Future()
    context = executor.context
    while context.ok() and not (done is not None and done()):
        executor.spin_until_future_complete(never, timeout_sec=slice_s)


def _make_executor() -> Any:
    from rclpy.experimental import EventsExecutor

    return EventsExecutor()


def _precheck_params_files(args: Sequence[str]) -> None:
    """Validate the ``--params-file`` files before rclpy parses them (a message naming the key
    instead of rcl's parser error); raises ConfigError or InputError."""
    files = params_files_from_args(args)
    if files:
        values = monitor_values(load_params_files(files, node_name_from_args(args)))
        check_ros_types(values)
        validate_values(values)


def is_managed(args: Sequence[str]) -> bool:
    """True when ``--managed`` is among the non-ROS arguments (outside ``--ros-args ... --``),
    found without parsing the ROS arguments (rcl's parser reads the params files)."""
    in_ros = False
    for tok in args:
        if tok == "--ros-args":
            in_ros = True
        elif tok == "--" and in_ros:
            in_ros = False
        elif tok == MANAGED_OPTION and not in_ros:
            return True
    return False


def run(args: Sequence[str] | None, make_node: Callable[[bool, Exception | None], Any]) -> int:
    """Run the console script ``pitchstab_monitor``: ``make_node(managed, files_error)`` makes
    the node (``files_error``: what the check of the params files found, for a managed node's
    ``configure``). Returns the exit status: 0 after a clean shutdown (SIGINT, SIGTERM; with
    ``--managed`` also the ``shutdown`` transition), 2 for a bad configuration (one line on
    stderr; a managed node fails ``configure`` instead and keeps running), 1 for anything
    else."""
    argv = list(sys.argv if args is None else args)
    managed = is_managed(argv)
    files_error: Exception | None = None
    try:
        _precheck_params_files(argv)
    except (ConfigError, InputError) as exc:
        if not managed:
            print(f"{NODE_NAME}: {first_line(exc)}", file=sys.stderr)
            return _EXIT_CONFIG
        files_error = exc  # the managed node's configure fails with it
    try:
        rclpy.init(args=argv)
    except _rclpy.RCLError as exc:
        print(f"{NODE_NAME}: bad ROS arguments: {first_line(exc)}", file=sys.stderr)
        return _EXIT_CONFIG
    node: Any = None
    executor: Any = None
    status = 0
    try:
        node = make_node(managed, files_error)
        executor = _make_executor()
        executor.add_node(node)
        spin_until_shutdown(executor, done=lambda: getattr(node, "finalized", False))
    except StartupError as exc:
        print(f"{NODE_NAME}: {first_line(exc)}", file=sys.stderr)
        status = _EXIT_CONFIG
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # A signal shuts the context down while the executor or a callback is mid-call: rclpy
        # then raises from inside spin (seen: RuntimeError "Unable to convert call argument" from
        # the EventsExecutor's binding, under an input overload and at a SIGINT under load).
        # That is the shutdown that was asked for, not a failure. rclpy shuts the context down
        # from its signal handler's own thread, so the exception may come first: wait for it.
        if not _context_goes_down(SIGNAL_SHUTDOWN_WAIT_S):
            raise
    finally:
        _shut_down(executor, node)
    return status


def _context_goes_down(timeout_s: float) -> bool:
    """True once rclpy's default context is shut down, within ``timeout_s`` seconds (a bound
    that only a real failure, with no signal behind it, waits out)."""
    deadline = time.monotonic() + timeout_s
    while rclpy.ok():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.01)
    return True


def _shut_down(executor: Any, node: Any) -> None:
    """Stop the executor before the node goes (it may still hold queued events of the node's
    subscriptions and timer: an overload leaves thousands), then the context."""
    if executor is not None:
        with contextlib.suppress(Exception):
            executor.shutdown(timeout_sec=5.0)
    if node is not None:
        try:
            node.destroy_node()
        except Exception:
            if rclpy.ok():  # a failure of its own, not the shut-down context's
                raise
    rclpy.try_shutdown()
