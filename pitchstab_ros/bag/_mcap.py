"""A small MCAP writer for the hot path: chunked, indexed, with Statistics and CRCs.

Why not ``mcap.writer.Writer``: it costs 6.6 us per message uncompressed and 10 us with zstd
(rosbags' writer 4.2 us), more than the whole per-message budget of the replay
(bench/bench_replay.py). This writer packs each message with one ``struct`` call into the chunk
buffer (about 0.7 us per message). It writes exactly the records of the MCAP specification
(https://mcap.dev/spec) that rosbag2's MCAP plugin writes: Header, Schema and Channel records in
the data section, chunks with per-channel MessageIndex records, Metadata, DataEnd, and a summary
section with the Schemas and Channels repeated, Statistics, ChunkIndex and MetadataIndex records,
SummaryOffset records and a Footer with the summary CRC. The tests read its files back with the
``mcap`` library (seeking and streaming readers, CRCs validated), rosbags and mcap_ros2.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Callable, Mapping
from typing import IO

import lz4.frame
import zstandard

from .errors import BagError
from .mcap_records import (
    MAGIC,
    MESSAGE_RECORD,
    OP_CHANNEL,
    OP_CHUNK,
    OP_CHUNK_INDEX,
    OP_DATA_END,
    OP_FOOTER,
    OP_HEADER,
    OP_MESSAGE,
    OP_MESSAGE_INDEX,
    OP_METADATA,
    OP_METADATA_INDEX,
    OP_SCHEMA,
    OP_STATISTICS,
    OP_SUMMARY_OFFSET,
    RECORD,
    TIME_MAX,
    U16,
    U32,
    U64,
)

ZSTD_LEVEL = 1


def _str(s: str) -> bytes:
    b = s.encode("utf-8")
    return U32.pack(len(b)) + b


def _bytes(b: bytes) -> bytes:
    return U32.pack(len(b)) + b


def _map(m: Mapping[str, str]) -> bytes:
    body = b"".join(_str(k) + _str(v) for k, v in m.items())
    return U32.pack(len(body)) + body


def _record(op: int, body: bytes) -> bytes:
    return RECORD.pack(op, len(body)) + body


class McapFileWriter:
    """Write an MCAP file to a binary stream (positioned at its start).

    Parameters
    ----------
    stream
        Writable binary file object.
    profile, library
        Header record fields (``"ros2"`` for rosbag2).
    chunk_size
        Uncompressed chunk size, bytes, before a chunk is closed.
    compression
        ``""``, ``"zstd"`` or ``"lz4"``.
    """

    def __init__(
        self,
        stream: IO[bytes],
        *,
        profile: str,
        library: str,
        chunk_size: int = 1 << 20,
        compression: str = "zstd",
    ) -> None:
        if compression not in ("", "zstd", "lz4"):
            raise ValueError(f"compression must be '', 'zstd' or 'lz4', got {compression!r}")
        self._out = stream
        self._pos = 0
        self._chunk_size = max(int(chunk_size), 64)
        self._compression = compression
        # zstd level 1: on the replay's 1 MiB chunks (mostly envelopes) 2.0 ms a chunk against
        # level 3's 3.0 ms, compressed to 20.8 % against 20.6 %.
        self._zstd = zstandard.ZstdCompressor(level=ZSTD_LEVEL) if compression == "zstd" else None
        self._schemas: list[bytes] = []  # records, for the summary
        self._channels: list[bytes] = []
        self._chunk_indexes: list[bytes] = []
        self._metadata_indexes: list[bytes] = []
        self._channel_counts: dict[int, int] = {}  # messages in the chunks written
        self._buf = bytearray()  # the open chunk's records (one buffer, cleared per chunk)
        # channel -> [t0, off0, t1, off1, ...] of the open chunk (one list per channel)
        self._index: dict[int, list[int]] = {}
        self._writers: dict[int, Callable[[int, bytes | memoryview], None]] = {}
        #: Set (to the reason) when no more messages may be written: the message writers then
        #: raise BagError with it.
        self.closed_reason: str | None = None
        self._n_schemas = 0
        self._n_channels = 0
        self._n_metadata = 0
        self._n_chunks = 0
        self._count = 0
        self._t_min = TIME_MAX
        self._t_max = 0
        self._new_chunk()
        self._write(MAGIC)
        self._write(_record(OP_HEADER, _str(profile) + _str(library)))

    # -- low level ---------------------------------------------------------------------------
    def _write(self, b: bytes | bytearray | memoryview) -> None:
        self._out.write(b)
        self._pos += len(b)

    def _new_chunk(self) -> None:
        self._buf.clear()
        for idx in self._index.values():
            idx.clear()
        self._c_min = TIME_MAX
        self._c_max = 0

    # -- records -----------------------------------------------------------------------------
    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Write a Schema record; returns its id (1, 2, ...)."""
        self._n_schemas += 1
        sid = self._n_schemas
        rec = _record(OP_SCHEMA, U16.pack(sid) + _str(name) + _str(encoding) + _bytes(data))
        self._schemas.append(rec)
        self._write(rec)
        return sid

    def add_channel(
        self, topic: str, message_encoding: str, schema_id: int, metadata: Mapping[str, str]
    ) -> int:
        """Write a Channel record; returns its id (1, 2, ...)."""
        self._n_channels += 1
        cid = self._n_channels
        body = (
            U16.pack(cid)
            + U16.pack(schema_id)
            + _str(topic)
            + _str(message_encoding)
            + _map(metadata)
        )
        rec = _record(OP_CHANNEL, body)
        self._channels.append(rec)
        self._channel_counts[cid] = 0
        self._index[cid] = []
        self._write(rec)
        return cid

    def add_message(self, channel_id: int, log_time: int, data: bytes) -> None:
        """Append a Message record (publish time = log time, sequence 0) to the open chunk.

        Raises KeyError for a channel id :meth:`add_channel` did not return."""
        add = self._writers.get(channel_id)
        if add is None:
            add = self._writers[channel_id] = self.message_writer(channel_id)
        add(log_time, data)

    def message_writer(self, channel_id: int) -> Callable[[int, bytes | memoryview], None]:
        """:meth:`add_message` on one channel, with the lookups done once: a function
        ``(log_time, data) -> None`` (the replay writes ~10^6 messages through these). It raises
        BagError once :attr:`closed_reason` is set.

        Raises KeyError for a channel id :meth:`add_channel` did not return."""
        idx = self._index[channel_id]
        buf = self._buf
        pack = MESSAGE_RECORD.pack
        chunk_size = self._chunk_size

        def add(log_time: int, data: bytes | memoryview) -> None:
            if self.closed_reason is not None:
                raise BagError(self.closed_reason)
            off = len(buf)
            buf.extend(pack(OP_MESSAGE, 22 + len(data), channel_id, 0, log_time, log_time))
            buf.extend(data)
            idx.append(log_time)
            idx.append(off)
            if log_time < self._c_min:  # noqa: PLR1730 - hot path, min() is slower
                self._c_min = log_time
            if log_time > self._c_max:  # noqa: PLR1730 - hot path, max() is slower
                self._c_max = log_time
            if len(buf) >= chunk_size:
                self._flush_chunk()

        return add

    def add_metadata(self, name: str, metadata: Mapping[str, str]) -> None:
        """Write a Metadata record (outside chunks) and remember its index entry."""
        self._flush_chunk()
        rec = _record(OP_METADATA, _str(name) + _map(metadata))
        start = self._pos
        self._write(rec)
        self._n_metadata += 1
        self._metadata_indexes.append(
            _record(OP_METADATA_INDEX, U64.pack(start) + U64.pack(len(rec)) + _str(name))
        )

    def _flush_chunk(self) -> None:
        """Write the buffered chunk, its message indexes, and remember its chunk index entry.

        Everything is built first and written with one write, and only then are the counts
        taken and the buffer cleared: an exception raised while the chunk is built (a
        KeyboardInterrupt landing in the compression) leaves the writer as it was, the chunk
        still buffered and written once at :meth:`finish`.
        """
        buf = self._buf
        if not buf:
            return
        records = bytes(buf)
        crc = zlib.crc32(records)
        if self._compression == "zstd":
            assert self._zstd is not None
            payload = self._zstd.compress(records)
        elif self._compression == "lz4":
            payload = lz4.frame.compress(records)
        else:
            payload = records
        c_min, c_max = self._c_min, self._c_max
        head = (
            U64.pack(c_min)
            + U64.pack(c_max)
            + U64.pack(len(records))
            + U32.pack(crc)
            + _str(self._compression)
            + U64.pack(len(payload))
        )
        chunk_start = self._pos
        parts = [RECORD.pack(OP_CHUNK, len(head) + len(payload)), head, payload]
        chunk_len = RECORD.size + len(head) + len(payload)
        pos = index_start = chunk_start + chunk_len
        offsets = []
        counts = []
        for cid in sorted(self._index):
            flat = self._index[cid]
            if not flat:
                continue
            counts.append((cid, len(flat) // 2))
            entries = struct.pack(f"<{len(flat)}Q", *flat)
            rec = _record(OP_MESSAGE_INDEX, U16.pack(cid) + _bytes(entries))
            offsets.append((cid, pos))
            parts.append(rec)
            pos += len(rec)
        index_len = pos - index_start
        off_map = b"".join(U16.pack(c) + U64.pack(o) for c, o in offsets)
        chunk_index = _record(
            OP_CHUNK_INDEX,
            U64.pack(c_min)
            + U64.pack(c_max)
            + U64.pack(chunk_start)
            + U64.pack(chunk_len)
            + U32.pack(len(off_map))
            + off_map
            + U64.pack(index_len)
            + _str(self._compression)
            + U64.pack(len(payload))
            + U64.pack(len(records)),
        )
        # The state changes: one write, then the counts and a cleared buffer.
        self._write(b"".join(parts))
        self._new_chunk()
        self._chunk_indexes.append(chunk_index)
        self._n_chunks += 1
        for cid, n in counts:
            self._channel_counts[cid] += n
            self._count += n
        self._t_min = min(self._t_min, c_min)
        self._t_max = max(self._t_max, c_max)

    # -- finishing ---------------------------------------------------------------------------
    def finish(self) -> None:
        """Close the last chunk, write DataEnd, the summary section and the footer."""
        if self.closed_reason is None:
            self.closed_reason = "the MCAP file is finished"
        self._flush_chunk()
        self._write(_record(OP_DATA_END, U32.pack(0)))
        summary_start = self._pos
        summary = bytearray()
        groups: list[tuple[int, int, int]] = []

        def group(op: int, records: list[bytes]) -> None:
            if not records:
                return
            start = summary_start + len(summary)
            for r in records:
                summary.extend(r)
            groups.append((op, start, summary_start + len(summary) - start))

        counts = b"".join(U16.pack(c) + U64.pack(n) for c, n in self._channel_counts.items())
        stats = _record(
            OP_STATISTICS,
            U64.pack(self._count)
            + U16.pack(self._n_schemas)
            + U32.pack(self._n_channels)
            + U32.pack(0)  # attachments
            + U32.pack(self._n_metadata)
            + U32.pack(self._n_chunks)
            + U64.pack(self._t_min if self._count else 0)
            + U64.pack(self._t_max if self._count else 0)
            + U32.pack(len(counts))
            + counts,
        )
        group(OP_SCHEMA, self._schemas)
        group(OP_CHANNEL, self._channels)
        group(OP_STATISTICS, [stats])
        group(OP_CHUNK_INDEX, self._chunk_indexes)
        group(OP_METADATA_INDEX, self._metadata_indexes)
        summary_offset_start = summary_start + len(summary)
        for op, start, length in groups:
            summary.extend(
                _record(OP_SUMMARY_OFFSET, bytes([op]) + U64.pack(start) + U64.pack(length))
            )
        footer_head = (
            RECORD.pack(OP_FOOTER, 20) + U64.pack(summary_start) + U64.pack(summary_offset_start)
        )
        crc = zlib.crc32(footer_head, zlib.crc32(summary))
        self._write(summary)
        self._write(footer_head + U32.pack(crc))
        self._write(MAGIC)

    @property
    def message_count(self) -> int:
        """Messages written so far (including the open chunk)."""
        flushed = sum(self._channel_counts.values())
        return flushed + sum(len(flat) for flat in self._index.values()) // 2

    def channel_count(self, channel_id: int) -> int:
        """Messages written so far on a channel."""
        return self._channel_counts[channel_id] + len(self._index[channel_id]) // 2

    @property
    def time_range(self) -> tuple[int, int] | None:
        """(first, last) log time written so far, ns; None before the first message."""
        if not self.message_count:
            return None
        lo, hi = self._t_min, self._t_max
        if self._buf:
            lo, hi = min(lo, self._c_min), max(hi, self._c_max)
        return lo, hi
