"""The node's output topics in the replay's output bag, written as the node publishes them.

Every message is the CDR of :mod:`pitchstab_ros.encode` (the bytes the live node publishes)
written straight into the bag: the warning when :class:`WarningGate` says so (on a change, and
at least once a second), then the coefficients, the forecast and the envelope of every tick;
the latched warning again and ``/diagnostics`` at the node's 1 Hz timer. A value that does not
fit its field (a time outside builtin_interfaces Time) raises :class:`OutputFieldError` naming
the topic and the field.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from pitchstab_ros.bag import BagWriter, QosProfile
from pitchstab_ros.encode import AssessmentEncoder, EncodeError
from pitchstab_ros.monitor import (
    OUTPUT_TOPICS,
    Assessment,
    Level,
    Monitor,
    StatusFields,
    WarningGate,
    diagnostic_statuses,
    warning_status,
)
from pitchstab_ros.monitor.outputs import resolve_topic

__all__ = ["WARNING_PERIOD_S", "NodeOutputs", "OutputFieldError"]

WARNING_PERIOD_S = 1.0  # the node's: latched warning at least once a second


class OutputFieldError(Exception):
    """An output message field cannot hold its value: ``str()`` names the topic and field,
    ``log_time_ns`` is when it was to be written."""

    def __init__(self, text: str, log_time_ns: int) -> None:
        super().__init__(text)
        self.log_time_ns = log_time_ns


def _qos(key: str) -> QosProfile:
    t = OUTPUT_TOPICS[key]
    return QosProfile(
        reliability="reliable" if t.reliable else "best_effort",
        durability="transient_local" if t.transient_local else "volatile",
        depth=t.depth,
    )


class NodeOutputs:
    """Writes the output topics of node ``node`` (hardware_id ``hardware_id``) into ``writer``.

    Counts what it wrote as the node does (``ticks``, ``warnings``) for the node status.
    """

    def __init__(self, writer: BagWriter, node: str, hardware_id: str) -> None:
        self.node = node
        self.hardware_id = hardware_id
        self.topics = {k: resolve_topic(t.name, node) for k, t in OUTPUT_TOPICS.items()}
        for key, t in OUTPUT_TOPICS.items():
            writer.add_topic(self.topics[key], t.msgtype, _qos(key))
        w = {k: writer.serialized_writer(topic) for k, topic in self.topics.items()}
        self._warning, self._coefficients = w["warning"], w["coefficients"]
        self._forecast, self._envelope = w["forecast"], w["envelope"]
        self._diagnostics = w["diagnostics"]
        self._identification = w["identification"]
        self._enc = AssessmentEncoder()
        self._gate = WarningGate(WARNING_PERIOD_S)
        self._latched = b""
        self._latched_t = -math.inf
        self.ticks = 0
        self.warnings = 0

    def _failed(self, key: str, exc: EncodeError, t_ns: int) -> OutputFieldError:
        return OutputFieldError(f"{self.topics[key]} {exc}", t_ns)

    def _write_warning(self, cdr: bytes, t_ns: int, t_clock: float) -> None:
        self._warning(t_ns, cdr)
        self._latched = cdr
        self._latched_t = t_clock
        self.warnings += 1

    def start(self, t_ns: int, t_s: float, required: Sequence[str]) -> None:
        """The status the node latches at start-up, before the first tick."""
        first = Assessment(
            t_s,
            Level.STALE,
            "stale_input",
            f"No assessment yet: waiting for the inputs ({', '.join(required)}).",
        )
        self._write_warning(
            self._status(warning_status(first, self.node, self.hardware_id), t_ns), t_ns, t_s
        )

    def _status(self, fields: StatusFields, t_ns: int) -> bytes:
        try:
            return self._enc.status(fields, self.hardware_id)
        except EncodeError as exc:
            raise self._failed("warning", exc, t_ns) from None

    def assessments(self, assessments: Sequence[Assessment], t_ns: int, t_s: float) -> None:
        """Every output of the ticks, as the node publishes them: the warnings first (of every
        tick), then each tick's coefficients, forecast and envelope."""
        enc = self._enc
        for a in assessments:
            if self._gate.should_publish(a):
                fields = warning_status(a, self.node, self.hardware_id)
                self._write_warning(self._status(fields, t_ns), t_ns, t_s)
        for a in assessments:
            try:
                key = "coefficients"
                self._coefficients(t_ns, enc.coefficients(a))
                key = "forecast"
                self._forecast(t_ns, enc.forecast(a))
                key = "envelope"
                self._envelope(t_ns, enc.envelope(a))
                key = "identification"
                self._identification(t_ns, enc.identification(a))
            except EncodeError as exc:
                raise self._failed(key, exc, t_ns) from None
            self.ticks += 1

    def timer(self, monitor: Monitor, t_ns: int, t_clock: float) -> None:
        """The node's 1 Hz work at clock ``t_clock`` s: the latched warning again when a second
        has passed without one, then ``/diagnostics``."""
        if not 0.0 <= t_clock - self._latched_t < WARNING_PERIOD_S - 1e-6:
            self._write_warning(self._latched, t_ns, t_clock)
        statuses = diagnostic_statuses(monitor, t_clock, self.node)
        statuses.append(self._node_status())
        try:
            cdr = self._enc.diagnostics(statuses, t_clock, self.hardware_id)
        except EncodeError as exc:
            raise self._failed("diagnostics", exc, t_ns) from None
        self._diagnostics(t_ns, cdr)

    def _node_status(self) -> StatusFields:
        return StatusFields(
            Level.OK,
            f"{self.node}: node",
            f"replay, {self.ticks} ticks and {self.warnings} warnings published",
            "",
            (
                ("executor", "pitchstab_replay"),
                ("ticks_published", str(self.ticks)),
                ("warnings_published", str(self.warnings)),
                ("use_sim_time", "true"),
            ),
        )
