"""Opening one MCAP file: through its summary when it can be trusted, else by a record scan.

- The container's header, footer and summary section (schemas, channels, chunk indexes,
  Statistics) are read with the ``mcap`` library. A file whose summary is usable (chunk
  indexes that point at chunk records with the same times, a summary CRC that passes) is read
  later chunk by chunk through the index.
- A file without one (truncated, killed recorder, no summary) is scanned record by record here:
  each chunk is decompressed and framed, the chunk cut by a truncation is salvaged up to its
  last complete message, and runs of loose message records become segments.
- A message record whose log time lies outside the range its chunk states (header; a header
  whose times disagree with its CRC-checked records is reported and not used) or outside the
  file's summary range is damage: reported, not counted, never delivered.
"""

from __future__ import annotations

import os
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import Any, BinaryIO

from mcap.data_stream import ReadDataStream
from mcap.reader import SeekingReader
from mcap.records import Channel, Schema, Statistics

from ..text import first_line
from .checks import bad_chunk_index, summary_crc_problem, summary_range
from .errors import BagError
from .framing import chunk_plain, frame
from .mcap_records import (
    CHUNK_TIMES,
    MAGIC,
    MAX_RECORD,
    MESSAGE_HEAD,
    OP_CHANNEL,
    OP_CHUNK,
    OP_DATA_END,
    OP_FOOTER,
    OP_MESSAGE,
    OP_SCHEMA,
    RECORD,
    TIME_MAX,
)
from .model import ChannelInfo, File, Unit, out_of_range

SEGMENT_BYTES = 1 << 20  # loose (unchunked) messages are read back in segments of ~1 MiB

MakeChannel = Callable[[Path, Channel, Schema | None], ChannelInfo]


@dataclass
class _Scan:
    """The running state of one record scan: the offset of the next record, what was found so
    far, and the loose message records found outside the file's range ``[lo_ok, hi_ok]`` ns."""

    lo_ok: int
    hi_ok: int
    pos: int = len(MAGIC)
    schemas: dict[int, Schema] = field(default_factory=dict)
    counts: Counter[int] = field(default_factory=Counter)
    t_lo: int | None = None
    t_hi: int | None = None
    seg: Unit | None = None
    chunk_no: int = 0
    loose_bad: int = 0
    loose_first: int = -1
    loose_example: int = -1

    def seen(self, t0: int, t1: int) -> None:
        """Widen the log-time range of the messages counted to ``[t0, t1]`` ns."""
        self.t_lo = t0 if self.t_lo is None else min(self.t_lo, t0)
        self.t_hi = t1 if self.t_hi is None else max(self.t_hi, t1)


class FileOpener:
    """Opens the files of one bag; damage goes to ``report``, observations to ``notes``,
    channels are described by ``make_channel``."""

    def __init__(
        self, report: Callable[[str], None], notes: list[str], make_channel: MakeChannel
    ) -> None:
        self._report = report
        self._notes = notes
        self._make_channel = make_channel

    def open_file(self, fp: Path, index: int, *, single: bool) -> File | None:
        """The file's channels and units (None if it cannot be read at all).

        Raises
        ------
        BagError
            If ``single`` (the bag is this one file) and it cannot be opened or is not MCAP.
        """
        try:
            fh = fp.open("rb")
        except OSError as exc:
            return self._unreadable(f"{fp}: cannot open ({exc.strerror or exc})", single)
        with fh:
            head = fh.read(len(MAGIC))
            if head != MAGIC:
                return self._unreadable(
                    f"{fp}: not an MCAP file (starts with {head[:8]!r})", single
                )
            size = os.fstat(fh.fileno()).st_size
            f = File(path=fp, index=index)
            summary = None
            try:
                fh.seek(0)
                summary = SeekingReader(fh).get_summary()
            except Exception as exc:
                self._report(
                    f"{fp}: no valid summary section ({type(exc).__name__}: "
                    f"{first_line(exc)}); the file is probably truncated, scanning its records"
                )
            if summary is not None and self._summary_usable(f, fh, summary, size):
                self._use_summary(f, summary)
            else:
                if summary is not None:
                    self._notes.append(f"{fp}: summary without chunk index; scanning its records")
                f.indexed = False
                self._scan(f, fh, size)
        return f

    def _unreadable(self, reason: str, single: bool) -> None:
        if single:
            raise BagError(reason)
        self._report(reason + "; skipped")

    def _summary_usable(self, f: File, fh: BinaryIO, summary: Any, size: int) -> bool:
        """Whether the file can be read through its summary's chunk index; sets the file's
        stated time range when the summary passes its CRC."""
        st: Statistics | None = summary.statistics
        usable = bool(summary.chunk_indexes) or (st is not None and st.message_count == 0)
        crc_bad = summary_crc_problem(fh, size)
        if st is not None:
            usable = usable and set(st.channel_message_counts) <= set(summary.channels)
            if not crc_bad and st.message_count:
                f.stated = summary_range(st, summary.chunk_indexes)
        if usable:
            bad = crc_bad or bad_chunk_index(fh, summary.chunk_indexes, size)
            if bad:
                self._report(
                    f"{f.path}: the summary's chunk index is wrong ({bad}); scanning records"
                )
                usable = False
        return usable

    def _use_summary(self, f: File, summary: Any) -> None:
        schemas: dict[int, Schema] = dict(summary.schemas)
        for cid, ch in summary.channels.items():
            f.channels[cid] = self._make_channel(f.path, ch, schemas.get(ch.schema_id))
        for n, ci in enumerate(sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)):
            t0, t1 = ci.message_start_time, ci.message_end_time
            lo, hi = f.allowed(t0, t1)
            f.units.append(Unit("chunk", ci.chunk_start_offset, ci.chunk_length, t0, t1, n, lo, hi))
        st: Statistics | None = summary.statistics
        if st is not None:
            f.counts = Counter({int(k): int(v) for k, v in st.channel_message_counts.items()})
            if st.message_count:
                f.t_start, f.t_end = st.message_start_time, st.message_end_time

    def _scan(self, f: File, fh: BinaryIO, size: int) -> None:
        """Walk the records of a file without a usable summary; build units, count messages."""
        lo_ok, hi_ok = f.allowed()  # a loose message record outside this range is damage
        s = _Scan(lo_ok, hi_ok)
        fh.seek(s.pos)
        while self._scan_record(f, fh, size, s):
            pass
        if s.loose_bad:
            where = f"{f.path}: message records outside chunks (first at offset {s.loose_first})"
            self._report(out_of_range(where, s.loose_bad, s.loose_example, lo_ok, hi_ok, "file's"))
        f.counts = s.counts
        f.t_start, f.t_end = s.t_lo, s.t_hi

    def _scan_record(self, f: File, fh: BinaryIO, size: int, s: _Scan) -> bool:
        """Read the record at ``s.pos`` and move past it; False when the scan stops there (end
        of data, footer, or a record that cannot be framed or is cut by the end of the file)."""
        head = self._record_header(f, fh, size, s.pos)
        if head is None:
            return False
        op, length = head
        if op in (OP_FOOTER, OP_DATA_END):
            return False
        body_missing = s.pos + 9 + length > size
        if op == OP_CHUNK:
            self._scan_chunk_record(f, fh.read(length), length, s)
            if body_missing:
                return False
        elif body_missing:
            self._report(
                f"{f.path}: file ends inside a record (opcode {op:#x}) at offset {s.pos}"
                + (" ; that message is lost" if op == OP_MESSAGE else "")
            )
            return False
        else:
            body = fh.read(length)
            if op == OP_MESSAGE and len(body) >= MESSAGE_HEAD.size:
                self._scan_message(f, body, length, s)
            else:
                s.seg = None if op not in (OP_SCHEMA, OP_CHANNEL) else s.seg
                self._parse_definition(f, op, body, s.schemas, s.pos)
        s.pos += 9 + length
        return True

    def _record_header(self, f: File, fh: BinaryIO, size: int, pos: int) -> tuple[int, int] | None:
        """The opcode and length of the record at ``pos``; None (reported) if the file ends
        inside its header or it claims more bytes than a record may have."""
        hdr = fh.read(9)
        if len(hdr) < 9:
            if hdr or pos < size:
                self._report(f"{f.path}: file ends inside a record header at offset {pos}")
            else:
                self._report(f"{f.path}: file ends at offset {pos} without a footer")
            return None
        op, length = RECORD.unpack(hdr)
        if length > MAX_RECORD:
            self._report(
                f"{f.path}: record at offset {pos} claims {length} bytes (opcode {op:#x}); "
                f"the rest of the file ({size - pos} bytes) cannot be framed and is skipped"
            )
            return None
        return op, length

    def _scan_chunk_record(self, f: File, body: bytes, length: int, s: _Scan) -> None:
        """Add the chunk record at ``s.pos`` (its unit, counts and times) to the scan; it ends
        the current segment of loose messages."""
        s.seg = None
        unit = self._scan_chunk(f, body, length, s.pos, s.chunk_no, s.counts, s.schemas)
        if unit is not None:
            f.units.append(unit)
            s.seen(unit.t_start, unit.t_end)
        s.chunk_no += 1

    def _scan_message(self, f: File, body: bytes, length: int, s: _Scan) -> None:
        """Count the loose message record at ``s.pos`` and add it to the current segment (a new
        one past ``SEGMENT_BYTES``); one whose log time is outside the file's range is damage."""
        cid, _, lt, _ = MESSAGE_HEAD.unpack_from(body)
        if not s.lo_ok <= lt <= s.hi_ok:
            s.loose_bad += 1
            s.loose_first = s.pos if s.loose_first < 0 else s.loose_first
            s.loose_example = lt if s.loose_example < 0 else s.loose_example
            return
        s.counts[cid] += 1
        s.seen(lt, lt)
        if s.seg is None or s.seg.length > SEGMENT_BYTES:
            s.seg = Unit("segment", s.pos, 0, lt, lt, -1, s.lo_ok, s.hi_ok, report_range=False)
            f.units.append(s.seg)
        s.seg.length = s.pos + 9 + length - s.seg.offset
        s.seg.t_start, s.seg.t_end = min(s.seg.t_start, lt), max(s.seg.t_end, lt)

    def _scan_chunk(
        self,
        f: File,
        body: bytes,
        length: int,
        pos: int,
        number: int,
        counts: Counter[int],
        schemas: dict[int, Schema],
    ) -> Unit | None:
        """Read a chunk met by the record scan: its schemas and channels, the count and time range
        of its messages whose log times lie in the range it states (header within summary);
        the others are reported as damage. None if no message is left."""
        where = f"{f.path}: chunk {number} at offset {pos}"
        plain, problems, verified = chunk_plain(body, length)
        messages, others, short, _, problem = frame(plain)
        for op, start, end in others:
            self._parse_definition(f, op, plain[start:end], schemas, pos)
        if problem:
            problems.append(problem)
            verified = False
        if problems:
            problems.append(f"{len(messages) + short} message(s) salvaged")
            self._report(f"{where}: " + "; ".join(problems))
        lo, hi = CHUNK_TIMES.unpack_from(body) if len(body) >= CHUNK_TIMES.size else (1, 0)
        if lo > hi:
            lo, hi = 0, TIME_MAX  # the header's times are damaged: the summary range only
        elif verified and not all(lo <= lt <= hi for lt, _, _ in messages):
            # records vouched for by the chunk's CRC: the header's times are the damage
            self._report(
                f"{where}: the chunk header's time range [{lo}, {hi}] ns does not hold its "
                f"CRC-checked records; the records are read"
            )
            lo, hi = 0, TIME_MAX
        lo, hi = f.allowed(lo, hi)
        kept = [(cid, lt) for lt, cid, _ in messages if lo <= lt <= hi]
        if len(kept) < len(messages):
            example = next(lt for lt, _, _ in messages if not lo <= lt <= hi)
            k = len(messages) - len(kept)
            self._report(out_of_range(where, k, example, lo, hi, "chunk's"))
        if not kept:
            return None
        counts.update(cid for cid, _ in kept)
        times = [lt for _, lt in kept]
        return Unit(
            "chunk", pos, 9 + length, min(times), max(times), number, lo, hi, report_range=False
        )

    def _parse_definition(
        self, f: File, op: int, body: bytes | memoryview, schemas: dict[int, Schema], pos: int
    ) -> None:
        """Read a Schema or Channel record met by the scan (other records are ignored)."""
        if op not in (OP_SCHEMA, OP_CHANNEL):
            return
        what = "schema" if op == OP_SCHEMA else "channel"
        try:
            stream = ReadDataStream(BytesIO(bytes(body)))
            rec = Schema.read(stream) if op == OP_SCHEMA else Channel.read(stream)
        except Exception as exc:
            self._report(
                f"{f.path}: unreadable {what} record near offset {pos} ({first_line(exc)})"
            )
            return
        if isinstance(rec, Schema):
            schemas[rec.id] = rec
        elif rec.id not in f.channels:
            f.channels[rec.id] = self._make_channel(f.path, rec, schemas.get(rec.schema_id))
