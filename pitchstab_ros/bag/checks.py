"""Whether a file's summary section can be trusted: its CRC, its chunk index against the chunk
records it points at, and the log-time range it states."""

from __future__ import annotations

import zlib
from typing import Any, BinaryIO

from mcap.records import Statistics

from .mcap_records import CHUNK_TIMES, FOOTER, MAGIC, OP_CHUNK, OP_FOOTER, RECORD


def summary_crc_problem(fh: BinaryIO, size: int) -> str:
    """Why the summary section fails its CRC ("" if it passes or carries no CRC)."""
    footer_at = size - len(MAGIC) - FOOTER.size
    if footer_at < len(MAGIC):
        return ""
    fh.seek(footer_at)
    op, _, start, _, crc = FOOTER.unpack(fh.read(FOOTER.size))
    if op != OP_FOOTER or crc == 0 or start == 0 or start > footer_at:
        return ""
    fh.seek(start)
    covered = fh.read(footer_at + FOOTER.size - 4 - start)
    actual = zlib.crc32(covered)
    return "" if actual == crc else f"summary CRC {actual:#010x} != {crc:#010x}"


def bad_chunk_index(fh: BinaryIO, indexes: list[Any], size: int) -> str:
    """Why the chunk index cannot be trusted ("" if every entry points at a chunk record)."""
    for ci in indexes:
        start, length = ci.chunk_start_offset, ci.chunk_length
        if start < len(MAGIC) or length < 9 or start + length > size:
            return f"chunk at offset {start} of {length} bytes lies outside the file ({size} bytes)"
        if ci.message_start_time > ci.message_end_time:
            return f"chunk at offset {start} has start time after end time"
        fh.seek(start)
        hdr = fh.read(9 + 16)
        if len(hdr) < 25:
            return f"chunk at offset {start} is cut off"
        op, rec_len = RECORD.unpack_from(hdr)
        if op != OP_CHUNK or rec_len + 9 != length:
            return f"no chunk record of {length} bytes at offset {start}"
        if CHUNK_TIMES.unpack_from(hdr, 9) != (ci.message_start_time, ci.message_end_time):
            return f"chunk at offset {start} has other times than its index entry"
    return ""


def summary_range(st: Statistics, chunk_indexes: list[Any]) -> tuple[int, int] | None:
    """The log-time range a summary states: its Statistics joined with its chunk indexes (in
    rosbag2's own convert_a bag the Statistics start at 1 ms, after a message at 0 that the chunk
    index holds); None if the statements are inverted."""
    lo = min([st.message_start_time, *(c.message_start_time for c in chunk_indexes)])
    hi = max([st.message_end_time, *(c.message_end_time for c in chunk_indexes)])
    return (lo, hi) if lo <= hi and st.message_start_time <= st.message_end_time else None
