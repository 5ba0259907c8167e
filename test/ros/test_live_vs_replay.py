"""The live node over DDS and the offline replay give the same answers for the same flight.

The inputs of a shipped bag (``bags/reentry_probe``, recorded by the simulator) are published to
a real ``pitchstab_monitor`` process with their original timing on sim time (``/clock`` of each
log time before the samples of that time, so the node stamps its std_msgs/Float64 inputs with
exactly the bag's log time), and the node's ``~/coefficients`` and ``~/warning`` are recorded by
a separate subscriber. ``pitchstab_replay`` runs the same bag with the same parameter files. The
two must agree: the same warnings (level, reason) at the same times, and the coefficient vectors
of every forecast tick equal to a tight tolerance. Decoded messages are compared, not CDR bytes.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from node_harness import (
    RELIABLE_DEEP,
    NodeProcess,
    Probe,
    key_values,
    reliable_input_overrides,
    write_params,
)

from pitchstab_ros import paths
from pitchstab_ros.bag import open_bag
from pitchstab_ros.replay import ReplayOptions, replay_bag

pytestmark = pytest.mark.ros

BAG = paths.share_dir() / "bags" / "reentry_probe"
VEHICLE = paths.vehicle_file("reentry_probe")
INPUTS = ("velocity", "altitude", "density", "thrust")
LIVE_UNTIL_S = 45.0  # past the first WARN (8.5 s) and the first ERROR (38.8 s)
RATE_FACTOR = 2.0  # sim time runs at twice real time: 22.5 s of wall time
COEFF_RTOL = 1e-12  # same samples, same code: only the last bits may differ (none expected)


def _level(status) -> int:
    return status.level[0] if isinstance(status.level, bytes | bytearray) else int(status.level)


def _changes(statuses) -> list[tuple[int, str, float]]:
    """(level, reason, t) at every change of level or reason, in order; without the node's
    start-up status ("no assessment yet", latched before any input), which a subscriber that
    joins after the node started may or may not see."""
    out: list[tuple[int, str, float]] = []
    for st in statuses:
        kv = key_values(st)
        if kv.get("reason") == "stale_input" and not out:
            continue
        key = (_level(st), kv.get("reason", ""))
        if not out or out[-1][:2] != key:
            out.append((*key, float(kv.get("t", "nan"))))
    return out


@pytest.fixture(scope="module")
def replayed(tmp_path_factory) -> tuple[list[list[float]], list]:
    out = tmp_path_factory.mktemp("replay") / "out"
    opts = ReplayOptions(
        params_files=(str(paths.config_file("pitchstab.yaml")), str(VEHICLE)),
        output=str(out),
        write_inputs=False,
    )
    replay_bag(BAG, opts)
    src = open_bag(out)
    coeffs = [list(m.msg.data) for m in src.messages(["/pitchstab_monitor/coefficients"])]
    warnings = [m.msg for m in src.messages(["/pitchstab_monitor/warning"])]
    return coeffs, warnings


@pytest.fixture(scope="module")
def live(tmp_path_factory) -> tuple[list[list[float]], list]:
    from diagnostic_msgs.msg import DiagnosticStatus
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64, Float64MultiArray

    tmp = tmp_path_factory.mktemp("live")
    # Reliable inputs with a deep queue: a user's qos_overrides, so no sample is dropped and the
    # node sees exactly the bag's sequence.
    extra = write_params(
        tmp / "live.yaml", {"use_sim_time": True, **reliable_input_overrides("", INPUTS)}
    )
    node = NodeProcess(
        "pitchstab_monitor",
        "",
        [paths.config_file("pitchstab.yaml"), VEHICLE, extra],
        tmp / "node.log",
    )
    probe = Probe("live_vs_replay_probe")
    try:
        n = probe.node
        clock = n.create_publisher(Clock, "/clock", RELIABLE_DEEP)
        pubs = {name: n.create_publisher(Float64, f"/{name}", RELIABLE_DEEP) for name in INPUTS}
        coeffs: list[list[float]] = []
        warnings: list = []
        n.create_subscription(
            Float64MultiArray,
            "/pitchstab_monitor/coefficients",
            lambda m: coeffs.append(list(m.data)),
            RELIABLE_DEEP,
        )
        n.create_subscription(
            DiagnosticStatus, "/pitchstab_monitor/warning", warnings.append, RELIABLE_DEEP
        )
        matched = probe.spin_until(
            lambda: (
                node.alive()
                and clock.get_subscription_count() > 0
                and all(p.get_subscription_count() > 0 for p in pubs.values())
                and n.count_publishers("/pitchstab_monitor/coefficients") > 0
            ),
            timeout=30.0,
        )
        assert matched, "node did not match the probe's endpoints:\n" + node.log()[-2000:]

        # The bag's inputs in log-time order, grouped by log time.
        src = open_bag(BAG)
        steps: dict[int, list[tuple[str, float]]] = {}
        for m in src.messages([f"/{name}" for name in INPUTS]):
            if m.log_time_ns * 1e-9 > LIVE_UNTIL_S:
                break
            steps.setdefault(m.log_time_ns, []).append((m.topic[1:], float(m.msg.data)))
        # Original timing at RATE_FACTOR: the clock of each step at its wall time, its samples
        # half a step later, so the node has taken that clock when they arrive (std_msgs/Float64
        # is stamped with the node clock on arrival; a sample that overtakes its clock would be
        # stamped one step early).
        times = sorted(steps)
        wall0 = time.monotonic()
        for i, t_ns in enumerate(times):
            step_s = ((times[i + 1] if i + 1 < len(times) else t_ns) - t_ns) * 1e-9
            _sleep_until(wall0 + (t_ns - times[0]) * 1e-9 / RATE_FACTOR)
            clock.publish(Clock(clock=_time(t_ns)))
            _sleep_until(time.monotonic() + 0.5 * step_s / RATE_FACTOR)
            for name, value in steps[t_ns]:
                pubs[name].publish(Float64(data=value))
            probe.spin_once(0.0)
        n_ticks = math.floor(LIVE_UNTIL_S * 10.0 + 1e-9)  # ticks 0 .. 44.9 s complete
        done = probe.spin_until(lambda: len(coeffs) >= n_ticks, timeout=60.0)
        assert done, f"{len(coeffs)} of {n_ticks} ticks arrived:\n" + node.log()[-2000:]
        assert node.alive(), node.log()[-2000:]
        return coeffs[:n_ticks], warnings
    finally:
        probe.close()
        node.stop()


def _sleep_until(deadline: float) -> None:
    left = deadline - time.monotonic()
    if left > 0.0:
        time.sleep(left)


def _time(t_ns: int):
    from builtin_interfaces.msg import Time

    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


def test_same_coefficients_every_tick(live, replayed):
    lc, _ = live
    rc, _ = replayed
    assert len(rc) >= len(lc) > 400
    a = np.array(lc)
    b = np.array(rc[: len(lc)])
    assert a.shape == b.shape
    same_nan = np.isnan(a) == np.isnan(b)
    assert same_nan.all(), f"NaN pattern differs at ticks {np.flatnonzero(~same_nan.all(1))[:5]}"
    ok = np.isnan(a) | np.isclose(a, b, rtol=COEFF_RTOL, atol=0.0)
    bad = np.flatnonzero(~ok.all(axis=1))
    assert bad.size == 0, f"ticks {bad[:5]} differ: live {a[bad[0]]} vs replay {b[bad[0]]}"


def test_same_warnings_at_the_same_times(live, replayed):
    _, lw = live
    _, rw = replayed
    live_changes = [c for c in _changes(lw) if c[2] <= LIVE_UNTIL_S - 0.1 or math.isnan(c[2])]
    replay_changes = [c for c in _changes(rw) if c[2] <= LIVE_UNTIL_S - 0.1 or math.isnan(c[2])]
    levels = {c[0] for c in live_changes}
    assert {1, 2} <= levels, f"the flight should WARN and ERROR before 45 s: {live_changes}"
    assert [c[:2] for c in live_changes] == [c[:2] for c in replay_changes]
    for lc, rc in zip(live_changes, replay_changes, strict=True):
        assert lc[2] == pytest.approx(rc[2], abs=1e-9, nan_ok=True), (lc, rc)
