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

import contextlib
import struct
import threading
import zlib
from collections.abc import Callable, Iterable, Mapping
from typing import IO

import lz4.frame
import zstandard

from .errors import BagError
from .mcap_records import (
    CHUNK_TIMES,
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
# A chunk of at least this many bytes is compressed (and its CRC taken) in a worker thread while
# the next one fills: zstd and zlib release the GIL. The bytes written are the same.
BACKGROUND_MIN = 1 << 16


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
        self._pending: _Chunk | None = None  # the chunk compressing in the background
        self._started: _Chunk | None = None  # the last chunk started in the background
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

    # -- records -----------------------------------------------------------------------------
    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Write a Schema record; returns its id (1, 2, ...)."""
        self._write_pending()  # the records in the order they were made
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
        self._write_pending()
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
        buf = self._buf  # (the one chunk buffer and index list, cleared per chunk)
        extend, append, pack = buf.extend, idx.append, MESSAGE_RECORD.pack
        chunk_size = self._chunk_size

        def add(log_time: int, data: bytes | memoryview) -> None:
            if self.closed_reason is not None:
                raise BagError(self.closed_reason)
            off = len(buf)
            extend(pack(OP_MESSAGE, 22 + len(data), channel_id, 0, log_time, log_time))
            extend(data)
            append(log_time)  # the chunk's first and last times are taken at its flush
            append(off)
            if len(buf) >= chunk_size:
                self._flush_chunk()

        return add

    def add_metadata(self, name: str, metadata: Mapping[str, str]) -> None:
        """Write a Metadata record (outside chunks) and remember its index entry."""
        self._flush_chunk()
        self._write_pending()
        rec = _record(OP_METADATA, _str(name) + _map(metadata))
        start = self._pos
        self._write(rec)
        self._n_metadata += 1
        self._metadata_indexes.append(
            _record(OP_METADATA_INDEX, U64.pack(start) + U64.pack(len(rec)) + _str(name))
        )

    def _flush_chunk(self) -> None:
        """Close the buffered chunk: its records, message indexes and chunk index entry are
        written now, or, for a chunk of at least :data:`BACKGROUND_MIN` bytes, once its
        compression in a worker thread is done (at the next flush, :meth:`add_metadata` or
        :meth:`finish`; the file's bytes are the same).

        Everything is built first and only then are the counts taken and the buffer cleared:
        an exception raised while the chunk is built (a KeyboardInterrupt landing in the
        compression or in waiting for the previous chunk) leaves the writer as it was, the
        chunk still buffered and written once at :meth:`finish`.
        """
        buf = self._buf
        if not buf:
            return
        chunk = _Chunk(bytes(buf), self._index, self._compression, self._zstd)
        self._write_pending()
        if self._started is not None:  # one compression at a time (they share the compressor)
            self._started.join()
        if len(chunk.records) >= BACKGROUND_MIN:
            self._started = chunk
            chunk.start()
        else:
            self._write_chunk(chunk)
        # The state changes: the counts and a cleared buffer.
        self._new_chunk()
        self._n_chunks += 1
        for cid, n in chunk.counts:
            self._channel_counts[cid] += n
            self._count += n
        self._t_min = min(self._t_min, chunk.t_min)
        self._t_max = max(self._t_max, chunk.t_max)
        if chunk.ident is not None:
            self._pending = chunk

    def _write_pending(self) -> None:
        """Write the chunk compressing in the background, if any (waits for it)."""
        chunk = self._pending
        if chunk is not None:
            self._write_chunk(chunk)

    def _write_chunk(self, chunk: _Chunk) -> None:
        """Write a chunk record and its message indexes with one write; remember its chunk
        index entry."""
        crc, payload = chunk.result()
        records = chunk.records
        head = (
            CHUNK_TIMES.pack(chunk.t_min, chunk.t_max)
            + U64.pack(len(records))
            + U32.pack(crc)
            + _str(self._compression)
            + U64.pack(len(payload))
        )
        chunk_start = self._pos
        chunk_len = RECORD.size + len(head) + len(payload)
        parts = [RECORD.pack(OP_CHUNK, len(head) + len(payload)), head, payload]
        pos = index_start = chunk_start + chunk_len
        offsets = []
        for cid, rec in chunk.indexes:
            offsets.append(U16.pack(cid) + U64.pack(pos))
            parts.append(rec)
            pos += len(rec)
        off_map = b"".join(offsets)
        chunk_index = _record(
            OP_CHUNK_INDEX,
            CHUNK_TIMES.pack(chunk.t_min, chunk.t_max)
            + U64.pack(chunk_start)
            + U64.pack(chunk_len)
            + U32.pack(len(off_map))
            + off_map
            + U64.pack(pos - index_start)
            + _str(self._compression)
            + U64.pack(len(payload))
            + U64.pack(len(records)),
        )
        self._write(b"".join(parts))
        self._pending = None
        self._chunk_indexes.append(chunk_index)

    # -- finishing ---------------------------------------------------------------------------
    def finish(self) -> None:
        """Close the last chunk, write DataEnd, the summary section and the footer."""
        if self.closed_reason is None:
            self.closed_reason = "the MCAP file is finished"
        self._flush_chunk()
        self._write_pending()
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
            c_min, c_max = _times(self._index.values())
            lo, hi = min(lo, c_min), max(hi, c_max)
        return lo, hi


def _times(flats: Iterable[list[int]]) -> tuple[int, int]:
    """The first and last log time of a chunk's index lists ``[t0, off0, t1, off1, ...]``."""
    lo, hi = TIME_MAX, 0
    for flat in flats:
        if flat:
            times = flat[0::2]
            t0, t1 = min(times), max(times)
            lo, hi = min(lo, t0), max(hi, t1)
    return lo, hi


class _Chunk(threading.Thread):
    """One chunk's records, its times, message index records and counts (built at once); its
    CRC and compressed payload computed by :meth:`result`, or in this thread once started."""

    def __init__(
        self,
        records: bytes,
        index: dict[int, list[int]],
        compression: str,
        zstd: zstandard.ZstdCompressor | None,
    ) -> None:
        super().__init__(name="mcap-chunk", daemon=True)
        self.records = records
        self._compression = compression
        self._zstd = zstd
        self.t_min, self.t_max = _times(index.values())
        self.counts: list[tuple[int, int]] = []
        self.indexes: list[tuple[int, bytes]] = []  # (channel id, MessageIndex record)
        for cid in sorted(index):
            flat = index[cid]
            if flat:
                self.counts.append((cid, len(flat) // 2))
                entries = struct.pack(f"<{len(flat)}Q", *flat)
                self.indexes.append(
                    (cid, _record(OP_MESSAGE_INDEX, U16.pack(cid) + _bytes(entries)))
                )
        self._out: tuple[int, bytes] | None = None

    def _compute(self) -> tuple[int, bytes]:
        records = self.records
        crc = zlib.crc32(records)
        if self._compression == "zstd":
            assert self._zstd is not None
            payload = self._zstd.compress(records)
        elif self._compression == "lz4":
            payload = lz4.frame.compress(records)
        else:
            payload = records
        return crc, payload

    def run(self) -> None:
        with contextlib.suppress(BaseException):  # result() then computes it again, raising there
            self._out = self._compute()

    def result(self) -> tuple[int, bytes]:
        """(CRC, payload): waits for the thread if started; computed here if it was not, or if
        it failed (an exception raised here leaves the chunk to be written later)."""
        if self.ident is not None:
            self.join()
        if self._out is None:
            self._out = self._compute()
        return self._out
