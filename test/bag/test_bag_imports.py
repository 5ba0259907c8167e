"""The bag library needs no ROS installation: importing and using it never loads rclpy."""

from __future__ import annotations

import subprocess
import sys

CODE = """
import sys
import pitchstab_ros.bag as bag
m = bag.make_message("std_msgs/msg/Float64", data=1.0)
assert m.data == 1.0
bad = sorted(k for k in sys.modules if k == "rclpy" or k.startswith(("rclpy.", "rosidl", "rcl_")))
print(",".join(bad))
"""


def test_bag_does_not_import_rclpy() -> None:
    out = subprocess.run(
        [sys.executable, "-c", CODE], capture_output=True, text=True, check=True, timeout=120
    )
    assert out.stdout.strip() == "", f"bag/ imported {out.stdout.strip()}"


def test_public_api() -> None:
    from pitchstab_ros import bag

    for name in (
        "BagError",
        "BagWriter",
        "QOS_SENSOR_DATA",
        "QOS_RELIABLE",
        "QOS_LATCHED",
        "open_bag",
        "BagSource",
        "TopicInfo",
        "BagMessage",
        "make_message",
    ):
        assert name in bag.__all__ and hasattr(bag, name)
    assert (bag.QOS_SENSOR_DATA.reliability, bag.QOS_SENSOR_DATA.durability) == (
        "best_effort",
        "volatile",
    )
    assert bag.QOS_SENSOR_DATA.depth == bag.QOS_RELIABLE.depth == 10
    assert (bag.QOS_RELIABLE.reliability, bag.QOS_RELIABLE.durability) == ("reliable", "volatile")
    assert (bag.QOS_LATCHED.reliability, bag.QOS_LATCHED.durability, bag.QOS_LATCHED.depth) == (
        "reliable",
        "transient_local",
        1,
    )
