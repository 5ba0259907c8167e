"""QoS of the monitor node's topics (docs/interface.md, "QoS"), and of the tools that read them:
the one home of every QoS profile of the package.

Inputs use the sensor-data profile (best effort, keep last 10, volatile: autopilots publish best
effort, and a reliable subscriber would not match them), overridable per topic with rclpy's
``qos_overrides.<topic>.subscription.<policy>`` parameters. Outputs use the profile of
:data:`pitchstab_ros.monitor.OUTPUT_TOPICS`, fixed: ground tools and the replay's output bags rely
on it (the latched ``~/warning`` is reliable + transient local, depth 1).
"""

from __future__ import annotations

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.qos_overriding_options import QoSOverridingOptions

from pitchstab_ros.monitor import OutputTopic

__all__ = ["CLOCK_QOS", "INPUT_QOS", "RECORDER_QOS", "input_qos_overriding", "output_qos"]

#: Inputs: best effort, keep last 10, volatile (docs/interface.md). rclpy's own
#: ``qos_profile_sensor_data`` keeps 5, hence this profile.
INPUT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)


#: ``/clock`` as a follower reads it (the watcher, the demo): best effort, the latest only.
CLOCK_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)

#: A reliable stream a recorder reads without loss (the demo's ``truth/alpha``).
RECORDER_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


def input_qos_overriding() -> QoSOverridingOptions:
    """Options that let ``qos_overrides./<topic>.subscription.{history,depth,reliability}``
    parameters (read-only, set at start-up, e.g. in a params file) change an input's QoS."""
    return QoSOverridingOptions.with_default_policies()


def output_qos(topic: OutputTopic, depth: int | None = None) -> QoSProfile:
    """The QoS profile of an output topic: reliability, durability and keep-last depth from
    :class:`~pitchstab_ros.monitor.OutputTopic`; a subscriber may keep a deeper queue
    (``depth``) with the same policies, so that it always matches."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=int(topic.depth if depth is None else depth),
        reliability=ReliabilityPolicy.RELIABLE if topic.reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=(
            DurabilityPolicy.TRANSIENT_LOCAL if topic.transient_local else DurabilityPolicy.VOLATILE
        ),
    )
