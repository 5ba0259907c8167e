"""Sensor sampling: grids, seeded noise, per-signal independence, the monitor's sample order."""

import itertools
import math

import numpy as np
import pytest
from vehicles import ROCKET

from pitchstab_ros.monitor.types import Signal
from pitchstab_ros.sim.dynamics import (
    ConstantThrust,
    ExponentialAtmosphere,
    FlightModel,
    InitialState,
    SimulationError,
    simulate,
)
from pitchstab_ros.sim.sensors import (
    SensorSpec,
    monitor_samples,
    sample_sensors,
    sample_signal,
    sample_times_ns,
)


@pytest.fixture(scope="module")
def traj():
    model = FlightModel(ROCKET, ExponentialAtmosphere(), ConstantThrust(1500.0))
    return simulate(model, InitialState(500.0, 3000.0, math.radians(40.0), 0.02), 20.0)


SPECS = {
    "velocity": SensorSpec(50.0, noise_std=0.5),
    "altitude": SensorSpec(50.0, noise_std=3.0),
    "density": SensorSpec(25.0, noise_relative=0.01),
    "thrust": SensorSpec(50.0, noise_relative=0.005),
    "truth_alpha": SensorSpec(200.0),
}


def test_same_seed_same_samples_other_seed_other_noise(traj):
    a = sample_sensors(traj, SPECS, seed=4)
    b = sample_sensors(traj, SPECS, seed=4)
    c = sample_sensors(traj, SPECS, seed=5)
    for name in SPECS:
        np.testing.assert_array_equal(a[name].value, b[name].value)
        np.testing.assert_array_equal(a[name].t_ns, b[name].t_ns)
    assert not np.array_equal(a["velocity"].value, c["velocity"].value)
    np.testing.assert_array_equal(a["truth_alpha"].value, a["truth_alpha"].truth)  # no noise


def test_a_signal_noise_does_not_depend_on_the_other_signals(traj):
    alone = sample_signal(traj, "velocity", SPECS["velocity"], seed=4)
    together = sample_sensors(traj, SPECS, seed=4)["velocity"]
    np.testing.assert_array_equal(alone.value, together.value)
    # Different signals with the same spec get different noise.
    v = sample_signal(traj, "velocity", SensorSpec(50.0, noise_std=1.0), seed=4)
    y = sample_signal(traj, "altitude", SensorSpec(50.0, noise_std=1.0), seed=4)
    assert not np.allclose(v.value - v.truth, y.value - y.truth)


def test_noise_statistics(traj):
    s = sample_signal(traj, "velocity", SensorSpec(400.0, noise_std=0.5), seed=1)
    err = s.value - s.truth
    assert s.t.size == 8001
    assert abs(np.mean(err)) < 4 * 0.5 / math.sqrt(err.size)
    assert np.std(err) == pytest.approx(0.5, rel=0.05)
    d = sample_signal(traj, "density", SensorSpec(400.0, noise_relative=0.01), seed=1)
    assert np.std((d.value - d.truth) / d.truth) == pytest.approx(0.01, rel=0.05)


def test_truth_is_the_trajectory_on_an_exact_grid(traj):
    s = sample_signal(traj, "truth_alpha", SensorSpec(100.0), seed=0)
    np.testing.assert_array_equal(s.t_ns, np.arange(2001) * 10_000_000)
    np.testing.assert_allclose(s.truth, traj.alpha(s.t), rtol=0, atol=0)
    # Commensurate rates share their common instants exactly.
    a, b = sample_times_ns(50.0, 20.0), sample_times_ns(200.0, 20.0)
    assert set(a.tolist()) <= set(b.tolist())
    assert sample_times_ns(3.0, 1.0).tolist() == [0, 333333333, 666666667, 1000000000]


def test_monitor_samples_are_time_ordered_and_leave_truth_out(traj):
    streams = sample_sensors(traj, SPECS, seed=2)
    samples = list(monitor_samples(streams))
    assert len(samples) == sum(len(streams[k]) for k in SPECS if k != "truth_alpha")
    assert all(a.t <= b.t for a, b in itertools.pairwise(samples))
    assert {s.signal for s in samples} == {
        Signal.VELOCITY,
        Signal.ALTITUDE,
        Signal.DENSITY,
        Signal.THRUST,
    }
    first = [s.signal for s in samples if s.t == 0.0]
    assert first == [Signal.VELOCITY, Signal.ALTITUDE, Signal.DENSITY, Signal.THRUST]


def test_bad_specs_are_rejected(traj):
    with pytest.raises(SimulationError, match="rate_hz must be > 0"):
        SensorSpec(0.0)
    with pytest.raises(SimulationError, match="noise_std must be >= 0"):
        SensorSpec(10.0, noise_std=-1.0)
    with pytest.raises(SimulationError, match="unknown signal 'pressure'"):
        sample_signal(traj, "pressure", SensorSpec(10.0))
