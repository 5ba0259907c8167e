"""diagnostic_msgs DiagnosticStatus (``~/warning``) and DiagnosticArray (``/diagnostics``) in CDR.

Layout (CDR, see :mod:`.cdr`): DiagnosticStatus = ``byte level``, ``string name``, ``string
message``, ``string hardware_id``, ``KeyValue[] values`` (``string key``, ``string value``);
DiagnosticArray = ``std_msgs/Header header`` (``Time stamp``, ``string frame_id``) and
``DiagnosticStatus[] status``. After its level byte a status holds only 4-aligned items
(strings and a count), so each string is written with the padding that aligns the next item;
only the level byte of the status that follows takes no alignment.
"""

from __future__ import annotations

from collections.abc import Iterable

from pitchstab_ros.monitor import StatusFields

from .cdr import ENCAPSULATION, STAMP, U32, EncodeError, string_bytes, time_fields

__all__ = ["encode_diagnostic_array", "encode_status"]

_TAIL = (b"\0\0\0\0", b"\0\0\0", b"\0\0", b"\0")  # the NUL and the padding to 4, by len % 4
_PAD = (b"", b"\0\0\0", b"\0\0", b"\0")  # padding to 4, by offset % 4
_pack_u32 = U32.pack


def _texts(f: StatusFields, hardware_id: str) -> list[tuple[str, str]]:
    """(field name, text) of the strings of ``f``, in order."""
    out = [("name", f.name), ("message", f.message), ("hardware_id", f.hardware_id or hardware_id)]
    for i, (k, v) in enumerate(f.values):
        out += [(f"values[{i}].key", k), (f"values[{i}].value", v)]
    return out


_RECORDS: dict[str, bytes] = {}  # text -> its CDR string, padded to 4: keys, levels, names
# Bounded: once full, new texts are not kept (the keys, levels and names came first; clearing
# it would make them miss again while the changing numbers, which never hit, refill it).
_RECORDS_MAX = 4096


def _record(text: str) -> bytes | None:
    """The CDR string of ``text`` (uint32 length with the NUL, the UTF-8 bytes, the NUL) padded
    to a multiple of 4, or None when it cannot be written. Cached: most texts of a status
    (the keys, the levels, the node's name) are the same tick after tick."""
    try:
        rec = _RECORDS.get(text)
    except TypeError:  # unhashable: not a str
        return None
    if rec is None:
        try:
            b = text.encode()
        except (UnicodeEncodeError, AttributeError):
            return None
        if b"\0" in b:
            return None
        rec = _pack_u32(len(b) + 1) + b + _TAIL[len(b) & 3]
        if len(_RECORDS) < _RECORDS_MAX:
            _RECORDS[text] = rec
    return rec


def _body(f: StatusFields, hardware_id: str, where: str) -> bytes:
    """The status after its level byte, from a 4-aligned offset, without trailing padding."""
    recs = [_record(f.name), _record(f.message), _record(f.hardware_id or hardware_id)]
    recs += [_record(s) for kv in f.values for s in kv]
    if None in recs:  # name the field
        for name, text in _texts(f, hardware_id):
            string_bytes(text, f"{where}{name}")
    if len(recs) == 3:
        recs.append(_pack_u32(0))
    else:
        last = recs[-1]
        recs[-1] = last[: 4 + U32.unpack_from(last)[0]]  # no padding after the last string
        recs.insert(3, _pack_u32(len(f.values)))
    return b"".join(recs)  # type: ignore[arg-type]


def _level(f: StatusFields) -> bytes:
    level = int(f.level)
    if not 0 <= level <= 255:
        raise EncodeError(f"level: {f.level!r} is not a byte")
    return bytes((level,))


def encode_status(f: StatusFields, hardware_id: str = "") -> bytes:
    """The CDR of the diagnostic_msgs/msg/DiagnosticStatus of ``f`` (``hardware_id`` when ``f``
    has none).

    Raises
    ------
    EncodeError
        A string that cannot be written (names the field).
    """
    return b"".join((ENCAPSULATION, _level(f), b"\0\0\0", _body(f, hardware_id, "")))


def encode_diagnostic_array(
    statuses: Iterable[StatusFields], t: float | tuple[int, int], hardware_id: str = ""
) -> bytes:
    """The CDR of the diagnostic_msgs/msg/DiagnosticArray of ``statuses``, header stamped ``t``
    s or ``t = (sec, nanosec)`` (frame_id empty).

    Raises
    ------
    EncodeError
        ``t`` is not a Time (``header.stamp``), or a string cannot be written (names the field).
    """
    sts = list(statuses)
    # header.stamp, frame_id "" (length 1, NUL), padding, the status count: 20 bytes
    parts = [ENCAPSULATION, STAMP.pack(*time_fields(t, "header.stamp")), b"\1\0\0\0\0\0\0\0"]
    parts.append(_pack_u32(len(sts)))
    offset = 20
    for i, f in enumerate(sts):
        pad = _PAD[(offset + 1) & 3]
        body = _body(f, hardware_id, f"status[{i}].")
        parts += (_level(f), pad, body)
        offset += 1 + len(pad) + len(body)
    return b"".join(parts)
