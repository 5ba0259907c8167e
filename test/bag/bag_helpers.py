"""Shared helpers for the bag tests: the interop bags, message comparison."""

from __future__ import annotations

import dataclasses
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

# Real bags written by rosbag2 itself, copied unchanged into test/data/rosbag2 (where they come
# from: test/data/rosbag2/PROVENANCE.md).
INTEROP = Path(__file__).resolve().parents[1] / "data" / "rosbag2"

# Bags of topics (directories and bare files) and the one negative case.
TOPIC_BAG_DIRS = [
    "bag_with_topics_and_service_events",
    "cdr_test",
    "convert_a",
    "talker",
    "test_bag_for_seek",
    "wbag",
]
BARE_MCAPS = [
    "rosbag2_cpp_bags/only_services.mcap",
    "rosbag2_cpp_bags/only_topics.mcap",
    "rosbag2_cpp_bags/topics_and_services.mcap",
]


def interop(rel: str) -> Path:
    path = INTEROP / rel
    if not path.exists():
        pytest.skip(f"interop bag {path} not present")
    return path


def copy_interop(rel: str, tmp_path: Path) -> Path:
    """A writable copy of an interop bag (they are read-only)."""
    src = interop(rel)
    dst = tmp_path / src.name
    if src.is_dir():
        shutil.copytree(src, dst)
        for p in dst.iterdir():
            p.chmod(0o644)
        dst.chmod(0o755)
    else:
        shutil.copyfile(src, dst)
        dst.chmod(0o644)
    return dst


def fields_of(msg: object) -> list[str]:
    """Message fields (ROS 2 field names are lower case; constants are upper case)."""
    return [
        f.name
        for f in dataclasses.fields(msg)
        if not f.name.startswith("__")
        and not f.name.isupper()
        and f.name != "structure_needs_at_least_one_member"  # rosbags' dummy for empty types
    ]


def assert_same(ours: object, theirs: object, path: str = "msg") -> None:
    """Recursively compare a rosbags message with another decoding (mcap_ros2, rclpy, dicts).

    rosbags decodes ROS 2 ``byte`` as a signed octet, others as unsigned: ints equal modulo 256
    within [-128, 255] are the same octet.
    """
    if dataclasses.is_dataclass(ours):
        for name in fields_of(ours):
            other = theirs[name] if isinstance(theirs, dict) else getattr(theirs, name)
            assert_same(getattr(ours, name), other, f"{path}.{name}")
        return
    if isinstance(ours, (np.ndarray, list, tuple)):
        theirs_seq = list(theirs) if not isinstance(theirs, np.ndarray) else theirs.tolist()
        ours_seq = ours.tolist() if isinstance(ours, np.ndarray) else list(ours)
        assert len(ours_seq) == len(theirs_seq), (
            f"{path}: length {len(ours_seq)} != {len(theirs_seq)}"
        )
        for i, (a, b) in enumerate(zip(ours_seq, theirs_seq, strict=True)):
            assert_same(a, b, f"{path}[{i}]")
        return
    if isinstance(ours, float) or isinstance(theirs, float):
        a, b = float(ours), float(theirs)
        assert (math.isnan(a) and math.isnan(b)) or a == b, f"{path}: {a!r} != {b!r}"
        return
    if isinstance(theirs, (bytes, bytearray)) and len(theirs) == 1:
        theirs = theirs[0]
    if isinstance(ours, int) and isinstance(theirs, int) and not isinstance(ours, bool):
        same_octet = -128 <= ours <= 255 and -128 <= theirs <= 255 and (ours - theirs) % 256 == 0
        assert ours == theirs or same_octet, f"{path}: {ours!r} != {theirs!r}"
        return
    assert ours == theirs, f"{path}: {ours!r} != {theirs!r}"
