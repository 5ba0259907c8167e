"""The vehicle a replay assumes is never hidden: --params, else the bag's, else the default."""

from __future__ import annotations

from pitchstab_ros import paths
from pitchstab_ros.bag import QOS_SENSOR_DATA, BagWriter, open_bag
from pitchstab_ros.replay import ReplayOptions, replay_bag

BAG = paths.share_dir() / "bags" / "reentry_probe"


def _vehicle_note(summary) -> str:
    notes = [n for n in summary.notes if n.startswith("vehicle:")]
    assert len(notes) == 1, summary.notes
    return notes[0]


def test_shipped_bag_names_its_vehicle_and_the_replay_uses_it():
    assert open_bag(BAG).custom_data["vehicle"] == "reentry_probe"
    s = replay_bag(BAG, ReplayOptions(write_output=False))
    assert "reentry_probe" in _vehicle_note(s)
    # The probe's physics, not the default vehicle's: its envelope grows below the critical
    # altitude (the default finned missile stays damped on this trajectory).
    assert s.first_error is not None and s.first_error["reason"] == "envelope_growing"


def test_params_vehicle_wins_over_the_bag(tmp_path):
    s = replay_bag(
        BAG,
        ReplayOptions(
            params_files=(str(paths.vehicle_file("slender_reentry")),), write_output=False
        ),
    )
    assert "slender_reentry" in _vehicle_note(s) and "--params" in _vehicle_note(s)


def test_bag_without_vehicle_says_the_default_is_assumed(tmp_path):
    src = open_bag(BAG)
    out = tmp_path / "anonymous"
    with BagWriter(out) as w:
        for t in src.topics:
            if t.name in ("/velocity", "/altitude", "/density", "/thrust"):
                w.add_topic(t.name, t.msgtype, QOS_SENSOR_DATA)
        for t_ns, topic, data in src.raw_messages(
            ["/velocity", "/altitude", "/density", "/thrust"]
        ):
            if t_ns > 5_000_000_000:
                break
            w.write_serialized(topic, t_ns, bytes(data))
    s = replay_bag(out, ReplayOptions(write_output=False))
    note = _vehicle_note(s)
    assert "default" in note and "--params" in note
