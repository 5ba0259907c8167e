"""Damaged bags, built in tmp_path: every readable message comes out, the damage says where.

Bags written here carry Float64 messages whose value is their index and whose log time is
``T0 + index ms``, so any message read back can be checked against what was written.
"""

from __future__ import annotations

import random
import shutil
from pathlib import Path

import pytest
import yaml
from bag_helpers import copy_interop
from mcap.reader import make_reader
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from pitchstab_ros.bag import BagError, BagWriter, make_message, open_bag

T0 = 1_000_000_000
DT = 1_000_000
N = 600


def write_numbered(path: Path, *, compression: str = "zstd", n: int = N, chunk: int = 2048) -> Path:
    with BagWriter(path, compression=compression, chunk_size=chunk) as w:
        w.add_topic("/velocity", "std_msgs/msg/Float64")
        w.add_topic("/altitude", "std_msgs/msg/Float64")
        for i in range(n):
            topic = "/velocity" if i % 2 else "/altitude"
            w.write(topic, T0 + i * DT, make_message("std_msgs/msg/Float64", data=float(i)))
    return next(path.glob("*.mcap"))


def chunk_indexes(mcap_file: Path) -> list:
    with mcap_file.open("rb") as fh:
        s = make_reader(fh).get_summary()
    return sorted(s.chunk_indexes, key=lambda c: c.chunk_start_offset)


def check_values(msgs: list) -> list[int]:
    """Each message is the one written at its time; returns the indices read, in order."""
    idx = []
    for m in msgs:
        i = (m.log_time_ns - T0) // DT
        assert m.msg.data == float(i), f"message at {m.log_time_ns} holds {m.msg.data}"
        assert m.topic == ("/velocity" if i % 2 else "/altitude")
        idx.append(i)
    assert idx == sorted(idx)
    return idx


def indices_in(ci) -> set[int]:
    lo = (ci.message_start_time - T0) // DT
    hi = (ci.message_end_time - T0) // DT
    return set(range(lo, hi + 1))


@pytest.mark.parametrize("compression", ["", "zstd", "lz4"])
def test_truncated_mid_chunk(tmp_path: Path, compression: str) -> None:
    f = write_numbered(tmp_path / "b", compression=compression)
    chunks = chunk_indexes(f)
    assert len(chunks) >= 5
    k = len(chunks) // 2
    cut = chunks[k].chunk_start_offset + chunks[k].chunk_length // 2
    data = f.read_bytes()[:cut]
    f.write_bytes(data)
    src = open_bag(tmp_path / "b")
    got = check_values(list(src.messages()))
    complete = set().union(*(indices_in(c) for c in chunks[:k]))
    assert set(got) >= complete
    assert got == list(range(len(got)))  # a prefix: nothing invented, nothing skipped
    if compression == "":
        assert len(got) > len(complete)  # the cut chunk is salvaged up to its last full record
    assert any(f.name in d and f"offset {chunks[k].chunk_start_offset}" in d for d in src.damage)
    assert any("summary" in d for d in src.damage)
    assert all("\n" not in d for d in src.damage)


def test_truncated_summary_loses_nothing(tmp_path: Path) -> None:
    f = write_numbered(tmp_path / "b")
    f.write_bytes(f.read_bytes()[:-100])
    src = open_bag(tmp_path / "b")
    assert check_values(list(src.messages())) == list(range(N))
    assert {t.name: t.message_count for t in src.topics} == {
        "/velocity": N // 2,
        "/altitude": N // 2,
    }
    assert any("summary" in d for d in src.damage)


@pytest.mark.parametrize("compression", ["", "zstd", "lz4"])
def test_corrupted_chunk(tmp_path: Path, compression: str) -> None:
    f = write_numbered(tmp_path / "b", compression=compression)
    chunks = chunk_indexes(f)
    k = 2
    raw = bytearray(f.read_bytes())
    mid = chunks[k].chunk_start_offset + chunks[k].chunk_length // 2
    raw[mid : mid + 16] = bytes(b ^ 0x5A for b in raw[mid : mid + 16])
    f.write_bytes(bytes(raw))
    src = open_bag(tmp_path / "b")
    got = check_values(list(src.messages()))  # every message read is the one written
    lost = indices_in(chunks[k])
    assert set(got) >= set(range(N)) - lost  # every other chunk is read
    assert len(got) < N
    where = f"chunk {k} at offset {chunks[k].chunk_start_offset}"
    assert any(f.name in d and where in d for d in src.damage), src.damage


def test_missing_file_of_split_bag(tmp_path: Path) -> None:
    bag = copy_interop("wbag", tmp_path)
    with (bag / "wbag_2.mcap").open("rb") as fh:
        lost = make_reader(fh).get_summary().statistics.message_count
    (bag / "wbag_2.mcap").unlink()
    src = open_bag(bag)
    msgs = list(src.messages())
    assert len(msgs) == 6074 - lost == 4834
    assert [m.log_time_ns for m in msgs] == sorted(m.log_time_ns for m in msgs)
    assert any("wbag_2.mcap" in d and "missing" in d for d in src.damage)


def _edit_yaml(bag: Path, edit) -> None:
    meta = bag / "metadata.yaml"
    data = yaml.safe_load(meta.read_text())
    edit(data["rosbag2_bagfile_information"])
    meta.write_text(yaml.safe_dump(data))


def test_metadata_yaml_lying_about_counts(tmp_path: Path) -> None:
    bag = copy_interop("wbag", tmp_path)

    def lie(info: dict) -> None:
        info["message_count"] = 3
        for t in info["topics_with_message_count"]:
            if t["topic_metadata"]["name"] == "AAA":
                t["message_count"] = 1

    _edit_yaml(bag, lie)
    src = open_bag(bag)
    assert src.topic("AAA").message_count == 804  # the MCAP statistics, not the yaml
    assert sum(1 for _ in src.messages()) == 6074
    assert any("AAA" in d and "804" in d and "metadata.yaml" in d for d in src.damage)
    assert any("6074" in d for d in src.damage)


def test_metadata_yaml_lying_about_file_names(tmp_path: Path) -> None:
    bag = copy_interop("wbag", tmp_path)

    def lie(info: dict) -> None:
        info["relative_file_paths"] = [f"other_{i}.mcap" for i in range(5)]

    _edit_yaml(bag, lie)
    src = open_bag(bag)
    assert sum(1 for _ in src.messages()) == 6074
    assert any("other_0.mcap" in d and "missing" in d for d in src.damage)
    assert any("wbag_0.mcap" in d and "not listed" in d for d in src.damage)


def test_metadata_yaml_not_yaml(tmp_path: Path) -> None:
    bag = copy_interop("wbag", tmp_path)
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed\n  - : :")
    src = open_bag(bag)
    assert sum(1 for _ in src.messages()) == 6074
    assert any("metadata.yaml" in d for d in src.damage)


def test_unknown_schemas(tmp_path: Path) -> None:
    """A schema with an undefined dependency, a non-ROS schema encoding, no schema at all."""
    f = tmp_path / "odd.mcap"
    ok = make_message("std_msgs/msg/Float64", data=4.0)
    from pitchstab_ros.bag.types import jazzy_typestore

    cdr = bytes(jazzy_typestore().serialize_cdr(ok, "std_msgs/msg/Float64"))
    with f.open("wb") as fh:
        w = McapWriter(fh, compression=CompressionType.NONE)
        w.start(profile="ros2", library="test")
        good = w.register_schema("std_msgs/msg/Float64", "ros2msg", b"float64 data\n")
        bad = w.register_schema("foo_msgs/msg/Bar", "ros2msg", b"foo_msgs/Baz baz\nfloat64 x\n")
        js = w.register_schema("foo_msgs/msg/Json", "jsonschema", b"{}")
        channels = {
            "/good": w.register_channel("/good", "cdr", good),
            "/bar": w.register_channel("/bar", "cdr", bad),
            "/json": w.register_channel("/json", "cdr", js),
            "/schemaless": w.register_channel("/schemaless", "cdr", 0),
        }
        for i in range(3):
            for cid in channels.values():
                w.add_message(cid, log_time=100 + i, data=cdr, publish_time=100 + i)
        w.finish()
    src = open_bag(f)
    assert set(src.undecodable_topics) == {"/bar", "/json", "/schemaless"}
    assert (
        "incomplete" in src.undecodable_topics["/bar"]
        or "foo_msgs" in src.undecodable_topics["/bar"]
    )
    assert "jsonschema" in src.undecodable_topics["/json"]
    assert "no schema" in src.undecodable_topics["/schemaless"]
    msgs = list(src.messages())
    assert [m.topic for m in msgs] == ["/good"] * 3 and all(m.msg.data == 4.0 for m in msgs)
    assert {t.name: t.message_count for t in src.topics} == dict.fromkeys(channels, 3)


def test_not_a_bag(tmp_path: Path) -> None:
    with pytest.raises(BagError, match="no such bag"):
        open_bag(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagError, match="not a rosbag2 bag"):
        open_bag(tmp_path / "empty")
    text = tmp_path / "notes.mcap"
    text.write_text("hello, this is not a bag")
    with pytest.raises(BagError, match="not an MCAP file"):
        open_bag(text)
    stub = tmp_path / "stub.mcap"
    stub.write_bytes(b"\x89MCAP0\r\n\x01\x02")
    with pytest.raises(BagError, match="nothing readable"):
        open_bag(stub)
    sq = tmp_path / "sq"
    sq.mkdir()
    (sq / "metadata.yaml").write_text(
        yaml.safe_dump(
            {
                "rosbag2_bagfile_information": {
                    "version": 5,
                    "storage_identifier": "sqlite3",
                    "relative_file_paths": ["sq_0.db3"],
                    "topics_with_message_count": [],
                }
            }
        )
    )
    with pytest.raises(BagError, match="sqlite3"):
        open_bag(sq)
    for err in ("nope", "empty", "notes.mcap", "sq"):
        try:
            open_bag(tmp_path / err)
        except BagError as exc:
            assert "\n" not in str(exc)


@pytest.mark.parametrize("compression", ["", "zstd"])
def test_random_damage_never_crashes(tmp_path: Path, compression: str) -> None:
    """Seeded random truncations and byte flips: a BagError at open or a clean iteration whose
    every message is the one written (CRCs catch corrupted chunk data)."""
    seed = 20240613 + len(compression)
    rng = random.Random(seed)
    print(f"random damage seed {seed}")
    pristine = tmp_path / "pristine"
    f0 = write_numbered(pristine, compression=compression, n=300, chunk=1024)
    good = f0.read_bytes()
    outcomes = {"error": 0, "read": 0}
    for trial in range(40):
        case = tmp_path / f"t{trial}"
        shutil.copytree(pristine, case)
        f = case / f0.name
        raw = bytearray(good)
        kind = rng.choice(["truncate", "flip", "zero"])
        pos = rng.randrange(8, len(raw))
        if kind == "truncate":
            raw = raw[:pos]
        elif kind == "flip":
            for _ in range(rng.randint(1, 8)):
                raw[rng.randrange(8, len(raw))] ^= 1 << rng.randrange(8)
        else:
            raw[pos : pos + rng.randint(1, 200)] = bytes(min(200, len(raw) - pos))
        f.write_bytes(bytes(raw))
        try:
            src = open_bag(case)
        except BagError as exc:
            assert "\n" not in str(exc)
            outcomes["error"] += 1
            continue
        check_values(list(src.messages()))
        outcomes["read"] += 1
    assert outcomes["read"] > 0
