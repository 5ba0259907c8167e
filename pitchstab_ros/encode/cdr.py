"""CDR primitives of the output encoders, and the one conversion of a time into a message field.

The output messages are written as plain little-endian CDR (XCDR1, encapsulation ``00 01 00
00``), the serialization ROS 2 Jazzy's rmw layers, rosbag2 and rosbags use: each primitive is
aligned to its own size, counted from the first byte after the 4-byte encapsulation header;
strings are a uint32 length (with the terminating NUL), the UTF-8 bytes and a NUL; sequences a
uint32 count and the elements. Padding bytes are zero (as rosbags writes them; rclpy's
serializer leaves them as whatever its buffer held, so rclpy's bytes equal these up to padding).

Every time written into an output message goes through :func:`time_fields` or
:func:`duration_fields` (or :func:`duration_arrays` for many): builtin_interfaces Time and
Duration hold ``int32 sec`` and ``uint32 nanosec``; a value they cannot hold raises
:class:`EncodeError` naming the field, never a wrapped or clipped value.
"""

from __future__ import annotations

import struct

import numpy as np

__all__ = [
    "ENCAPSULATION",
    "CdrWriter",
    "EncodeError",
    "duration_arrays",
    "duration_fields",
    "stamp_fields",
    "string_bytes",
    "time_fields",
]

#: The CDR encapsulation header: CDR_LE, options 0.
ENCAPSULATION = b"\x00\x01\x00\x00"
NS_PER_S = 1_000_000_000
INT32_MIN = -(2**31)
INT32_MAX = 2**31 - 1
_NS_LIMIT = 2.0**31 * 1e9  # |t| in ns below this has an int32 second count

U32 = struct.Struct("<I")
STAMP = struct.Struct("<iI")  # builtin_interfaces Time/Duration: int32 sec, uint32 nanosec


class EncodeError(ValueError):
    """A value cannot be written into its output message field; the message names the field
    (and the shell adds the topic)."""


def _rounded_ns(t: float, field: str, what: str) -> int:
    try:
        return round(float(t) * 1e9)
    except (ValueError, OverflowError, TypeError):  # NaN, inf, not a number
        raise EncodeError(f"{field}: {t!r} s is not a finite {what}") from None


def time_fields(t: float | tuple[int, int], field: str = "stamp") -> tuple[int, int]:
    """builtin_interfaces/Time ``(sec, nanosec)`` of ``t`` s, rounded to the nanosecond (or of
    ``t = (sec, nanosec)``, checked by :func:`stamp_fields`).

    Here a Time is a time since the epoch of the node's clock: ``0 <= sec <= 2**31 - 1``
    (int32), ``0 <= nanosec < 10**9`` (uint32).

    Raises
    ------
    EncodeError
        ``t`` is NaN, infinite, negative or 2**31 s or later (names ``field``).
    """
    if isinstance(t, tuple):
        return stamp_fields(*t, field=field)
    sec, nanosec = divmod(_rounded_ns(t, field, "time"), NS_PER_S)
    if not 0 <= sec <= INT32_MAX:
        raise EncodeError(
            f"{field}: {t!r} s is outside builtin_interfaces/Time "
            f"(int32 sec from 0 to {INT32_MAX} s here)"
        )
    return sec, nanosec


def stamp_fields(sec: int, nanosec: int, field: str = "stamp") -> tuple[int, int]:
    """A Time given as ``(sec, nanosec)`` (e.g. an rclpy Time), checked as :func:`time_fields`.

    Raises
    ------
    EncodeError
        ``sec`` outside 0 .. 2**31 - 1 or ``nanosec`` outside 0 .. 10**9 - 1 (names ``field``).
    """
    if not (0 <= sec <= INT32_MAX and 0 <= nanosec < NS_PER_S):
        raise EncodeError(
            f"{field}: sec={sec!r}, nanosec={nanosec!r} is outside builtin_interfaces/Time "
            f"(int32 sec from 0 to {INT32_MAX} s here, nanosec below 10**9)"
        )
    return int(sec), int(nanosec)


def duration_fields(dt: float, field: str = "duration") -> tuple[int, int]:
    """builtin_interfaces/Duration ``(sec, nanosec)`` of ``dt`` s, rounded to the nanosecond:
    ``-2**31 <= sec <= 2**31 - 1`` (int32), ``0 <= nanosec < 10**9`` (uint32; a negative
    duration has a negative ``sec`` and a positive ``nanosec``, as rclpy's Duration).

    Raises
    ------
    EncodeError
        ``dt`` is NaN, infinite or outside the int32 second range (names ``field``).
    """
    sec, nanosec = divmod(_rounded_ns(dt, field, "duration"), NS_PER_S)
    if not INT32_MIN <= sec <= INT32_MAX:
        raise EncodeError(
            f"{field}: {dt!r} s is outside builtin_interfaces/Duration "
            f"(int32 sec from {INT32_MIN} to {INT32_MAX} s)"
        )
    return sec, nanosec


def duration_arrays(dt: np.ndarray, field: str = "duration[{i}]") -> tuple[np.ndarray, np.ndarray]:
    """:func:`duration_fields` of every element of ``dt`` (s): int64 arrays ``(sec, nanosec)``,
    equal element by element to the scalar conversion (round half to even, as ``round``).

    Raises
    ------
    EncodeError
        For the first element out of range, naming ``field.format(i=index)``.
    """
    with np.errstate(over="ignore", invalid="ignore"):  # inf, NaN: reported below
        ns = np.rint(np.asarray(dt, dtype=np.float64) * 1e9)
    ok = (ns >= -_NS_LIMIT) & (ns < _NS_LIMIT)  # False for NaN
    if not ok.all():
        i = int(np.flatnonzero(~ok)[0])
        raise EncodeError(
            f"{field.format(i=i)}: {float(dt[i])!r} s is not a finite duration within "
            f"builtin_interfaces/Duration (int32 sec from {INT32_MIN} to {INT32_MAX} s)"
        )
    sec, nanosec = np.divmod(ns.astype(np.int64), NS_PER_S)
    return sec, nanosec


def string_bytes(s: str, field: str = "string") -> bytes:
    """The UTF-8 bytes of a string field (without the NUL).

    Raises
    ------
    EncodeError
        The text cannot be UTF-8 (a lone surrogate) or holds a NUL, which the C serializers
        would cut the string at (names ``field``).
    """
    try:
        b = s.encode("utf-8")
    except (UnicodeEncodeError, AttributeError) as exc:
        raise EncodeError(f"{field}: {s!r} is not a UTF-8 string ({exc})") from None
    if b"\x00" in b:
        raise EncodeError(f"{field}: {s!r} holds a NUL character")
    return b


class CdrWriter:
    """Append CDR primitives to a buffer that starts with the encapsulation header: the
    fixed parts of the arrays and the envelope are laid out with it once."""

    __slots__ = ("buf",)

    def __init__(self) -> None:
        self.buf = bytearray(ENCAPSULATION)

    def align(self, n: int) -> None:
        """Zero padding up to a multiple of ``n`` bytes from the end of the header."""
        pad = -(len(self.buf) - 4) % n
        if pad:
            self.buf += bytes(pad)

    def u32(self, v: int) -> None:
        self.align(4)
        self.buf += U32.pack(v)

    def stamp(self, sec: int, nanosec: int) -> None:
        """A builtin_interfaces Time or Duration (already range-checked)."""
        self.align(4)
        self.buf += STAMP.pack(sec, nanosec)

    def string(self, s: str, field: str = "string") -> None:
        b = string_bytes(s, field)
        self.u32(len(b) + 1)
        self.buf += b
        self.buf.append(0)

    def offset(self) -> int:
        """Bytes written after the encapsulation header."""
        return len(self.buf) - 4
