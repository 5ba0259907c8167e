"""``pitchstab_monitor --managed``: the monitor as a managed (lifecycle) node.

:class:`ManagedShell` is the lifecycle shell (an ``rclpy.lifecycle.LifecycleNode``);
:class:`pitchstab_ros.ros.node.ManagedMonitor` puts it over the plain node's entities, so that
both build and release the same subscriptions, publishers, service and timers (the plain node's
``_build`` and ``_release``). The transitions, through the standard services ``~/change_state``
and ``~/get_state`` (lifecycle_msgs), docs/interface.md "Managed node":

- ``configure``: validates the parameters as they are then (as the plain node does at start-up:
  the descriptors, the params files, the whole set) and creates the subscriptions and
  publishers. A bad configuration fails with the reason logged; the node stays
  ``unconfigured`` and a later ``configure`` (after the parameters were set through the
  parameter services) tries again.
- ``activate``: starts assessing and publishing, the latched ``~/warning`` first (STALE "No
  assessment yet"; after an earlier activation, the monitor is reset: STALE ``reset``).
- ``deactivate``: ``~/warning`` says STALE ``inactive`` (latched, so a late ground tool reads
  that, not an old level), then the outputs stop; inputs are counted and dropped;
  ``/diagnostics`` goes on at 1 Hz saying the monitor is inactive.
- ``cleanup`` and ``shutdown``: release every entity of ``configure``; after ``shutdown`` the
  process exits with status 0.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from rcl_interfaces.msg import SetParametersResult
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter

from pitchstab_ros.monitor import (
    INPUT_NAMES,
    OUTPUT_TOPICS,
    PARAMETERS,
    Assessment,
    ConfigError,
    InputError,
    Level,
    MonitorConfig,
    StatusFields,
    stamp_to_seconds,
    warning_status,
)
from pitchstab_ros.text import first_line

from .convert import diagnostic_array, time_msg
from .params import (
    NODE_NAME,
    check_ros_types,
    declare_parameters,
    monitor_values,
    node_overrides,
    validate_values,
)
from .qos import output_qos

__all__ = ["INACTIVE_REASON", "ManagedShell"]

#: The reason of the STALE ``~/warning`` status a managed monitor latches when deactivated.
INACTIVE_REASON = "inactive"  # one of pitchstab_ros.monitor.REASONS
_INACTIVE_MESSAGE = (
    "Monitor inactive (lifecycle state {state}): pitch stability not assessed until it is "
    "activated again."
)
_DIAGNOSTICS_PERIOD_S = 1.0  # s of the node clock, as the plain node's /diagnostics
_SUCCESS = TransitionCallbackReturn.SUCCESS
_FAILURE = TransitionCallbackReturn.FAILURE


def _reason(exc: BaseException) -> str:
    """One line naming the key, as the plain node's start-up refusal."""
    return f"parameter {first_line(exc)}" if isinstance(exc, ConfigError) else first_line(exc)


class ManagedShell(LifecycleNode):
    """The lifecycle transitions over the plain node's build and release (see the module).

    Meant as the first base of a class whose next base is the plain node
    (:class:`pitchstab_ros.ros.node.ManagedMonitor`): the methods it overrides call the plain
    node's through ``super()``.

    Parameters
    ----------
    files_error : Exception | None
        What the check of the ``--params-file`` files found (ConfigError, InputError): fails
        ``configure`` until its key is set through the parameter services.
    """

    def __init__(
        self, node_name: str = NODE_NAME, *, files_error: Exception | None = None, **kwargs: Any
    ) -> None:
        LifecycleNode.__init__(self, node_name, **kwargs)
        self.finalized = False  # the shutdown transition has run: the process ends
        self._built = False
        self._active = False
        self._activations = 0
        self._dropped = dict.fromkeys(INPUT_NAMES, 0)  # inputs received while not active
        self._refused: dict[str, str] = {}  # start-up values rclpy refused: name -> reason
        overrides = node_overrides(self)
        self._start_error: Exception | None = files_error
        if files_error is None:
            try:
                check_ros_types(overrides)
                validate_values(overrides)
            except (ConfigError, InputError) as exc:
                self._start_error = exc
        declare_parameters(self, on_refused=self._refused.__setitem__)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self.get_logger().info(
            "managed node: unconfigured; configure and activate it through ~/change_state"
        )

    # ------------------------------------------------------------------ transitions
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Validate the parameters and build the entities; FAILURE (stays unconfigured, the
        reason logged) for a bad configuration."""
        self._dropped = dict.fromkeys(INPUT_NAMES, 0)  # before the callbacks that count in it
        try:
            config = self._configuration()
            self._build(config)
        except Exception as exc:  # a bad configuration: ConfigError, InputError, StartupError
            self.get_logger().error(
                f"configure failed: {_reason(exc)}; the node stays unconfigured (set the "
                "parameters through the parameter services, then configure again)"
            )
            return _FAILURE
        self._built = True
        self._activations = 0
        self.get_logger().info(f"configured for vehicle {config.vehicle_name!r}")
        return super().on_configure(state)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Enable the outputs, latch the first status, start assessing."""
        ret = super().on_activate(state)  # enables the lifecycle publishers
        if ret != _SUCCESS:
            return ret
        self._activations += 1
        if self._activations == 1:
            self._latch_first_status()
        else:  # a new flight from now: what came before the deactivation is forgotten
            now = stamp_to_seconds(self.get_clock().now().to_msg())
            a = self._monitor.reset(now, "activated again")
            self._gate.should_publish(a)
            self._publish_warning_fields(warning_status(a, self._status_name, self._hardware_id))
            self.get_logger().info(a.message)
        self._timer_last = -math.inf  # /diagnostics at the next poll
        self._active = True
        return _SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Latch STALE ``inactive`` on ``~/warning``, stop the outputs, say so in /diagnostics."""
        self._stop("inactive")
        ret = super().on_deactivate(state)  # disables the lifecycle publishers
        self._timer_last = -math.inf
        self._on_poll()  # the first "inactive" /diagnostics now
        return ret

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Release every entity of ``configure``."""
        self._unbuild()
        return super().on_cleanup(state)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Release everything, from any state; the process then exits (status 0)."""
        if self._active:
            self._stop("finalized")
        self._unbuild()
        self.finalized = True
        self.get_logger().info("shut down (lifecycle): exiting")
        return _SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """A transition raised: release what was built, back to unconfigured."""
        self.get_logger().error(f"a transition from {state.label!r} failed; releasing")
        self._unbuild()
        return _SUCCESS

    def _stop(self, state: str) -> None:
        self._active = False
        self._finish_outputs()  # the last ticks' outputs before the status and the deactivation
        a = Assessment(self._now(), Level.STALE, INACTIVE_REASON, self._inactive_message(state))
        self._publish_warning_fields(warning_status(a, self._status_name, self._hardware_id))

    def _unbuild(self) -> None:
        self._active = False
        if self._built:
            self._built = False
            self._release()

    # ------------------------------------------------------------------ configuration
    def _configuration(self) -> MonitorConfig:
        """The parameters now, validated as the plain node validates its start-up set; raises
        ConfigError or InputError naming the key."""
        if self._refused:
            name, reason = next(iter(self._refused.items()))
            raise ConfigError("", f"{name}: {reason}")
        if self._start_error is not None:
            raise self._start_error
        return validate_values({s.name: self.get_parameter(s.name).value for s in PARAMETERS})

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Configured: the plain node's check of the set as a whole. Unconfigured: each value
        only against its descriptor (rclpy's check); ``configure`` checks the whole set."""
        if self._built:
            return super()._on_set_parameters(params)
        return SetParametersResult(successful=True)

    def _on_parameters_set(self, params: list[Parameter]) -> None:
        """A key set through the services clears its start-up refusal; configured, the set
        takes effect at once (the plain node's)."""
        names = set(monitor_values((p.name, p.value) for p in params))
        for name in names:
            self._refused.pop(name, None)
        if getattr(self._start_error, "key", None) in names:
            self._start_error = None
        if self._built:
            super()._on_parameters_set(params)

    # ------------------------------------------------------------------ entities
    def _publisher(self, key: str, msg_type: type):
        """Lifecycle publishers for the outputs (silent unless active); ``/diagnostics`` a
        plain one, which says "inactive" while the others are silent."""
        if key == "diagnostics":
            return super()._publisher(key, msg_type)
        topic = OUTPUT_TOPICS[key]
        return self.create_lifecycle_publisher(msg_type, topic.name, output_qos(topic))

    def _destroy_publisher(self, publisher: Any) -> None:
        if publisher is self._pub_diagnostics:
            super()._destroy_publisher(publisher)
        else:
            self.destroy_lifecycle_publisher(publisher)

    def _input_callback(self, input_name: str, msgtype: str, cls: type) -> Callable[[bytes], None]:
        """The plain node's callback while active; otherwise the message is counted and
        dropped (``dropped_while_inactive.<input>`` in the node status)."""
        on_message = super()._input_callback(input_name, msgtype, cls)
        dropped = self._dropped

        def gated(data: bytes) -> None:
            if self._active:
                on_message(data)
            else:
                dropped[input_name] += 1

        return gated

    # ------------------------------------------------------------------ diagnostics
    def _on_poll(self) -> None:
        """Active: the plain node's poll. Inactive: only /diagnostics, once a second of the
        node clock, with the stability status STALE ``inactive``."""
        if self._active:
            super()._on_poll()
            return
        try:
            now = self._now()
            if now <= 0.0 or not (
                now - self._timer_last >= _DIAGNOSTICS_PERIOD_S or now < self._timer_last
            ):
                return
            self._timer_last = now
            stability = StatusFields(
                Level.STALE,
                f"{self._status_name}: stability",
                self._inactive_message("inactive"),
                "",
                (("reason", INACTIVE_REASON), ("lifecycle_state", "inactive")),
            )
            statuses = [stability, self._node_status()]
            self._pub_diagnostics.publish(
                diagnostic_array(statuses, time_msg(now), self._hardware_id)
            )
        except Exception as exc:
            self._failed("inactive diagnostics", exc)

    def _node_status(self) -> StatusFields:
        """The plain node's status, then ``lifecycle_state`` and the inputs dropped while
        inactive; inactive, its message says so."""
        st = super()._node_status()
        message = st.message
        if not self._active and st.level == Level.OK:
            message = "inactive (lifecycle): inputs dropped, no outputs until activated; " + (
                message.removeprefix("running, ")
            )
        values = (
            *st.values,
            ("lifecycle_state", "active" if self._active else "inactive"),
            *((f"dropped_while_inactive.{k}", str(v)) for k, v in self._dropped.items()),
        )
        return StatusFields(st.level, st.name, message, st.hardware_id, values)

    def _inactive_message(self, state: str) -> str:
        return _INACTIVE_MESSAGE.format(state=state)
