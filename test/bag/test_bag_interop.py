"""Every bag rosbag2 itself wrote (test/data/rosbag2/PROVENANCE.md) through open_bag.

Expected values come from independent sources: the bag's metadata.yaml read with PyYAML, the MCAP
summary read with the ``mcap`` library (Statistics, channels, schemas), and the messages decoded
by ``mcap_ros2`` (a CDR decoder other than the rosbags one open_bag uses).
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from bag_helpers import BARE_MCAPS, TOPIC_BAG_DIRS, assert_same, interop
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from pitchstab_ros.bag import BagError, open_bag


def _mcap_files(bag: Path) -> list[Path]:
    return [bag] if bag.is_file() else sorted(bag.glob("*.mcap"))


def _summary_view(bag: Path) -> tuple[dict[str, int], dict[str, str], int, int]:
    """topic -> count (Statistics), topic -> schema name, first and last log time."""
    counts: dict[str, int] = {}
    types: dict[str, str] = {}
    start, end = None, None
    for f in _mcap_files(bag):
        with f.open("rb") as fh:
            s = make_reader(fh).get_summary()
        assert s is not None and s.statistics is not None
        for cid, ch in s.channels.items():
            counts[ch.topic] = counts.get(ch.topic, 0) + s.statistics.channel_message_counts.get(
                cid, 0
            )
            types[ch.topic] = s.schemas[ch.schema_id].name
        if s.statistics.message_count:
            st = s.statistics
            start = st.message_start_time if start is None else min(start, st.message_start_time)
            end = st.message_end_time if end is None else max(end, st.message_end_time)
    return counts, types, start or 0, end or 0


def _yaml_counts(bag: Path) -> dict[str, int] | None:
    meta = bag / "metadata.yaml"
    if not meta.exists():
        return None
    info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
    return {
        t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]
    }


def _is_service_event(topic: str) -> bool:
    return topic.endswith("/_service_event")


@pytest.mark.parametrize("rel", TOPIC_BAG_DIRS + BARE_MCAPS)
def test_topic_bag_opens_lists_topics_and_yields_counts(rel: str) -> None:
    bag = interop(rel)
    src = open_bag(bag)
    counts, schema_types, start, end = _summary_view(bag)

    assert {t.name for t in src.topics} == set(counts)
    for t in src.topics:
        assert t.message_count == counts[t.name], t.name
        # normalised pkg/msg/Type (test_bag_for_seek stores the old "test_msgs/BasicTypes")
        assert t.msgtype == schema_types[t.name].replace(
            "test_msgs/BasicTypes", "test_msgs/msg/BasicTypes"
        )
        assert t.msgtype.count("/") == 2, t.msgtype
    yaml_counts = _yaml_counts(bag)
    if yaml_counts is not None:
        assert {t.name: t.message_count for t in src.topics} == yaml_counts
    assert (src.start_ns, src.end_ns) == (start, end)
    assert src.message_count == sum(counts.values())

    msgs = list(src.messages())
    times = [m.log_time_ns for m in msgs]
    assert times == sorted(times)
    decodable = {n: c for n, c in counts.items() if not _is_service_event(n)}
    assert len(msgs) == sum(decodable.values())
    per_topic: dict[str, int] = {}
    for m in msgs:
        per_topic[m.topic] = per_topic.get(m.topic, 0) + 1
    assert per_topic == {n: c for n, c in decodable.items() if c}
    assert src.damage == []
    assert set(src.undecodable_topics) == {n for n in counts if _is_service_event(n)}


@pytest.mark.parametrize("rel", TOPIC_BAG_DIRS + BARE_MCAPS)
def test_decoded_values_equal_mcap_ros2(rel: str) -> None:
    """Every decoded field equals the independent mcap_ros2 decoding of the same record."""
    bag = interop(rel)
    theirs = []
    for f in _mcap_files(bag):
        with f.open("rb") as fh:
            reader = make_reader(fh, decoder_factories=[DecoderFactory()])
            topics = [
                c.topic
                for c in reader.get_summary().channels.values()
                if not _is_service_event(c.topic)
            ]
            theirs += [
                (m.log_time, ch.topic, d)
                for _, ch, m, d in reader.iter_decoded_messages(topics=topics, log_time_order=True)
            ]
    theirs.sort(key=lambda x: x[0])
    ours = list(open_bag(bag).messages())
    assert len(ours) == len(theirs) > 0 or rel.endswith("only_services.mcap")

    # equal log times may be ordered differently between files; compare per (time, topic) key
    def key(t: int, topic: str) -> tuple[int, str]:
        return (t, topic)

    theirs_by = {}
    for t, topic, d in theirs:
        theirs_by.setdefault(key(t, topic), []).append(d)
    for m in ours:
        candidates = theirs_by[key(m.log_time_ns, m.topic)]
        assert_same(m.msg, candidates.pop(0), f"{rel}:{m.topic}@{m.log_time_ns}")


def test_wrong_rmw_raises_bag_error_naming_the_format() -> None:
    with pytest.raises(BagError, match="wrong_format") as err:
        open_bag(interop("wrong_rmw_test"))
    assert "\n" not in str(err.value)
    assert "cdr" in str(err.value)


def test_wrong_rmw_bare_mcap_raises_too() -> None:
    with pytest.raises(BagError, match="wrong_format"):
        open_bag(interop("wrong_rmw_test/wrong_rmw_test_0.mcap"))


@pytest.mark.parametrize(
    "rel",
    [
        "bag_with_topics_and_service_events",
        "rosbag2_cpp_bags/only_services.mcap",
        "rosbag2_cpp_bags/topics_and_services.mcap",
        "rosbag2_cpp_bags",
    ],
)
def test_service_event_topics_are_reported_undecodable_and_others_read(rel: str) -> None:
    src = open_bag(interop(rel))
    events = {t.name for t in src.topics if _is_service_event(t.name)}
    assert events, "each of these bags has service-event topics"
    assert set(src.undecodable_topics) == events
    for reason in src.undecodable_topics.values():
        assert "2365" in reason and ".srv" in reason
    others = {t.name for t in src.topics if t.message_count > 0} - events
    assert {m.topic for m in src.messages()} == others


def test_split_bag_yields_6074_messages_in_time_order() -> None:
    src = open_bag(interop("wbag"))
    msgs = list(src.messages())
    assert len(msgs) == 6074
    assert [m.log_time_ns for m in msgs] == sorted(m.log_time_ns for m in msgs)
    # messages of several files interleave in time: the merge is across files
    assert len(src._files) == 5
    assert all(m.msg.data.startswith("Hello, world!") for m in msgs)


def test_qos_differing_between_yaml_and_channel_still_reads_every_message() -> None:
    """convert_a: metadata.yaml has two QoS profiles, the channels none (rosbags reads zero)."""
    src = open_bag(interop("convert_a"))
    assert sum(1 for _ in src.messages()) == 150
    a_empty = src.topic("a_empty")
    assert len(a_empty.qos_profiles) == 2  # taken from metadata.yaml, the channel has none
    assert {p.reliability for p in a_empty.qos_profiles} == {"reliable", "best_effort"}


def test_topic_filter_and_raw_mode() -> None:
    src = open_bag(interop("talker"))
    only = list(src.messages(["/topic"]))
    assert len(only) == 10 and {m.topic for m in only} == {"/topic"}
    assert [m.msg.data for m in only][:2] == ["Hello, world! 0", "Hello, world! 1"]
    raw = list(src.messages(decode=False))
    assert len(raw) == 20 and all(m.msg is None and bytes(m.data[:2]) == b"\x00\x01" for m in raw)
    with pytest.raises(BagError, match="/nope"):
        src.messages(["/nope"])


def test_raw_mode_includes_undecodable_topics() -> None:
    src = open_bag(interop("bag_with_topics_and_service_events"))
    assert sum(1 for _ in src.messages(decode=False)) == 10


def test_raw_messages_and_decoder_agree_with_messages() -> None:
    src = open_bag(interop("wbag"))
    decoded = list(src.messages())
    raw = list(src.raw_messages())
    assert [(m.log_time_ns, m.topic, bytes(m.data)) for m in decoded] == [
        (t, topic, bytes(d)) for t, topic, d in raw
    ]
    dec = src.decoder("AAA")
    assert [dec(d).data for t, topic, d in raw if topic == "AAA"] == [
        m.msg.data for m in decoded if m.topic == "AAA"
    ]
    events = open_bag(interop("bag_with_topics_and_service_events"))
    with pytest.raises(BagError, match="2365"):
        events.decoder("/test_service1/_service_event")
    with pytest.raises(BagError, match="no topic"):
        src.decoder("/nope")
