"""Salvaged records with garbage log times: counted and reported as damage, never delivered.

A record whose log time lies outside its chunk's own time range (chunk index and header), or
outside the summary's range, is damage. The bags are built in tmp_path with Float64 messages
whose value is their index and whose log time is ``T0 + index ms`` (as in test_bag_damage), so
every message read back is checked against what was written; garbage 8-byte times are written
over the log-time field of chosen message records, at offsets computed from the MCAP layout.
"""

from __future__ import annotations

import random
import struct
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from test_bag_damage import DT, T0, check_values, chunk_indexes, write_numbered

from pitchstab_ros.bag import make_message, open_bag
from pitchstab_ros.bag.types import jazzy_typestore

N = 600
REC = 9  # opcode + length of every record
MSG_HEAD = 22  # channel id, sequence, log time, publish time
LOG_TIME_AT = REC + 2 + 4  # the log time within a message record
GARBAGE = [2**63 + 12345, 7, T0 + 10**15]  # far future, before the flight, inside no chunk


def cdr(value: float) -> bytes:
    return bytes(
        jazzy_typestore().serialize_cdr(
            make_message("std_msgs/msg/Float64", data=value), "std_msgs/msg/Float64"
        )
    )


def write_plain_mcap(path: Path, *, crcs: bool, chunked: bool = True, n: int = N) -> Path:
    """The numbered messages, uncompressed, with the mcap library's writer (chunk CRCs as
    asked; ``chunked=False`` writes loose message records)."""
    with path.open("wb") as fh:
        w = McapWriter(
            fh,
            compression=CompressionType.NONE,
            chunk_size=2048,
            enable_crcs=crcs,
            use_chunking=chunked,
        )
        w.start(profile="ros2", library="test")
        sid = w.register_schema("std_msgs/msg/Float64", "ros2msg", b"float64 data\n")
        alt = w.register_channel("/altitude", "cdr", sid)
        vel = w.register_channel("/velocity", "cdr", sid)
        for i in range(n):
            t = T0 + i * DT
            w.add_message(vel if i % 2 else alt, log_time=t, data=cdr(float(i)), publish_time=t)
        w.finish()
    return path


def message_offsets(raw: bytes, start: int, end: int) -> list[tuple[int, int]]:
    """(file offset of the record, log time) of every message record in ``raw[start:end]``,
    which holds uncompressed records (a chunk's records or the data section)."""
    out = []
    pos = start
    while pos + REC <= end:
        op, length = struct.unpack_from("<BQ", raw, pos)
        if op == 5:
            (lt,) = struct.unpack_from("<Q", raw, pos + LOG_TIME_AT)
            out.append((pos, lt))
        pos += REC + length
    return out


def chunk_records_span(raw: bytes, ci) -> tuple[int, int]:
    """File span of an uncompressed chunk's records."""
    p = ci.chunk_start_offset + REC + 8 + 8 + 8 + 4
    (clen,) = struct.unpack_from("<I", raw, p)
    p += 4 + clen
    (rlen,) = struct.unpack_from("<Q", raw, p)
    return p + 8, p + 8 + rlen


def put_time(raw: bytearray, record_at: int, t: int) -> None:
    struct.pack_into("<Q", raw, record_at + LOG_TIME_AT, t)


def index_of(t: int) -> int:
    return (t - T0) // DT


def assert_in_range_and_reported(src, msgs: list, where: str) -> None:
    times = [m.log_time_ns for m in msgs]
    assert all(src.start_ns <= t <= src.end_ns for t in times)
    hits = [d for d in src.damage if "outside" in d and where in d]
    assert hits, src.damage
    assert all("\n" not in d for d in src.damage)


@pytest.mark.parametrize("garbage", GARBAGE)
def test_garbage_time_in_a_chunk_without_crc_is_damage(tmp_path: Path, garbage: int) -> None:
    """An indexed bag whose chunks carry no CRC: the chunk is read through its index, the records
    with garbage times are dropped and reported with the file and the chunk."""
    f = write_plain_mcap(tmp_path / "b.mcap", crcs=False)
    chunks = chunk_indexes(f)
    raw = bytearray(f.read_bytes())
    k = len(chunks) // 2
    recs = message_offsets(raw, *chunk_records_span(raw, chunks[k]))
    hit = [recs[0], recs[len(recs) // 2], recs[-1]]
    for at, _ in hit:
        put_time(raw, at, garbage)
    f.write_bytes(bytes(raw))
    src = open_bag(f)
    msgs = list(src.messages())
    got = check_values(msgs)
    assert set(got) == set(range(N)) - {index_of(t) for _, t in hit}
    where = f"{f}: chunk {k} at offset {chunks[k].chunk_start_offset}"
    assert_in_range_and_reported(src, msgs, where)
    assert any(f"{where}: 3 message(s)" in d for d in src.damage), src.damage
    assert (src.start_ns, src.end_ns) == (T0, T0 + (N - 1) * DT)
    raw_times = [t for t, _, _ in open_bag(f).raw_messages()]
    assert raw_times == [m.log_time_ns for m in msgs]  # the replay's path drops them too


def test_garbage_time_in_the_cut_chunk_of_a_truncated_file(tmp_path: Path) -> None:
    """The chunk cut by a truncation is salvaged without a CRC to check it: a garbage time in
    what is left of it is dropped and reported; the file's start and end stay true."""
    f = write_numbered(tmp_path / "b", compression="")
    chunks = chunk_indexes(f)
    k = len(chunks) // 2
    raw = bytearray(f.read_bytes())
    recs = message_offsets(raw, *chunk_records_span(raw, chunks[k]))
    put_time(raw, recs[1][0], GARBAGE[0])
    put_time(raw, recs[2][0], GARBAGE[1])
    cut = recs[len(recs) // 2][0] + 20  # inside a later record of the same chunk
    f.write_bytes(bytes(raw[:cut]))
    src = open_bag(tmp_path / "b")
    msgs = list(src.messages())
    got = check_values(msgs)
    last = index_of(recs[len(recs) // 2 - 1][1])  # salvaged up to the cut
    assert got == [
        i for i in range(last + 1) if i not in (index_of(recs[1][1]), index_of(recs[2][1]))
    ]
    where = f"{f}: chunk {k} at offset {chunks[k].chunk_start_offset}"
    assert_in_range_and_reported(src, msgs, where)
    assert src.end_ns == T0 + max(got) * DT and src.start_ns == T0
    counts = {t.name: t.message_count for t in src.topics}
    assert sum(counts.values()) == len(got)  # the scan's counts leave the damage out


def test_bit_flips_in_log_times_of_a_chunk(tmp_path: Path) -> None:
    """Single high-bit flips in the log times of a chunk without CRC: out of range, dropped;
    a low-bit flip that keeps the time inside the chunk's range cannot be told from data and
    is delivered (with its true value)."""
    f = write_plain_mcap(tmp_path / "b.mcap", crcs=False)
    chunks = chunk_indexes(f)
    raw = bytearray(f.read_bytes())
    k = 1
    recs = message_offsets(raw, *chunk_records_span(raw, chunks[k]))
    flipped = []
    for j, bit in ((0, 62), (3, 40), (5, 33)):
        at, t = recs[j]
        raw[at + LOG_TIME_AT + bit // 8] ^= 1 << (bit % 8)
        flipped.append(index_of(t))
    f.write_bytes(bytes(raw))
    src = open_bag(f)
    msgs = list(src.messages())
    got = [(m.log_time_ns - T0) // DT for m in msgs]
    assert set(got) == set(range(N)) - set(flipped)
    where = f"{f}: chunk {k} at offset {chunks[k].chunk_start_offset}"
    assert_in_range_and_reported(src, msgs, where)


def test_garbage_times_over_loose_records(tmp_path: Path) -> None:
    """Unchunked records (no chunk range): the summary's Statistics range still holds."""
    f = write_plain_mcap(tmp_path / "b.mcap", crcs=True, chunked=False)
    raw = bytearray(f.read_bytes())
    with f.open("rb") as fh:
        assert make_reader(fh).get_summary().statistics.message_count == N
    recs = message_offsets(raw, 8, len(raw))
    assert [t for _, t in recs] == [T0 + i * DT for i in range(N)]
    for j in (10, 11, 300):
        put_time(raw, recs[j][0], GARBAGE[0] + j)
    f.write_bytes(bytes(raw))
    src = open_bag(f)
    msgs = list(src.messages())
    got = check_values(msgs)
    assert set(got) == set(range(N)) - {10, 11, 300}
    assert_in_range_and_reported(src, msgs, f"{f}: message records outside chunks")
    assert any("3 message(s)" in d for d in src.damage)


def test_damaged_chunk_header_times_with_a_good_crc(tmp_path: Path) -> None:
    """Garbage over a chunk header's time fields: the summary's chunk index no longer matches,
    the file is scanned; the chunk's CRC vouches for its records, which are all read, and the
    header is reported."""
    f = write_numbered(tmp_path / "b", compression="zstd")
    chunks = chunk_indexes(f)
    k = 2
    raw = bytearray(f.read_bytes())
    struct.pack_into("<QQ", raw, chunks[k].chunk_start_offset + REC, 5, 9)
    f.write_bytes(bytes(raw))
    src = open_bag(tmp_path / "b")
    assert check_values(list(src.messages())) == list(range(N))
    assert any("header's time range [5, 9]" in d and f"chunk {k}" in d for d in src.damage)


def test_random_garbage_times_never_delivered(tmp_path: Path) -> None:
    """Seeded: garbage 8-byte times over random records of random chunks (no CRC), some files
    truncated after: every message read is one written, at its own time."""
    seed = 20261217
    rng = random.Random(seed)
    print(f"garbage-times seed {seed}")
    pristine = write_plain_mcap(tmp_path / "p.mcap", crcs=False)
    good = pristine.read_bytes()
    chunks = chunk_indexes(pristine)
    recs_of = [(ci, message_offsets(good, *chunk_records_span(good, ci))) for ci in chunks]
    for trial in range(30):
        raw = bytearray(good)
        hit: set[int] = set()
        for _ in range(rng.randint(1, 6)):
            ci, recs = rng.choice(recs_of)
            at, t = rng.choice(recs)
            garbage = rng.choice(
                [
                    rng.randrange(ci.message_end_time + 1, 2**64),  # later than its chunk
                    rng.randrange(ci.message_start_time),  # earlier than its chunk
                    ci.message_end_time + rng.randint(1, 10 * DT),  # just after it
                ]
            )
            put_time(raw, at, garbage)
            hit.add(index_of(t))
        cut = rng.random() < 0.3
        if cut:
            raw = raw[: rng.randrange(len(raw) // 2, len(raw))]
        f = tmp_path / f"t{trial}.mcap"
        f.write_bytes(bytes(raw))
        src = open_bag(f)
        msgs = list(src.messages())
        got = check_values(msgs)  # each at its own time with its own value, in order
        assert not set(got) & hit, f"trial {trial}: garbage times delivered"
        if not cut:
            assert set(got) == set(range(N)) - hit
            assert any("outside" in d for d in src.damage)


def test_undecodable_cdr_in_a_chunk_without_crc_is_not_delivered_raw(tmp_path: Path) -> None:
    """No CRC vouches for the chunk: a record whose CDR does not decode (a broken encapsulation
    header, a cut body) is damage even for raw readers (the replay copies what it reads raw
    into its output bag, which must read back); the others come out unchanged."""
    f = write_plain_mcap(tmp_path / "b.mcap", crcs=False)
    chunks = chunk_indexes(f)
    raw = bytearray(f.read_bytes())
    recs = message_offsets(raw, *chunk_records_span(raw, chunks[1]))
    at, t = recs[3]
    raw[at + REC + MSG_HEAD + 1] = 0x7F  # encapsulation kind 0x007f: not CDR
    f.write_bytes(bytes(raw))
    src = open_bag(f)
    got = [(lt, bytes(d)) for lt, _, d in src.raw_messages()]
    assert [lt for lt, _ in got] == [T0 + i * DT for i in range(N) if i != index_of(t)]
    assert all(d == cdr(float(index_of(lt))) for lt, d in got)
    where = f"{f}: chunk 1 at offset {chunks[1].chunk_start_offset}"
    assert any(where in d and "could not be decoded" in d for d in src.damage), src.damage
    raw_msgs = list(open_bag(f).messages(decode=False))
    assert [m.log_time_ns for m in raw_msgs] == [lt for lt, _ in got]


def test_messages_of_an_unreadable_channel_record_are_reported(tmp_path: Path) -> None:
    """No summary (cut off) and the /altitude channel record damaged: that channel is unknown,
    its messages are reported as on an unknown channel id (in every reading mode), the other
    topic is read whole."""
    f = write_numbered(tmp_path / "b")
    raw = bytearray(f.read_bytes()[:-100])
    pos = 8
    while (
        True
    ):  # the first Channel record of the data section (our writer: /velocity, then /altitude)
        op, length = struct.unpack_from("<BQ", raw, pos)
        if op == 4 and b"/altitude" in raw[pos : pos + REC + length]:
            break
        pos += REC + length
    raw[pos + REC + 8] = 0xFF  # the topic name is no longer UTF-8
    f.write_bytes(bytes(raw))
    for read in ("decode", "raw", "tuple"):
        src = open_bag(tmp_path / "b")
        if read == "tuple":
            times = [t for t, _, _ in src.raw_messages()]
        else:
            times = [m.log_time_ns for m in src.messages(decode=read == "decode")]
        assert times == [T0 + i * DT for i in range(1, N, 2)]
        assert any("unreadable channel record" in d for d in src.damage)
        assert any("on unknown channel id" in d for d in src.damage), (read, src.damage)
