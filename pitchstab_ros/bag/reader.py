"""Reading rosbag2 bags (MCAP storage): split bags, bare ``.mcap`` files, damaged files.

Design
------
- The container is read with the ``mcap`` library where it is cheap (header, footer and summary
  section: schemas, channels, chunk indexes, Statistics) and record by record where it must be
  robust or fast: the messages inside a chunk are framed by a 9-byte record header and a 22-byte
  message header, parsed here with ``struct`` (the mcap library's message iterator costs ~10
  us/message, three times rosbags' reader; see bench/bench_replay.py). CDR is decoded by the
  rosbags typestore, with the types registered from each bag's own schema text.
- Files with a usable summary are read chunk by chunk through the chunk index; files without
  one (truncated, killed recorder, no summary) are scanned record by record at open, and the
  chunk cut by a truncation is salvaged up to its last complete message.
- Damage never raises: what could not be read goes into :attr:`BagSource.damage` with the file,
  the offset or chunk, and the topic; topics whose type cannot be decoded go into
  :attr:`BagSource.undecodable_topics` and the other topics are still read. Only a bag with
  nothing readable raises :class:`BagError`, with a one-line reason.
- A message record whose log time lies outside its chunk's own time range (chunk index and
  header) or outside the file's summary range (Statistics and chunk indexes, when the summary
  passes its CRC) is damage: a salvaged record of a damaged chunk with a garbage time. It is
  counted in :attr:`BagSource.damage` with the file and chunk or offset, never delivered, and
  left out of the counts and time range.
- Topics come from the MCAP channels, never from matching metadata.yaml against them (rosbags'
  reader reads zero messages when the yaml's QoS differs from the channel's, as in rosbag2's own
  convert_a test bag); metadata.yaml only fills in what the MCAP lacks and is checked against the
  MCAP Statistics.
"""

from __future__ import annotations

import heapq
import os
import re
import struct
import zlib
from collections import Counter
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import Any, BinaryIO

import lz4.frame
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.reader import SeekingReader
from mcap.records import Channel, Schema, Statistics
from rosbags.typesys import Stores, TypesysError, get_types_from_idl, get_types_from_msg
from rosbags.typesys import get_typestore as _get_typestore
from rosbags.typesys.store import Typestore

from .errors import BagError
from .metadata import BagInfo, load_metadata
from .qos import QosProfile, describe_profiles, parse_qos_profiles
from .types import jazzy_typestore, normalize_msgtype

MAGIC = b"\x89MCAP0\r\n"
_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 1, 2, 3, 4, 5, 6
_OP_DATA_END = 0x0F
_REC = struct.Struct("<BQ")
_MSG = struct.Struct("<HIQQ")
_CHUNK_FIXED = struct.Struct("<QQQII")  # start, end, uncompressed size, crc, compression length
_U64 = struct.Struct("<Q")
_TIME_MAX = 2**64 - 1
_TIMES = struct.Struct("<QQ")  # a chunk's message start and end time
_MAX_RECORD = 4 * 2**30
_SEGMENT_BYTES = 1 << 20  # loose (unchunked) messages are read back in segments of ~1 MiB
_SEPARATOR = "=" * 80 + "\n"
SUPPORTED_SERIALIZATION = "cdr"


@dataclass(frozen=True)
class TopicInfo:
    """A topic of a bag.

    ``msgtype`` is normalised to ``pkg/msg/Type``; ``message_count`` comes from the MCAP
    Statistics (or the record scan of a damaged file; metadata.yaml only when neither exists,
    -1 if unknown); ``qos`` is a readable summary of the offered profiles, ``qos_profiles`` the
    profiles themselves (to copy the topic into another bag).
    """

    name: str
    msgtype: str
    message_count: int
    qos: str
    qos_profiles: tuple[QosProfile, ...] = ()
    serialization_format: str = SUPPORTED_SERIALIZATION
    type_description_hash: str = ""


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
class _Decoder:
    msgtype: str
    typestore: Typestore | None
    error: str = ""
    _le: Any = None  # rosbags' generated little-endian deserializer, set on first use
    _cls: Any = None

    def decode(self, data: bytes | memoryview) -> object:
        """CDR -> message. Little-endian CDR (all of ROS 2 on x86/ARM) takes rosbags' generated
        deserializer directly; anything else goes through ``Typestore.deserialize_cdr``."""
        store = self.typestore
        assert store is not None
        if self._le is None:
            md = store.get_msgdef(self.msgtype)
            self._le, self._cls = md.deserialize_cdr_le, md.cls
        if len(data) >= 4 and data[0] == 0 and data[1] == 1:
            msg, pos = self._le(data[4:], 0, self._cls, store)
            if pos + 4 + 3 < len(data):
                raise ValueError(f"CDR message size mismatch for {self.msgtype!r}")
            return msg
        return store.deserialize_cdr(data, self.msgtype)


@dataclass
class _ChannelInfo:
    topic: str
    msgtype: str
    encoding: str
    qos: tuple[QosProfile, ...]
    qos_error: str
    type_hash: str
    decoder: _Decoder


@dataclass
class _Unit:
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
    hi: int = _TIME_MAX
    report_range: bool = True  # False when the record scan at open already reported it


@dataclass
class _File:
    path: Path
    index: int
    channels: dict[int, _ChannelInfo] = field(default_factory=dict)
    units: list[_Unit] = field(default_factory=list)
    counts: Counter[int] | None = None  # channel id -> messages, None if not known
    t_start: int | None = None
    t_end: int | None = None
    indexed: bool = True
    # (first, last) log time of the file's MCAP Statistics when its summary passes its CRC
    stated: tuple[int, int] | None = None

    def allowed(self, lo: int = 0, hi: int = _TIME_MAX) -> tuple[int, int]:
        """``[lo, hi]`` within the file's stated (summary) time range, ns."""
        if self.stated is None:
            return lo, hi
        return max(lo, self.stated[0]), min(hi, self.stated[1])


def open_bag(path: str | os.PathLike[str]) -> BagSource:
    """Open a rosbag2 directory (metadata.yaml + one or several .mcap) or a bare .mcap file.

    Raises
    ------
    BagError
        With a one-line reason: no such path, not a bag, storage or serialization format not
        supported (e.g. ``wrong_format``), no readable file.
    """
    return BagSource(Path(path))


class BagSource:
    """An open bag: topics, time range, counts, and a time-ordered message iterator.

    Attributes
    ----------
    path : Path
        The bag directory or file as given.
    topics : list[TopicInfo]
        Every topic of the bag (including undecodable ones), sorted by name.
    start_ns, end_ns : int
        First and last log time, ns (0 for an empty bag).
    message_count : int
        Messages in the bag, all topics.
    damage : list[str]
        What could not be read and where (file, offset or chunk, topic); filled at open and while
        iterating.
    undecodable_topics : dict[str, str]
        topic -> why its messages cannot be decoded (e.g. a service-event schema stored as raw
        .srv text, rosbag2 issue #2365; a serialization format other than cdr).
    notes : list[str]
        Observations that are not damage (no metadata.yaml, QoS taken from metadata.yaml ...).
    custom_data : dict[str, str]
        metadata.yaml's ``custom_data`` (empty without one).
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self.damage: list[str] = []
        self.notes: list[str] = []
        self.undecodable_topics: dict[str, str] = {}
        self._damage_seen: set[str] = set()
        self._decoders: dict[tuple[str, str, bytes], _Decoder] = {}
        self._typestore = _get_typestore(Stores.EMPTY)
        self._metadata: BagInfo | None = None
        self._files: list[_File] = []

        file_paths = self._resolve_files()
        for i, fp in enumerate(file_paths):
            f = self._open_file(fp, i, single=len(file_paths) == 1)
            if f is not None:
                self._files.append(f)
        if not self._files:
            msg = f"{self.path}: no readable MCAP file ({'; '.join(self.damage) or 'none found'})"
            raise BagError(msg)
        if self.damage and not any(f.channels for f in self._files):
            msg = f"{self.path}: nothing readable ({self.damage[0]})"
            raise BagError(msg)
        self._build_topics()
        self.custom_data: dict[str, str] = dict(
            (self._metadata.custom_data if self._metadata else None) or {}
        )

    # -- opening --------------------------------------------------------------------------
    def _resolve_files(self) -> list[Path]:
        p = self.path
        if not p.exists():
            msg = f"{p}: no such bag (neither a rosbag2 directory nor an .mcap file)"
            raise BagError(msg)
        if p.is_file():
            if p.name == "metadata.yaml":
                self.path = p = p.parent
            else:
                return [p]
        meta_path = p / "metadata.yaml"
        present = sorted(p.glob("*.mcap"), key=_natural_key)
        if not meta_path.exists():
            if not present:
                others = sorted(x.name for x in p.iterdir())[:8]
                msg = (
                    f"{p}: not a rosbag2 bag (no metadata.yaml and no .mcap file; "
                    f"found {others or 'nothing'})"
                )
                raise BagError(msg)
            self.notes.append(f"{p}: no metadata.yaml; reading {len(present)} .mcap file(s)")
            return present
        try:
            self._metadata = load_metadata(meta_path)
        except BagError as exc:
            if not present:
                raise
            self._report(f"{exc}; reading the .mcap files of the directory instead")
            return present
        info = self._metadata
        if info.storage_identifier and info.storage_identifier != "mcap":
            msg = (
                f"{p}: storage '{info.storage_identifier}' is not supported; only 'mcap' is "
                f"(convert with `ros2 bag convert` first)"
            )
            raise BagError(msg)
        if info.compression_mode.lower() in ("file", "message"):
            msg = (
                f"{p}: rosbag2 {info.compression_mode} compression "
                f"({info.compression_format or '?'}) is not supported; only MCAP chunk "
                f"compression is (decompress with `ros2 bag decompress` first)"
            )
            raise BagError(msg)
        bad_formats = {
            t.serialization_format
            for t in info.topics
            if t.serialization_format != SUPPORTED_SERIALIZATION
        }
        if bad_formats and all(
            t.serialization_format != SUPPORTED_SERIALIZATION for t in info.topics
        ):
            msg = (
                f"{p}: serialization format {_fmt_set(bad_formats)} of every topic is not "
                f"supported; only '{SUPPORTED_SERIALIZATION}' is"
            )
            raise BagError(msg)
        listed: list[Path] = []
        for rel in info.relative_file_paths:
            cand = p / rel
            if not cand.exists() and (p / Path(rel).name).exists():
                cand = p / Path(rel).name  # old bags list "<bag>/<bag>_0.db3"
            if cand.exists():
                listed.append(cand)
            else:
                n = next(
                    (f.message_count for f in info.files if Path(f.path).name == Path(rel).name),
                    None,
                )
                lost = f" ({n} messages per metadata.yaml)" if n is not None else ""
                self._report(
                    f"{p / rel}: listed in metadata.yaml but missing; its messages are lost{lost}"
                )
        unlisted = [x for x in present if x.resolve() not in {y.resolve() for y in listed}]
        for x in unlisted:
            self._report(f"{x}: not listed in metadata.yaml relative_file_paths; read anyway")
        files = sorted(listed + unlisted, key=_natural_key)
        if not files:
            msg = (
                f"{p}: none of the files listed in metadata.yaml exist ({info.relative_file_paths})"
            )
            raise BagError(msg)
        return files

    def _open_file(self, fp: Path, index: int, *, single: bool) -> _File | None:
        try:
            fh = fp.open("rb")
        except OSError as exc:
            reason = f"{fp}: cannot open ({exc.strerror or exc})"
            if single:
                raise BagError(reason) from None
            self._report(reason + "; skipped")
            return None
        with fh:
            head = fh.read(len(MAGIC))
            if head != MAGIC:
                reason = f"{fp}: not an MCAP file (starts with {head[:8]!r})"
                if single:
                    raise BagError(reason)
                self._report(reason + "; skipped")
                return None
            size = os.fstat(fh.fileno()).st_size
            f = _File(path=fp, index=index)
            summary = None
            try:
                fh.seek(0)
                summary = SeekingReader(fh).get_summary()
            except Exception as exc:
                self._report(
                    f"{fp}: no valid summary section ({type(exc).__name__}: "
                    f"{_one_line(exc)}); the file is probably truncated, scanning its records"
                )
            usable = summary is not None and (
                summary.chunk_indexes
                or (summary.statistics is not None and summary.statistics.message_count == 0)
            )
            crc_bad = _summary_crc_problem(fh, size) if summary is not None else ""
            if summary is not None and summary.statistics is not None:
                st = summary.statistics
                used = set(st.channel_message_counts)
                usable = usable and used <= set(summary.channels)
                if not crc_bad and st.message_count:
                    f.stated = _summary_range(st, summary.chunk_indexes)
            if usable and summary is not None:
                bad = crc_bad or _bad_chunk_index(fh, summary.chunk_indexes, size)
                if bad:
                    self._report(
                        f"{fp}: the summary's chunk index is wrong ({bad}); scanning records"
                    )
                    usable = False
            if usable:
                assert summary is not None
                self._use_summary(f, summary, size)
            else:
                if summary is not None:
                    self.notes.append(f"{fp}: summary without chunk index; scanning its records")
                f.indexed = False
                self._scan(f, fh, size)
        return f

    def _use_summary(self, f: _File, summary: Any, size: int) -> None:
        schemas: dict[int, Schema] = dict(summary.schemas)
        for cid, ch in summary.channels.items():
            f.channels[cid] = self._channel_info(f.path, ch, schemas.get(ch.schema_id))
        for n, ci in enumerate(sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)):
            lo, hi = f.allowed(ci.message_start_time, ci.message_end_time)
            f.units.append(
                _Unit(
                    "chunk",
                    ci.chunk_start_offset,
                    ci.chunk_length,
                    ci.message_start_time,
                    ci.message_end_time,
                    n,
                    lo,
                    hi,
                )
            )
        st: Statistics | None = summary.statistics
        if st is not None:
            f.counts = Counter({int(k): int(v) for k, v in st.channel_message_counts.items()})
            if st.message_count:
                f.t_start, f.t_end = st.message_start_time, st.message_end_time

    def _scan(self, f: _File, fh: BinaryIO, size: int) -> None:
        """Walk the records of a file without a usable summary; build units, count messages."""
        schemas: dict[int, Schema] = {}
        counts: Counter[int] = Counter()
        t_lo, t_hi = None, None
        pos = len(MAGIC)
        seg: _Unit | None = None
        chunk_no = 0
        lo_ok, hi_ok = f.allowed()  # a loose message record outside this range is damage
        loose_bad, loose_first, loose_example = 0, -1, -1
        fh.seek(pos)
        while True:
            hdr = fh.read(9)
            if len(hdr) < 9:
                if hdr or pos < size:
                    self._report(f"{f.path}: file ends inside a record header at offset {pos}")
                else:
                    self._report(f"{f.path}: file ends at offset {pos} without a footer")
                break
            op, length = _REC.unpack(hdr)
            if length > _MAX_RECORD:
                self._report(
                    f"{f.path}: record at offset {pos} claims {length} bytes (opcode {op:#x}); "
                    f"the rest of the file ({size - pos} bytes) cannot be framed and is skipped"
                )
                break
            if op in (_OP_FOOTER, _OP_DATA_END):
                break
            body_missing = pos + 9 + length > size
            if op == _OP_CHUNK:
                seg = None
                unit = self._scan_chunk(f, fh.read(length), length, pos, chunk_no, counts, schemas)
                if unit is not None:
                    f.units.append(unit)
                    t_lo = unit.t_start if t_lo is None else min(t_lo, unit.t_start)
                    t_hi = unit.t_end if t_hi is None else max(t_hi, unit.t_end)
                chunk_no += 1
                if body_missing:
                    break
                pos += 9 + length
                continue
            if body_missing:
                self._report(
                    f"{f.path}: file ends inside a record (opcode {op:#x}) at offset {pos}"
                    + (" ; that message is lost" if op == _OP_MESSAGE else "")
                )
                break
            body = fh.read(length)
            if op == _OP_MESSAGE and len(body) >= _MSG.size:
                cid, _, lt, _ = _MSG.unpack_from(body)
                if not lo_ok <= lt <= hi_ok:
                    loose_bad += 1
                    loose_first = pos if loose_first < 0 else loose_first
                    loose_example = lt if loose_example < 0 else loose_example
                    pos += 9 + length
                    continue
                counts[cid] += 1
                t_lo = lt if t_lo is None else min(t_lo, lt)
                t_hi = lt if t_hi is None else max(t_hi, lt)
                if seg is None or seg.length > _SEGMENT_BYTES:
                    seg = _Unit("segment", pos, 0, lt, lt, -1, lo_ok, hi_ok, report_range=False)
                    f.units.append(seg)
                seg.length = pos + 9 + length - seg.offset
                seg.t_start, seg.t_end = min(seg.t_start, lt), max(seg.t_end, lt)
            else:
                seg = None if op not in (_OP_SCHEMA, _OP_CHANNEL) else seg
                if op == _OP_SCHEMA:
                    self._parse_schema(f, body, schemas, pos)
                elif op == _OP_CHANNEL:
                    self._parse_channel(f, body, schemas, pos)
            pos += 9 + length
        if loose_bad:
            where = f"{f.path}: message records outside chunks (first at offset {loose_first})"
            self._report(_out_of_range(where, loose_bad, loose_example, lo_ok, hi_ok, "file's"))
        f.counts = counts
        f.t_start, f.t_end = t_lo, t_hi

    def _scan_chunk(
        self,
        f: _File,
        body: bytes,
        length: int,
        pos: int,
        number: int,
        counts: Counter[int],
        schemas: dict[int, Schema],
    ) -> _Unit | None:
        """Read a chunk met by the record scan: its schemas and channels, the count and time range
        of its messages whose log times lie in the range it states (header within summary);
        the others are reported as damage. None if no message is left."""
        where = f"{f.path}: chunk {number} at offset {pos}"
        recs, problem, verified = _chunk_records(body, length)
        found: list[tuple[int, int]] = []  # (channel id, log time)
        for rop, rbody in recs:
            if rop == _OP_MESSAGE and len(rbody) >= _MSG.size:
                cid, _, lt, _ = _MSG.unpack_from(rbody)
                found.append((cid, lt))
            elif rop == _OP_SCHEMA:
                self._parse_schema(f, rbody, schemas, pos)
            elif rop == _OP_CHANNEL:
                self._parse_channel(f, rbody, schemas, pos)
        if problem:
            self._report(f"{where}: {problem}")
        lo, hi = _TIMES.unpack_from(body) if len(body) >= _TIMES.size else (1, 0)
        if lo > hi:
            lo, hi = 0, _TIME_MAX  # the header's times are damaged: the summary range only
        elif verified and found and not all(lo <= lt <= hi for _, lt in found):
            # records vouched for by the chunk's CRC: the header's times are the damage
            self._report(
                f"{where}: the chunk header's time range [{lo}, {hi}] ns does not hold its "
                f"CRC-checked records; the records are read"
            )
            lo, hi = 0, _TIME_MAX
        lo, hi = f.allowed(lo, hi)
        kept = [(cid, lt) for cid, lt in found if lo <= lt <= hi]
        if len(kept) < len(found):
            example = next(lt for _, lt in found if not lo <= lt <= hi)
            self._report(_out_of_range(where, len(found) - len(kept), example, lo, hi, "chunk's"))
        if not kept:
            return None
        counts.update(cid for cid, _ in kept)
        times = [lt for _, lt in kept]
        return _Unit(
            "chunk", pos, 9 + length, min(times), max(times), number, lo, hi, report_range=False
        )

    def _parse_schema(self, f: _File, body: bytes, schemas: dict[int, Schema], pos: int) -> None:
        try:
            sc = Schema.read(ReadDataStream(BytesIO(body)))
        except Exception as exc:
            self._report(f"{f.path}: unreadable schema record near offset {pos} ({_one_line(exc)})")
            return
        schemas[sc.id] = sc

    def _parse_channel(self, f: _File, body: bytes, schemas: dict[int, Schema], pos: int) -> None:
        try:
            ch = Channel.read(ReadDataStream(BytesIO(body)))
        except Exception as exc:
            self._report(
                f"{f.path}: unreadable channel record near offset {pos} ({_one_line(exc)})"
            )
            return
        if ch.id not in f.channels:
            f.channels[ch.id] = self._channel_info(f.path, ch, schemas.get(ch.schema_id))

    def _channel_info(self, fp: Path, ch: Channel, schema: Schema | None) -> _ChannelInfo:
        yaml_topic = self._yaml_topic(ch.topic)
        qos_error = ""
        try:
            qos = parse_qos_profiles(ch.metadata.get("offered_qos_profiles", ""))
        except BagError as exc:
            qos, qos_error = (), f"channel {ch.topic}: {exc}"
        if not qos and yaml_topic is not None and yaml_topic.qos:
            qos = yaml_topic.qos
        type_hash = ch.metadata.get("topic_type_hash", "") or (
            yaml_topic.type_description_hash if yaml_topic else ""
        )
        encoding = ch.message_encoding
        if schema is None:
            msgtype = normalize_msgtype(yaml_topic.msgtype) if yaml_topic else ""
            if ch.schema_id != 0:
                self._report(
                    f"{fp}: channel {ch.topic} refers to schema {ch.schema_id}, not in the file"
                )
            decoder = self._decoder_without_schema(msgtype)
        else:
            msgtype = normalize_msgtype(schema.name)
            decoder = self._decoder(msgtype, schema.encoding, schema.data)
        return _ChannelInfo(ch.topic, msgtype, encoding, qos, qos_error, type_hash, decoder)

    def _yaml_topic(self, name: str) -> Any:
        if self._metadata is None:
            return None
        return next((t for t in self._metadata.topics if t.name == name), None)

    # -- types ----------------------------------------------------------------------------
    def _decoder_without_schema(self, msgtype: str) -> _Decoder:
        if msgtype and msgtype in jazzy_typestore().fielddefs:
            return _Decoder(msgtype, jazzy_typestore())
        what = msgtype or "unknown type"
        return _Decoder(
            msgtype, None, f"no schema for {what} in the bag and not a Jazzy standard type"
        )

    def _decoder(self, msgtype: str, encoding: str, data: bytes) -> _Decoder:
        key = (msgtype, encoding, bytes(data))
        if key not in self._decoders:
            self._decoders[key] = self._make_decoder(msgtype, encoding, bytes(data))
        return self._decoders[key]

    def _make_decoder(self, msgtype: str, encoding: str, data: bytes) -> _Decoder:
        text = data.decode("utf-8", errors="replace")
        if encoding not in ("ros2msg", "ros2idl"):
            return _Decoder(
                msgtype, None, f"schema encoding {encoding!r} is not supported (ros2msg, ros2idl)"
            )
        if not text.strip():
            if msgtype in jazzy_typestore().fielddefs:
                return _Decoder(msgtype, jazzy_typestore())
            if msgtype.endswith("/Empty"):
                text = ""
            else:
                return _Decoder(
                    msgtype, None, f"empty schema for {msgtype} and not a Jazzy standard type"
                )
        if "/srv/" in msgtype and re.search(r"^---\s*$", text, re.MULTILINE):
            return _Decoder(
                msgtype,
                None,
                f"schema of {msgtype} is the raw .srv text, not a message definition "
                f"(rosbag2 issue #2365); service-event messages cannot be decoded",
            )
        try:
            if encoding == "ros2msg":
                types = get_types_from_msg(text, msgtype)
            elif text.startswith(_SEPARATOR + "IDL: "):
                types = {}
                for part in text.split(_SEPARATOR)[1:]:
                    _, idl = part.split("\n", 1)
                    types.update(get_types_from_idl(idl))
            else:
                types = get_types_from_idl(text)
        except Exception as exc:
            return _Decoder(
                msgtype, None, f"schema of {msgtype} cannot be parsed ({_one_line(exc)})"
            )
        if msgtype not in types:
            return _Decoder(msgtype, None, f"schema of {msgtype} does not define {msgtype}")
        store = self._typestore
        try:
            store.register(types)
        except TypesysError:
            # Two schemas of one bag disagree on a shared type: give this one its own store.
            store = _get_typestore(Stores.EMPTY)
            store.register(types)
        try:
            store.get_msgdef(msgtype)
        except Exception as exc:
            return _Decoder(msgtype, None, f"schema of {msgtype} is incomplete ({_one_line(exc)})")
        return _Decoder(msgtype, store)

    # -- topics ---------------------------------------------------------------------------
    def _build_topics(self) -> None:
        counts: dict[str, int] = {}
        known: dict[str, bool] = {}
        first: dict[str, _ChannelInfo] = {}
        bad_format: dict[str, str] = {}
        for f in self._files:
            for cid, ch in f.channels.items():
                if ch.topic not in first:
                    first[ch.topic] = ch
                elif ch.msgtype != first[ch.topic].msgtype:
                    self._report(
                        f"{f.path}: topic {ch.topic} has type {ch.msgtype} here but "
                        f"{first[ch.topic].msgtype} elsewhere; its messages in this file are "
                        f"skipped"
                    )
                    ch.decoder = _Decoder(ch.msgtype, None, "type differs between files")
                if ch.qos_error:
                    self.notes.append(f"{f.path}: {ch.qos_error}")
                if ch.encoding != SUPPORTED_SERIALIZATION:
                    bad_format[ch.topic] = ch.encoding
                if f.counts is not None:
                    counts[ch.topic] = counts.get(ch.topic, 0) + f.counts.get(cid, 0)
                    known.setdefault(ch.topic, True)
                else:
                    known[ch.topic] = False
        if bad_format and len(bad_format) == len(first):
            msg = (
                f"{self.path}: serialization format {_fmt_set(set(bad_format.values()))} of "
                f"topics {', '.join(sorted(bad_format))} is not supported; only "
                f"'{SUPPORTED_SERIALIZATION}' is"
            )
            raise BagError(msg)
        for topic, fmt in bad_format.items():
            self.undecodable_topics[topic] = (
                f"serialization format {fmt!r} is not supported; "
                f"only '{SUPPORTED_SERIALIZATION}' is"
            )
        for topic, ch in first.items():
            if topic not in self.undecodable_topics and ch.decoder.error:
                self.undecodable_topics[topic] = ch.decoder.error
        topics = []
        for topic, ch in sorted(first.items()):
            n = counts.get(topic, 0)
            if not known.get(topic, False):
                yt = self._yaml_topic(topic)
                n = yt.message_count if yt is not None and len(self._files) == 1 else -1
                if n == -1 and counts.get(topic):
                    n = counts[topic]
            topics.append(
                TopicInfo(
                    name=topic,
                    msgtype=ch.msgtype,
                    message_count=n,
                    qos=describe_profiles(ch.qos),
                    qos_profiles=ch.qos,
                    serialization_format=ch.encoding,
                    type_description_hash=ch.type_hash,
                )
            )
        self.topics: list[TopicInfo] = topics
        starts = [f.t_start for f in self._files if f.t_start is not None]
        ends = [f.t_end for f in self._files if f.t_end is not None]
        self.start_ns: int = min(starts) if starts else 0
        self.end_ns: int = max(ends) if ends else 0
        self.message_count: int = sum(max(t.message_count, 0) for t in topics)
        self._check_metadata()

    def _check_metadata(self) -> None:
        info = self._metadata
        if info is None:
            return
        if not all(f.counts is not None and f.indexed for f in self._files):
            return  # damaged files: the comparison says nothing new
        ours = {t.name: t.message_count for t in self.topics}
        for t in info.topics:
            if t.name not in ours:
                if t.message_count:
                    self._report(
                        f"{self.path / 'metadata.yaml'}: lists topic {t.name} with "
                        f"{t.message_count} messages, not in the MCAP files"
                    )
            elif t.message_count != ours[t.name]:
                self._report(
                    f"{self.path / 'metadata.yaml'}: says {t.message_count} messages on {t.name}, "
                    f"the MCAP statistics say {ours[t.name]}"
                )
        if info.message_count != self.message_count and all(t.name in ours for t in info.topics):
            self._report(
                f"{self.path / 'metadata.yaml'}: says {info.message_count} messages in all, "
                f"the MCAP statistics say {self.message_count}"
            )

    def topic(self, name: str) -> TopicInfo:
        """The :class:`TopicInfo` of ``name``.

        Raises
        ------
        BagError
            If the bag has no such topic (the message lists the bag's topics and types).
        """
        for t in self.topics:
            if t.name == name:
                return t
        msg = f"{self.path}: no topic {name!r}; the bag has {self.describe_topics()}"
        raise BagError(msg)

    def decoder(self, topic: str) -> Callable[[bytes | memoryview], object]:
        """A function CDR bytes -> message for ``topic`` (to decode ``decode=False`` messages).

        Raises
        ------
        BagError
            If the bag has no such topic or the topic is undecodable (with the reason).
        """
        self.topic(topic)
        if topic in self.undecodable_topics:
            msg = f"{self.path}: topic {topic} cannot be decoded ({self.undecodable_topics[topic]})"
            raise BagError(msg)
        for f in self._files:
            for ch in f.channels.values():
                if ch.topic == topic and ch.decoder.typestore is not None:
                    return ch.decoder.decode
        msg = f"{self.path}: topic {topic} has no decodable channel"
        raise BagError(msg)

    def describe_topics(self) -> str:
        """``"/a (std_msgs/msg/Float64, 10 msgs), /b (...)"`` or ``"no topics"``."""
        if not self.topics:
            return "no topics"
        return ", ".join(f"{t.name} ({t.msgtype}, {t.message_count} msgs)" for t in self.topics)

    # -- messages -------------------------------------------------------------------------
    def messages(
        self, topics: Iterable[str] | None = None, *, decode: bool = True
    ) -> Iterator[BagMessage]:
        """Messages in log-time order, merged across chunks and split files.

        ``topics`` limits the topics (None: all). Undecodable topics are skipped when
        ``decode`` (they are in :attr:`undecodable_topics`); with ``decode=False`` every
        message is yielded with ``msg=None`` and its raw ``data``. Messages with equal log
        times keep file order. Damage found on the way is appended to :attr:`damage`.

        Raises
        ------
        BagError
            If ``topics`` names a topic the bag does not have.
        """
        return self._merge(self._wanted(topics), "decode" if decode else "raw")

    def raw_messages(self, topics: Iterable[str] | None = None) -> Iterator[tuple[int, str, Any]]:
        """Like ``messages(topics, decode=False)`` but yields plain ``(log_time_ns, topic,
        cdr)`` tuples: the cheapest way through a bag (the replay's input path).

        Raises
        ------
        BagError
            If ``topics`` names a topic the bag does not have.
        """
        return self._merge(self._wanted(topics), "tuple")

    def _wanted(self, topics: Iterable[str] | None) -> set[str] | None:
        if topics is None:
            return None
        wanted = set([topics] if isinstance(topics, str) else topics)
        missing = wanted - {t.name for t in self.topics}
        if missing:
            msg = (
                f"{self.path}: no topic(s) {', '.join(sorted(missing))}; "
                f"the bag has {self.describe_topics()}"
            )
            raise BagError(msg)
        return wanted

    def _merge(self, wanted: set[str] | None, mode: str) -> Iterator[Any]:
        handles: dict[int, BinaryIO] = {}
        heap: list[tuple[Any, ...]] = []
        try:
            for f in self._files:
                if wanted is not None and not any(c.topic in wanted for c in f.channels.values()):
                    continue
                for u in f.units:
                    heapq.heappush(heap, (u.t_start, f.index, u.offset, -1, f, u))
            while heap:
                item = heapq.heappop(heap)
                _, fidx, off, _, f, u = item
                if isinstance(u, _Unit):
                    fh = handles.get(fidx)
                    if fh is None:
                        try:
                            fh = handles[fidx] = f.path.open("rb")
                        except OSError as exc:
                            self._report(
                                f"{f.path}: cannot reopen ({exc.strerror or exc}); skipped"
                            )
                            heap = [h for h in heap if h[1] != fidx]
                            heapq.heapify(heap)
                            continue
                    loaded = self._load(f, fh, u, wanted, mode)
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

    def _load(
        self, f: _File, fh: BinaryIO, u: _Unit, wanted: set[str] | None, mode: str
    ) -> tuple[list[int], list[Any]]:
        """The messages of a unit in log-time order, as (times, items); items are BagMessages
        (mode "decode" or "raw") or (log_time_ns, topic, cdr) tuples (mode "tuple")."""
        where = (
            f"{f.path}: chunk {u.number} at offset {u.offset}"
            if u.kind == "chunk"
            else f"{f.path}: records at offset {u.offset}"
        )
        try:
            fh.seek(u.offset)
            raw = fh.read(u.length)
        except (OSError, OverflowError, ValueError) as exc:
            self._report(f"{where}: cannot be read ({exc}); skipped")
            return [], []
        problems: list[str] = []
        if u.kind == "chunk":
            if len(raw) < 9:
                self._report(f"{where}: missing (file too short)")
                return [], []
            op, length = _REC.unpack_from(raw)
            if op != _OP_CHUNK:
                self._report(f"{where}: no chunk record there (opcode {op:#x}); chunk skipped")
                return [], []
            buf, problems, _ = _chunk_plain(memoryview(raw)[9 : 9 + length], length)
        else:
            buf = memoryview(raw)
        out: list[Any] = []
        times: list[int] = []
        decode = mode == "decode"
        tuples = mode == "tuple"
        fails: Counter[str] = Counter()
        first_err: dict[str, str] = {}
        unknown_channels: Counter[int] = Counter()
        channels = f.channels
        undecodable = self.undecodable_topics
        rec_unpack, msg_unpack = _REC.unpack_from, _MSG.unpack_from
        ordered = True
        last = -1
        pos, n = 0, len(buf)
        n_msgs = 0
        while pos < n:
            if n - pos < 9:
                problems.append(
                    f"{n - pos} trailing byte(s) at record offset {pos} are not a record"
                )
                break
            op, length = rec_unpack(buf, pos)
            end = pos + 9 + length
            if end > n:
                lost = " (a message is lost)" if op == _OP_MESSAGE else ""
                problems.append(f"record at offset {pos} (opcode {op:#x}) is cut off{lost}")
                break
            if op != _OP_MESSAGE:
                pos = end
                continue
            if length < _MSG.size:
                fails["?"] += 1
                first_err.setdefault("?", "message record shorter than its header")
                pos = end
                continue
            cid, _, lt, _ = msg_unpack(buf, pos + 9)
            data = buf[pos + 9 + _MSG.size : end]
            pos = end
            n_msgs += 1
            ch = channels.get(cid)
            if ch is None:
                unknown_channels[cid] += 1
                continue
            topic = ch.topic
            if wanted is not None and topic not in wanted:
                continue
            if tuples:
                if lt < last:
                    ordered = False
                last = lt
                times.append(lt)
                out.append((lt, topic, data))
                continue
            if not decode:
                msg = None
            elif topic in undecodable or ch.decoder.typestore is None:
                continue
            else:
                try:
                    msg = ch.decoder.decode(data)
                except Exception as exc:
                    fails[topic] += 1
                    first_err.setdefault(topic, _one_line(exc))
                    continue
            if lt < last:
                ordered = False
            last = lt
            times.append(lt)
            out.append(BagMessage(lt, topic, ch.msgtype, msg, data))
        if problems:
            problems.append(f"{n_msgs} message(s) salvaged")
            self._report(f"{where}: " + "; ".join(problems))
        for topic, k in fails.items():
            self._report(
                f"{where}: {k} message(s) on {topic} could not be decoded "
                f"({first_err[topic]}); skipped"
            )
        for cid, k in unknown_channels.items():
            self._report(f"{where}: {k} message(s) on unknown channel id {cid}; skipped")
        if times and (min(times) < u.lo or max(times) > u.hi):
            # garbage log times (a salvaged record of a damaged chunk): damage, never delivered
            keep = [k for k, t in enumerate(times) if u.lo <= t <= u.hi]
            example = next(t for t in times if not u.lo <= t <= u.hi)
            if u.report_range:
                k = len(times) - len(keep)
                self._report(_out_of_range(where, k, example, u.lo, u.hi, "chunk's"))
            times = [times[k] for k in keep]
            out = [out[k] for k in keep]
        if not ordered:  # stable: equal times keep file order
            order = sorted(range(len(times)), key=times.__getitem__)
            times = [times[k] for k in order]
            out = [out[k] for k in order]
        return times, out

    def _report(self, text: str) -> None:
        if text not in self._damage_seen:
            self._damage_seen.add(text)
            self.damage.append(text)

    def __repr__(self) -> str:
        return (
            f"BagSource({str(self.path)!r}, {len(self.topics)} topics, "
            f"{self.message_count} messages, {len(self.damage)} damage reports)"
        )


# -- record framing -----------------------------------------------------------------------
def _records(buf: memoryview) -> tuple[list[tuple[int, memoryview]], str]:
    """Split a byte run into (opcode, body) records; stop at the first incomplete one."""
    out = []
    pos = 0
    n = len(buf)
    unpack = _REC.unpack_from
    while pos < n:
        if n - pos < 9:
            return out, f"{n - pos} trailing byte(s) at record offset {pos} are not a record"
        op, length = unpack(buf, pos)
        end = pos + 9 + length
        if end > n:
            lost = " (a message is lost)" if op == _OP_MESSAGE else ""
            return out, f"record at offset {pos} (opcode {op:#x}) is cut off{lost}"
        out.append((op, buf[pos + 9 : end]))
        pos = end
    return out, ""


def _chunk_records(
    body: bytes | memoryview, length: int
) -> tuple[list[tuple[int, memoryview]], str, bool]:
    """Records inside a chunk body; salvage what a truncation or corruption left readable.
    Returns (records, problems met or "", whether the chunk's CRC vouched for the records)."""
    plain, problems, verified = _chunk_plain(body, length)
    recs, problem = _records(plain)
    if problem:
        problems.append(problem)
    if problems:
        problems.append(f"{sum(1 for op, _ in recs if op == _OP_MESSAGE)} message(s) salvaged")
    return recs, "; ".join(problems), verified and not problem


def _out_of_range(where: str, k: int, example: int, lo: int, hi: int, whose: str) -> str:
    """The damage report of ``k`` message records whose log times lie outside ``[lo, hi]``."""
    stated = (
        "the chunk's own time range (chunk index and header) within the summary's"
        if whose == "chunk's"
        else "the file's summary time range"
    )
    return (
        f"{where}: {k} message(s) with log times outside {stated}, [{lo}, {hi}] ns "
        f"(e.g. {example} ns); skipped as damage"
    )


def _chunk_plain(body: bytes | memoryview, length: int) -> tuple[memoryview, list[str], bool]:
    """The uncompressed records of a chunk body, the problems met (empty if none) and whether
    the chunk's CRC vouched for them."""
    body = memoryview(body)
    lost = memoryview(b"")
    truncated = len(body) < length
    if len(body) < _CHUNK_FIXED.size:
        return lost, ["chunk header cut off; chunk lost"], False
    _, _, usize, crc, clen = _CHUNK_FIXED.unpack_from(body)
    p = _CHUNK_FIXED.size
    if p + clen + 8 > len(body):
        return lost, ["chunk header cut off; chunk lost"], False
    compression = bytes(body[p : p + clen]).decode("ascii", errors="replace")
    p += clen
    (rlen,) = _U64.unpack_from(body, p)
    p += 8
    data = body[p : p + rlen]
    short = len(data) < rlen
    problems = []
    verified = False
    if truncated or short:
        problems.append(f"chunk cut off after {len(data)} of {rlen} bytes")
    if usize > _MAX_RECORD:
        return lost, [f"chunk claims {usize} uncompressed bytes; chunk lost"], False
    if compression == "":
        plain, frame_done = data, not short
    elif compression in ("zstd", "lz4"):
        try:
            out, frame_done = _decompress(compression, data)
        except (zstandard.ZstdError, RuntimeError, ValueError, OSError) as exc:
            return (
                lost,
                [f"{compression} data cannot be decompressed ({_one_line(exc)}); chunk lost"],
                False,
            )
        plain = memoryview(out)
    else:
        msg = f"compression {compression!r} is not supported (zstd, lz4, none); chunk lost"
        return lost, [msg], False
    if frame_done:
        # all the records are there (a compressed frame that ended, or complete plain records)
        if crc and zlib.crc32(plain) != crc:
            return lost, ["CRC mismatch (corrupted chunk); its messages are skipped"], False
        verified = crc != 0
        if len(plain) != usize:
            problems.append(f"{len(plain)} bytes instead of the {usize} its header says")
    elif not (short or truncated):
        # corrupt, not cut off: a prefix decoded before the decompressor gave up
        if crc:
            return (
                lost,
                [
                    f"{compression} data corrupt after {len(plain)} of {usize} bytes; the chunk's "
                    f"CRC cannot vouch for a part, so its messages are skipped"
                ],
                False,
            )
        problems.append(
            f"{compression} data corrupt after {len(plain)} of {usize} bytes (no CRC to check "
            f"the part read)"
        )
    return plain, problems, verified


def _decompress(compression: str, data: memoryview) -> tuple[bytes, bool]:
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


def _bad_chunk_index(fh: BinaryIO, indexes: list[Any], size: int) -> str:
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
        op, rec_len = _REC.unpack_from(hdr)
        if op != _OP_CHUNK or rec_len + 9 != length:
            return f"no chunk record of {length} bytes at offset {start}"
        if struct.unpack_from("<QQ", hdr, 9) != (ci.message_start_time, ci.message_end_time):
            return f"chunk at offset {start} has other times than its index entry"
    return ""


_FOOTER = struct.Struct("<BQQQI")  # opcode, length, summary start, summary offset start, crc


def _summary_crc_problem(fh: BinaryIO, size: int) -> str:
    """Why the summary section fails its CRC ("" if it passes or carries no CRC)."""
    footer_at = size - len(MAGIC) - _FOOTER.size
    if footer_at < len(MAGIC):
        return ""
    fh.seek(footer_at)
    op, _, start, _, crc = _FOOTER.unpack(fh.read(_FOOTER.size))
    if op != _OP_FOOTER or crc == 0 or start == 0 or start > footer_at:
        return ""
    fh.seek(start)
    covered = fh.read(footer_at + _FOOTER.size - 4 - start)
    actual = zlib.crc32(covered)
    return "" if actual == crc else f"summary CRC {actual:#010x} != {crc:#010x}"


def _summary_range(st: Statistics, chunk_indexes: list[Any]) -> tuple[int, int] | None:
    """The log-time range a summary states: its Statistics joined with its chunk indexes (in
    rosbag2's own convert_a bag the Statistics start at 1 ms, after a message at 0 that the chunk
    index holds); None if the statements are inverted."""
    lo = min([st.message_start_time, *(c.message_start_time for c in chunk_indexes)])
    hi = max([st.message_end_time, *(c.message_end_time for c in chunk_indexes)])
    return (lo, hi) if lo <= hi and st.message_start_time <= st.message_end_time else None


def _natural_key(p: Path) -> list[Any]:
    return [int(s) if s.isdigit() else s for s in re.split(r"(\d+)", p.name)]


def _fmt_set(values: set[str]) -> str:
    return ", ".join(repr(v) for v in sorted(values))


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    first = text[0] if text else type(exc).__name__
    return first[:200]
