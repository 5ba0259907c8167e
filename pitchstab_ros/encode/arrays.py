"""std_msgs Float64MultiArray (``~/coefficients``, ``~/forecast``) in CDR, precomputed layout.

Layout (CDR, see :mod:`.cdr`): ``MultiArrayLayout layout`` (``MultiArrayDimension[] dim``:
``string label``, ``uint32 size``, ``uint32 stride``; ``uint32 data_offset``) and ``float64[]
data``. The node's convention: one dimension, size = stride = len(data), data_offset 0. For a
given label and length all but the data is constant: it is built once and the doubles are
packed behind it.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

from .cdr import CdrWriter, EncodeError

__all__ = ["MultiArrayEncoder", "encode_multiarray"]


class MultiArrayEncoder:
    """Float64MultiArray with one dimension ``label`` of ``n`` values."""

    __slots__ = ("_pack", "_prefix", "label", "n")

    def __init__(self, label: str, n: int) -> None:
        self.label = label
        self.n = n
        w = CdrWriter()
        w.u32(1)  # layout.dim: one dimension
        w.string(label, "layout.dim[0].label")
        w.u32(n)  # size
        w.u32(n)  # stride
        w.u32(0)  # layout.data_offset
        w.u32(n)  # data: n doubles, aligned to 8 bytes
        if n:
            w.align(8)
        self._prefix = bytes(w.buf)
        self._pack = struct.Struct(f"<{n}d").pack

    def encode(self, data: Sequence[float]) -> bytes:
        """The CDR of the array holding ``data`` (``n`` numbers; NaN bits kept as they are).

        Raises
        ------
        EncodeError
            ``data`` has another length or holds a non-number.
        """
        try:
            return self._prefix + self._pack(*data)
        except struct.error as exc:
            raise EncodeError(
                f"data: {len(data)} values for a {self.n}-value array {self.label!r} ({exc})"
            ) from None


_CACHE: dict[tuple[str, int], MultiArrayEncoder] = {}


def encode_multiarray(label: str, data: Sequence[float]) -> bytes:
    """The CDR of a Float64MultiArray with one dimension ``label`` holding ``data``."""
    key = (label, len(data))
    enc = _CACHE.get(key)
    if enc is None:
        if len(_CACHE) > 64:  # a bounded cache: labels are few (the two output topics)
            _CACHE.clear()
        enc = _CACHE[key] = MultiArrayEncoder(label, len(data))
    return enc.encode(data)
