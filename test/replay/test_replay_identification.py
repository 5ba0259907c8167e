"""pitchstab_replay with the in-flight identification: a shipped flight bag (bags/reentry_probe)
with its measured alpha (``--remap alpha:=/truth/alpha``) and a vehicle file whose C_m_alpha is
30 % low. The output bag's ``~/identification`` equals a Monitor fed directly with the same
samples, value for value; the summary names the identified vehicle and the model mismatch."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from pitchstab_ros import paths
from pitchstab_ros.bag import open_bag
from pitchstab_ros.monitor import (
    Monitor,
    config_from_parameters,
    load_params_files,
    multiarray_fields,
    sample_from_message,
)
from pitchstab_ros.monitor.identify import IDENTIFICATION_LABELS
from pitchstab_ros.replay import ReplayOptions, ns_to_seconds, replay_bag
from pitchstab_ros.replay.summary import format_summary

BAG = paths.share_dir() / "bags" / "reentry_probe"
VEHICLE = paths.vehicle_file("reentry_probe")
ROUTES = {"/velocity": "velocity", "/altitude": "altitude", "/density": "density",
          "/thrust": "thrust", "/truth/alpha": "alpha"}  # fmt: skip
UNTIL_S = 40.0


def _same(a: float, b: float) -> bool:
    return a == b or (math.isnan(a) and math.isnan(b))


@pytest.fixture(scope="module")
def wrong_file(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("params") / "ident.yaml"
    flat = {"Cm_alpha": -0.07}
    doc = {
        "/**": {
            "ros__parameters": {
                "vehicle": flat,
                "inputs": {"alpha": {"enabled": True}},
                "identification": {"enabled": True},
            }
        }
    }
    p.write_text(yaml.safe_dump(doc))
    return p


@pytest.fixture(scope="module")
def short_bag(tmp_path_factory) -> Path:
    """The first UNTIL_S s of the shipped bag (inputs and the true alpha)."""
    from pitchstab_ros.bag import BagWriter, QosProfile

    out = tmp_path_factory.mktemp("bag") / "reentry"
    src = open_bag(BAG)
    with BagWriter(out) as w:
        for t in src.topics:
            if t.name in ROUTES:
                w.add_topic(t.name, t.msgtype, QosProfile())
        for t_ns, topic, data in src.raw_messages(list(ROUTES)):
            if t_ns * 1e-9 <= UNTIL_S:
                w.write_serialized(topic, t_ns, bytes(data))
    return out


def _direct_and_replayed(bag: Path, files: tuple[str, ...], routes: dict, out: Path):
    """(assessments of a Monitor fed the bag's samples directly, the replay's
    ``~/identification`` messages, the replay's summary) with the params ``files``."""
    monitor = Monitor(config_from_parameters(load_params_files(list(files))))
    expected = []
    for m in open_bag(bag).messages(list(routes)):
        s = sample_from_message(routes[m.topic], m.msgtype, m.msg, ns_to_seconds(m.log_time_ns))
        expected += monitor.push(s)
    opts = ReplayOptions(
        params_files=files,
        remaps=(("alpha", "/truth/alpha"),),
        output=str(out),
        write_inputs=False,
    )
    summary = replay_bag(bag, opts)
    got = [m.msg for m in open_bag(out).messages(["/pitchstab_monitor/identification"])]
    return expected, got, summary


def test_identification_topic_equals_the_monitor_fed_directly(short_bag, wrong_file, tmp_path):
    cfg = config_from_parameters(load_params_files([str(VEHICLE), str(wrong_file)]))
    assert cfg.ident_enabled and cfg.alpha_enabled
    files = (str(VEHICLE), str(wrong_file))
    expected, got, summary = _direct_and_replayed(short_bag, files, ROUTES, tmp_path / "out")
    assert len(got) == len(expected) == summary.ticks > 300
    for a, msg in zip(expected, got, strict=True):
        label, data = multiarray_fields(a, "identification")
        assert msg.layout.dim[0].label == label == ",".join(IDENTIFICATION_LABELS)
        assert all(_same(x, y) for x, y in zip(data, msg.data.tolist(), strict=True))
    # The true alpha identifies the true C_m_alpha (-0.1, not the file's -0.07): a mismatch.
    ident = summary.identification
    assert ident["ticks_model_mismatch"] > 0 and ident["ticks_identifiable"] > 50
    last = ident["last"]
    assert last["Cm_alpha"] == pytest.approx(-0.1, abs=max(3.0 * last["sigma_Cm_alpha"], 1e-3))
    text = format_summary(summary)
    assert "identified vehicle (t=" in text and "C_m_alpha = -0.1" in text
    assert "with model_mismatch (first at t=" in text


@pytest.fixture(scope="module")
def bag_with_imu(tmp_path_factory) -> Path:
    """The first UNTIL_S s of the shipped bag plus the simulated flight's pitch rate as
    sensor_msgs/msg/Imu on /pitch_rate (REP 103 body frame: angular_velocity.y = -q), 100 Hz,
    stamped with its sample time, a gyro noise of 0.002 rad/s."""
    import numpy as np
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Imu

    from pitchstab_ros.bag import BagWriter, QosProfile
    from pitchstab_ros.sim.scenario import load_scenario

    traj = load_scenario("reentry_probe").simulate()
    t = np.arange(0.0, UNTIL_S, 0.01)
    q = traj.sample(t).q + 0.002 * np.random.default_rng(13).standard_normal(t.size)
    out = tmp_path_factory.mktemp("bag") / "reentry_imu"
    src = open_bag(BAG)
    imu = []
    for k, (tk, qk) in enumerate(zip(t, q, strict=True)):
        m = Imu()
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(k * 10_000_000, 1_000_000_000)
        m.header.frame_id = "base_link"
        m.angular_velocity.y = -float(qk)
        imu.append((round(tk * 1e9), serialize_message(m)))
    rows = [r for r in src.raw_messages(list(ROUTES)) if r[0] * 1e-9 <= UNTIL_S]
    rows += [(t_ns, "/pitch_rate", data) for t_ns, data in imu]
    rows.sort(key=lambda r: r[0])
    with BagWriter(out) as w:
        for tp in src.topics:
            if tp.name in ROUTES:
                w.add_topic(tp.name, tp.msgtype, QosProfile())
        w.add_topic("/pitch_rate", "sensor_msgs/msg/Imu", QosProfile())
        for t_ns, topic, data in rows:
            w.write_serialized(topic, t_ns, bytes(data))
    return out


def test_pitch_rate_imu_replay_equals_the_monitor_fed_directly(bag_with_imu, wrong_file, tmp_path):
    """With the pitch rate from an Imu topic (mapped by its name) the replay's
    ``~/identification`` equals a Monitor fed the same samples, value for value; the moment
    equation is used (pitch_rate_used 1) and identifies the true C_m_alpha, with a mismatch."""
    imu = tmp_path / "imu.yaml"
    doc = {"/**": {"ros__parameters": {"inputs": {"pitch_rate": {
        "enabled": True, "type": "sensor_msgs/msg/Imu"}}}}}  # fmt: skip
    imu.write_text(yaml.safe_dump(doc))
    files = (str(VEHICLE), str(wrong_file), str(imu))
    cfg = config_from_parameters(load_params_files(list(files)))
    assert cfg.pitch_rate_enabled and "pitch_rate" in cfg.used_inputs
    routes = {**ROUTES, "/pitch_rate": "pitch_rate"}
    expected, got, summary = _direct_and_replayed(bag_with_imu, files, routes, tmp_path / "out")
    assert len(got) == len(expected) == summary.ticks > 300
    i_used = IDENTIFICATION_LABELS.index("pitch_rate_used")
    i_ok = IDENTIFICATION_LABELS.index("identifiable")
    for a, msg in zip(expected, got, strict=True):
        _label, data = multiarray_fields(a, "identification")
        assert all(_same(x, y) for x, y in zip(data, msg.data.tolist(), strict=True))
        if data[i_ok] == 1.0:
            assert data[i_used] == 1.0
    last = summary.identification["last"]
    assert summary.identification["ticks_model_mismatch"] > 0
    assert last["Cm_alpha"] == pytest.approx(-0.1, abs=max(3.0 * last["sigma_Cm_alpha"], 1e-3))
