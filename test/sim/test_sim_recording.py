"""Recording without DDS (``--record --no-publish``) and the shipped sample bags."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pitchstab_ros import paths
from pitchstab_ros.bag import QOS_RELIABLE, QOS_SENSOR_DATA, open_bag
from pitchstab_ros.sim.scenario import load_scenario, scenario_names
from pitchstab_ros.sim.timeline import build_steps

ROOT = Path(__file__).resolve().parents[2]
FLOAT_TOPICS = {
    "/velocity": "velocity",
    "/altitude": "altitude",
    "/density": "density",
    "/thrust": "thrust",
    "/truth/alpha": "truth_alpha",
}

_PROBE = """
import json, sys
from pitchstab_ros.sim import cli
rc = cli.main(sys.argv[1:])
print(json.dumps({"rc": rc, "rclpy": any(m.split(".")[0] == "rclpy" for m in sys.modules)}))
sys.exit(rc)
"""


def _run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", _PROBE, *args],
        check=False,
        capture_output=True,
        text=True,
        timeout=120,
        env=os.environ.copy(),
        cwd=ROOT,
    )


def test_steps_put_every_sample_once_in_time_order():
    sc = load_scenario("unstable_body")
    _traj, streams = sc.run()
    steps = build_steps(streams)
    times = [s.t_ns for s in steps]
    assert times == sorted(set(times))
    assert sum(len(s.samples) for s in steps) == sum(len(v) for v in streams.values())
    # 50 Hz inputs and 100 Hz truth: every other step has the inputs, in the fixed order.
    assert [k for k, _ in steps[0].samples] == [
        "velocity",
        "altitude",
        "density",
        "thrust",
        "truth_alpha",
    ]
    assert [k for k, _ in steps[1].samples] == ["truth_alpha"]


def test_record_no_publish_writes_the_bag_without_ros(tmp_path):
    out = tmp_path / "bag"
    r = _run_cli("--scenario", "unstable_body", "--record", str(out), "--no-publish")
    assert r.returncode == 0, r.stderr
    result = json.loads(r.stdout.strip().splitlines()[-1])
    assert result == {"rc": 0, "rclpy": False}  # no ROS, hence no DDS traffic
    bag = open_bag(out)
    assert not bag.damage
    topics = {t.name: t for t in bag.topics}
    assert set(topics) == {"/clock", *FLOAT_TOPICS}
    assert topics["/clock"].msgtype == "rosgraph_msgs/msg/Clock"
    assert topics["/velocity"].msgtype == "std_msgs/msg/Float64"
    assert topics["/velocity"].qos_profiles == (QOS_SENSOR_DATA,)
    assert topics["/truth/alpha"].qos_profiles == (QOS_RELIABLE,)
    assert topics["/clock"].qos_profiles == (QOS_RELIABLE,)

    _traj, streams = load_scenario("unstable_body").run()
    got: dict[str, list[tuple[int, float]]] = {k: [] for k in FLOAT_TOPICS}
    clock_times, last_clock = [], -1
    for m in bag.messages():
        if m.topic == "/clock":
            t = m.msg.clock.sec * 1_000_000_000 + m.msg.clock.nanosec
            assert t == m.log_time_ns  # log time = sim time
            clock_times.append(t)
            last_clock = t
        else:
            assert m.log_time_ns == last_clock  # the clock of this time came first
            got[m.topic].append((m.log_time_ns, m.msg.data))
    for topic, key in FLOAT_TOPICS.items():
        t_ns, values = zip(*got[topic], strict=True)
        np.testing.assert_array_equal(t_ns, streams[key].t_ns)
        np.testing.assert_array_equal(values, streams[key].value)  # bit for bit
    assert clock_times == sorted(set(clock_times))


def test_cli_errors_are_one_line(tmp_path):
    r = _run_cli("--scenario", "no_such_scenario", "--record", str(tmp_path / "x"), "--no-publish")
    assert r.returncode == 2
    assert "no scenario named 'no_such_scenario'" in r.stderr
    assert "Traceback" not in r.stderr
    r = _run_cli("--scenario", "unstable_body", "--no-publish")
    assert r.returncode == 2 and "--no-publish needs --record" in r.stderr
    (tmp_path / "exists").mkdir()
    r = _run_cli(
        "--scenario", "unstable_body", "--record", str(tmp_path / "exists"), "--no-publish"
    )
    assert r.returncode == 2 and "--overwrite" in r.stderr


@pytest.mark.parametrize("name", scenario_names())
def test_shipped_bag_is_current_and_loads_with_rosbags(name):
    """bags/<name>/ exists, rosbags reads it, and it matches a fresh run of the scenario
    (regenerate with ``python -m pitchstab_ros.sim.make_bags`` when this fails).
    """
    from rosbags.highlevel import AnyReader

    bag_dir = paths.share_dir() / "bags" / name
    assert (bag_dir / "metadata.yaml").is_file(), f"{bag_dir} missing: run make_bags"
    with AnyReader([bag_dir]) as reader:
        conns = [c for c in reader.connections if c.topic == "/velocity"]
        values = [reader.deserialize(raw, c.msgtype).data for c, _t, raw in reader.messages(conns)]
        count = reader.message_count
    _traj, streams = load_scenario(name).run()
    expected = sum(len(s) for s in streams.values()) + len(build_steps(streams))
    assert count == expected
    np.testing.assert_allclose(values, streams["velocity"].value, rtol=1e-9, atol=1e-9)
    total = sum(p.stat().st_size for p in bag_dir.iterdir())
    assert total < 1.5 * 1024 * 1024


def test_shipped_bags_are_small_in_all():
    total = sum(p.stat().st_size for p in (paths.share_dir() / "bags").rglob("*") if p.is_file())
    assert total < 4 * 1024 * 1024
