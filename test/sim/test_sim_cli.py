"""The ``pitchstab_sim`` command line: ROS arguments split off by rclpy's own parser."""

from pitchstab_ros.sim import cli, node


def test_ros_args_are_split_off_by_rclpy():
    argv = ["--scenario", "x", "--ros-args", "-r", "__ns:=/a", "--", "--linger", "2"]
    own, ros = cli.split_ros_args(argv)
    assert own == ["--scenario", "x", "--linger", "2"]  # after "--" the CLI's own again
    assert ros == argv  # rclpy.init reads only its --ros-args sections
    assert cli.split_ros_args(["--ros-args", "-p", "use_sim_time:=true"])[0] == []


def test_without_ros_args_nothing_is_split():
    assert cli.split_ros_args(["--list"]) == (["--list"], [])


def test_old_module_name_runs_the_same_cli():
    assert node.main is cli.main


def test_the_node_offers_the_qos_the_bag_records():
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy

    from pitchstab_ros.bag import QOS_LATCHED, QOS_RELIABLE, QOS_SENSOR_DATA
    from pitchstab_ros.sim.publisher import rclpy_qos

    sensor, reliable, latched = (rclpy_qos(p) for p in (QOS_SENSOR_DATA, QOS_RELIABLE, QOS_LATCHED))
    assert sensor.reliability == ReliabilityPolicy.BEST_EFFORT
    assert reliable.reliability == latched.reliability == ReliabilityPolicy.RELIABLE
    assert sensor.durability == reliable.durability == DurabilityPolicy.VOLATILE
    assert latched.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert {q.history for q in (sensor, reliable, latched)} == {HistoryPolicy.KEEP_LAST}
    assert (sensor.depth, reliable.depth, latched.depth) == (10, 10, 1)
