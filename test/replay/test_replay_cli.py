"""pitchstab_replay on real MCAP flight bags: output bag, summary, report, exit codes, mapping.

Expected values are independent of the replay: the output topics, types and QoS are the table
of docs/interface.md (written out here), the assessments are those of a Monitor fed directly with
``sample_from_message`` of every decoded input message, the input copy is compared byte for byte
with the source bag.
"""

from __future__ import annotations

import json
import math
import struct
from pathlib import Path

import pytest
import yaml
from replay_helpers import VEHICLE, entry_flight, run_cli, write_float64_bag
from rosbags.highlevel import AnyReader

from pitchstab_ros.bag import BagWriter, make_message, open_bag
from pitchstab_ros.monitor import (
    Monitor,
    config_from_parameters,
    load_params_files,
    multiarray_fields,
    sample_from_message,
)
from pitchstab_ros.replay import ReplayOptions, ns_to_seconds, replay_bag
from pitchstab_ros.replay.cli import main

pytestmark = pytest.mark.slow  # more than a few seconds: scheduled early (conftest)

# docs/interface.md "Outputs": topic -> (type, reliability, durability, depth)
CONTRACT_OUTPUTS = {
    "/pitchstab_monitor/warning": (
        "diagnostic_msgs/msg/DiagnosticStatus",
        "reliable",
        "transient_local",
        1,
    ),
    "/pitchstab_monitor/coefficients": (
        "std_msgs/msg/Float64MultiArray",
        "reliable",
        "volatile",
        10,
    ),
    "/pitchstab_monitor/forecast": (
        "std_msgs/msg/Float64MultiArray",
        "reliable",
        "transient_local",
        1,
    ),
    "/pitchstab_monitor/envelope": (
        "trajectory_msgs/msg/JointTrajectory",
        "reliable",
        "volatile",
        1,
    ),
    "/diagnostics": ("diagnostic_msgs/msg/DiagnosticArray", "reliable", "volatile", 10),
    "/pitchstab_monitor/identification": (
        "std_msgs/msg/Float64MultiArray",
        "reliable",
        "volatile",
        10,
    ),
}
INPUT_TOPICS = ("/velocity", "/altitude", "/density", "/thrust")


def _same(a: float, b: float) -> bool:
    return a == b or (math.isnan(a) and math.isnan(b))


def test_cli_writes_output_bag_with_the_node_topics(flight_bag: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    r = run_cli(str(flight_bag), "--params", str(VEHICLE), "-o", str(out), "--no-progress")
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    assert "FIRST ERROR" in r.stdout and "input velocity" in r.stdout
    src, res = open_bag(flight_bag), open_bag(out)
    assert res.damage == [] and res.undecodable_topics == {}
    topics = {t.name: t for t in res.topics}
    for name, (msgtype, rel, dur, depth) in CONTRACT_OUTPUTS.items():
        t = topics[name]
        assert t.msgtype == msgtype
        (q,) = t.qos_profiles
        assert (q.reliability, q.durability, q.history, q.depth) == (rel, dur, "keep_last", depth)
    # the inputs (and /clock) copied unchanged, with their QoS
    for name in (*INPUT_TOPICS, "/clock"):
        assert topics[name].message_count == src.topic(name).message_count
        assert topics[name].qos_profiles == src.topic(name).qos_profiles
    copied = [(t, tp, bytes(d)) for t, tp, d in res.raw_messages(list(INPUT_TOPICS))]
    original = [(t, tp, bytes(d)) for t, tp, d in src.raw_messages(list(INPUT_TOPICS))]
    assert copied == original
    # metadata.yaml v9 and a reader that matches yaml QoS against channel QoS reads everything
    info = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["ros_distro"] == "jazzy"
    with AnyReader([out]) as reader:
        assert sum(1 for _ in reader.messages()) == res.message_count


def test_replay_equals_the_monitor_fed_directly(flight_bag: Path, tmp_path: Path) -> None:
    """Same samples -> same assessments, bit for bit (the Float64 fast path included)."""
    cfg = config_from_parameters(load_params_files([str(VEHICLE)]))
    monitor = Monitor(cfg)
    expected = []
    for m in open_bag(flight_bag).messages(list(INPUT_TOPICS)):
        s = sample_from_message(m.topic[1:], m.msgtype, m.msg, ns_to_seconds(m.log_time_ns))
        expected += monitor.push(s)
    out = tmp_path / "out"
    summary = replay_bag(flight_bag, ReplayOptions(params_files=(str(VEHICLE),), output=str(out)))
    res = open_bag(out)
    coeffs = [m.msg for m in res.messages(["/pitchstab_monitor/coefficients"])]
    forecasts = [m.msg for m in res.messages(["/pitchstab_monitor/forecast"])]
    envelopes = [m.msg for m in res.messages(["/pitchstab_monitor/envelope"])]
    assert len(expected) == len(coeffs) == len(forecasts) == len(envelopes) == summary.ticks > 100
    for a, c, f, e in zip(expected, coeffs, forecasts, envelopes, strict=True):
        label, data = multiarray_fields(a, "coefficients")
        assert c.layout.dim[0].label == label and c.layout.dim[0].size == len(data)
        assert all(_same(x, y) for x, y in zip(data, c.data.tolist(), strict=True))
        label, data = multiarray_fields(a, "forecast")
        assert f.layout.dim[0].label == label
        assert all(_same(x, y) for x, y in zip(data, f.data.tolist(), strict=True))
        assert e.joint_names == ["alpha_envelope"]
        assert e.header.stamp.sec + e.header.stamp.nanosec * 1e-9 == pytest.approx(a.t, abs=1e-9)
    # warnings: a first latched status, then every change of level or reason, in order (and
    # again at least once a second: consecutive repeats are dropped for the comparison)
    warnings = [m.msg for m in res.messages(["/pitchstab_monitor/warning"])]
    assert warnings[0].level == 3 and warnings[0].message.startswith("No assessment yet")
    assert {w.hardware_id for w in warnings} == {"reentry_probe"}  # the vehicle, as the node
    levels = [(w.level, w.values[1].value) for w in warnings[1:]]
    changes = []
    for a in expected:
        key = (int(a.level), a.reason)
        if not changes or changes[-1] != key:
            changes.append(key)
    dedup = [k for i, k in enumerate(levels) if i == 0 or levels[i - 1] != k]
    assert dedup == changes
    assert summary.max_level == "ERROR"
    # /diagnostics at 1 Hz of bag time, one status per input and the stability one
    diags = list(res.messages(["/diagnostics"]))
    span = (res.end_ns - res.start_ns) * 1e-9
    assert abs(len(diags) - span) <= 2
    names = [s.name for s in diags[-1].msg.status]
    assert names[-2:] == ["pitchstab_monitor: stability", "pitchstab_monitor: node"]
    assert {"pitchstab_monitor: velocity input", "pitchstab_monitor: thrust input"} <= set(names)


def test_fail_on_gates_the_exit_code(flight_bag: Path, tmp_path: Path, capsys) -> None:
    args = [str(flight_bag), "--params", str(VEHICLE), "--no-output", "-q"]
    assert main([*args, "--fail-on", "error"]) == 1
    assert main([*args, "--fail-on", "warn"]) == 1
    assert main(args) == 0
    early = write_float64_bag(tmp_path / "early", duration_s=16.0)  # WARN from 9 s, no ERROR
    assert main([str(early), "--params", str(VEHICLE), "--no-output", "--fail-on", "error"]) == 0
    assert main([str(early), "--params", str(VEHICLE), "--no-output", "--fail-on", "warn"]) == 1
    err = capsys.readouterr().err
    assert "--fail-on warn: the flight reached WARN" in err


def test_remap_and_missing_inputs(tmp_path: Path) -> None:
    names = {
        "velocity": "/ap/airspeed",
        "altitude": "/ap/alt",
        "density": "/air/rho",
        "thrust": "/eng/thrust",
    }
    bag = write_float64_bag(tmp_path / "ap", duration_s=10.0, names=names)
    r = run_cli(str(bag), "--params", str(VEHICLE), "--no-output")
    assert r.returncode == 3
    line = r.stderr.strip()
    assert line.count("\n") == 0 and "Traceback" not in line
    # /eng/thrust is found by its name (last segment), the others are not
    assert "missing required input(s) velocity, altitude, density (" in line
    assert "/ap/airspeed (std_msgs/msg/Float64" in line and "--remap" in line
    remap = [f"{k}:={v}" for k, v in names.items()]
    r = run_cli(
        str(bag),
        "--params",
        str(VEHICLE),
        "--no-output",
        *[a for x in remap for a in ("--remap", x)],
    )
    assert r.returncode == 0, r.stderr
    assert "input velocity    <- /ap/airspeed (std_msgs/msg/Float64, by remap)" in r.stdout
    r = run_cli(str(bag), "--remap", "velocity=/ap/airspeed")
    assert r.returncode == 2 and "INPUT:=TOPIC" in r.stderr
    r = run_cli(str(bag), "--remap", "speed:=/ap/airspeed")
    assert r.returncode == 2 and "unknown input 'speed'" in r.stderr
    r = run_cli(str(bag), "--remap", "velocity:=/nope", "--no-output")
    assert r.returncode == 3 and "/nope: no such topic" in r.stderr


def test_inputs_mapped_by_type_and_header_stamps(tmp_path: Path) -> None:
    """nav_msgs/Odometry feeds velocity (norm of the linear twist) and altitude (pose z), a
    WrenchStamped the thrust; their samples are stamped by header.stamp (the log time is 20 ms
    later, as a recorder sees them): the replay equals a Monitor fed sample_from_message."""
    f = entry_flight(20.0, 50.0)
    bag = tmp_path / "odom"
    latency = 20_000_000
    with BagWriter(bag) as w:
        w.add_topic("/nav/odom", "nav_msgs/msg/Odometry")
        w.add_topic("/density", "std_msgs/msg/Float64")
        w.add_topic("/eng/wrench", "geometry_msgs/msg/WrenchStamped")
        for i, t in enumerate(f["t"].tolist()):
            stamp_ns = round(t * 1e9) + 1_000_000_000
            sec, nsec = divmod(stamp_ns, 1_000_000_000)
            header = {"stamp": {"sec": sec, "nanosec": nsec}}
            v = float(f["velocity"][i])
            odom = make_message(
                "nav_msgs/msg/Odometry",
                header=header,
                pose={"pose": {"position": {"z": float(f["altitude"][i])}}},
                twist={"twist": {"linear": {"x": 0.6 * v, "y": 0.8 * v}}},
            )
            w.write("/nav/odom", stamp_ns + latency, odom)
            rho = struct.pack("<4sd", b"\x00\x01\x00\x00", float(f["density"][i]))
            w.write_serialized("/density", stamp_ns, rho)
            thrust = make_message("geometry_msgs/msg/WrenchStamped", header=header)
            w.write("/eng/wrench", stamp_ns + latency, thrust)
    out = tmp_path / "out"
    summary = replay_bag(bag, ReplayOptions(params_files=(str(VEHICLE),), output=str(out)))
    how = {i["name"]: (i["topic"], i["how"], i["accepted"]) for i in summary.inputs}
    assert how["velocity"][:2] == ("/nav/odom", "type")
    assert how["altitude"][:2] == ("/nav/odom", "type")
    assert how["thrust"][:2] == ("/eng/wrench", "type")
    assert how["density"][:2] == ("/density", "name")
    assert all(n == f["t"].size for _, _, n in how.values())
    assert summary.damage == []

    monitor = Monitor(config_from_parameters(load_params_files([str(VEHICLE)])))
    expected = []
    routes = {
        "/nav/odom": ("velocity", "altitude"),
        "/density": ("density",),
        "/eng/wrench": ("thrust",),
    }
    for m in open_bag(bag).messages():
        for name in routes[m.topic]:
            s = sample_from_message(name, m.msgtype, m.msg, ns_to_seconds(m.log_time_ns))
            expected += monitor.push(s)
    coeffs = [m.msg for m in open_bag(out).messages(["/pitchstab_monitor/coefficients"])]
    assert len(coeffs) == len(expected) == summary.ticks > 100
    for a, c in zip(expected, coeffs, strict=True):
        _, data = multiarray_fields(a, "coefficients")
        assert all(_same(x, y) for x, y in zip(data, c.data.tolist(), strict=True))
    # tick times follow the stamps (1 s .. 21 s)
    assert 1.0 <= summary.t0 < 2.0 and summary.regimes[-1]["t_end"] <= 21.0


def test_no_inputs_writes_only_the_outputs(flight_bag: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert (
        main([str(flight_bag), "--params", str(VEHICLE), "-o", str(out), "--no-inputs", "-q"]) == 0
    )
    assert {t.name for t in open_bag(out).topics} == set(CONTRACT_OUTPUTS)


def test_report_is_written(flight_bag: Path, tmp_path: Path) -> None:
    rep = tmp_path / "report"
    assert (
        main([str(flight_bag), "--params", str(VEHICLE), "--no-output", "--report", str(rep), "-q"])
        == 0
    )
    page = (rep / "index.html").read_text()
    pngs = sorted(p.name for p in rep.glob("*.png"))
    assert pngs == [
        "coefficients.png",
        "critical_altitude.png",
        "inputs.png",
        "vs_altitude.png",
        "warnings.png",
    ]
    for name in pngs:
        assert (rep / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"src='{name}'" in page
    assert "FIRST ERROR" in page and "envelope_growing" in page
    data = json.loads((rep / "summary.json").read_text())
    assert data["max_level"] == "ERROR" and data["first_error"]["reason"] == "envelope_growing"


def test_existing_output_and_bad_inputs_exit_3(flight_bag: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert main([str(flight_bag), "--params", str(VEHICLE), "-o", str(out), "-q"]) == 0
    r = run_cli(str(flight_bag), "--params", str(VEHICLE), "-o", str(out))
    assert r.returncode == 3 and "exists already" in r.stderr and "--overwrite" in r.stderr
    r = run_cli(str(flight_bag), "--params", str(VEHICLE), "-o", str(out), "--overwrite", "-q")
    assert r.returncode == 0, r.stderr
    r = run_cli(str(tmp_path / "no_such_bag"))
    assert r.returncode == 3 and "no such bag" in r.stderr and r.stderr.count("\n") == 1
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters:\n    vehicle:\n      mass: -3.0\n")
    r = run_cli(str(flight_bag), "--params", str(bad), "--no-output")
    assert r.returncode == 3 and "vehicle" in r.stderr and "Traceback" not in r.stderr


def test_many_bags_in_parallel(flight_bag: Path, tmp_path: Path) -> None:
    second = write_float64_bag(tmp_path / "second", duration_s=20.0)
    outdir = tmp_path / "outs"
    r = run_cli(
        str(flight_bag),
        str(second),
        str(tmp_path / "missing"),
        "--params",
        str(VEHICLE),
        "-o",
        str(outdir),
        "-j",
        "2",
    )
    assert r.returncode == 3, r.stderr
    lines = r.stdout.strip().splitlines()
    assert len(lines) == 2 and all(" | " in line for line in lines)
    assert lines[0].startswith(str(flight_bag)) and lines[1].startswith(str(second))
    assert "no such bag" in r.stderr
    assert sorted(p.name for p in outdir.iterdir()) == ["entry_pitchstab", "second_pitchstab"]
    assert (
        open_bag(outdir / "second_pitchstab").topic("/pitchstab_monitor/coefficients").message_count
        > 0
    )


def test_damaged_input_bag_is_replayed_with_the_damage_reported(
    flight_bag: Path, tmp_path: Path
) -> None:
    import shutil

    bag = tmp_path / "cut"
    shutil.copytree(flight_bag, bag)
    (mcap,) = bag.glob("*.mcap")
    raw = mcap.read_bytes()
    mcap.write_bytes(raw[: int(len(raw) * 0.6)])
    out = tmp_path / "out"
    summary = replay_bag(bag, ReplayOptions(params_files=(str(VEHICLE),), output=str(out)))
    assert summary.damage and any("mcap" in d for d in summary.damage)
    assert summary.ticks > 50
    res = open_bag(out)
    assert (
        res.damage == []
        and res.topic("/pitchstab_monitor/coefficients").message_count == summary.ticks
    )
