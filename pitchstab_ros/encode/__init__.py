"""Output messages straight into CDR bytes: one home for each encoder (pure: numpy and struct).

The live node publishes these bytes (rclpy's ``Publisher.publish`` takes serialized ``bytes``)
and the replay writes them into its output bag, so the two produce the same bytes for the same
assessment. Each encoder is tested byte for byte against rosbags' ``serialize_cdr`` (Jazzy
typestore) and rclpy's ``serialize_message``.

- :mod:`.cdr`: the CDR primitives and the one conversion of every time written into a message
  (:func:`time_fields`, :func:`duration_fields`: range-checked, :class:`EncodeError` naming the
  field);
- :mod:`.status`: DiagnosticStatus, DiagnosticArray; :mod:`.arrays`: Float64MultiArray;
  :mod:`.envelope`: JointTrajectory, vectorised over its points;
- :mod:`.assessment`: :class:`AssessmentEncoder`, the bytes of every output topic.

Imports only :mod:`pitchstab_ros.monitor` (for the fields): never rclpy, mcap or rosbags.
"""

from .arrays import MultiArrayEncoder, encode_multiarray
from .assessment import AssessmentEncoder
from .cdr import (
    ENCAPSULATION,
    EncodeError,
    duration_arrays,
    duration_fields,
    stamp_fields,
    time_fields,
)
from .envelope import EnvelopeEncoder
from .status import encode_diagnostic_array, encode_status

__all__ = [
    "ENCAPSULATION",
    "AssessmentEncoder",
    "EncodeError",
    "EnvelopeEncoder",
    "MultiArrayEncoder",
    "duration_arrays",
    "duration_fields",
    "encode_diagnostic_array",
    "encode_multiarray",
    "encode_status",
    "stamp_fields",
    "time_fields",
]
