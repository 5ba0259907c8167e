"""physics/ and monitor/ are pure: no rclpy, mcap or rosbags, checked in a fresh interpreter."""

from __future__ import annotations

import os
import subprocess
import sys


def test_physics_and_monitor_import_no_ros_or_bag_libraries():
    code = (
        "import sys\n"
        "import pitchstab_ros.physics, pitchstab_ros.monitor\n"
        "from pitchstab_ros.monitor import Monitor, MonitorConfig\n"
        "Monitor(MonitorConfig.defaults())\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('rclpy', 'mcap', 'rosbags',"
        " 'mcap_ros2', 'rosidl_runtime_py'))\n"
        "print(','.join(bad))\n"
    )
    res = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=os.environ.copy(),
        timeout=120, check=False,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "", f"imported: {res.stdout.strip()}"
