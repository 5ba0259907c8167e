"""BagWriter -> read back by open_bag, by rosbags' AnyReader, by the mcap library, by rclpy.

The expected values are the inputs given to make_message (field specs below), rosbag2's own
files in test/data/rosbag2 (see its PROVENANCE.md; metadata layout, RIHS01 hashes) and rclpy's
serializer.
"""

from __future__ import annotations

import math
import os
import signal
import struct
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from bag_helpers import assert_same, interop
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_types_from_msg

from pitchstab_ros.bag import (
    QOS_LATCHED,
    QOS_RELIABLE,
    QOS_SENSOR_DATA,
    BagError,
    BagWriter,
    make_message,
    open_bag,
)

# topic -> (type, QoS, [field specs]); one spec per message, times 10 ms apart.
CASES: dict[str, tuple[str, Any, list[dict[str, Any]]]] = {
    "/velocity": ("std_msgs/msg/Float64", QOS_SENSOR_DATA, [{"data": 1.5}, {"data": -2e300}]),
    "/twist": (
        "geometry_msgs/msg/TwistStamped",
        QOS_SENSOR_DATA,
        [
            {
                "header": {"stamp": {"sec": 12, "nanosec": 500_000_000}, "frame_id": "base"},
                "twist": {"linear": {"x": 250.0, "y": -1.0, "z": 3.25}, "angular": {"z": 0.1}},
            }
        ],
    ),
    "/odom": (
        "nav_msgs/msg/Odometry",
        QOS_SENSOR_DATA,
        [
            {
                "header": {"stamp": {"sec": 7, "nanosec": 1}, "frame_id": "map"},
                "child_frame_id": "body",
                "pose": {"pose": {"position": {"z": 30500.0}}, "covariance": [0.5] * 36},
                "twist": {"twist": {"linear": {"x": 1000.0, "z": -20.0}}},
            }
        ],
    ),
    "/pitchstab_monitor/warning": (
        "diagnostic_msgs/msg/DiagnosticStatus",
        QOS_LATCHED,
        [
            {
                "level": 1,
                "name": "pitchstab_monitor: stability",
                "message": "Critical altitude 31 km ahead in 42 s",
                "hardware_id": "vehicle",
                "values": [
                    {"key": "regime", "value": "coasting_descent"},
                    {"key": "critical_altitude_m", "value": "31000.0"},
                ],
            },
            {"level": 2, "name": "pitchstab_monitor: stability", "message": "Envelope grows"},
        ],
    ),
    "/pitchstab_monitor/coefficients": (
        "std_msgs/msg/Float64MultiArray",
        QOS_RELIABLE,
        [
            {
                "layout": {
                    "dim": [{"label": "b,c,c_dot", "size": 3, "stride": 3}],
                    "data_offset": 0,
                },
                "data": [0.25, 16.0, math.nan],
            }
        ],
    ),
    "/pitchstab_monitor/envelope": (
        "trajectory_msgs/msg/JointTrajectory",
        QOS_RELIABLE,
        [
            {
                "header": {"stamp": {"sec": 100, "nanosec": 0}},
                "joint_names": ["alpha_envelope"],
                "points": [
                    {"positions": [1.0], "time_from_start": {"sec": 0, "nanosec": 0}},
                    {"positions": [0.8], "time_from_start": {"sec": 1, "nanosec": 500}},
                ],
            }
        ],
    ),
}


def check_spec(msg: object, spec: Any, path: str = "msg") -> None:
    """Every field named in ``spec`` has the given value in ``msg`` (recursively)."""
    if isinstance(spec, dict):
        for k, v in spec.items():
            check_spec(getattr(msg, k), v, f"{path}.{k}")
    elif isinstance(spec, list):
        seq = list(msg)
        assert len(seq) == len(spec), path
        for i, (a, b) in enumerate(zip(seq, spec, strict=True)):
            check_spec(a, b, f"{path}[{i}]")
    elif isinstance(spec, float) and math.isnan(spec):
        assert math.isnan(msg), path
    else:
        assert msg == spec, f"{path}: {msg!r} != {spec!r}"


def write_cases(path: Path, **kwargs: Any) -> dict[str, list[int]]:
    times: dict[str, list[int]] = {}
    t = 1_700_000_000_000_000_000
    with BagWriter(path, **kwargs) as w:
        for topic, (msgtype, qos, _) in CASES.items():
            w.add_topic(topic, msgtype, qos)
        for topic, (msgtype, _, specs) in CASES.items():
            for spec in specs:
                w.write(topic, t, make_message(msgtype, **spec))
                times.setdefault(topic, []).append(t)
                t += 10_000_000
    return times


@pytest.mark.parametrize("compression", ["zstd", "lz4", ""])
def test_roundtrip_decoded_fields_equal(tmp_path: Path, compression: str) -> None:
    bag = tmp_path / "out"
    times = write_cases(bag, compression=compression)
    src = open_bag(bag)
    assert src.damage == [] and src.undecodable_topics == {}
    got: dict[str, list[Any]] = {}
    for m in src.messages():
        got.setdefault(m.topic, []).append(m)
    for topic, (msgtype, _, specs) in CASES.items():
        assert [m.log_time_ns for m in got[topic]] == times[topic]
        assert {m.msgtype for m in got[topic]} == {msgtype}
        for m, spec in zip(got[topic], specs, strict=True):
            check_spec(m.msg, spec, topic)
    assert {t.name: t.message_count for t in src.topics} == {k: len(v[2]) for k, v in CASES.items()}


def test_roundtrip_read_by_rosbags_and_mcap_ros2(tmp_path: Path) -> None:
    bag = tmp_path / "out"
    write_cases(bag)
    by_rosbags: dict[str, list[object]] = {}
    with AnyReader([bag]) as reader:  # matches yaml QoS against channel QoS: all must be read
        for conn, _, raw in reader.messages():
            by_rosbags.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
    for topic, (_, _, specs) in CASES.items():
        assert len(by_rosbags[topic]) == len(specs)
        for msg, spec in zip(by_rosbags[topic], specs, strict=True):
            check_spec(msg, spec, topic)
    (mcap_file,) = bag.glob("*.mcap")
    with mcap_file.open("rb") as fh:
        decoded = {}
        for _, ch, _, d in make_reader(
            fh, decoder_factories=[DecoderFactory()]
        ).iter_decoded_messages():
            decoded.setdefault(ch.topic, []).append(d)
    ours = {}
    for m in open_bag(bag).messages():
        ours.setdefault(m.topic, []).append(m.msg)
    for topic in CASES:
        for a, b in zip(ours[topic], decoded[topic], strict=True):
            assert_same(a, b, topic)


def test_mcap_records_follow_rosbag2(tmp_path: Path) -> None:
    bag = tmp_path / "flight"
    write_cases(bag)
    assert sorted(p.name for p in bag.iterdir()) == ["flight_0.mcap", "metadata.yaml"]
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    with (bag / "flight_0.mcap").open("rb") as fh:
        reader = make_reader(fh)
        header = reader.get_header()
        summary = reader.get_summary()
        records = list(reader.iter_metadata())
    assert header.profile == "ros2"
    yaml_topics = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    st = summary.statistics
    n_written = sum(len(specs) for _, _, specs in CASES.values())
    assert st is not None and st.message_count == info["message_count"] == n_written
    for cid, ch in summary.channels.items():
        schema = summary.schemas[ch.schema_id]
        assert ch.message_encoding == "cdr"
        assert schema.encoding == "ros2msg"
        assert schema.name == CASES[ch.topic][0]
        tm = yaml_topics[ch.topic]["topic_metadata"]
        # QoS in the channel identical to the yaml's; hash identical too
        assert yaml.safe_load(ch.metadata["offered_qos_profiles"]) == tm["offered_qos_profiles"]
        assert ch.metadata["topic_type_hash"] == tm["type_description_hash"]
        assert st.channel_message_counts[cid] == yaml_topics[ch.topic]["message_count"]
    odom = next(s for s in summary.schemas.values() if s.name == "nav_msgs/msg/Odometry")
    text = odom.data.decode()
    assert "=" * 80 + "\nMSG: std_msgs/Header\n" in text
    assert "\nMSG: geometry_msgs/PoseWithCovariance\n" in text
    # the rosbag2 metadata record carries the same metadata
    (rec,) = [r for r in records if r.name == "rosbag2"]
    assert yaml.safe_load(rec.metadata["serialized_metadata"]) == info


def test_metadata_yaml_matches_rosbag2_field_for_field(tmp_path: Path) -> None:
    """Key names and order as in rosbag2's own metadata.yaml (v8 here, v9 differs in QoS only)."""
    bag = tmp_path / "out"
    times = write_cases(bag)
    real = yaml.safe_load(
        (interop("bag_with_topics_and_service_events") / "metadata.yaml").read_text()
    )
    ours = yaml.safe_load((bag / "metadata.yaml").read_text())
    assert list(ours) == list(real) == ["rosbag2_bagfile_information"]
    r, o = real["rosbag2_bagfile_information"], ours["rosbag2_bagfile_information"]
    assert list(o) == list(r)
    assert list(o["topics_with_message_count"][0]) == list(r["topics_with_message_count"][0])
    assert list(o["topics_with_message_count"][0]["topic_metadata"]) == list(
        r["topics_with_message_count"][0]["topic_metadata"]
    )
    assert list(o["files"][0]) == list(r["files"][0])
    all_times = [t for ts in times.values() for t in ts]
    assert o["version"] == 9
    assert o["storage_identifier"] == "mcap"
    assert o["starting_time"] == {"nanoseconds_since_epoch": min(all_times)}
    assert o["duration"] == {"nanoseconds": max(all_times) - min(all_times)}
    assert o["message_count"] == len(all_times)
    assert o["compression_format"] == "" and o["compression_mode"] == ""
    assert o["relative_file_paths"] == ["out_0.mcap"]
    assert o["files"] == [
        {
            "path": "out_0.mcap",
            "starting_time": {"nanoseconds_since_epoch": min(all_times)},
            "duration": {"nanoseconds": max(all_times) - min(all_times)},
            "message_count": len(all_times),
        }
    ]
    assert o["custom_data"] is None and "custom_data: ~" in (bag / "metadata.yaml").read_text()
    assert o["ros_distro"] == "jazzy"
    for t in o["topics_with_message_count"]:
        tm = t["topic_metadata"]
        assert tm["serialization_format"] == "cdr"
        assert isinstance(tm["offered_qos_profiles"], list)  # v9: a YAML list, not a string
        assert tm["type_description_hash"].startswith("RIHS01_")
        (qos,) = tm["offered_qos_profiles"]
        assert list(qos) == [
            "history", "depth", "reliability", "durability", "deadline", "lifespan",
            "liveliness", "liveliness_lease_duration", "avoid_ros_namespace_conventions",
        ]  # fmt: skip
    warning = next(
        t["topic_metadata"]
        for t in o["topics_with_message_count"]
        if t["topic_metadata"]["name"] == "/pitchstab_monitor/warning"
    )
    (latched,) = warning["offered_qos_profiles"]
    assert (
        latched["reliability"],
        latched["durability"],
        latched["history"],
        latched["depth"],
    ) == (
        "reliable",
        "transient_local",
        "keep_last",
        1,
    )
    velocity = next(
        t["topic_metadata"]
        for t in o["topics_with_message_count"]
        if t["topic_metadata"]["name"] == "/velocity"
    )
    assert velocity["offered_qos_profiles"][0]["reliability"] == "best_effort"


@pytest.mark.parametrize(
    ("msgtype", "real_bag"),
    [
        ("rcl_interfaces/msg/Log", "rosbag2_cpp_bags/only_topics.mcap"),
        ("rcl_interfaces/msg/ParameterEvent", "rosbag2_cpp_bags/only_topics.mcap"),
    ],
)  # fmt: skip
def test_hash_and_schema_equal_rosbag2s(tmp_path: Path, msgtype: str, real_bag: str) -> None:
    """RIHS01 and the parsed schema of a type equal what rosbag2 recorded for it.

    (Types whose definition changed between that recording and Jazzy, such as
    rosbag2_interfaces/msg/WriteSplitEvent, rightly hash differently and are not listed.)
    """
    from rosbags.typesys import Stores, get_typestore

    if msgtype not in get_typestore(Stores.ROS2_JAZZY).fielddefs:
        pytest.skip(f"{msgtype} is not in the Jazzy typestore")
    bag = tmp_path / "h"
    with BagWriter(bag) as w:
        w.add_topic("/t", msgtype)
    with interop(real_bag).open("rb") as fh:
        s = make_reader(fh).get_summary()
    ch = next(c for c in s.channels.values() if s.schemas[c.schema_id].name == msgtype)
    with next(bag.glob("*.mcap")).open("rb") as fh:
        ours = make_reader(fh).get_summary()
    (och,) = ours.channels.values()
    assert och.metadata["topic_type_hash"] == ch.metadata["topic_type_hash"]
    theirs_types = get_types_from_msg(s.schemas[ch.schema_id].data.decode(), msgtype)
    ours_types = get_types_from_msg(ours.schemas[och.schema_id].data.decode(), msgtype)
    assert ours_types == theirs_types


rclpy_serialization = pytest.importorskip("rclpy.serialization")


def test_rclpy_serialized_cdr_roundtrip(tmp_path: Path) -> None:
    """CDR from rclpy (write_serialized) reads back; CDR we write deserializes in rclpy."""
    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
    from geometry_msgs.msg import TwistStamped
    from rosbags.typesys import Stores, get_typestore
    from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension

    twist = TwistStamped()
    twist.header.stamp.sec = 5
    twist.header.frame_id = "base"
    twist.twist.linear.x = 321.5
    status = DiagnosticStatus(
        level=DiagnosticStatus.WARN, name="n", message="m", values=[KeyValue(key="k", value="v")]
    )
    arr = Float64MultiArray(data=[1.0, 2.5, -3.0])
    arr.layout.dim = [MultiArrayDimension(label="b,c,k1", size=3, stride=3)]
    rclpy_msgs = {
        "/f": ("std_msgs/msg/Float64", Float64(data=9.81)),
        "/twist": ("geometry_msgs/msg/TwistStamped", twist),
        "/status": ("diagnostic_msgs/msg/DiagnosticStatus", status),
        "/arr": ("std_msgs/msg/Float64MultiArray", arr),
    }
    bag = tmp_path / "rclpy_in"
    with BagWriter(bag) as w:
        for i, (topic, (msgtype, msg)) in enumerate(rclpy_msgs.items()):
            w.add_topic(topic, msgtype)
            w.write_serialized(topic, 1000 + i, rclpy_serialization.serialize_message(msg))
    for m in open_bag(bag).messages():
        assert_same(m.msg, rclpy_msgs[m.topic][1], m.topic)

    # the other way: our serialization deserialized by rclpy
    classes = {
        "/f": Float64,
        "/twist": TwistStamped,
        "/status": DiagnosticStatus,
        "/arr": Float64MultiArray,
    }
    bag2 = tmp_path / "ours"
    ts = get_typestore(Stores.ROS2_JAZZY)
    with BagWriter(bag2) as w:
        for i, (topic, (msgtype, _)) in enumerate(rclpy_msgs.items()):
            w.add_topic(topic, msgtype)
            ours = ts.deserialize_cdr(
                rclpy_serialization.serialize_message(rclpy_msgs[topic][1]), msgtype
            )
            w.write(topic, 2000 + i, ours)
    for m in open_bag(bag2).messages():
        back = rclpy_serialization.deserialize_message(bytes(m.data), classes[m.topic])
        assert_same(m.msg, back, m.topic)
        assert back == rclpy_msgs[m.topic][1]


def test_partial_directory_while_open_and_rename_on_close(tmp_path: Path) -> None:
    bag = tmp_path / "out"
    w = BagWriter(bag)
    w.add_topic("/v", "std_msgs/msg/Float64")
    w.write("/v", 5, make_message("std_msgs/msg/Float64", data=1.0))
    assert not bag.exists()
    assert (tmp_path / "out.partial" / "out_0.mcap").exists()
    assert not (tmp_path / "out.partial" / "metadata.yaml").exists()
    assert w.close() == bag
    assert bag.is_dir() and not (tmp_path / "out.partial").exists()
    assert sum(1 for _ in open_bag(bag).messages()) == 1


def test_exception_inside_with_leaves_no_bag(tmp_path: Path) -> None:
    bag = tmp_path / "out"
    with pytest.raises(RuntimeError, match="boom"), BagWriter(bag) as w:
        w.add_topic("/v", "std_msgs/msg/Float64")
        w.write("/v", 5, make_message("std_msgs/msg/Float64", data=1.0))
        raise RuntimeError("boom")
    assert not bag.exists() and not (tmp_path / "out.partial").exists()


def test_sigkill_while_writing_leaves_nothing_that_looks_complete(tmp_path: Path) -> None:
    bag = tmp_path / "killed"
    code = textwrap.dedent(
        f"""
        import sys
        from pitchstab_ros.bag import BagWriter, make_message
        w = BagWriter({str(bag)!r}, chunk_size=1024)
        w.add_topic("/v", "std_msgs/msg/Float64")
        i = 0
        while True:
            w.write("/v", i, make_message("std_msgs/msg/Float64", data=float(i)))
            i += 1
            if i == 2000:
                print("writing", flush=True)
        """
    )
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, env=os.environ)
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().strip() == b"writing"
        time.sleep(0.2)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    assert not bag.exists()
    partial = tmp_path / "killed.partial"
    assert partial.is_dir() and not (partial / "metadata.yaml").exists()
    # what the killed writer left is still readable up to the cut (no summary, no footer)
    src = open_bag(partial / "killed_0.mcap")
    values = [m.msg.data for m in src.messages()]
    assert len(values) >= 1000 and values == [float(i) for i in range(len(values))]
    assert any("without a footer" in d or "truncated" in d or "cut off" in d for d in src.damage)
    # a new writer on the same path replaces the stale partial directory
    with BagWriter(bag) as w:
        w.add_topic("/v", "std_msgs/msg/Float64")
    assert open_bag(bag).message_count == 0


def test_overwrite_rules(tmp_path: Path) -> None:
    bag = tmp_path / "out"
    write_cases(bag)
    with pytest.raises(BagError, match="exists already"):
        BagWriter(bag)
    with BagWriter(bag, overwrite=True) as w:
        w.add_topic("/only", "std_msgs/msg/Float64")
        w.write("/only", 1, make_message("std_msgs/msg/Float64", data=2.0))
    src = open_bag(bag)
    assert [t.name for t in src.topics] == ["/only"]
    assert not (tmp_path / "out.old").exists()
    a_file = tmp_path / "file"
    a_file.write_text("x")
    with pytest.raises(BagError, match="not a directory"):
        BagWriter(a_file, overwrite=True)


def test_writer_errors_are_bag_errors(tmp_path: Path) -> None:
    with BagWriter(tmp_path / "b") as w:
        w.add_topic("/v", "std_msgs/msg/Float64")
        f64 = make_message("std_msgs/msg/Float64", data=1.0)
        with pytest.raises(BagError, match="was not added"):
            w.write("/nope", 1, f64)
        with pytest.raises(BagError, match="has type std_msgs/msg/Float64"):
            w.write("/v", 1, make_message("std_msgs/msg/String", data="x"))
        with pytest.raises(BagError, match="log_time_ns"):
            w.write("/v", -1, f64)
        with pytest.raises(BagError, match="not CDR"):
            w.write_serialized("/v", 1, b"\x07\x07\x00\x00")
        with pytest.raises(BagError, match="not known"):
            w.add_topic("/x", "foo_msgs/msg/Bar")
        with pytest.raises(BagError, match="already has type"):
            w.add_topic("/v", "std_msgs/msg/String")
        w.add_topic("/v", "std_msgs/msg/Float64")  # same again: no-op
    with pytest.raises(BagError, match="closed"):
        w.write("/v", 1, f64)


def test_make_message_defaults_and_errors() -> None:
    odom = make_message("nav_msgs/msg/Odometry")
    assert odom.header.stamp.sec == 0 and odom.header.frame_id == ""
    assert isinstance(odom.pose.covariance, np.ndarray) and odom.pose.covariance.shape == (36,)
    status = make_message("diagnostic_msgs/msg/DiagnosticStatus", level=b"\x02")  # rclpy's bytes
    assert status.level == 2
    assert make_message("std_msgs/Float64", data=3).data == 3.0  # old name, int -> float64
    with pytest.raises(BagError, match="unknown field"):
        make_message("std_msgs/msg/Float64", value=1.0)
    with pytest.raises(BagError, match="must be float64"):
        make_message("std_msgs/msg/Float64", data="fast")
    with pytest.raises(BagError, match="exactly 36"):
        make_message("geometry_msgs/msg/PoseWithCovariance", covariance=[0.0] * 3)
    with pytest.raises(BagError, match="out of range"):
        make_message("builtin_interfaces/msg/Time", nanosec=-1)


def test_serialized_writer_copies_a_bag(tmp_path: Path) -> None:
    src_path = tmp_path / "src"
    write_cases(src_path)
    src = open_bag(src_path)
    dst_path = tmp_path / "dst"
    with BagWriter(dst_path) as w:
        for t in src.topics:
            w.add_topic(t.name, t.msgtype, t.qos_profiles)
        copy = {t.name: w.serialized_writer(t.name) for t in src.topics}
        for t_ns, topic, data in src.raw_messages():
            copy[topic](t_ns, data)
        with pytest.raises(BagError, match="was not added"):
            w.serialized_writer("/nope")
    dst = open_bag(dst_path)
    assert [(t, p, bytes(d)) for t, p, d in dst.raw_messages()] == [
        (t, p, bytes(d)) for t, p, d in src.raw_messages()
    ]
    assert [(t.name, t.msgtype, t.message_count, t.qos_profiles) for t in dst.topics] == [
        (t.name, t.msgtype, t.message_count, t.qos_profiles) for t in src.topics
    ]
    with pytest.raises(BagError, match="the bag writer is closed"):
        copy[src.topics[0].name](src.start_ns, b"\x00\x01\x00\x00")
    assert open_bag(dst_path).message_count == src.message_count  # nothing more written


def test_serialized_writer_after_abort_and_counts_across_chunks(tmp_path: Path) -> None:
    w = BagWriter(tmp_path / "a", chunk_size=200)  # a chunk every few messages
    w.add_topic("/x", "std_msgs/msg/Float64")
    w.add_topic("/y", "std_msgs/msg/Float64")
    x, y = w.serialized_writer("/x"), w.serialized_writer("/y")
    for i in range(50):
        (x if i % 3 else y)(1000 + i, struct.pack("<4sd", b"\x00\x01\x00\x00", float(i)))
        assert w.message_count == i + 1  # the open chunk's messages counted too
    info = {t.name: t.message_count for t in w.info().topics}
    assert info == {"/x": 33, "/y": 17}
    w.abort()
    with pytest.raises(BagError, match="the bag writer is closed"):
        x(2000, b"\x00\x01\x00\x00")
    assert not (tmp_path / "a").exists() and not (tmp_path / "a.partial").exists()


@pytest.mark.parametrize(
    "custom",
    [
        None,
        {"source": "/data/flights/run 7.mcap", "params": "a.yaml,b.yaml"},
        {"odd": "'quoted' \"twice\": x # not a comment", "lead": "  spaces", "empty": ""},
        {"two lines": "first\nsecond", "blank line": "a\n\nb", "unicode": "alpha \u03b1"},
        {"tab": "a\tb", "cr": "a\rb", "nel": "a\x85b"},
    ],
)
def test_metadata_yaml_nested_from_the_serialized_text_is_the_dumped_text(
    tmp_path: Path, custom: dict[str, str] | None
) -> None:
    """metadata.yaml made by indenting the MCAP's serialized_metadata text under the top key is
    the text yaml dumps for it (or, where indenting would not give it, is dumped)."""
    from pitchstab_ros.bag.metadata import (
        TOP_KEY,
        dump_yaml,
        metadata_yaml_text,
        serialized_metadata_text,
    )

    with BagWriter(tmp_path / "b", custom_data=custom) as w:
        w.add_topic("/a", "std_msgs/msg/Float64")
        w.add_topic("/s", "std_msgs/msg/String", QOS_LATCHED)
        w.write("/a", 5, make_message("std_msgs/msg/Float64", data=1.0))
        info = w.info()
    serialized = serialized_metadata_text(info)
    want = dump_yaml({TOP_KEY: info.to_dict()})
    assert metadata_yaml_text(info, serialized) == want == metadata_yaml_text(info)
    assert (tmp_path / "b" / "metadata.yaml").read_text(encoding="utf-8") == want
    assert yaml.safe_load(want)[TOP_KEY]["custom_data"] == custom
