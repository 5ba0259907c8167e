"""Monitor output fields -> rosbags messages for the output bag.

The fields come from :mod:`pitchstab_ros.monitor.outputs` (as for the live node, whose rclpy
counterpart is ``pitchstab_ros.ros.convert``); the conventions are the node's: times rounded to
the nanosecond, one MultiArray dimension with size = stride = len(data), the envelope stamped at
the forecast time with one point per horizon sample. The messages are built from the Jazzy
typestore's classes directly (an envelope has ``forecast.points`` points at every tick, too many
for :func:`pitchstab_ros.bag.make_message`'s per-field checks); the tests compare them with
make_message's and with rclpy's.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from pitchstab_ros.bag.types import jazzy_typestore
from pitchstab_ros.monitor import Assessment, StatusFields, envelope_points
from pitchstab_ros.monitor.outputs import ENVELOPE_JOINT

_T = jazzy_typestore().types
_Time = _T["builtin_interfaces/msg/Time"]
_Duration = _T["builtin_interfaces/msg/Duration"]
_Header = _T["std_msgs/msg/Header"]
_KeyValue = _T["diagnostic_msgs/msg/KeyValue"]
_Status = _T["diagnostic_msgs/msg/DiagnosticStatus"]
_Array = _T["diagnostic_msgs/msg/DiagnosticArray"]
_Dim = _T["std_msgs/msg/MultiArrayDimension"]
_Layout = _T["std_msgs/msg/MultiArrayLayout"]
_MultiArray = _T["std_msgs/msg/Float64MultiArray"]
_Trajectory = _T["trajectory_msgs/msg/JointTrajectory"]
_Point = _T["trajectory_msgs/msg/JointTrajectoryPoint"]
_EMPTY = np.zeros(0, dtype=np.float64)


def _split_ns(x: float) -> tuple[int, int]:
    ns = round(x * 1e9)
    return ns // 1_000_000_000, ns % 1_000_000_000


def time_fields(t: float) -> dict[str, int]:
    """builtin_interfaces/Time fields of ``t`` s (>= 0; rounded to the nanosecond)."""
    sec, nsec = _split_ns(t) if math.isfinite(t) and t > 0.0 else (0, 0)
    return {"sec": sec, "nanosec": nsec}


def duration_fields(dt: float) -> dict[str, int]:
    """builtin_interfaces/Duration fields of ``dt`` s (rounded to the nanosecond)."""
    sec, nsec = _split_ns(dt) if math.isfinite(dt) else (0, 0)
    return {"sec": sec, "nanosec": nsec}


def _time(t: float) -> Any:
    return _Time(**time_fields(t))


def status_message(f: StatusFields, hardware_id: str = "") -> Any:
    """diagnostic_msgs/msg/DiagnosticStatus of ``f``."""
    return _Status(
        level=int(f.level),
        name=f.name,
        message=f.message,
        hardware_id=f.hardware_id or hardware_id,
        values=[_KeyValue(key=k, value=v) for k, v in f.values],
    )


def diagnostic_array(statuses: Iterable[StatusFields], t: float, hardware_id: str = "") -> Any:
    """diagnostic_msgs/msg/DiagnosticArray of the statuses, header stamped ``t`` s."""
    return _Array(
        header=_Header(stamp=_time(t), frame_id=""),
        status=[status_message(s, hardware_id) for s in statuses],
    )


def multiarray_message(label: str, data: Sequence[float]) -> Any:
    """std_msgs/msg/Float64MultiArray with one dimension labelled ``label``."""
    n = len(data)
    return _MultiArray(
        layout=_Layout(dim=[_Dim(label=label, size=n, stride=n)], data_offset=0),
        data=np.asarray(data, dtype=np.float64),
    )


def envelope_message(a: Assessment) -> Any:
    """trajectory_msgs/msg/JointTrajectory of the predicted |alpha| envelope of ``a``."""
    points = []
    for t, e in envelope_points(a):
        sec, nsec = _split_ns(t) if math.isfinite(t) else (0, 0)
        points.append(
            _Point(
                positions=np.array([e], dtype=np.float64),
                velocities=_EMPTY,
                accelerations=_EMPTY,
                effort=_EMPTY,
                time_from_start=_Duration(sec=sec, nanosec=nsec),
            )
        )
    return _Trajectory(
        header=_Header(stamp=_time(a.t), frame_id=""),
        joint_names=[ENVELOPE_JOINT],
        points=points,
    )
