"""The node refuses a bad start-up configuration: exit status 2 and one line that names the key.

Each case starts the real node process (the console script, or ``python -m``) and reads its
stderr; the processes run side by side.
"""

from __future__ import annotations

import subprocess
import time

import pytest
from node_harness import CONFIG, REPO, monitor_command, write_params

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(600)]

START_BOUND_S = 300.0  # a hang guard: eight nodes start at once, each exits at once when refused

PROBE = CONFIG / "vehicles" / "reentry_probe.yaml"

# (id, extra ROS args, params to write (a dict, raw text, or False: no params files at all),
#  substrings expected in the one line)
CASES = [
    (
        "unsupported_type",
        ["-p", "inputs.velocity.type:=geometry_msgs/msg/Pose"],
        None,
        ["'velocity'", "geometry_msgs/msg/Pose", "accepted", "geometry_msgs/msg/TwistStamped"],
    ),
    (
        "unsupported_type_in_file",
        [],
        {"inputs.altitude.type": "sensor_msgs/msg/Imu"},
        ["'altitude'", "sensor_msgs/msg/Imu", "accepted", "sensor_msgs/msg/NavSatFix"],
    ),
    ("out_of_range", [], {"forecast.horizon_s": -3.0}, ["forecast.horizon_s", "-3.0"]),
    ("unknown_key", [], {"forecast.horizon": 10.0}, ["forecast.horizon", "not a parameter"]),
    ("integer_for_double", [], {"warnings.warn_time_s": 20}, ["warnings.warn_time_s", "20.0"]),
    ("cross_field", [], {"warnings.error_ratio": 1.5}, ["warnings.error_ratio", "warn_ratio"]),
    ("bad_yaml", [], "/**:\n  ros__parameters:\n    forecast: [1, 2\n", ["not valid YAML"]),
    # -p alone (rclpy lets params files win over -p, whatever the order).
    ("override_exclusive_bound", ["-p", "vehicle.mass:=0.0"], False, ["vehicle.mass", "> 0"]),
]


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("startup")
    procs = {}
    for name, args, params, _ in CASES:
        files = [CONFIG / "pitchstab.yaml", PROBE] if params is not False else []
        if isinstance(params, dict):
            files.append(write_params(tmp / f"{name}.yaml", params))
        elif isinstance(params, str):
            (tmp / f"{name}.yaml").write_text(params)
            files.append(tmp / f"{name}.yaml")
        cmd = [*monitor_command(), "--ros-args"]
        for f in files:
            cmd += ["--params-file", str(f)]
        cmd += args
        procs[name] = (
            subprocess.Popen(
                cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO
            ),
            files[-1] if files else None,
        )
    out = {}
    deadline = time.monotonic() + START_BOUND_S
    for name, (p, last_file) in procs.items():
        try:
            stdout, stderr = p.communicate(timeout=max(1.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()
            stdout, stderr = p.communicate()
        out[name] = (p.returncode, stdout, stderr, last_file)
    return out


@pytest.mark.parametrize(("name", "expected"), [(c[0], c[3]) for c in CASES])
def test_bad_start_up_configuration_fails_with_one_line(outcomes, name, expected):
    rc, stdout, stderr, last_file = outcomes[name]
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert rc == 2, f"exit status {rc}\nstdout:\n{stdout}\nstderr:\n{stderr}"
    assert len(lines) == 1, stderr
    line = lines[0]
    assert line.startswith("pitchstab_monitor: "), line
    for s in expected:
        assert s in line, f"{s!r} not in {line!r}"
    if name == "bad_yaml":
        assert str(last_file) in line
