"""The CDR bytes of every output topic of an assessment: what the node publishes and the replay
writes (pure: no rclpy, no rosbags).

The fields come from :mod:`pitchstab_ros.monitor.outputs` and the label tuples of
:mod:`pitchstab_ros.monitor.types` (the one home of their content and order); this module only
lays them out. The topics are named by the shells, which add the topic to an
:class:`~pitchstab_ros.encode.EncodeError`'s field.
"""

from __future__ import annotations

from collections.abc import Iterable
from operator import attrgetter

from pitchstab_ros.monitor import Assessment, StatusFields, multiarray_fields
from pitchstab_ros.monitor.types import COEFFICIENT_LABELS, FORECAST_LABELS

from .arrays import MultiArrayEncoder, encode_multiarray
from .envelope import EnvelopeEncoder
from .status import encode_diagnostic_array, encode_status

__all__ = ["AssessmentEncoder"]


class AssessmentEncoder:
    """Encoders of one publisher set (the node's, or one output bag's), with their buffers.

    ``~/warning`` is :meth:`status`, ``~/coefficients`` :meth:`coefficients`, ``~/forecast``
    :meth:`forecast`, ``~/envelope`` :meth:`envelope`, ``~/identification``
    :meth:`identification`, ``/diagnostics`` :meth:`diagnostics`.
    Every method returns ``bytes`` (the encapsulation header included) that rclpy's
    ``Publisher.publish`` and the bag writer's ``write_serialized`` take as they are.
    """

    def __init__(self) -> None:
        self._coefficients = MultiArrayEncoder(
            ",".join(COEFFICIENT_LABELS), len(COEFFICIENT_LABELS)
        )
        self._forecast = MultiArrayEncoder(",".join(FORECAST_LABELS), len(FORECAST_LABELS))
        self._envelope = EnvelopeEncoder()
        self._coefficient_values = attrgetter(*COEFFICIENT_LABELS)
        self._forecast_values = attrgetter(*FORECAST_LABELS)
        self._no_identification = b""  # the bytes without identification (the same each tick)

    @staticmethod
    def status(fields: StatusFields, hardware_id: str = "") -> bytes:
        """diagnostic_msgs/msg/DiagnosticStatus (``hardware_id`` when ``fields`` has none)."""
        return encode_status(fields, hardware_id)

    def coefficients(self, a: Assessment) -> bytes:
        """std_msgs/msg/Float64MultiArray of :data:`COEFFICIENT_LABELS`."""
        return self._coefficients.encode(self._coefficient_values(a))

    def forecast(self, a: Assessment) -> bytes:
        """std_msgs/msg/Float64MultiArray of :data:`FORECAST_LABELS`."""
        return self._forecast.encode(self._forecast_values(a))

    def envelope(self, a: Assessment) -> bytes:
        """trajectory_msgs/msg/JointTrajectory of the predicted envelope."""
        return self._envelope.encode(a)

    def identification(self, a: Assessment) -> bytes:
        """std_msgs/msg/Float64MultiArray of ``multiarray_fields(a, "identification")`` (the
        node's ``encode_multiarray`` of them); without identification the same bytes every
        tick, encoded once."""
        if a.identification:
            return encode_multiarray(*multiarray_fields(a, "identification"))
        if not self._no_identification:
            self._no_identification = encode_multiarray(*multiarray_fields(a, "identification"))
        return self._no_identification

    @staticmethod
    def diagnostics(
        statuses: Iterable[StatusFields], t: float | tuple[int, int], hardware_id: str = ""
    ) -> bytes:
        """diagnostic_msgs/msg/DiagnosticArray stamped ``t`` s (or ``(sec, nanosec)``)."""
        return encode_diagnostic_array(statuses, t, hardware_id)
