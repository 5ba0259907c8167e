"""The topic table: each MCAP channel's topic, type, QoS and decoder, and the bag's topics.

Topics come from the MCAP channels, never from matching metadata.yaml against them (rosbags'
reader reads zero messages when the yaml's QoS differs from the channel's, as in rosbag2's own
convert_a test bag); metadata.yaml only fills in what the MCAP lacks and is checked against the
MCAP Statistics.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from mcap.records import Channel, Schema

from .decode import Decoder, Decoders
from .errors import BagError
from .metadata import BagInfo, TopicRecord
from .model import ChannelInfo, File
from .qos import QosProfile, describe_profiles, parse_qos_profiles
from .resolve import SUPPORTED_SERIALIZATION, fmt_set
from .types import normalize_msgtype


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


def yaml_topic(metadata: BagInfo | None, name: str) -> TopicRecord | None:
    """metadata.yaml's entry of topic ``name`` (None without one)."""
    if metadata is None:
        return None
    return next((t for t in metadata.topics if t.name == name), None)


def channel_info(
    fp: Path,
    ch: Channel,
    schema: Schema | None,
    metadata: BagInfo | None,
    decoders: Decoders,
    report: Callable[[str], None],
) -> ChannelInfo:
    """The reader's view of channel ``ch`` of file ``fp`` (QoS and type filled in from
    metadata.yaml where the MCAP lacks them)."""
    yt = yaml_topic(metadata, ch.topic)
    qos_error = ""
    try:
        qos = parse_qos_profiles(ch.metadata.get("offered_qos_profiles", ""))
    except BagError as exc:
        qos, qos_error = (), f"channel {ch.topic}: {exc}"
    if not qos and yt is not None and yt.qos:
        qos = yt.qos
    type_hash = ch.metadata.get("topic_type_hash", "") or (yt.type_description_hash if yt else "")
    if schema is None:
        msgtype = normalize_msgtype(yt.msgtype) if yt else ""
        if ch.schema_id != 0:
            report(f"{fp}: channel {ch.topic} refers to schema {ch.schema_id}, not in the file")
        decoder = decoders.without_schema(msgtype)
    else:
        msgtype = normalize_msgtype(schema.name)
        decoder = decoders.for_schema(msgtype, schema.encoding, schema.data)
    return ChannelInfo(ch.topic, msgtype, ch.message_encoding, qos, qos_error, type_hash, decoder)


def build_topics(
    bag: Path,
    files: list[File],
    metadata: BagInfo | None,
    report: Callable[[str], None],
    notes: list[str],
    undecodable: dict[str, str],
) -> list[TopicInfo]:
    """The bag's topics, sorted by name; fills ``undecodable`` (topic -> why).

    Raises
    ------
    BagError
        If no topic has a supported serialization format.
    """
    counts: dict[str, int] = {}
    known: dict[str, bool] = {}
    first: dict[str, ChannelInfo] = {}
    bad_format: dict[str, str] = {}
    for f in files:
        for cid, ch in f.channels.items():
            if ch.topic not in first:
                first[ch.topic] = ch
            elif ch.msgtype != first[ch.topic].msgtype:
                report(
                    f"{f.path}: topic {ch.topic} has type {ch.msgtype} here but "
                    f"{first[ch.topic].msgtype} elsewhere; its messages in this file are skipped"
                )
                ch.decoder = Decoder(ch.msgtype, None, "type differs between files")
            if ch.qos_error:
                notes.append(f"{f.path}: {ch.qos_error}")
            if ch.encoding != SUPPORTED_SERIALIZATION:
                bad_format[ch.topic] = ch.encoding
            if f.counts is not None:
                counts[ch.topic] = counts.get(ch.topic, 0) + f.counts.get(cid, 0)
                known.setdefault(ch.topic, True)
            else:
                known[ch.topic] = False
    if bad_format and len(bad_format) == len(first):
        msg = (
            f"{bag}: serialization format {fmt_set(set(bad_format.values()))} of "
            f"topics {', '.join(sorted(bad_format))} is not supported; only "
            f"'{SUPPORTED_SERIALIZATION}' is"
        )
        raise BagError(msg)
    for topic, fmt in bad_format.items():
        undecodable[topic] = (
            f"serialization format {fmt!r} is not supported; only '{SUPPORTED_SERIALIZATION}' is"
        )
    for topic, ch in first.items():
        if topic not in undecodable and ch.decoder.error:
            undecodable[topic] = ch.decoder.error
    topics = []
    for topic, ch in sorted(first.items()):
        n = counts.get(topic, 0)
        if not known.get(topic, False):
            yt = yaml_topic(metadata, topic)
            n = yt.message_count if yt is not None and len(files) == 1 else -1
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
    return topics


def check_metadata(
    bag: Path,
    metadata: BagInfo | None,
    files: list[File],
    topics: list[TopicInfo],
    report: Callable[[str], None],
) -> None:
    """Report where metadata.yaml's counts differ from the MCAP Statistics (intact files)."""
    if metadata is None:
        return
    if not all(f.counts is not None and f.indexed for f in files):
        return  # damaged files: the comparison says nothing new
    ours = {t.name: t.message_count for t in topics}
    total = sum(max(t.message_count, 0) for t in topics)
    where = bag / "metadata.yaml"
    for t in metadata.topics:
        if t.name not in ours:
            if t.message_count:
                report(
                    f"{where}: lists topic {t.name} with {t.message_count} messages, not in the "
                    f"MCAP files"
                )
        elif t.message_count != ours[t.name]:
            report(
                f"{where}: says {t.message_count} messages on {t.name}, the MCAP statistics say "
                f"{ours[t.name]}"
            )
    if metadata.message_count != total and all(t.name in ours for t in metadata.topics):
        report(
            f"{where}: says {metadata.message_count} messages in all, the MCAP statistics say "
            f"{total}"
        )
