"""What the reader knows of an open MCAP file: its channels, its units (chunks, runs of loose
message records) with the log times they may hold, its counts and time range; and the message
it yields."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from .decode import Decoder
from .mcap_records import TIME_MAX
from .qos import QosProfile


@dataclass(frozen=True, slots=True)
class BagMessage:
    """One message: log (receive) time in ns, topic, type, decoded message, raw CDR bytes.

    ``msg`` is a rosbags dataclass (attribute access as in rclpy; primitive arrays are numpy),
    or None when reading with ``decode=False``. ``data`` is the CDR as stored (with its
    encapsulation header), ready for :meth:`BagWriter.write_serialized`.
    """

    log_time_ns: int
    topic: str
    msgtype: str
    msg: object
    data: bytes | memoryview = b""


@dataclass
class ChannelInfo:
    """An MCAP channel as the reader uses it."""

    topic: str
    msgtype: str
    encoding: str
    qos: tuple[QosProfile, ...]
    qos_error: str
    type_hash: str
    decoder: Decoder


@dataclass
class Unit:
    """A piece of a file read at once: a chunk record or a run of loose message records."""

    kind: str  # "chunk" | "segment"
    offset: int  # file offset of the first record
    length: int  # bytes (whole record for a chunk, span for a segment)
    t_start: int
    t_end: int
    number: int  # chunk number within the file, for damage reports
    # Log times a message of this unit may have (ns): the chunk's own stated range (chunk index
    # and header) within the file's summary range. A record outside is damage, never delivered.
    lo: int = 0
    hi: int = TIME_MAX
    report_range: bool = True  # False when the record scan at open already reported it

    def where(self, path: Path) -> str:
        """Where the unit is, for damage reports."""
        if self.kind == "chunk":
            return f"{path}: chunk {self.number} at offset {self.offset}"
        return f"{path}: records at offset {self.offset}"


@dataclass
class File:
    """One MCAP file of a bag."""

    path: Path
    index: int
    channels: dict[int, ChannelInfo] = field(default_factory=dict)
    units: list[Unit] = field(default_factory=list)
    counts: Counter[int] | None = None  # channel id -> messages, None if not known
    t_start: int | None = None
    t_end: int | None = None
    indexed: bool = True
    # (first, last) log time the file's summary states when it passes its CRC
    stated: tuple[int, int] | None = None

    def allowed(self, lo: int = 0, hi: int = TIME_MAX) -> tuple[int, int]:
        """``[lo, hi]`` within the file's stated (summary) time range, ns."""
        if self.stated is None:
            return lo, hi
        return max(lo, self.stated[0]), min(hi, self.stated[1])


def out_of_range(where: str, k: int, example: int, lo: int, hi: int, whose: str) -> str:
    """The damage report of ``k`` message records whose log times lie outside ``[lo, hi]``
    (``whose``: ``"chunk's"`` or ``"file's"``, the range they break)."""
    stated = (
        "the chunk's own time range (chunk index and header) within the summary's"
        if whose == "chunk's"
        else "the file's summary time range"
    )
    return (
        f"{where}: {k} message(s) with log times outside {stated}, [{lo}, {hi}] ns "
        f"(e.g. {example} ns); skipped as damage"
    )
