"""Reading rosbag2 bags (MCAP storage): split bags, bare ``.mcap`` files, damaged files.

The reader's parts, one job each:

- :mod:`.resolve`: which MCAP files a bag path stands for, and its metadata.yaml;
- :mod:`.scan`: opening one file, through its summary when :mod:`.checks` trusts it (CRC, chunk
  index), else by a record scan that salvages what a truncation or corruption left;
- :mod:`.framing`: bytes into records, chunk bodies into their uncompressed records
  (:mod:`.mcap_records` holds the record layout, for the writer too);
- :mod:`.decode`: schema -> CDR decoder (rosbags typestore, types from the bag's own schemas);
- :mod:`.topics`: the topic table (topics come from the MCAP channels; metadata.yaml fills in
  what the MCAP lacks and is checked against the MCAP Statistics);
- :mod:`.merge`: messages in log-time order across chunks and split files.

The container's header, footer and summary are read with the ``mcap`` library; the messages
inside a chunk are framed here with ``struct`` (the mcap library's message iterator costs ~10
us/message, three times rosbags' reader; see bench/bench_replay.py).

Damage never raises: what could not be read goes into :attr:`BagSource.damage` with the file,
the offset or chunk, and the topic; topics whose type cannot be decoded go into
:attr:`BagSource.undecodable_topics` and the other topics are still read. A message record whose
log time lies outside its chunk's own time range (chunk index and header) or outside the file's
summary range (Statistics and chunk indexes, when the summary passes its CRC) is damage: a
salvaged record of a damaged chunk with a garbage time. It is counted in the damage report with
the file and chunk or offset, never delivered, and left out of the counts and time range. Only
a bag with nothing readable raises :class:`BagError`, with a one-line reason.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

from mcap.records import Channel, Schema

from .decode import Decoders
from .errors import BagError
from .merge import merge
from .model import BagMessage, ChannelInfo, File
from .resolve import SUPPORTED_SERIALIZATION, resolve_files
from .scan import FileOpener
from .topics import TopicInfo, build_topics, channel_info, check_metadata

__all__ = ["SUPPORTED_SERIALIZATION", "BagMessage", "BagSource", "TopicInfo", "open_bag"]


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
        self._decoders = Decoders()
        self._files: list[File] = []

        resolved = resolve_files(path, self._report, self.notes)
        self.path = resolved.path
        self._metadata = resolved.metadata
        opener = FileOpener(self._report, self.notes, self._channel_info)
        for i, fp in enumerate(resolved.files):
            f = opener.open_file(fp, i, single=len(resolved.files) == 1)
            if f is not None:
                self._files.append(f)
        if not self._files:
            msg = f"{self.path}: no readable MCAP file ({'; '.join(self.damage) or 'none found'})"
            raise BagError(msg)
        if self.damage and not any(f.channels for f in self._files):
            msg = f"{self.path}: nothing readable ({self.damage[0]})"
            raise BagError(msg)
        self.topics: list[TopicInfo] = build_topics(
            self.path,
            self._files,
            self._metadata,
            self._report,
            self.notes,
            self.undecodable_topics,
        )
        starts = [f.t_start for f in self._files if f.t_start is not None]
        ends = [f.t_end for f in self._files if f.t_end is not None]
        self.start_ns: int = min(starts) if starts else 0
        self.end_ns: int = max(ends) if ends else 0
        self.message_count: int = sum(max(t.message_count, 0) for t in self.topics)
        check_metadata(self.path, self._metadata, self._files, self.topics, self._report)
        self.custom_data: dict[str, str] = dict(
            (self._metadata.custom_data if self._metadata else None) or {}
        )

    def _channel_info(self, fp: Path, ch: Channel, schema: Schema | None) -> ChannelInfo:
        return channel_info(fp, ch, schema, self._metadata, self._decoders, self._report)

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
        mode = "decode" if decode else "raw"
        return merge(self._files, self._wanted(topics), mode, self.undecodable_topics, self._report)

    def raw_messages(self, topics: Iterable[str] | None = None) -> Iterator[tuple[int, str, Any]]:
        """Like ``messages(topics, decode=False)`` but yields plain ``(log_time_ns, topic,
        cdr)`` tuples: the cheapest way through a bag (the replay's input path).

        Raises
        ------
        BagError
            If ``topics`` names a topic the bag does not have.
        """
        wanted = self._wanted(topics)
        return merge(self._files, wanted, "tuple", self.undecodable_topics, self._report)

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

    def _report(self, text: str) -> None:
        if text not in self._damage_seen:
            self._damage_seen.add(text)
            self.damage.append(text)

    def __repr__(self) -> str:
        return (
            f"BagSource({str(self.path)!r}, {len(self.topics)} topics, "
            f"{self.message_count} messages, {len(self.damage)} damage reports)"
        )
