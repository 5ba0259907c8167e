"""``pitchstab_monitor``: the live pitch-stability monitor node (the rclpy shell of the monitor).

Subscribes the telemetry inputs, feeds them to :class:`pitchstab_ros.monitor.Monitor` and
publishes its assessments, to the interface of docs/interface.md:

- inputs ``velocity``, ``altitude``, ``density``, ``pressure``, ``temperature``, ``thrust``,
  ``alpha``, ``pitch_rate`` (relative names, remappable), sensor-data QoS overridable by
  ``qos_overrides``, the message type of each chosen by the read-only parameter
  ``inputs.<name>.type``;
- outputs ``~/warning`` (latched DiagnosticStatus), ``~/coefficients``, ``~/forecast``,
  ``~/envelope``, and ``/diagnostics`` at 1 Hz of the node clock (a status per input, the
  stability status, the node's own status, and ``input types``: publishers of another
  type on an input topic, which DDS never delivers, see :mod:`.topic_check`);
- the service ``~/reset`` (std_srvs/Trigger): a new flight without a restart (:meth:`Monitor.reset`
  at the node clock's now; STALE ``reset`` on ``~/warning`` at once);
- every parameter of :data:`pitchstab_ros.monitor.PARAMETERS`, validated as a whole by the
  set-parameters callback (a rejected set keeps the old values and says why; an accepted one
  takes effect at once).

Stamped inputs are timed by ``header.stamp``, ``std_msgs/Float64`` by the node clock on arrival
(sim time when ``use_sim_time`` is true). No callback lets an exception into the executor: bad
data is judged and counted by the monitor, anything else is logged and counted in the node's
diagnostics status.

Outputs: the warning is published in the callback that completes the tick, first; the tick's
``~/coefficients``, ``~/forecast``, ``~/envelope`` and ``~/identification`` (encoded there, as
CDR) are written by the output thread of :mod:`.output_thread`, which releases the GIL while
Fast DDS writes, so that the next input callback is not held up (``output_thread`` and
``output_ticks_dropped`` in the node status; ``PITCHSTAB_OUTPUT_THREAD=0``: all in the callback).

Executor: ``rclpy.experimental.EventsExecutor``. On this rclpy (Jazzy 7.1.x wheels) its
argument-less ``spin()`` busy-waits and dispatches nothing, while its timed calls work, so the
node spins it in one-second slices (:func:`spin_until_shutdown`).

Run: ``pitchstab_monitor [--managed] --ros-args --params-file config/pitchstab.yaml
--params-file config/vehicles/reentry_probe.yaml [-p use_sim_time:=true]``; ``--managed`` runs
the lifecycle node of :mod:`.managed` instead, which builds and releases the same entities
(:meth:`PitchstabMonitor._build`, :meth:`PitchstabMonitor._release`) in its transitions.
"""

from __future__ import annotations

import math
import sys
import time
import traceback
from collections import deque
from collections.abc import Callable, Sequence
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from pitchstab_ros.encode import AssessmentEncoder, encode_multiarray
from pitchstab_ros.monitor import (
    INPUT_NAMES,
    OUTPUT_TOPICS,
    Assessment,
    ConfigError,
    InputError,
    Level,
    Monitor,
    MonitorConfig,
    Signal,
    StatusFields,
    WarningGate,
    diagnostic_statuses,
    multiarray_fields,
    sample_from_message,
    stamp_to_seconds,
    warning_status,
)
from pitchstab_ros.monitor.cdr_inputs import cdr_sample, float64_value
from pitchstab_ros.monitor.outputs import status_prefix, vehicle_id
from pitchstab_ros.physics import native
from pitchstab_ros.text import first_line

from .convert import diagnostic_array, import_message, time_msg
from .managed import ManagedShell
from .output_thread import OutputThread, rcl_publish_function
from .params import (
    NODE_NAME,
    check_ros_types,
    declare_parameters,
    monitor_values,
    named_refusal,
    node_overrides,
    validate_values,
)
from .process import EXECUTOR_NAME, StartupError, run, spin_until_shutdown
from .qos import INPUT_QOS, input_qos_overriding, output_qos
from .topic_check import InputTypeCheck

__all__ = [
    "EXECUTOR_NAME",
    "ManagedMonitor",
    "PitchstabMonitor",
    "StartupError",
    "main",
    "spin_until_shutdown",
]

_F64 = "std_msgs/msg/Float64"
_DIAGNOSTICS_PERIOD_S = 1.0  # s of the node clock
_POLL_PERIOD_S = 0.02  # s of the steady clock
_WARNING_PERIOD_S = 1.0
_LOG_THROTTLE_S = 5.0
_OUTPUT_QUEUE_TICKS = 64  # ticks of bulk outputs that may wait for the output thread
_OUTPUT_CLOSE_S = 5.0  # s the output thread may take to write what waits, at release


class PitchstabMonitor(Node):
    """The monitor node. Wires parameters, subscriptions, publishers and the diagnostics timer.

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``parameter_overrides``, ...).

    Raises
    ------
    StartupError
        A parameter of the start-up set is bad (names the key), an input type is not accepted
        (names the input, the type and the accepted types), or a message package is missing.
    """

    def __init__(self, node_name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self._build(self._declare_parameters())
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self._latch_first_status()

    # ------------------------------------------------------------------ build and release
    def _build(self, config: MonitorConfig) -> None:
        """Create the monitor for ``config`` and every entity of the node: the output
        publishers (:meth:`_publisher`), the input subscriptions, the input type check, the
        ``~/reset`` service and the 50 Hz poll. Undone by :meth:`_release`.

        Raises
        ------
        StartupError
            A message package of an input type is missing.
        """
        self._config = config
        self._status_name = status_prefix(self.get_name(), self.get_namespace())
        self._hardware_id = vehicle_id(config.vehicle_name, self.get_namespace())
        self._monitor = Monitor(config)
        self._gate = WarningGate(_WARNING_PERIOD_S)

        # Counters for the node's own diagnostics status.
        self._received = dict.fromkeys(INPUT_NAMES, 0)
        self._undecodable = dict.fromkeys(INPUT_NAMES, 0)  # payloads that are not valid CDR
        self._failures: dict[str, int] = {}
        self._failures_reported = 0
        self._params_accepted = 0
        self._params_rejected = 0
        self._ticks = 0
        self._warnings = 0
        # Processing time of the callbacks that completed ticks (s): to the warning, and in all.
        self._to_warning: deque[float] = deque(maxlen=512)
        self._tick_callback: deque[float] = deque(maxlen=512)
        self._encoder = AssessmentEncoder()  # CDR bytes, as the replay writes them
        self._last_warning: bytes | None = None  # CDR
        self._last_warning_time = -math.inf

        self._input_types: dict[str, str] = {}
        classes: dict[str, type] = {}
        for input_name in INPUT_NAMES:
            msgtype = config.input_type(input_name)
            try:
                classes[input_name] = import_message(msgtype)
            except ValueError as exc:
                raise StartupError(f"input {input_name!r}: {exc}") from exc
            self._input_types[input_name] = msgtype

        self._pub_warning = self._publisher("warning", DiagnosticStatus)
        self._pub_coefficients = self._publisher("coefficients", Float64MultiArray)
        self._pub_forecast = self._publisher("forecast", Float64MultiArray)
        self._pub_envelope = self._publisher("envelope", JointTrajectory)
        self._pub_diagnostics = self._publisher("diagnostics", DiagnosticArray)
        self._pub_identification = self._publisher("identification", Float64MultiArray)
        # The bulk outputs from one thread (the warning stays in the callback, first).
        publish = rcl_publish_function()
        self._outputs = (
            None
            if publish is None
            else OutputThread(
                publish, self._output_failed, _OUTPUT_QUEUE_TICKS, self._tick_published
            )
        )
        # Raw: the node decodes the CDR itself, so that a payload that does not decode is
        # counted (``undecodable.<input>``) instead of failing inside the rmw's take.
        self._subscriptions_built = [
            self.create_subscription(
                cls,
                input_name,
                self._input_callback(input_name, self._input_types[input_name], cls),
                INPUT_QOS,
                qos_overriding_options=input_qos_overriding(),
                raw=True,
            )
            for input_name, cls in classes.items()
        ]

        # Publishers of another type on an input topic are never delivered: find and report them.
        self._type_check = InputTypeCheck(self, self._input_types, on_error=self._failed)
        self._reset_service = self.create_service(Trigger, "~/reset", self._on_reset)
        # A steady-clock poll that runs the 1 Hz work per second of the node clock (sim time when
        # use_sim_time): the EventsExecutor stops serving sim-time timers once its input queues
        # overflow (ros2/rclcpp#2457), and a steady timer keeps /diagnostics, STALE and the
        # warning repeat alive. 50 Hz polling keeps 1 Hz of sim time up to 50x real time.
        self._timer_last = -math.inf
        self._poll_due = 0.0  # perf_counter time of the next poll
        self._timer = self.create_timer(
            _POLL_PERIOD_S, self._on_poll, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )

    def _release(self) -> None:
        """Destroy what :meth:`_build` created (the parameters and their callbacks stay)."""
        for sub in self._subscriptions_built:
            self.destroy_subscription(sub)
        self._subscriptions_built = []
        self.destroy_timer(self._timer)
        self._type_check.close()
        self.destroy_service(self._reset_service)
        self._finish_outputs(close=True)  # what waits is written before the publishers go
        for pub in (
            self._pub_warning,
            self._pub_coefficients,
            self._pub_forecast,
            self._pub_envelope,
            self._pub_diagnostics,
            self._pub_identification,
        ):
            self._destroy_publisher(pub)
        self._last_warning = None

    def _finish_outputs(self, close: bool = False) -> None:
        """Wait until the output thread has written every queued tick; with ``close``, stop it
        too (before its publishers go)."""
        outputs = getattr(self, "_outputs", None)
        if outputs is None:
            return
        if close:
            self._outputs = None
        if not (outputs.close if close else outputs.drain)(_OUTPUT_CLOSE_S):
            self.get_logger().error(
                f"the output thread did not {'stop' if close else 'write what waits'} within "
                f"{_OUTPUT_CLOSE_S:g} s ({outputs.waiting} ticks unwritten)"
            )

    def destroy_node(self) -> None:
        """Stop the output thread, then destroy the node."""
        self._finish_outputs(close=True)
        super().destroy_node()

    def _latch_first_status(self) -> None:
        """Latch a first status, so that a ground tool sees the monitor before the first tick."""
        self._publish_warning_fields(
            warning_status(
                Assessment(
                    self._now(),
                    Level.STALE,
                    "stale_input",
                    "No assessment yet: waiting for the inputs "
                    f"({', '.join(self._monitor.required_inputs)}).",
                ),
                self._status_name,
                self._hardware_id,
            )
        )
        inputs = ", ".join(f"{n} ({t})" for n, t in self._input_types.items())
        self.get_logger().info(
            f"monitoring vehicle {self._config.vehicle_name!r}; inputs {inputs}; required "
            f"{', '.join(self._monitor.required_inputs)}; executor {EXECUTOR_NAME}"
        )

    # ------------------------------------------------------------------ set-up
    def _publisher(self, key: str, msg_type: type):
        """The publisher of output ``key``; it is given the encoders' CDR ``bytes``."""
        topic = OUTPUT_TOPICS[key]
        return self.create_publisher(msg_type, topic.name, output_qos(topic))

    def _destroy_publisher(self, publisher: Any) -> None:
        """Destroy a publisher made by :meth:`_publisher`."""
        self.destroy_publisher(publisher)

    def _declare_parameters(self) -> MonitorConfig:
        """Declare every monitor parameter with its descriptor; validate the start-up set.

        The overrides (params files, ``-p``) are checked first, so that a bad or unknown key
        fails with the monitor's reason rather than rclpy's."""
        overrides = node_overrides(self)
        try:
            check_ros_types(overrides)
            validate_values(overrides)
            return validate_values(declare_parameters(self))
        except InputError as exc:
            raise StartupError(str(exc)) from exc
        except ConfigError as exc:
            raise StartupError(f"parameter {exc}") from exc

    # ------------------------------------------------------------------ callbacks
    def _input_callback(self, input_name: str, msgtype: str, cls: type) -> Callable[[bytes], None]:
        clock = self.get_clock()
        stamped = msgtype != _F64
        signal = Signal(input_name)
        received = self._received
        undecodable = self._undecodable
        perf = time.perf_counter

        def on_message(data: bytes) -> None:
            t0 = perf()
            try:
                # Read from the CDR where the layout allows (monitor.cdr_inputs, tested against
                # rclpy's deserialization: a tenth of its cost), else decoded by rclpy.
                sample = cdr_sample(input_name, msgtype, data) if stamped else None
                value = None if stamped else float64_value(data)
                try:
                    msg = None
                    if sample is None and value is None:
                        msg = deserialize_message(data, cls)
                except Exception:  # not valid CDR for the type (rclpy raises RMWError)
                    undecodable[input_name] += 1
                    self._log_undecodable(input_name, len(data))
                else:
                    received[input_name] += 1
                    t = math.nan if stamped else clock.now().nanoseconds * 1e-9
                    if value is not None:  # a Float64's sample: (receive time, data)
                        out = self._monitor.push_value(signal, t, value)
                    else:
                        if sample is None:
                            sample = sample_from_message(input_name, msgtype, msg, t)
                        out = self._monitor.push(sample)
                    if out:
                        self._publish_assessments(out, t0)
                        self._tick_callback.append(perf() - t0)
            except Exception as exc:  # never into the executor: log and count
                self._failed(f"{input_name} input", exc)
            if t0 >= self._poll_due:  # a burst of inputs never holds the poll back
                self._on_poll()

        return on_message

    def _log_undecodable(self, input_name: str, size: int) -> None:
        self.get_logger().warning(
            f"{input_name}: dropped a {size}-byte payload that is not valid CDR for "
            f"{self._input_types[input_name]} ({self._undecodable[input_name]} so far: "
            f"undecodable.{input_name} in /diagnostics)",
            throttle_duration_sec=_LOG_THROTTLE_S,
        )

    def _on_poll(self) -> None:
        """The 50 Hz poll: from the steady timer, or from an input callback when the timer's
        event is due but queued behind a burst of input events (the EventsExecutor serves its
        events in order), so the periodic work is never more than one poll period and one
        callback late however long the burst."""
        self._poll_due = time.perf_counter() + _POLL_PERIOD_S
        now = self._now()
        if now <= 0.0:  # sim time before the first /clock
            return
        # Every poll: the ticks a silent input holds up are released (STALE) within one poll
        # of inputs.stale_timeout_s, not at the next second.
        try:
            out = self._monitor.advance(now)
            if out:
                self._publish_assessments(out)
        except Exception as exc:
            self._failed("stale check", exc)
        if now - self._timer_last >= _DIAGNOSTICS_PERIOD_S or now < self._timer_last:
            self._timer_last = now
            self._on_timer()

    def _on_timer(self) -> None:
        """The once-a-second work of the node clock: the warning repeat and /diagnostics."""
        try:
            now = self._now()
            if self._last_warning is not None and not (
                0.0 <= now - self._last_warning_time < _WARNING_PERIOD_S - 1e-6
            ):
                self._pub_warning.publish(self._last_warning)
                self._last_warning_time = now
                self._warnings += 1
            statuses = diagnostic_statuses(self._monitor, now, self._status_name)
            statuses.append(self._node_status())
            statuses.append(self._type_check.status(self._status_name))
            self._pub_diagnostics.publish(
                diagnostic_array(statuses, time_msg(now), self._hardware_id)
            )
        except Exception as exc:
            self._failed("diagnostics timer", exc)

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """``~/reset``: forget the flight (samples stamped before the node clock's now are
        stragglers from then on), publish the STALE ``reset`` warning at once, and answer what was
        cleared."""
        try:
            # The node clock as a stamp is read (sec + nanosec), so that a sample stamped at the
            # reset time is on its side of it.
            now = stamp_to_seconds(self.get_clock().now().to_msg())
            a = self._monitor.reset(now, "~/reset service")
            self._gate.should_publish(a)  # the gate's last published level is this one
            self._publish_warning_fields(warning_status(a, self._status_name, self._hardware_id))
            response.success = True
            response.message = a.message
            self.get_logger().info(a.message)
        except Exception as exc:
            self._failed("reset service", exc)
            response.success = False
            response.message = f"reset failed: {first_line(exc)}"
        return response

    def _apply_descriptor(
        self,
        parameter: Parameter,
        descriptor: ParameterDescriptor | None = None,
        check_read_only: bool = True,
    ) -> SetParametersResult:
        """rclpy's check of one value against its descriptor (read-only, type, range), which
        runs before the set-parameters callback: a refusal is made to name the key (rclpy
        7.1's "Wrong parameter type, expected 'Type.DOUBLE' got 'Type.INTEGER'" does not, and
        SetParameters answers by position) and counted with the node's other refusals."""
        result = super()._apply_descriptor(parameter, descriptor, check_read_only)
        if result.successful:
            return result
        if hasattr(self, "_params_rejected"):  # not while the parameters are declared
            self._params_rejected += 1
        return SetParametersResult(successful=False, reason=named_refusal(parameter, result.reason))

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Validate the new set as a whole; reject with the reason, keeping the old values."""
        try:
            values = monitor_values((p.name, p.value) for p in params)
            if values:
                validate_values(values, self._config)
        except (ConfigError, InputError) as exc:
            self._params_rejected += 1
            return SetParametersResult(successful=False, reason=str(exc))
        except Exception as exc:
            self._params_rejected += 1
            self._failed("set-parameters callback", exc)
            return SetParametersResult(successful=False, reason=f"internal error: {exc}")
        return SetParametersResult(successful=True)

    def _on_parameters_set(self, params: list[Parameter]) -> None:
        """Apply an accepted set without a restart."""
        try:
            values = monitor_values((p.name, p.value) for p in params)
            if not values:
                return
            config = validate_values(values, self._config)
            self._config = config
            self._hardware_id = vehicle_id(config.vehicle_name, self.get_namespace())
            self._monitor.reconfigure(config)
            self._params_accepted += 1
            changed = ", ".join(f"{k}={v!r}" for k, v in values.items())
            self.get_logger().info(f"parameters updated: {changed}")
        except Exception as exc:
            self._failed("post-set-parameters callback", exc)

    # ------------------------------------------------------------------ publishing
    def _publish_assessments(self, assessments: Sequence[Assessment], t0: float = math.nan) -> None:
        """Publish the ticks as the encoders' CDR: the warnings first (when the gate says so:
        the urgent ones, of every tick), then each tick's coefficients, forecast, envelope and
        identification (queued for the output thread, when there is one)."""
        name = self._status_name
        enc = self._encoder
        for a in assessments:
            if self._gate.should_publish(a):
                self._publish_warning_fields(warning_status(a, name, self._hardware_id))
                if not math.isnan(t0):
                    self._to_warning.append(time.perf_counter() - t0)
        outputs = self._outputs
        for a in assessments:
            ident = multiarray_fields(a, "identification")  # NaN unless identification.enabled
            batch = (
                (self._pub_coefficients, enc.coefficients(a)),
                (self._pub_forecast, enc.forecast(a)),
                (self._pub_envelope, enc.envelope(a)),
                (self._pub_identification, encode_multiarray(*ident)),
            )
            if outputs is not None:  # written by the output thread, in this order
                outputs.put(batch)
            else:
                for publisher, data in batch:
                    publisher.publish(data)
                self._tick_published()

    def _tick_published(self) -> None:
        self._ticks += 1

    def _output_failed(self, where: str, exc: BaseException) -> None:
        """A write of the output thread failed: counted and logged, unless the context is
        shutting down (a signal: the writes that were queued then cannot go out)."""
        if self.context.ok():
            self._failed(where, exc)

    def _publish_warning_fields(self, fields: StatusFields) -> None:
        msg = self._encoder.status(fields, self._hardware_id)
        self._pub_warning.publish(msg)
        self._last_warning = msg
        self._last_warning_time = self._now()
        self._warnings += 1

    def _node_status(self) -> StatusFields:
        outputs = self._outputs
        failed = sum(self._failures.values())
        new = failed - self._failures_reported
        self._failures_reported = failed
        if new:
            level = Level.WARN
            msg = f"{new} callback failures since the last report ({failed} in all); see the log"
        else:
            level = Level.OK
            msg = f"running, {self._ticks} ticks and {self._warnings} warnings published"
        values = [
            ("executor", EXECUTOR_NAME),
            ("ticks_published", str(self._ticks)),
            ("warnings_published", str(self._warnings)),
            ("callback_failures", str(failed)),
            *((f"callback_failures.{k}", str(v)) for k, v in self._failures.items()),
            *((f"received.{k}", str(v)) for k, v in self._received.items()),
            ("parameter_sets_accepted", str(self._params_accepted)),
            ("parameter_sets_rejected", str(self._params_rejected)),
            ("use_sim_time", str(self.get_parameter("use_sim_time").value).lower()),
            *_timing("warning_latency_ms", self._to_warning),
            *_timing("tick_callback_ms", self._tick_callback),
            *((f"undecodable.{k}", str(v)) for k, v in self._undecodable.items()),
            ("output_thread", "true" if outputs is not None else "false"),
            ("output_ticks_dropped", str(outputs.dropped if outputs is not None else 0)),
            ("native_kernel", native.status()),  # the compiled tick kernel: true / false (why)
        ]
        return StatusFields(level, f"{self._status_name}: node", msg, "", tuple(values))

    # ------------------------------------------------------------------ helpers
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _failed(self, where: str, exc: BaseException) -> None:
        n = self._failures.get(where, 0) + 1
        self._failures[where] = n
        logger = self.get_logger()
        if n == 1:
            logger.error(
                f"{where} failed ({type(exc).__name__}: {exc}); the node keeps running:\n"
                + "".join(traceback.format_exception(exc))
            )
        else:
            logger.error(
                f"{where} failed again ({type(exc).__name__}: {exc}); {n} failures",
                throttle_duration_sec=_LOG_THROTTLE_S,
            )

    @property
    def monitor(self) -> Monitor:
        """The monitor engine this node feeds."""
        return self._monitor

    @property
    def config(self) -> MonitorConfig:
        """The configuration in effect."""
        return self._config


def _timing(key: str, samples: deque[float]) -> list[tuple[str, str]]:
    """Median and max (ms) of recent processing times, as diagnostics key-values."""
    if not samples:
        return []
    xs = sorted(samples)
    return [
        (f"{key}.median", f"{1e3 * xs[len(xs) // 2]:.3f}"),
        (f"{key}.max", f"{1e3 * xs[-1]:.3f}"),
    ]


class ManagedMonitor(ManagedShell, PitchstabMonitor):
    """``pitchstab_monitor --managed``: the lifecycle node of :mod:`.managed` (an
    ``rclpy.lifecycle.LifecycleNode``) over the entities of :class:`PitchstabMonitor`."""


def _make_node(managed: bool, files_error: Exception | None) -> Node:
    return ManagedMonitor(files_error=files_error) if managed else PitchstabMonitor()


def main(args: Sequence[str] | None = None) -> int:
    """Console script ``pitchstab_monitor`` (see :func:`.process.run`)."""
    return run(args, _make_node)


if __name__ == "__main__":
    sys.exit(main())
