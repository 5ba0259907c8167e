"""Property-based fuzzing of the monitor core (hypothesis): random sample sequences never raise,
every published field is finite or documented NaN, and the level is one of the four.

The hypothesis seed is printed (run with -s to see it; it is also in every failure message) and
can be fixed with PITCHSTAB_FUZZ_SEED=<int>. This file pushes >= 20,000 samples.
"""

from __future__ import annotations

import math
import os
import random

import numpy as np
from hypothesis import HealthCheck, given, note, settings
from hypothesis import seed as hseed
from hypothesis import strategies as st

from pitchstab_ros.monitor import (
    REASONS,
    Assessment,
    Level,
    Monitor,
    Regime,
    Sample,
    Signal,
    config_from_parameters,
    diagnostic_statuses,
    envelope_points,
    multiarray_fields,
    warning_status,
)

SEED = int(os.environ.get("PITCHSTAB_FUZZ_SEED", random.SystemRandom().randrange(2**31)))
print(f"pitchstab monitor fuzz seed: {SEED} (PITCHSTAB_FUZZ_SEED={SEED} to repeat)")

CONFIGS = [
    config_from_parameters({}),
    config_from_parameters(
        {"atmosphere.source": "pressure_temperature", "inputs.filter_window_s": 0.3}
    ),
    config_from_parameters(
        {"atmosphere.source": "standard", "inputs.alpha.enabled": True, "forecast.points": 17}
    ),
    config_from_parameters(
        {"inputs.thrust.required": False, "inputs.filter_degree": 1, "forecast.rate_hz": 25.0}
    ),
    config_from_parameters(
        {
            "inputs.alpha.enabled": True,
            "inputs.pitch_rate.enabled": True,
            "identification.enabled": True,
        }
    ),
    config_from_parameters(
        {
            "flight.flight_path_angle": -0.5,
            "atmosphere.scale_height": 7200.0,
            "warnings.debounce_s": 0.0,
            "inputs.stale_timeout_s": 0.2,
        }
    ),
    config_from_parameters(
        {
            "vehicle.Cm_alpha": 0.3,
            "vehicle.CD": 0.0,
            "vehicle.Cm_q": -2000.0,
            "inputs.reset_jump_s": 0.05,
        }
    ),
]
SIGNALS = list(Signal)
NOMINAL = {
    Signal.VELOCITY: (20.0, 8000.0),
    Signal.ALTITUDE: (-500.0, 90000.0),
    Signal.DENSITY: (1e-7, 1.4),
    Signal.PRESSURE: (10.0, 1.1e5),
    Signal.TEMPERATURE: (-90.0, 40.0),
    Signal.THRUST: (0.0, 5e5),
    Signal.ALPHA: (-0.3, 0.3),
    Signal.PITCH_RATE: (-2.0, 2.0),
}
EXTREME = [math.nan, math.inf, -math.inf, 0.0, -0.0, -1.0, 1e30, -1e30, 5e-324, 1e-300, 2.0e4,
           1.0e6, -1.0e3, 3.0, 2.0e5, 1e8, math.pi, -273.15]  # fmt: skip
COUNT = {"samples": 0, "ticks": 0, "generated_runs": 0}


def check(a: Assessment, cfg) -> None:
    assert isinstance(a, Assessment)
    assert a.level in (Level.OK, Level.WARN, Level.ERROR, Level.STALE)
    assert a.reason in REASONS, a.reason
    assert isinstance(a.regime, Regime)
    assert isinstance(a.message, str) and a.message
    for name, _f in a.__dataclass_fields__.items():
        v = getattr(a, name)
        if isinstance(v, float):
            assert not math.isinf(v), (name, v)
        elif isinstance(v, np.ndarray):
            assert not np.any(np.isinf(v)), name
    assert math.isfinite(a.t)
    assert a.envelope.shape == a.envelope_time.shape
    assert a.envelope.size in (0, cfg.points)
    if a.envelope.size:
        bad = ~np.isfinite(a.envelope)
        if bad.any():  # NaN only from where c turns <= 0 on: a suffix
            assert bad[int(np.argmax(bad)) :].all()
        assert np.all(a.envelope[~bad] >= 0.0)
    if a.level is not Level.STALE:
        for name in ("b", "c", "c_dot", "sonin_indicator", "mu", "V", "V_dot", "altitude",
                     "climb_rate", "rho", "rho_dot", "T", "T_dot", "gamma0", "beta"):  # fmt: skip
            assert math.isfinite(getattr(a, name)), name
        assert a.regime is not Regime.UNKNOWN
        if a.c > 0:
            assert math.isfinite(a.natural_frequency)
        else:
            assert a.level is Level.ERROR and a.reason == "statically_unstable"
        coasting = a.regime in (Regime.COASTING_ASCENT, Regime.COASTING_DESCENT)
        if not coasting:
            assert math.isnan(a.k1) and math.isnan(a.critical_altitude_m)
    else:
        assert a.envelope.size == 0
    warning_status(a)
    multiarray_fields(a, "coefficients")
    multiarray_fields(a, "forecast")
    envelope_points(a)


def drive(cfg, events) -> Monitor:
    mon = Monitor(cfg)
    for ev in events:
        out = mon.advance(ev) if isinstance(ev, float) else mon.push(ev)
        for a in out:
            check(a, cfg)
        COUNT["ticks"] += len(out)
        COUNT["samples"] += not isinstance(ev, float)
    assert mon.internal_errors == 0
    for s in diagnostic_statuses(mon, 1e3):
        assert s.level in Level
    return mon


def generated_events(rng: np.random.Generator, bad_rate: float, n: int = 320) -> list:
    """A plausible flight with random stamps, rates, faults, resets, gaps and clock calls."""
    state = {s: rng.uniform(*NOMINAL[s]) for s in SIGNALS}
    t = float(rng.uniform(0.0, 50.0))
    events: list = []
    active = [s for s in SIGNALS if rng.random() < 0.97]  # sometimes an input never comes
    for i in range(n):
        u = rng.random()
        if u < 0.003:
            t = max(0.0, t - float(rng.uniform(0.0, 30.0)))  # sim reset (or small step back)
        elif u < 0.006:
            t += float(rng.uniform(1.0, 6.0))  # a gap
        elif u < 0.03:
            pass  # a duplicate stamp
        else:
            t += float(rng.exponential(0.008))
        # Mostly round robin (all inputs flow), sometimes a random one (bursts, starvation).
        k = i if rng.random() < 0.8 else int(rng.integers(7))
        sig = active[k % len(active)] if active else Signal.VELOCITY
        lo, hi = NOMINAL[sig]
        state[sig] = float(np.clip(state[sig] + rng.normal(0, 0.01 * (hi - lo)), lo, hi))
        val = state[sig]
        if rng.random() < bad_rate:
            val = EXTREME[int(rng.integers(len(EXTREME)))]
        stamp = t
        if rng.random() < 0.02 * bad_rate:
            stamp = [math.nan, -1.0, math.inf, 1e12][int(rng.integers(4))]
        events.append(Sample(stamp, sig, val))
        if rng.random() < 0.01:
            events.append(float(t + rng.uniform(-1.0, 3.0)))
    return events


@hseed(SEED)
@settings(max_examples=70, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow])  # fmt: skip
@given(
    cfg_i=st.integers(0, len(CONFIGS) - 1),
    rng_seed=st.integers(0, 2**32 - 1),
    bad_rate=st.sampled_from([0.0, 0.01, 0.05, 0.3]),
)
def test_generated_flights_with_faults(cfg_i, rng_seed, bad_rate):
    note(f"fuzz seed {SEED}, cfg {cfg_i}, rng {rng_seed}, bad {bad_rate}")
    events = generated_events(np.random.default_rng(rng_seed), bad_rate)
    drive(CONFIGS[cfg_i], events)
    COUNT["generated_runs"] += 1


finite_or_odd = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-1e4, max_value=1e5),
    st.sampled_from(EXTREME),
)
sample_st = st.builds(
    Sample,
    t=st.one_of(st.floats(min_value=0.0, max_value=60.0), st.sampled_from([math.nan, -1.0])),
    signal=st.sampled_from(SIGNALS),
    value=finite_or_odd,
)


@hseed(SEED + 1)
@settings(max_examples=120, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow])  # fmt: skip
@given(
    cfg_i=st.integers(0, len(CONFIGS) - 1),
    events=st.lists(st.one_of(sample_st, st.floats(0.0, 80.0)), max_size=60),
)
def test_arbitrary_sequences(cfg_i, events):
    """Shrinkable: anything at all, in any order."""
    note(f"fuzz seed {SEED}")
    drive(CONFIGS[cfg_i], sorted(events, key=lambda e: e if isinstance(e, float) else e.t)
          if len(events) % 2 else events)  # fmt: skip


def test_fuzz_pushed_enough_samples():
    """Runs after the fuzz tests of this file (pytest keeps file order)."""
    if COUNT["generated_runs"] == 0:
        import pytest

        pytest.skip("the generated-flight fuzz test did not run in this session")
    print(f"fuzz: {COUNT['samples']} samples, {COUNT['ticks']} assessments, seed {SEED}")
    assert COUNT["samples"] >= 20_000, COUNT
