"""pitchstab_ros: in-flight pitch stability monitor after Laitone (AIAA J., 1972/73).

Layers (imports go one way): ``physics`` (pure functions of the paper) <- ``monitor`` (the
stateful engine, pure) <- shells: ``ros`` (rclpy node, watcher), ``replay`` (bag replay),
``sim`` (simulator). ``bag`` is the rosbag2/MCAP reading and writing library the shells share.
"""

__version__ = "0.1.0"
