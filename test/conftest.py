"""Test isolation for ROS 2: a distinct domain per run, loopback discovery, logs in a temp dir.

Set before anything imports rclpy, so every node of the run (and every child process, which
inherits the environment) is confined to this run.
"""

import os
import tempfile

os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="pitchstab_roslog_"))
