"""Harness of the node tests: the monitor in its own process, a probe node in the test process.

No mocks: :class:`NodeProcess` starts ``pitchstab_monitor`` (the console script when installed,
else ``python -m pitchstab_ros.ros.node``) with a params file, inheriting the environment that
test/conftest.py confined to this run (ROS_DOMAIN_ID, LOCALHOST discovery, ROS_LOG_DIR).
:class:`Probe` is an rclpy node in its own context that publishes ``/clock`` and telemetry,
subscribes the outputs and calls the parameter services. Every wait is on a condition with a
timeout (matched endpoints, received messages, futures), never a fixed sleep.
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import rclpy
import yaml
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from pitchstab_ros.monitor import OUTPUT_TOPICS
from pitchstab_ros.ros.qos import RECORDER_QOS, output_qos

REPO = Path(__file__).resolve().parents[2]
CONFIG = REPO / "config"

RELIABLE_DEEP = RECORDER_QOS  # reliable, keep last 1000, volatile
LATCHED = output_qos(OUTPUT_TOPICS["warning"])  # reliable, keep last 1, transient local


def monitor_command() -> list[str]:
    """The command that starts the node: the console script next to this interpreter if it is
    installed, else the module."""
    script = Path(sys.executable).with_name("pitchstab_monitor")
    if script.exists():
        return [str(script)]
    found = shutil.which("pitchstab_monitor")
    if found and Path(found).resolve().parent == Path(sys.executable).resolve().parent:
        return [found]
    return [sys.executable, "-m", "pitchstab_ros.ros.node"]


def _nest(flat: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in flat.items():
        parts = (
            key.split(".")
            if not key.startswith("qos_overrides.")
            else ["qos_overrides", *key[len("qos_overrides.") :].rsplit(".", 2)]
        )
        d = out
        for p in parts[:-1]:
            d = d.setdefault(p, {})
        d[parts[-1]] = value
    return out


def write_params(path: Path, flat: dict[str, Any], top: str = "/**") -> Path:
    """Write flat dotted parameters as a ROS 2 params file (doubles keep their decimal point)."""
    path.write_text(yaml.safe_dump({top: {"ros__parameters": _nest(flat)}}, sort_keys=False))
    return path


def reliable_input_overrides(namespace: str, inputs: Iterable[str]) -> dict[str, Any]:
    """qos_overrides that make the inputs reliable with a deep queue (lockstep driving)."""
    out: dict[str, Any] = {}
    for name in inputs:
        topic = f"/{namespace}/{name}" if namespace else f"/{name}"
        out[f"qos_overrides.{topic}.subscription.reliability"] = "reliable"
        out[f"qos_overrides.{topic}.subscription.depth"] = 1000
    return out


class NodeProcess:
    """``pitchstab_monitor`` in a child process, named ``name`` in namespace ``namespace``."""

    def __init__(
        self,
        name: str,
        namespace: str,
        params_files: Iterable[Path | str],
        log_path: Path,
        extra_args: Iterable[str] = (),
    ) -> None:
        self.name = name
        self.namespace = namespace
        cmd = [*monitor_command(), "--ros-args", "-r", f"__node:={name}"]
        if namespace:
            cmd += ["-r", f"__ns:=/{namespace}"]
        for f in params_files:
            cmd += ["--params-file", str(f)]
        cmd += list(extra_args)
        self.cmd = cmd
        self.log_path = log_path
        self._log = open(log_path, "w")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(
            cmd, stdout=self._log, stderr=subprocess.STDOUT, env=os.environ.copy(), cwd=REPO
        )

    @property
    def status_name(self) -> str:
        """The node part of its /diagnostics and ~/warning status names (``ns/name``; the bare
        name in the root namespace)."""
        return f"{self.namespace}/{self.name}" if self.namespace else self.name

    @property
    def fqn(self) -> str:
        return f"/{self.namespace}/{self.name}" if self.namespace else f"/{self.name}"

    def topic(self, relative: str) -> str:
        """Resolved name of an input (``velocity``) or output (``~/warning``) topic."""
        if relative.startswith("~/"):
            return f"{self.fqn}/{relative[2:]}"
        return f"/{self.namespace}/{relative}" if self.namespace else f"/{relative}"

    def alive(self) -> bool:
        return self.proc.poll() is None

    def log(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors="replace")

    def stop(self, sig: int = signal.SIGINT, timeout: float = 15.0) -> int:
        """Send ``sig`` and wait for the exit status (kill after ``timeout``)."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5.0)
        self._log.close()
        return self.proc.returncode


class Probe:
    """The test side: an rclpy node in its own context, spun by the test thread."""

    def __init__(self, name: str = "pitchstab_probe") -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread: threading.Thread | None = None
        self._ready: set[Any] = set()  # clients whose server has answered them (ready())

    def spin_in_background(self) -> None:
        """Spin in a thread of its own from now on, as a ground tool does: what this probe
        receives, and when, does not depend on what the test thread is busy with (publishing a
        flood, say). Its callbacks then run in that thread; the test thread only reads what they
        appended (and must not spin this probe)."""
        self._thread = threading.Thread(target=self._spin, name=f"{self.node.get_name()} spin")
        self._thread.start()

    def _spin(self) -> None:
        with contextlib.suppress(ExternalShutdownException):
            self.executor.spin()

    def wait_until(self, pred: Callable[[], bool], timeout: float) -> bool:
        """Wait (without spinning) until ``pred()`` is true, for a probe spun in the background."""
        deadline = time.monotonic() + timeout
        while not pred():
            if time.monotonic() > deadline:
                return False
            time.sleep(0.02)
        return True

    def close(self) -> None:
        self.executor.shutdown()
        if self._thread is not None:
            self._thread.join(10.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def spin_once(self, timeout: float = 0.0) -> None:
        self.executor.spin_once(timeout_sec=timeout)

    def spin_until(self, pred: Callable[[], bool], timeout: float) -> bool:
        """Spin until ``pred()`` is true (True) or ``timeout`` seconds pass (False)."""
        deadline = time.monotonic() + timeout
        while not pred():
            left = deadline - time.monotonic()
            if left <= 0.0:
                return False
            self.executor.spin_once(timeout_sec=min(0.05, left))
        return True

    def call(self, client: Any, request: Any, timeout: float = 10.0) -> Any:
        """Call a service and return the response (fails the test on a timeout).

        The first call of a client waits until the server answers it (:meth:`ready`), so the
        request itself is sent once, to a server that can reply."""
        self.ready(client, timeout)
        future = client.call_async(request)
        assert self._wait_future(future, timeout), (
            f"service {client.srv_name} did not answer within {timeout} s"
        )
        return future.result()

    def ready(self, client: Any, timeout: float = 60.0) -> None:
        """Wait until ``client``'s server answers it, with a request of no effect (see
        :func:`harmless_request`) sent again every ``RESEND_S`` until a reply comes.

        ``wait_for_service`` sees only the client's side matched. Fast DDS's server drops a
        reply ("client will not receive response", a RuntimeWarning in the server) when its
        reply writer has not yet matched the client's reply reader 100 ms after the request
        came: under load the first request of a new client can go unanswered for good. A
        reply is the only sign the client has of the server's side; re-sending a request of
        no effect until one comes makes the outcome independent of which side discovers the
        other first."""
        if client in self._ready:
            return
        assert client.wait_for_service(timeout_sec=timeout), f"service {client.srv_name} absent"
        request = harmless_request(client.srv_type)
        deadline = time.monotonic() + timeout
        futures = []
        while not any(f.done() for f in futures):
            left = deadline - time.monotonic()
            assert left > 0.0, f"service {client.srv_name} answered nothing within {timeout} s"
            futures.append(client.call_async(request))
            self._wait_future(futures[-1], min(RESEND_S, left))
        for f in futures:
            if not f.done():
                client.remove_pending_request(f)
        self._ready.add(client)

    def _wait_future(self, future: Any, timeout: float) -> bool:
        if self._thread is not None:  # spun in the background: only wait
            return self.wait_until(future.done, timeout)
        self.executor.spin_until_future_complete(future, timeout_sec=timeout)
        return future.done()


RESEND_S = 2.0  # how often ready() sends its request of no effect again (not a verdict's bound)


def harmless_request(srv_type: Any) -> Any:
    """A request of ``srv_type`` that changes nothing in the server: the lifecycle queries, a
    transition by a label no state machine has (refused, success false, nothing logged), the
    parameter services with no parameters. Other service types (``~/reset``) have none: their
    tests order their endpoints instead (see test_node_reset)."""
    from lifecycle_msgs import srv as lifecycle
    from lifecycle_msgs.msg import Transition
    from rcl_interfaces import srv as parameters

    if srv_type is lifecycle.ChangeState:
        return srv_type.Request(transition=Transition(label="pitchstab_test_no_such_transition"))
    harmless = (
        lifecycle.GetState,
        lifecycle.GetAvailableStates,
        parameters.DescribeParameters,
        parameters.GetParameters,
        parameters.GetParameterTypes,
        parameters.ListParameters,
        parameters.SetParameters,
        parameters.SetParametersAtomically,
    )
    assert srv_type in harmless, f"no request of no effect known for {srv_type.__name__}"
    return srv_type.Request()


def stamp_ns(t_ns: int) -> Any:
    """builtin_interfaces/Time of an integer nanosecond time."""
    from builtin_interfaces.msg import Time

    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


def key_values(status: Any) -> dict[str, str]:
    """The key-values of a DiagnosticStatus as a dict."""
    return {kv.key: kv.value for kv in status.values}


def as_float(s: str) -> float:
    try:
        return float(s)
    except ValueError:
        return math.nan
