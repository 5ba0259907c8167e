"""Byte framing: a run of bytes into MCAP records, a chunk body into its uncompressed records.

Both salvage what a truncation or corruption left readable and say what they met; neither
raises on damage. :func:`frame` is the one record splitter (the record scan at open and the
chunk reader use it), unpacking the message header of each message record on the way.
"""

from __future__ import annotations

import zlib
from typing import Any

import lz4.frame
import zstandard

from ..text import first_line
from .mcap_records import CHUNK_HEAD, MAX_RECORD, MESSAGE_RECORD, OP_MESSAGE, RECORD, U64

_EMPTY = memoryview(b"")

# (messages, other records, short message records, records on unnamed channels, problem)
Framed = tuple[list[tuple[int, Any, memoryview]], list[tuple[int, int, int]], int, int, str]
_UNNAMED = object()


def frame(buf: memoryview, names: dict[int, Any] | None = None) -> Framed:
    """Split a byte run into records; stop at the first incomplete one.

    Returns ``(messages, others, short, problem)``: per message record ``(log time, channel
    id, data)``, or with ``names`` (channel id -> topic, channel ...; None for a channel to skip)
    ``(log time, name, data)`` of the records on the named channels only (the readers' path: one
    pass, no list of the records they skip); per other record ``(opcode, body start, body
    end)``; the number of message records too short for their header; the number on channel ids
    ``names`` lacks; why framing stopped early ("" if it did not).
    """
    messages: list[tuple[int, Any, memoryview]] = []
    others: list[tuple[int, int, int]] = []
    short = unnamed = 0
    rec_unpack, whole_unpack = RECORD.unpack_from, MESSAGE_RECORD.unpack_from
    whole = MESSAGE_RECORD.size
    add = messages.append
    name_of = names.get if names is not None else None
    pos, n = 0, len(buf)
    while pos < n:
        if n - pos >= whole:  # room for a message record's header: unpack it at once
            op, length, cid, _, lt, _ = whole_unpack(buf, pos)
        elif n - pos >= 9:
            op, length = rec_unpack(buf, pos)
        else:
            problem = f"{n - pos} trailing byte(s) at record offset {pos} are not a record"
            return messages, others, short, unnamed, problem
        end = pos + 9 + length
        if end > n:
            lost = " (a message is lost)" if op == OP_MESSAGE else ""
            problem = f"record at offset {pos} (opcode {op:#x}) is cut off{lost}"
            return messages, others, short, unnamed, problem
        if op != OP_MESSAGE:
            others.append((op, pos + 9, end))
        elif pos + whole > end:
            short += 1
        elif name_of is None:
            add((lt, cid, buf[pos + whole : end]))
        else:
            name = name_of(cid, _UNNAMED)
            if name is _UNNAMED:
                unnamed += 1
            elif name is not None:
                add((lt, name, buf[pos + whole : end]))
        pos = end
    return messages, others, short, unnamed, ""


def chunk_plain(body: bytes | memoryview, length: int) -> tuple[memoryview, list[str], bool]:
    """The uncompressed records of a chunk body (``length`` bytes as its record header says),
    the problems met (empty if none) and whether the chunk's CRC vouched for them."""
    body = memoryview(body)
    truncated = len(body) < length
    if len(body) < CHUNK_HEAD.size:
        return _EMPTY, ["chunk header cut off; chunk lost"], False
    _, _, usize, crc, clen = CHUNK_HEAD.unpack_from(body)
    p = CHUNK_HEAD.size
    if p + clen + 8 > len(body):
        return _EMPTY, ["chunk header cut off; chunk lost"], False
    compression = bytes(body[p : p + clen]).decode("ascii", errors="replace")
    p += clen
    (rlen,) = U64.unpack_from(body, p)
    p += 8
    data = body[p : p + rlen]
    short = len(data) < rlen
    problems = []
    verified = False
    if truncated or short:
        problems.append(f"chunk cut off after {len(data)} of {rlen} bytes")
    if usize > MAX_RECORD:
        return _EMPTY, [f"chunk claims {usize} uncompressed bytes; chunk lost"], False
    if compression == "":
        plain, frame_done = data, not short
    elif compression in ("zstd", "lz4"):
        try:
            out, frame_done = decompress(compression, data)
        except (zstandard.ZstdError, RuntimeError, ValueError, OSError) as exc:
            why = f"{compression} data cannot be decompressed ({first_line(exc)}); chunk lost"
            return _EMPTY, [why], False
        plain = memoryview(out)
    else:
        msg = f"compression {compression!r} is not supported (zstd, lz4, none); chunk lost"
        return _EMPTY, [msg], False
    if frame_done:
        # all the records are there (a compressed frame that ended, or complete plain records)
        if crc and zlib.crc32(plain) != crc:
            return _EMPTY, ["CRC mismatch (corrupted chunk); its messages are skipped"], False
        verified = crc != 0
        if len(plain) != usize:
            problems.append(f"{len(plain)} bytes instead of the {usize} its header says")
    elif not (short or truncated):
        # corrupt, not cut off: a prefix decoded before the decompressor gave up
        if crc:
            why = (
                f"{compression} data corrupt after {len(plain)} of {usize} bytes; the chunk's "
                f"CRC cannot vouch for a part, so its messages are skipped"
            )
            return _EMPTY, [why], False
        problems.append(
            f"{compression} data corrupt after {len(plain)} of {usize} bytes (no CRC to check "
            f"the part read)"
        )
    return plain, problems, verified


def decompress(compression: str, data: memoryview) -> tuple[bytes, bool]:
    """Decompress a chunk: (output, whether the frame ended). A cut-off or corrupt frame gives
    what decoded before the end or the error."""
    raw = bytes(data)
    if compression == "zstd":
        dobj = zstandard.ZstdDecompressor().decompressobj()
        err: type[Exception] = zstandard.ZstdError
    else:
        dobj = lz4.frame.LZ4FrameDecompressor()
        err = RuntimeError
    try:
        out = dobj.decompress(raw)
        return out, bool(dobj.eof)
    except err:
        pass
    # decode piecewise to keep what precedes the corruption
    dobj = (
        zstandard.ZstdDecompressor().decompressobj()
        if compression == "zstd"
        else lz4.frame.LZ4FrameDecompressor()
    )
    parts = []
    step = 1 << 12
    for i in range(0, len(raw), step):
        try:
            parts.append(dobj.decompress(raw[i : i + step]))
        except err:
            if not parts:
                raise
            break
    return b"".join(parts), False
