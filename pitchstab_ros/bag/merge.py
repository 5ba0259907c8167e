"""Messages in log-time order: each unit (chunk or segment) read and framed at once, the units
of every file merged through a heap.

A unit's messages are sorted by log time (stable: equal times keep file order); the heap holds
one entry per unit not yet read (keyed by its start time) or per read unit not yet emptied
(keyed by its next message time), so a bag of any size is merged with one unit per file in
memory. Messages are yielded as :class:`BagMessage` (decoded or raw) or, the replay's input path,
as plain ``(log_time_ns, topic, cdr)`` tuples.
"""

from __future__ import annotations

import heapq
from collections import Counter
from collections.abc import Callable, Iterator
from itertools import islice
from operator import le
from typing import Any, BinaryIO

from ..text import first_line
from .framing import chunk_plain, frame
from .mcap_records import OP_CHUNK, RECORD
from .model import BagMessage, File, Unit, out_of_range

Report = Callable[[str], None]


def merge(
    files: list[File],
    wanted: set[str] | None,
    mode: str,
    undecodable: dict[str, str],
    report: Report,
) -> Iterator[Any]:
    """The messages of ``files`` on the ``wanted`` topics (None: all) in log-time order; ``mode``
    is ``"decode"``, ``"raw"`` (BagMessages) or ``"tuple"``."""
    handles: dict[int, BinaryIO] = {}
    heap: list[tuple[Any, ...]] = []
    try:
        for f in files:
            if wanted is not None and not any(c.topic in wanted for c in f.channels.values()):
                continue
            for u in f.units:
                heapq.heappush(heap, (u.t_start, f.index, u.offset, -1, f, u))
        while heap:
            item = heapq.heappop(heap)
            _, fidx, off, _, f, u = item
            if isinstance(u, Unit):
                fh = handles.get(fidx)
                if fh is None:
                    try:
                        fh = handles[fidx] = f.path.open("rb")
                    except OSError as exc:
                        report(f"{f.path}: cannot reopen ({exc.strerror or exc}); skipped")
                        heap = [h for h in heap if h[1] != fidx]
                        heapq.heapify(heap)
                        continue
                loaded = load_unit(f, fh, u, wanted, mode, undecodable, report)
                if loaded[0]:
                    heapq.heappush(heap, (loaded[0][0], fidx, off, 0, f, loaded))
                continue
            times, msgs = u
            i = item[3]
            n = len(msgs)
            if heap:
                top_t = heap[0][0]
                top = heap[0][:4]
                while i < n:
                    t = times[i]
                    if t > top_t or (t == top_t and (t, fidx, off, i) > top):
                        break
                    yield msgs[i]
                    i += 1
            else:
                yield from msgs[i:] if i else msgs
                i = n
            if i < n:
                heapq.heappush(heap, (times[i], fidx, off, i, f, u))
    finally:
        for fh in handles.values():
            fh.close()


def _read_unit(
    fh: BinaryIO, u: Unit, where: str, report: Report
) -> tuple[memoryview | None, list[str], bool]:
    """The records of a unit (a chunk's uncompressed), the problems met, and whether a CRC
    vouched for them; None if nothing can be read (reported)."""
    try:
        fh.seek(u.offset)
        raw = fh.read(u.length)
    except (OSError, OverflowError, ValueError) as exc:
        report(f"{where}: cannot be read ({exc}); skipped")
        return None, [], False
    if u.kind != "chunk":
        return memoryview(raw), [], False
    if len(raw) < 9:
        report(f"{where}: missing (file too short)")
        return None, [], False
    op, length = RECORD.unpack_from(raw)
    if op != OP_CHUNK:
        report(f"{where}: no chunk record there (opcode {op:#x}); chunk skipped")
        return None, [], False
    return chunk_plain(memoryview(raw)[9 : 9 + length], length)


def load_unit(
    f: File,
    fh: BinaryIO,
    u: Unit,
    wanted: set[str] | None,
    mode: str,
    undecodable: dict[str, str],
    report: Report,
) -> tuple[list[int], list[Any]]:
    """The messages of a unit in log-time order, as (times, items); items are BagMessages
    (mode "decode" or "raw") or (log_time_ns, topic, cdr) tuples (mode "tuple").

    Records no CRC vouched for (a damaged chunk's salvage, a chunk without CRC, loose records)
    are decoded even in the raw modes: one that does not decode is damage, not delivered.
    """
    where = u.where(f.path)
    buf, problems, verified = _read_unit(fh, u, where, report)
    if buf is None:
        return [], []
    channels = f.channels
    fails: Counter[str] = Counter()
    first_err: dict[str, str] = {}
    out: list[Any]
    mine = {c: ch if wanted is None or ch.topic in wanted else None for c, ch in channels.items()}
    if mode == "tuple":
        topic_of = {c: ch.topic if ch is not None else None for c, ch in mine.items()}
        out, _, short, unnamed, problem = frame(buf, topic_of)
        if not verified:
            out = _decodable(out, channels, fails, first_err, lambda m: (m[1], m[2]))
        times = [m[0] for m in out]
    else:
        framed, _, short, unnamed, problem = frame(buf, mine)
        times, out = _messages(framed, mode, undecodable, fails, first_err)
        if not verified and mode == "raw":
            out = _decodable(out, channels, fails, first_err, lambda m: (m.topic, m.data))
            times = [m.log_time_ns for m in out]
    if short:
        fails["?"] += short
        first_err.setdefault("?", "message record shorter than its header")
    if problem:
        problems.append(problem)
    unknown: Counter[int] = Counter()
    if problems or fails or unnamed or not verified:
        # damage, or no CRC to rule it out: count what the first pass did not look at
        messages = frame(buf)[0]
        unknown.update(c for _, c, _ in messages if c not in channels)
        if problems:
            problems.append(f"{len(messages)} message(s) salvaged")
            report(f"{where}: " + "; ".join(problems))
    for topic, k in fails.items():
        report(
            f"{where}: {k} message(s) on {topic} could not be decoded ({first_err[topic]}); skipped"
        )
    for cid, k in unknown.items():
        report(f"{where}: {k} message(s) on unknown channel id {cid}; skipped")
    if times and (min(times) < u.lo or max(times) > u.hi):
        # garbage log times (a salvaged record of a damaged chunk): damage, never delivered
        keep = [k for k, t in enumerate(times) if u.lo <= t <= u.hi]
        example = next(t for t in times if not u.lo <= t <= u.hi)
        if u.report_range:
            k = len(times) - len(keep)
            report(out_of_range(where, k, example, u.lo, u.hi, "chunk's"))
        times = [times[k] for k in keep]
        out = [out[k] for k in keep]
    if not all(map(le, times, islice(times, 1, None))):
        order = sorted(range(len(times)), key=times.__getitem__)  # stable: file order kept
        times = [times[k] for k in order]
        out = [out[k] for k in order]
    return times, out


def _messages(
    framed: list[tuple[int, Any, memoryview]],
    mode: str,
    undecodable: dict[str, str],
    fails: Counter[str],
    first_err: dict[str, str],
) -> tuple[list[int], list[BagMessage]]:
    """The BagMessages of framed message records ``(log time, ChannelInfo, data)`` (decoded in
    mode "decode")."""
    decode = mode == "decode"
    times: list[int] = []
    out: list[BagMessage] = []
    for lt, ch, data in framed:
        topic = ch.topic
        if not decode:
            msg = None
        elif topic in undecodable or ch.decoder.typestore is None:
            continue
        else:
            try:
                msg = ch.decoder.decode(data)
            except Exception as exc:
                fails[topic] += 1
                first_err.setdefault(topic, first_line(exc))
                continue
        times.append(lt)
        out.append(BagMessage(lt, topic, ch.msgtype, msg, data))
    return times, out


def _decodable(
    items: list[Any],
    channels: dict[int, Any],
    fails: Counter[str],
    first_err: dict[str, str],
    topic_and_data: Callable[[Any], tuple[str, Any]],
) -> list[Any]:
    """The items whose CDR decodes (topics without a decoder are kept as they are)."""
    decoders = {ch.topic: ch.decoder for ch in channels.values() if ch.decoder.typestore}
    kept = []
    for item in items:
        topic, data = topic_and_data(item)
        dec = decoders.get(topic)
        if dec is not None:
            try:
                dec.decode(data)
            except Exception as exc:
                fails[topic] += 1
                first_err.setdefault(topic, first_line(exc))
                continue
        kept.append(item)
    return kept
