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
