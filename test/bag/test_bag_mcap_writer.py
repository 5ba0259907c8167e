"""The small MCAP writer (pitchstab_ros.bag._mcap) against the mcap library's readers and the spec.

Independent checks: the mcap library's seeking and streaming readers with CRC validation, its
record parser for the MessageIndex/ChunkIndex/Statistics records, a summary CRC computed here
from the MCAP specification, and rosbags' MCAP reader.
"""

from __future__ import annotations

import contextlib
import struct
import zlib
from io import BytesIO
from pathlib import Path

import pytest
from mcap.reader import NonSeekingReader, make_reader
from mcap.records import Chunk, ChunkIndex, MessageIndex, Statistics
from mcap.stream_reader import StreamReader, breakup_chunk
from rosbags.highlevel import AnyReader

from pitchstab_ros.bag import BagWriter, make_message


def _write(path: Path, compression: str) -> list[tuple[str, int, float]]:
    """Two topics from the start, a third added after some chunks; times not monotonic."""
    written = []
    with BagWriter(path, compression=compression, chunk_size=700) as w:
        w.add_topic("/a", "std_msgs/msg/Float64")
        w.add_topic("/b", "std_msgs/msg/Float64")
        for i in range(300):
            topic = "/a" if i % 3 else "/b"
            t = 10_000 + i * 1000 + (500 if i % 7 == 0 else 0)  # some out of order
            w.write(topic, t, make_message("std_msgs/msg/Float64", data=float(i)))
            written.append((topic, t, float(i)))
            if i == 150:
                w.add_topic("/c", "std_msgs/msg/String")
            if i > 150 and i % 10 == 0:
                w.write("/c", t, make_message("std_msgs/msg/String", data=f"s{i}"))
                written.append(("/c", t, f"s{i}"))
    return written


@pytest.fixture(params=[False, True], ids=["inline", "background"])
def background(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> bool:
    """Every chunk compressed in the flushing thread, or every chunk in a worker thread."""
    from pitchstab_ros.bag import _mcap

    monkeypatch.setattr(_mcap, "BACKGROUND_MIN", 0 if request.param else 1 << 62)
    return request.param


@pytest.mark.parametrize("compression", ["", "zstd", "lz4"])
def test_mcap_library_reads_everything_with_crcs(
    tmp_path: Path, compression: str, background: bool
) -> None:
    bag = tmp_path / "w"
    written = _write(bag, compression)
    (f,) = bag.glob("*.mcap")
    with f.open("rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        summary = reader.get_summary()
        got = [(ch.topic, m.log_time) for _, ch, m in reader.iter_messages(log_time_order=True)]
    assert sorted(got, key=lambda x: x[1]) == got
    assert sorted(got) == sorted((t, ts) for t, ts, _ in written)
    assert len(summary.chunk_indexes) > 5
    st = summary.statistics
    assert st.message_count == len(written)
    by_topic = {ch.topic: cid for cid, ch in summary.channels.items()}
    for topic, cid in by_topic.items():
        assert st.channel_message_counts[cid] == sum(1 for w in written if w[0] == topic)
    assert st.message_start_time == min(w[1] for w in written)
    assert st.message_end_time == max(w[1] for w in written)
    assert st.chunk_count == len(summary.chunk_indexes)
    with f.open("rb") as fh:  # the streaming reader validates every chunk CRC on the way
        n = sum(1 for _ in NonSeekingReader(fh, validate_crcs=True).iter_messages())
    assert n == len(written)


@pytest.mark.parametrize("compression", ["", "zstd"])
def test_indexes_point_at_the_records(tmp_path: Path, compression: str, background: bool) -> None:
    bag = tmp_path / "w"
    _write(bag, compression)
    (f,) = bag.glob("*.mcap")
    data = f.read_bytes()
    records = list(StreamReader(BytesIO(data), emit_chunks=True).records)
    chunk_at: dict[int, Chunk] = {}
    pos = 8
    for rec in records:  # walk record offsets (opcode 1 + length 8 + body)
        (length,) = struct.unpack_from("<Q", data, pos + 1)
        if isinstance(rec, Chunk):
            chunk_at[pos] = rec
        pos += 9 + length
        if pos >= len(data) - 8:
            break
    indexes = [r for r in records if isinstance(r, ChunkIndex)]
    assert indexes and {ci.chunk_start_offset for ci in indexes} == set(chunk_at)
    for ci in indexes:
        chunk = chunk_at[ci.chunk_start_offset]
        msgs = [r for r in breakup_chunk(chunk, validate_crc=True) if hasattr(r, "log_time")]
        assert ci.message_start_time == min(m.log_time for m in msgs)
        assert ci.message_end_time == max(m.log_time for m in msgs)
        assert ci.compression == compression and ci.compressed_size == len(chunk.data)
        # every message index entry points at a message of that channel and time
        plain = chunk.data if compression == "" else __import__("zstandard").decompress(chunk.data)
        assert ci.uncompressed_size == len(plain) and chunk.uncompressed_crc == zlib.crc32(plain)
        n = 0
        for cid, offset in ci.message_index_offsets.items():
            (mi,) = [
                r
                for r in StreamReader(BytesIO(data[offset:]), skip_magic=True).records
                if isinstance(r, MessageIndex)
            ][:1]
            assert mi.channel_id == cid
            for log_time, rec_off in mi.records:
                op, _, ch, _, lt = struct.unpack_from("<BQHIQ", plain, rec_off)
                assert (op, ch, lt) == (5, cid, log_time)
                n += 1
        assert n == len(msgs)
    assert any(isinstance(r, Statistics) for r in records)


def test_summary_crc_and_offsets_follow_the_spec(tmp_path: Path) -> None:
    bag = tmp_path / "w"
    _write(bag, "zstd")
    (f,) = bag.glob("*.mcap")
    data = f.read_bytes()
    assert data[:8] == data[-8:] == b"\x89MCAP0\r\n"
    footer = data[-8 - 29 : -8]
    op, length, summary_start, summary_offset_start, crc = struct.unpack("<BQQQI", footer)
    assert (op, length) == (0x02, 20)
    assert crc == zlib.crc32(data[summary_start : len(data) - 8 - 4])
    # each summary offset names a group of records of its opcode
    pos = summary_offset_start
    groups = []
    while pos < len(data) - 8 - 29:
        rop, rlen = struct.unpack_from("<BQ", data, pos)
        assert rop == 0x0E
        gop, gstart, glen = struct.unpack_from("<BQQ", data, pos + 9)
        groups.append(gop)
        p = gstart
        while p < gstart + glen:
            assert data[p] == gop
            p += 9 + struct.unpack_from("<Q", data, p + 1)[0]
        assert p == gstart + glen
        pos += 9 + rlen
    assert groups == [0x03, 0x04, 0x0B, 0x08, 0x0D]


def test_rosbags_reads_the_bag(tmp_path: Path) -> None:
    bag = tmp_path / "w"
    written = _write(bag, "zstd")
    with AnyReader([bag]) as reader:
        got = [
            (c.topic, t, reader.deserialize(raw, c.msgtype).data) for c, t, raw in reader.messages()
        ]
    assert sorted(got, key=lambda x: (x[1], x[0], str(x[2]))) == sorted(
        written, key=lambda x: (x[1], x[0], str(x[2]))
    )


@pytest.mark.parametrize("compression", ["", "zstd", "lz4"])
def test_chunks_compressed_in_the_background_are_the_same_bytes(
    tmp_path: Path, compression: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A chunk compressed in a worker thread (written at the next flush) gives the file the
    same bytes as one compressed at its flush; 1 MiB chunks of the default size too."""
    from pitchstab_ros.bag import _mcap

    files = []
    for side, at in (("inline", 1 << 62), ("background", 0)):
        monkeypatch.setattr(_mcap, "BACKGROUND_MIN", at)
        bag = tmp_path / side / "w"
        _write(bag, compression)
        files.append((bag / "w_0.mcap").read_bytes())
        big = tmp_path / side / "big"
        with BagWriter(big, compression=compression) as w:
            w.add_topic("/a", "std_msgs/msg/Float64")
            for i in range(150_000):
                w.write_serialized("/a", 1000 * i, struct.pack("<4xd", float(i % 977)))
        files.append((big / "big_0.mcap").read_bytes())
    assert files[0] == files[2] and files[1] == files[3]
    reader = make_reader(BytesIO(files[3]), validate_crcs=True)
    assert reader.get_summary().statistics.message_count == 150_000
    assert len(reader.get_summary().chunk_indexes) > 2


@pytest.mark.parametrize("where", ["compression", "message index", "background wait"])
def test_an_exception_inside_a_chunk_flush_leaves_the_writer_consistent(
    where: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A KeyboardInterrupt raised while a chunk is being built (in its compression, in
    packing its message indexes, or in waiting for the chunk before it to compress in the
    background) changes nothing: the chunk stays buffered, and the finished file holds every
    message once, its statistics counting what its chunks hold."""
    from pitchstab_ros.bag import _mcap

    if where == "background wait":
        monkeypatch.setattr(_mcap, "BACKGROUND_MIN", 0)

    out = BytesIO()
    w = _mcap.McapFileWriter(out, profile="ros2", library="test", chunk_size=400)
    sid = w.add_schema("std_msgs/msg/Float64", "ros2msg", b"float64 data")
    cid = w.add_channel("/a", "cdr", sid, {})
    write = w.message_writer(cid)
    raised = []

    def interrupting(real):
        def call(*args):  # in the third flush, once
            if w._n_chunks == 2 and not raised:
                raised.append(True)
                raise KeyboardInterrupt
            return real(*args)

        return call

    if where == "compression":
        zstd = w._zstd
        w._zstd = type("Z", (), {"compress": staticmethod(interrupting(zstd.compress))})()
    elif where == "message index":
        monkeypatch.setattr(_mcap, "_bytes", interrupting(_mcap._bytes))
    else:
        monkeypatch.setattr(_mcap._Chunk, "result", interrupting(_mcap._Chunk.result))
    n = 200
    for i in range(n):
        # the message was added before the flush: go on, as the replay does
        with contextlib.suppress(KeyboardInterrupt):
            write(1000 + i, struct.pack("<4xd", float(i)))
    assert raised, "no flush was interrupted"
    w.finish()
    out.seek(0)
    reader = make_reader(out, validate_crcs=True)
    got = [m.log_time for _, _, m in reader.iter_messages()]
    assert sorted(got) == [1000 + i for i in range(n)]
    st = reader.get_summary().statistics
    assert st.message_count == n and st.channel_message_counts[cid] == n
    out.seek(0)
    assert sum(1 for _ in NonSeekingReader(out, validate_crcs=True).iter_messages()) == n


def test_a_compression_failing_in_the_background_is_done_again_at_the_write(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The worker thread's compression raises (once): the chunk is compressed again when it is
    written, and the file holds every message once, its CRCs valid."""
    from pitchstab_ros.bag import _mcap

    monkeypatch.setattr(_mcap, "BACKGROUND_MIN", 0)
    out = BytesIO()
    w = _mcap.McapFileWriter(out, profile="ros2", library="test", chunk_size=400)
    zstd = w._zstd
    failed = []

    def compress(data: bytes) -> bytes:
        if not failed:
            failed.append(True)
            raise MemoryError
        return zstd.compress(data)

    w._zstd = type("Z", (), {"compress": staticmethod(compress)})()
    sid = w.add_schema("std_msgs/msg/Float64", "ros2msg", b"float64 data")
    write = w.message_writer(w.add_channel("/a", "cdr", sid, {}))
    for i in range(200):
        write(1000 + i, struct.pack("<4xd", float(i)))
    w.finish()
    assert failed
    out.seek(0)
    reader = make_reader(out, validate_crcs=True)
    assert [m.log_time for _, _, m in reader.iter_messages()] == [1000 + i for i in range(200)]
    assert reader.get_summary().statistics.message_count == 200
