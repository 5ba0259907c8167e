"""diagnostic_msgs DiagnosticStatus (``~/warning``) and DiagnosticArray (``/diagnostics``) in CDR.

Layout (CDR, see :mod:`.cdr`): DiagnosticStatus = ``byte level``, ``string name``, ``string
message``, ``string hardware_id``, ``KeyValue[] values`` (``string key``, ``string value``);
DiagnosticArray = ``std_msgs/Header header`` (``Time stamp``, ``string frame_id``) and
``DiagnosticStatus[] status``.
"""

from __future__ import annotations

from collections.abc import Iterable

from pitchstab_ros.monitor import StatusFields

from .cdr import CdrWriter, EncodeError, string_bytes, time_fields

__all__ = ["encode_diagnostic_array", "encode_status"]


def _strings(f: StatusFields, hardware_id: str) -> list[tuple[str, str]]:
    """(field name, text) of the strings of ``f``, in order (for naming a bad one)."""
    out = [("name", f.name), ("message", f.message), ("hardware_id", f.hardware_id or hardware_id)]
    for i, (k, v) in enumerate(f.values):
        out += [(f"values[{i}].key", k), (f"values[{i}].value", v)]
    return out


def _put_status(w: CdrWriter, f: StatusFields, hardware_id: str, where: str) -> None:
    try:
        w.u8(int(f.level))
        w.string(f.name)
        w.string(f.message)
        w.string(f.hardware_id or hardware_id)
        w.u32(len(f.values))
        for k, v in f.values:
            w.string(k)
            w.string(v)
    except EncodeError:  # name the field (the fast path above names none)
        for name, text in _strings(f, hardware_id):
            string_bytes(text, f"{where}{name}")
        raise


def encode_status(f: StatusFields, hardware_id: str = "") -> bytes:
    """The CDR of the diagnostic_msgs/msg/DiagnosticStatus of ``f`` (``hardware_id`` when ``f``
    has none).

    Raises
    ------
    EncodeError
        A string that cannot be written (names the field).
    """
    w = CdrWriter()
    _put_status(w, f, hardware_id, "")
    return w.getvalue()


def encode_diagnostic_array(
    statuses: Iterable[StatusFields], t: float, hardware_id: str = ""
) -> bytes:
    """The CDR of the diagnostic_msgs/msg/DiagnosticArray of ``statuses``, header stamped ``t``
    s (frame_id empty).

    Raises
    ------
    EncodeError
        ``t`` is not a Time (``header.stamp``), or a string cannot be written (names the field).
    """
    sts = list(statuses)
    w = CdrWriter()
    w.stamp(*time_fields(t, "header.stamp"))
    w.string("")
    w.u32(len(sts))
    for i, f in enumerate(sts):
        _put_status(w, f, hardware_id, f"status[{i}].")
    return w.getvalue()
