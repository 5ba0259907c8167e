"""rosbag2/MCAP reading and writing shared by the replay and the simulator (no rclpy).

- :func:`open_bag` reads a rosbag2 directory (metadata.yaml + one or many .mcap, split bags) or a
  bare .mcap into a :class:`BagSource`: topics, counts, time range, and messages merged in
  log-time order, decoded by the rosbags typestore from the bag's own schemas. Damaged files
  yield what is readable and say where the damage is (:attr:`BagSource.damage`).
- :class:`BagWriter` writes a rosbag2 directory that ``ros2 bag info`` / ``ros2 bag play``
  accept (metadata.yaml version 9, MCAP profile ``ros2``, ``ros2msg`` schemas, ``cdr``, QoS in
  the channel metadata identical to the yaml's, Statistics), via ``<path>.partial`` and a rename.
- :func:`make_message` builds messages of ROS 2 Jazzy types without rclpy.
"""

from .errors import BagError
from .qos import QOS_LATCHED, QOS_RELIABLE, QOS_SENSOR_DATA, QosProfile, parse_qos_profiles
from .reader import BagMessage, BagSource, TopicInfo, open_bag
from .types import make_message, normalize_msgtype
from .writer import BagWriter

__all__ = [
    "QOS_LATCHED",
    "QOS_RELIABLE",
    "QOS_SENSOR_DATA",
    "BagError",
    "BagMessage",
    "BagSource",
    "BagWriter",
    "QosProfile",
    "TopicInfo",
    "make_message",
    "normalize_msgtype",
    "open_bag",
    "parse_qos_profiles",
]
