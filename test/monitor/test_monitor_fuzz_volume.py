"""Volume fuzzing of the monitor core: >= 100,000 random samples through Monitor.push/advance.

The hypothesis fuzzer (test_monitor_fuzz.py) shrinks; this one is cheap and wide: a numpy RNG
(seed printed, ``PITCHSTAB_FUZZ_SEED=<int>`` to repeat) builds streams for random
configurations with NaN, ±inf, ±0, negatives, absurd values (beyond the documented
:data:`~pitchstab_ros.monitor.BOUNDS`), subnormals, duplicate, out-of-order and backward-jumping
stamps (sim resets), bad stamps, gaps, rates from 0.1 Hz to 2 kHz per input, inputs missing
entirely, arrival order different from stamp order, and clock calls (``advance``) with odd
values. Every assessment is checked against docs/interface.md's definitions (not against the code):

- level one of the four, reason one of :data:`REASONS`, and the reason's documented level;
- no ±inf anywhere: coefficient_vector, forecast_vector, envelope, envelope_time, every float;
- NaN only where undefined: an assessed (non-STALE) tick has finite b, c, ċ, c' + 2bc and μ;
  √c, b/(2√c), r = (ċ + 2bc)/(4c) and r/√c are what their definitions give when c > 0 and NaN
  when c <= 0 (then ERROR "statically unstable"); k1..k3 and the critical altitudes only in a
  coasting regime; the horizon ratio is the envelope's last point over its first; a STALE tick
  carries no envelope;
- ERROR "envelope_forecast_high" has ratio > error_ratio, WARN "critical_altitude_ahead" has
  0 <= time_to_critical_s <= warn_time_s;
- ticks on the grid t_k = k / rate_hz, increasing except across a counted reset;
- every pushed sample is accepted or rejected exactly once per input, and the rejections that
  depend on the sample alone (bad stamp, NaN, inf, non-positive, out of range, not used) are
  counted exactly, per input and reason;
- ``internal_errors`` stays 0.

A pure-core soak (1 h of sim time) is in bench/bench_reliability.py; the short version here
bounds the memory growth per 100,000 samples of a varied 4 x 100 Hz flight.
"""

from __future__ import annotations

import gc
import itertools
import math
import os
import random
import time
import tracemalloc
from collections import Counter

import numpy as np
import pytest
from monitor_flights import constant_acceleration_flight, straight_flight

from pitchstab_ros import physics
from pitchstab_ros.monitor import (
    BOUNDS,
    INPUT_NAMES,
    INPUT_TYPES,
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
    load_params_files,
    sample_from_message,
    warning_status,
)
from pitchstab_ros.monitor.monitor import MAX_STAMP_S
from pitchstab_ros.paths import vehicle_file

pytestmark = pytest.mark.slow(40)  # seconds on a quiet machine: the scheduling order (conftest)

SEED = int(os.environ.get("PITCHSTAB_FUZZ_SEED", random.SystemRandom().randrange(2**31)))
print(f"pitchstab monitor volume fuzz seed: {SEED} (PITCHSTAB_FUZZ_SEED={SEED} to repeat)")

TOTAL_SAMPLES = 100_000
SAMPLES_PER_RUN = 2_500


def _vehicle(name: str) -> dict:
    return load_params_files([vehicle_file(name)])


_CONFIG_VALUES = [
    {},
    {"atmosphere.source": "pressure_temperature", "inputs.filter_window_s": 0.3},
    {"atmosphere.source": "standard", "inputs.alpha.enabled": True, "forecast.points": 17},
    {"inputs.thrust.required": False, "inputs.filter_degree": 1, "forecast.rate_hz": 50.0},
    {"forecast.rate_hz": 100.0, "forecast.points": 2, "forecast.horizon_s": 0.5,
     "inputs.filter_window_s": 0.02, "warnings.debounce_s": 0.0},
    {"flight.flight_path_angle": -0.5, "atmosphere.scale_height": 7200.0,
     "inputs.stale_timeout_s": 0.05, "inputs.reset_jump_s": 0.01},
    {"forecast.rate_hz": 1.0, "forecast.horizon_s": 120.0, "inputs.filter_window_s": 5.0,
     "inputs.stale_timeout_s": 30.0, "inputs.reset_jump_s": 500.0},
    {**_vehicle("reentry_probe"), "inputs.thrust.required": False},
    {**_vehicle("slender_reentry"), "atmosphere.source": "pressure_temperature"},
    {**_vehicle("unstable_body"), "inputs.alpha.enabled": True},
    {**_vehicle("finned_missile"), "flight.flight_path_angle": 0.0,
     "atmosphere.fit_window_m": 10.0},
    {"vehicle.Cm_alpha": 0.3, "vehicle.CD": 0.0, "vehicle.Cm_q": -2000.0},
]  # fmt: skip
CONFIGS = [config_from_parameters(v) for v in _CONFIG_VALUES]

SIGNALS = [Signal(n) for n in INPUT_NAMES]
NOMINAL = {
    "velocity": (20.0, 8000.0),
    "altitude": (-500.0, 90000.0),
    "density": (1e-7, 1.4),
    "pressure": (10.0, 1.1e5),
    "temperature": (-90.0, 40.0),
    "thrust": (0.0, 5e5),
    "alpha": (-0.3, 0.3),
    "pitch_rate": (-2.0, 2.0),
}
ODD_VALUES = np.array([
    math.nan, math.inf, -math.inf, 0.0, -0.0, -1.0, -1e-300, 1e30, -1e30, 1e308, -1e308,
    5e-324, -5e-324, 1e-300, 2.0e4, 2.0e4 * (1 + 1e-15), 1.0e6, 1.0e6 + 1.0, -1.0e3, -1001.0,
    3.0, 3.0000001, 2.0e5, 1e8, 1.0000001e8, -1.0e8, -2e8, math.pi, -math.pi, 4.0, -273.15,
    -200.0, -200.1, 2000.0, 2000.5, 1.0, 1e-7, 101325.0,
])  # fmt: skip
# Stamps far beyond any clock (1e300 s) are a case of their own (test_absurd_stamps_return_at_once):
# here at most 1e12 s (int64 nanoseconds of a bag end at 9.2e9 s).
BAD_STAMPS = np.array([math.nan, math.inf, -math.inf, -1.0, -1e-9, 1e12, 0.0])

# Reasons that depend on the sample alone (and the configuration): counted exactly.
VALUE_REASONS = ("not_a_number", "bad_stamp", "nan", "inf", "non_positive", "out_of_range",
                 "not_used")  # fmt: skip

COUNT = Counter()


def expected_value_reason(name: str, t: object, x: object, used: frozenset[str]) -> str | None:
    """The reason a sample is rejected for by itself, in the documented order (module docstring
    of pitchstab_ros.monitor.monitor: non-numeric, bad stamp, NaN, ±inf, V/ρ/p <= 0, beyond
    BOUNDS, input not used); None if only its stamp order can reject it."""
    try:
        tf, xf = float(t), float(x)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return "not_a_number"
    if not (0.0 <= tf <= MAX_STAMP_S):
        return "bad_stamp"
    if math.isnan(xf):
        return "nan"
    if math.isinf(xf):
        return "inf"
    lo, hi, lo_exclusive = BOUNDS[name]
    if lo_exclusive and xf <= lo:
        return "non_positive"
    if xf < lo or xf > hi:
        return "out_of_range"
    if name not in used:
        return "not_used"
    return None


def _truth_flights() -> list[tuple[str, dict, object]]:
    """Flights the physics knows (monitor_flights: DOP853), so that fuzzed runs also reach
    assessed OK / WARN / ERROR ticks: (name, flat vehicle params, Flight)."""
    out = []
    for name, vname, V0, y0, gamma_deg, dur in (
        ("high_drag_descent", "reentry_probe", 3500.0, 105000.0, -45.0, 40.0),
        ("coasting_ascent", "finned_missile", 1600.0, 20000.0, 60.0, 24.0),
        ("slender_descent", "slender_reentry", 3000.0, 60000.0, -60.0, 20.0),
        ("unstable_descent", "unstable_body", 600.0, 8000.0, -30.0, 10.0),
    ):
        params = _vehicle(vname)
        veh = config_from_parameters(params).vehicle
        out.append((name, params, straight_flight(veh, V0, y0, math.radians(gamma_deg), dur)))
    params = _vehicle("finned_missile")
    veh = config_from_parameters(params).vehicle
    out.append(
        (
            "constant_acceleration",
            params,
            constant_acceleration_flight(veh, 250.0, 20.0, 5000.0, 20.0),
        )
    )
    return out


TRUTHS = _truth_flights()
TRUTH_OVERRIDES = [
    {},
    {"forecast.rate_hz": 50.0},
    {"atmosphere.source": "pressure_temperature"},
    {"atmosphere.source": "standard"},
    {"inputs.alpha.enabled": True},
    {"inputs.filter_window_s": 0.3, "warnings.debounce_s": 0.0},
    {"inputs.stale_timeout_s": 0.2, "forecast.points": 7},
    {"inputs.thrust.required": False},
]
_TEMPERATURE_C = 15.0


def _truth_values(fl, name: str, tau: np.ndarray) -> np.ndarray:
    """The flight's ``name`` input at flight times ``tau`` (s, clipped to the flight)."""
    tau = np.clip(tau, fl.t[0], fl.t[-1])
    if name == "velocity":
        return np.interp(tau, fl.t, fl.V)
    if name == "altitude":
        return np.interp(tau, fl.t, fl.y)
    rho = np.interp(tau, fl.t, fl.rho)
    if name == "density":
        return rho
    if name == "pressure":
        return rho * physics.R_AIR * (_TEMPERATURE_C + 273.15)
    if name == "temperature":
        return np.full_like(tau, _TEMPERATURE_C)
    if name == "thrust":
        return np.interp(tau, fl.t, fl.T)
    return 0.05 * np.sin(2.0 * math.pi * 3.0 * tau)  # alpha, rad


def generate_run(rng: np.random.Generator, n_total: int) -> tuple[object, list, dict]:
    """One random stream: (config, events, plan); an event is a Sample or a float (an
    ``advance`` call). Half the runs follow a true flight (with faults), half random walks."""
    truth = rng.random() < 0.5
    if truth:
        ti = int(rng.integers(len(TRUTHS)))
        tname, params, fl = TRUTHS[ti]
        oi = int(rng.integers(len(TRUTH_OVERRIDES)))
        cfg = config_from_parameters({**params, **TRUTH_OVERRIDES[oi]})
        plan = {"truth": tname, "overrides": TRUTH_OVERRIDES[oi]}
        present = [Signal(n) for n in cfg.used_inputs]
        if rng.random() < 0.1:
            present = present[:-1]  # an input missing entirely
        r = float(rng.choice([20.0, 50.0, 100.0, 400.0]))
        rates = {s: r * float(rng.uniform(0.8, 1.25)) for s in present}
        bad_rate = float(rng.choice([0.0, 0.001, 0.01, 0.05]))
        fault_scale = float(rng.choice([0.0, 0.1, 1.0]))
    else:
        ci = int(rng.integers(len(CONFIGS)))
        cfg = CONFIGS[ci]
        fl = None
        plan = {"config": ci}
        present = [s for s in SIGNALS if rng.random() < 0.9]  # sometimes an input never comes
        if not present:
            present = [Signal.VELOCITY]
        rates = {s: float(10.0 ** rng.uniform(-1.0, 3.3)) for s in present}  # 0.1 Hz .. 2 kHz
        if rng.random() < 0.5:  # often all at one nominal rate
            r = float(rng.choice([10.0, 50.0, 100.0, 1000.0]))
            rates = {s: r * float(rng.uniform(0.9, 1.1)) for s in present}
        bad_rate = float(rng.choice([0.0, 0.01, 0.05, 0.3, 0.9]))
        fault_scale = 1.0
    total_rate = sum(rates.values())
    t0 = float(rng.choice([0.0, rng.uniform(0.0, 1e4), 1.7e9 + rng.uniform(0.0, 1e6)]))
    span = n_total / total_rate
    tau0 = float(rng.uniform(0.0, max(0.0, fl.t[-1] - span))) if fl is not None else 0.0
    stamps_all, values_all, names_all, keys_all = [], [], [], []
    for s in present:
        n = max(1, round(n_total * rates[s] / total_rate))
        dt = rng.exponential(1.0 / rates[s], n)
        if rng.random() < 0.5:
            dt = np.full(n, 1.0 / rates[s])  # a regular sensor
        tau = tau0 + float(rng.uniform(0.0, 1.0 / rates[s])) + np.cumsum(dt)
        u = rng.random(n) / max(fault_scale, 1e-12)
        # Stamp faults: duplicates, small steps back, resets (big jumps back), gaps, bad stamps.
        tau[1:] = np.where(u[1:] < 0.02, tau[:-1], tau[1:])
        back = (u >= 0.02) & (u < 0.04)
        tau[back] -= rng.uniform(0.0, 0.5, back.sum()) * (1.0 / rates[s] + 0.01)
        for i in np.flatnonzero((u >= 0.04) & (u < 0.0415)):
            tau[i:] -= rng.uniform(2.0, 1000.0)  # a sim reset: everything after it is earlier
        for i in np.flatnonzero((u >= 0.0415) & (u < 0.044)):
            tau[i:] += rng.uniform(1.0, 60.0)  # a gap
        if fl is None:
            lo, hi = NOMINAL[s.value]  # a bounded random walk inside the nominal range
            walk = np.clip(rng.uniform(0.2, 0.8) + np.cumsum(rng.normal(0.0, 0.01, n)), 0, 1)
            x = lo + (hi - lo) * walk
            if rng.random() < 0.2:
                x[:] = x[0]  # flat (degenerate fits: flat altitude, constant speed)
        else:
            x = _truth_values(fl, s.value, tau)
            if rng.random() < 0.3:
                x = x * (1.0 + 1e-4 * rng.standard_normal(n))  # sensor noise
        t = t0 + tau
        t = np.maximum(t, 0.0) if rng.random() < 0.7 else t
        badt = rng.random(n) < 0.02 * bad_rate
        t[badt] = rng.choice(BAD_STAMPS, badt.sum())
        badx = rng.random(n) < bad_rate
        x[badx] = rng.choice(ODD_VALUES, badx.sum())
        stamps_all.append(t)
        values_all.append(x)
        names_all.append(np.full(n, SIGNALS.index(s)))
        # Arrival order: by stamp plus a per-input lag and jitter (topics interleave freely).
        key = np.where(np.isfinite(t) & (t >= 0.0) & (t < 1e11), t, t0 + tau0 + np.cumsum(dt))
        lag = rng.uniform(0.0, 0.3) if rng.random() < 0.5 else 0.0
        keys_all.append(key + lag + rng.exponential(0.002, n))
    t = np.concatenate(stamps_all)
    x = np.concatenate(values_all)
    who = np.concatenate(names_all)
    order = np.argsort(np.concatenate(keys_all), kind="stable")
    tl, xl, wl = t[order].tolist(), x[order].tolist(), who[order].tolist()
    events: list = []
    odd_types = [None, "12.5", "high", b"\x00", [1.0], complex(1, 1)]
    last_finite = t0
    odd_p = 0.001 * fault_scale
    for i in range(len(tl)):
        ti, xi = tl[i], xl[i]
        if rng.random() < odd_p:  # a value that is not a real number at all
            xi = odd_types[int(rng.integers(len(odd_types)))]
        if rng.random() < 0.5 * odd_p:
            ti = "soon"
        events.append(Sample(ti, SIGNALS[wl[i]], xi))
        if isinstance(ti, float) and math.isfinite(ti) and ti < 1e11:
            last_finite = ti
        if rng.random() < 0.004:  # the node's clock: near the stamps, far ahead, or odd
            c = rng.random()
            if c < 0.9 or fault_scale < 1.0:
                events.append(last_finite + float(rng.uniform(-1.0, 3.0)))
            elif c < 0.95:
                events.append(last_finite + float(rng.uniform(10.0, 1e6)))
            else:
                events.append(float(rng.choice([math.nan, math.inf, -1.0, 0.0, 1e12])))
    plan.update(rates={k.value: round(v, 2) for k, v in rates.items()}, bad_rate=bad_rate, t0=t0)
    return cfg, events, plan


def _close(a: float, b: float, rel: float = 1e-9) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return abs(a - b) <= rel * max(abs(a), abs(b)) + 1e-300


def check_assessment(a: Assessment, cfg) -> None:
    """docs/interface.md's rules for one published assessment (see the module docstring)."""
    assert isinstance(a, Assessment)
    assert a.level in (Level.OK, Level.WARN, Level.ERROR, Level.STALE), a.level
    assert a.reason in REASONS, a.reason
    assert REASONS[a.reason].split(":")[0] == a.level.name, (a.level, a.reason)
    assert isinstance(a.message, str) and a.message.strip()
    assert isinstance(a.regime, Regime)
    assert math.isfinite(a.t) and a.t >= 0.0
    coeff = np.array(a.coefficient_vector())
    fore = np.array(a.forecast_vector())
    assert not np.isinf(coeff).any(), coeff
    assert not np.isinf(fore).any(), fore
    assert not np.isinf(a.envelope).any() and not np.isinf(a.envelope_time).any()
    for name in a.__dataclass_fields__:
        v = getattr(a, name)
        if isinstance(v, float):
            assert not math.isinf(v), (name, v)
    assert a.envelope.shape == a.envelope_time.shape
    for _key, value in warning_status(a).values:
        assert value not in ("inf", "-inf"), (_key, value)
    pts = envelope_points(a)
    assert all(math.isfinite(p) and p >= 0.0 for _, p in pts)
    assert all(0.0 <= t <= cfg.horizon_s + 1e-9 for t, _ in pts)
    if a.level is Level.STALE:
        assert a.envelope.size == 0, "a STALE tick must not carry an envelope"
        return
    # An assessed tick: the coefficients of Eqs 5-7 are defined.
    b, c, c_dot, sonin, mu = a.b, a.c, a.c_dot, a.sonin_indicator, a.mu
    for name, v in (("b", b), ("c", c), ("c_dot", c_dot), ("sonin", sonin), ("mu", mu)):
        assert math.isfinite(v), (name, v)
    assert a.regime is not Regime.UNKNOWN
    scale = abs(c_dot) + abs(2.0 * b * c)
    assert abs(sonin - (c_dot + 2.0 * b * c)) <= 1e-9 * scale + 1e-300, "c' + 2bc"
    if c > 0.0:
        wn = math.sqrt(c)
        assert _close(a.natural_frequency, wn), (a.natural_frequency, wn)
        if math.isfinite(a.damping_ratio):
            assert _close(a.damping_ratio, b / (2.0 * wn)), "b / (2 sqrt c)"
        if math.isfinite(a.envelope_rate):
            assert _close(a.envelope_rate, sonin / (4.0 * c), 1e-7), "r = (c' + 2bc) / 4c"
            assert _close(a.effective_damping_ratio, a.envelope_rate / wn, 1e-7), "r / sqrt c"
    else:
        assert a.level is Level.ERROR and a.reason == "statically_unstable"
        for name in ("natural_frequency", "damping_ratio", "envelope_rate",
                     "effective_damping_ratio"):  # fmt: skip
            assert math.isnan(getattr(a, name)), f"{name} is undefined for c <= 0"
        assert a.envelope.size == 0
    coasting = a.regime in (Regime.COASTING_ASCENT, Regime.COASTING_DESCENT)
    if not coasting:
        for name in ("k1", "k2", "k3", "critical_altitude_m", "critical_altitude_paper_m",
                     "critical_altitude_allen_m", "time_to_critical_s"):  # fmt: skip
            assert math.isnan(getattr(a, name)), f"{name} outside a coasting regime"
    if math.isfinite(a.time_to_critical_s):
        assert math.isfinite(a.critical_altitude_m) and a.time_to_critical_s >= 0.0
    if a.envelope.size:
        assert a.envelope.size == cfg.points
        e0, e1 = float(a.envelope[0]), float(a.envelope[-1])
        if math.isfinite(e1) and e0 > 0.0 and math.isfinite(a.envelope_ratio_at_horizon):
            assert _close(a.envelope_ratio_at_horizon, e1 / e0, 1e-9), "horizon ratio"
        bad = ~np.isfinite(a.envelope)
        if bad.any():  # undefined only from where c turns <= 0 on: a suffix
            assert bad[int(np.argmax(bad)) :].all()
    else:
        assert math.isnan(a.envelope_ratio_at_horizon)
    # The reason's own condition sets the level, unless the level is held (warnings.hold_s:
    # its cause cleared less than hold_s ago or not by its margin; then the hold test holds or
    # it is within hold_s of clearing).
    assert not a.level_held or (cfg.hold_s > 0.0 and "Held at" in a.message)
    if a.reason == "envelope_forecast_high" and not a.level_held:
        assert a.envelope_ratio_at_horizon > cfg.error_ratio
    if a.reason == "critical_altitude_ahead" and not a.level_held:
        assert 0.0 <= a.time_to_critical_s <= cfg.warn_time_s


def drive(cfg, events: list) -> Monitor:
    """Push the events through a Monitor, checking every assessment and the counting."""
    mon = Monitor(cfg)
    used = frozenset(cfg.used_inputs)
    pushed = Counter()
    want = Counter()
    last_t = -math.inf
    resets = 0
    for ev in events:
        if isinstance(ev, float):
            out = mon.advance(ev)
            COUNT["advance"] += 1
        else:
            out = mon.push(ev)
            name = ev.signal.value
            pushed[name] += 1
            reason = expected_value_reason(name, ev.t, ev.value, used)
            if reason is not None:
                want[(name, reason)] += 1
            COUNT["samples"] += 1
        for a in out:
            check_assessment(a, cfg)
            k = a.t * cfg.rate_hz
            assert abs(k - round(k)) <= 1e-6 * max(1.0, abs(k)), f"tick off the grid: {a.t}"
            if a.t <= last_t:
                assert mon.resets > resets, f"tick {a.t} after {last_t} without a reset"
            resets = mon.resets
            last_t = a.t
            COUNT["ticks"] += 1
            COUNT[f"level.{a.level.name}"] += 1
    assert mon.internal_errors == 0
    status = mon.input_status(last_t if math.isfinite(last_t) else 0.0)
    for name in INPUT_NAMES:
        st = status.get(name)
        accepted = st.accepted if st else 0
        rejected = st.rejected if st else {}
        assert accepted + sum(rejected.values()) == pushed[name], (name, accepted, rejected)
        for reason in VALUE_REASONS:
            assert rejected.get(reason, 0) == want[(name, reason)], (name, reason, rejected)
        COUNT["rejected"] += sum(rejected.values())
    for s in diagnostic_statuses(mon, 1e3):
        assert s.level in Level
    COUNT["resets"] += mon.resets
    return mon


@pytest.mark.timeout(120)
def test_volume_fuzz_of_push_and_advance():
    """>= 100,000 random samples in streams of 2,500; the failing run's seed is in the message."""
    master = np.random.default_rng(SEED)
    t_start = time.perf_counter()
    run = 0
    while COUNT["samples"] < TOTAL_SAMPLES:
        run_seed = int(master.integers(2**63))
        cfg, events, plan = generate_run(np.random.default_rng(run_seed), SAMPLES_PER_RUN)
        try:
            drive(cfg, events)
        except AssertionError as exc:
            raise AssertionError(
                f"fuzz seed {SEED}, run {run} (rng {run_seed}, {plan}): {exc}"
            ) from exc
        run += 1
    dt = time.perf_counter() - t_start
    print(
        f"volume fuzz: seed {SEED}, {run} runs, {COUNT['samples']} samples "
        f"({COUNT['rejected']} rejected), {COUNT['advance']} advance calls, {COUNT['ticks']} "
        f"assessments (OK {COUNT['level.OK']}, WARN {COUNT['level.WARN']}, ERROR "
        f"{COUNT['level.ERROR']}, STALE {COUNT['level.STALE']}), {COUNT['resets']} resets, "
        f"{dt:.1f} s"
    )
    assert COUNT["samples"] >= TOTAL_SAMPLES
    # The streams must reach every outcome, or the fuzzer tests less than it claims.
    for lvl in ("OK", "WARN", "ERROR", "STALE"):
        assert COUNT[f"level.{lvl}"] > 0, f"no {lvl} assessment in the fuzz: {dict(COUNT)}"
    # Sim resets need RESET_CONFIRM samples of one input on an earlier timeline in a row; this
    # generator's arrival order (by stamp) rarely makes them: test_a_lone_sample_stamped_far_back
    # and test_monitor_robustness.py::test_sim_reset_clears_the_state cover them.
    assert COUNT["rejected"] > 0


@pytest.mark.timeout(20)
@pytest.mark.parametrize("stamp", [1e15, 1e20, 1e300, 1.7976931348623157e308])
def test_absurd_stamps_return_at_once(stamp):
    """A finite stamp (or clock) far beyond any real clock must not hang the tick arithmetic
    (t * rate_hz beyond 2**53 no longer moves by one tick per step): push and advance return,
    the sample is counted once, and a normal flight afterwards is assessed."""
    cfg = config_from_parameters({"inputs.thrust.required": False})
    mon = Monitor(cfg)
    good = [s for s in soak_samples(0, 300, 50.0) if s.signal is not Signal.THRUST]
    for s in good[:150]:
        mon.push(s)
    for sig in (Signal.VELOCITY, Signal.ALTITUDE, Signal.DENSITY):
        out = mon.push(Sample(stamp, sig, good[0].value if sig is Signal.VELOCITY else 1.0))
        for a in out:
            check_assessment(a, cfg)
    for a in mon.advance(stamp):
        check_assessment(a, cfg)
    st = mon.input_status(10.0)
    assert sum(st["velocity"].rejected.values()) + st["velocity"].accepted == 51
    mon2 = Monitor(cfg)
    for a in mon2.advance(stamp):
        check_assessment(a, cfg)
    out = []
    for s in good:
        out.extend(mon.push(s))
    assert mon.internal_errors == 0


# ---------------------------------------------------------------------------- bounded memory
def soak_samples(k0: int, k1: int, rate_hz: float = 100.0):
    """A varied 4-input flight at ``rate_hz`` (samples k0..k1-1 of each input): speed and altitude
    wander slowly (regime changes between general and coasting, atmosphere refits), the thrust
    switches on and off, and the density follows an exponential atmosphere."""
    for k in range(k0, k1):
        t = k / rate_hz
        V = 300.0 + 30.0 * math.sin(2.0 * math.pi * t / 600.0)
        y = 8000.0 + 2000.0 * math.sin(2.0 * math.pi * t / 900.0)
        rho = 1.225 * math.exp(-y / 7000.0)
        T = 2000.0 if (t % 300.0) < 100.0 else 0.0
        yield Sample(t, Signal.VELOCITY, V)
        yield Sample(t, Signal.ALTITUDE, y)
        yield Sample(t, Signal.DENSITY, rho)
        yield Sample(t, Signal.THRUST, T)


def test_memory_growth_per_100k_samples_is_bounded():
    """12 minutes of sim time at 4 x 100 Hz (288,000 samples, 7,200 ticks): traced memory
    after minute 3 and minute 12 differ by < 20 kB per 100,000 samples. A monitor that kept a
    Python float per sample would grow by > 2 MB per 100,000."""
    cfg = config_from_parameters({})
    mon = Monitor(cfg)
    rate = 100.0
    gc.collect()
    tracemalloc.start()
    try:
        n_warm = int(3 * 60 * rate)
        n_end = int(12 * 60 * rate)
        ticks = 0
        for s in soak_samples(0, n_warm, rate):
            ticks += len(mon.push(s))
        # The input buffers fill to 2 x CHANNEL_CAPACITY and drop half: traced memory is a saw
        # tooth. Compare the peaks of the first and the last three minutes, not two instants.
        marks = []
        for minute in range(3, 12):
            lo, hi = int(minute * 60 * rate), int((minute + 1) * 60 * rate)
            for s in soak_samples(lo, hi, rate):
                ticks += len(mon.push(s))
            gc.collect()
            marks.append(tracemalloc.get_traced_memory()[0])
        before, after = max(marks[:3]), max(marks[-3:])
    finally:
        tracemalloc.stop()
    samples = 4 * (n_end - n_warm)
    per_100k = (after - before) / samples * 1e5
    print(
        f"core soak: {samples} samples, {ticks} ticks, traced {before / 1e6:.3f} MB -> "
        f"{after / 1e6:.3f} MB, {per_100k:.0f} B per 100k samples"
    )
    assert ticks >= 0.99 * 12 * 60 * cfg.rate_hz
    assert mon.internal_errors == 0
    assert mon.latest is not None and mon.latest.level is not Level.STALE
    assert per_100k < 20_000, f"memory grows {per_100k:.0f} B per 100,000 samples"


@pytest.mark.parametrize("value", [math.nan, math.inf, -1.0, 0.0, 1e30])
def test_a_flood_of_one_bad_value_is_only_counted(value):
    """40,000 identical bad samples on one input: counted, no tick, no state, no memory."""
    mon = Monitor(config_from_parameters({}))
    reason = expected_value_reason("velocity", 1.0, value, frozenset(mon.used_inputs))
    gc.collect()
    tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        for i in range(40_000):
            assert mon.push(Sample(1.0 + i * 1e-3, Signal.VELOCITY, value)) == []
        grown = tracemalloc.get_traced_memory()[0] - base
    finally:
        tracemalloc.stop()
    st = mon.input_status(100.0)["velocity"]
    assert st.accepted == 0 and st.rejected == {reason: 40_000}
    assert grown < 10_000, grown
    assert mon.latest is None


# ---------------------------------------------------------------------------- lone odd stamps
@pytest.mark.parametrize("stamp", [0.0, 500.0])
def test_a_lone_sample_stamped_far_back_does_not_silence_the_monitor(stamp):
    """A flight on the wall clock (here 1000-1020 s) gets one valid velocity sample stamped 0 s
    (a driver that leaves header.stamp unset) or 500 s (a sensor with a wrong clock). It may be
    taken for a sim reset, but the flight goes on: the ticks must be assessed again within
    inputs.stale_timeout_s + inputs.filter_window_s (+ a tick) of it, not STALE for ever."""
    cfg = config_from_parameters({})
    mon = Monitor(cfg)
    ss = list(soak_samples(100_000, 102_000))  # 1000 s .. 1020 s, 4 inputs at 100 Hz
    half = len(ss) // 2
    before = []
    for i, s in enumerate(ss[:half]):
        before += mon.push(s)
        if i % 100 == 99:
            before += mon.advance(s.t)
    assert any(a.level is not Level.STALE for a in before)
    t_odd = ss[half].t
    mon.push(Sample(stamp, Signal.VELOCITY, 300.0))
    after = []
    for i, s in enumerate(ss[half:]):
        after += mon.push(s)
        if i % 100 == 99:  # the node's clock, 4 times a second
            after += mon.advance(s.t)
    recovered = t_odd + cfg.stale_timeout_s + cfg.filter_window_s + 2.0 / cfg.rate_hz
    late = [a for a in after if a.t > recovered]
    levels = Counter((a.level.name, a.reason) for a in late)
    status = {n: s.rejected for n, s in mon.input_status(ss[-1].t).items()}
    assert late, "no tick after the odd sample"
    assert all(a.level is not Level.STALE for a in late), (levels, status)


# ---------------------------------------------------------------------------- message -> sample
def _ns(**kw):
    from types import SimpleNamespace

    return SimpleNamespace(**kw)


def _vec(x, y, z):
    return _ns(x=x, y=y, z=z)


def _header(sec, nanosec):
    return _ns(stamp=_ns(sec=sec, nanosec=nanosec), frame_id="")


EXTREME_FIELDS = [math.nan, math.inf, -math.inf, 0.0, -0.0, 1e308, -1e308, 1e200, 5e-324, 250.0]
EXTREME_STAMPS = [(0, 0), (-(2**31), 0), (2**31 - 1, 999_999_999), (1_700_000_000, 4_294_967_295)]


def _messages(msgtype: str, x: float, y: float, z: float, stamp: tuple[int, int]):
    h = _header(*stamp)
    return {
        "std_msgs/msg/Float64": _ns(data=x),
        "geometry_msgs/msg/TwistStamped": _ns(
            header=h, twist=_ns(linear=_vec(x, y, z), angular=_vec(0.0, 0.0, 0.0))
        ),
        "geometry_msgs/msg/Vector3Stamped": _ns(header=h, vector=_vec(x, y, z)),
        "geometry_msgs/msg/PointStamped": _ns(header=h, point=_vec(y, z, x)),
        "nav_msgs/msg/Odometry": _ns(
            header=h,
            pose=_ns(pose=_ns(position=_vec(y, z, x))),
            twist=_ns(twist=_ns(linear=_vec(x, y, z))),
        ),
        "sensor_msgs/msg/NavSatFix": _ns(header=h, latitude=y, longitude=z, altitude=x),
        "geometry_msgs/msg/WrenchStamped": _ns(
            header=h, wrench=_ns(force=_vec(x, y, z), torque=_vec(z, y, x))
        ),
        "sensor_msgs/msg/FluidPressure": _ns(header=h, fluid_pressure=x, variance=y),
        "sensor_msgs/msg/Temperature": _ns(header=h, temperature=x, variance=y),
        "sensor_msgs/msg/Imu": _ns(header=h, angular_velocity=_vec(y, -x, z)),  # q = -ω_y
    }[msgtype]


_VECTOR_VALUE = {"geometry_msgs/msg/TwistStamped", "geometry_msgs/msg/Vector3Stamped"}


@pytest.mark.parametrize(
    ("input_name", "msgtype"), [(n, t) for n, types in INPUT_TYPES.items() for t in types]
)
def test_message_conversion_never_raises_on_extreme_fields(input_name, msgtype):
    """Every accepted type, every combination of extreme field values and stamps: a Sample (the
    monitor judges the value), never an exception. A vector input is the norm of the vector:
    math.hypot semantics (inf if any component is infinite, else NaN if any is NaN, no
    overflow for finite components)."""
    n = 0
    mon = Monitor(config_from_parameters({}))
    for x, y, z in itertools.product(EXTREME_FIELDS, repeat=3):
        for stamp in EXTREME_STAMPS:
            msg = _messages(msgtype, x, y, z, stamp)
            s = sample_from_message(input_name, msgtype, msg, 1234.5)
            assert s.signal is Signal(input_name)
            assert isinstance(s.value, float) and isinstance(s.t, float)
            if msgtype == "std_msgs/msg/Float64":
                assert s.t == 1234.5
            else:
                assert s.t == stamp[0] + stamp[1] * 1e-9
            vector = msgtype in _VECTOR_VALUE or (
                msgtype == "nav_msgs/msg/Odometry" and input_name == "velocity"
            )
            if not vector:
                assert s.value == x or (math.isnan(s.value) and math.isnan(x)), (x, s.value)
            elif all(math.isfinite(c) for c in (x, y, z)):
                assert s.value == math.hypot(x, y, z), (x, y, z, s.value)  # no overflow
            else:
                assert not math.isfinite(s.value), (x, y, z, s.value)
            mon.push(s)  # judged and counted, never raised
            n += 1
            st = mon.input_status(0.0).get(input_name)
            assert st is not None and st.accepted + sum(st.rejected.values()) == n
    assert n == len(EXTREME_FIELDS) ** 3 * len(EXTREME_STAMPS)


@pytest.mark.parametrize(
    "odd",
    [
        # (signal, stamp) pushed in this order between the two halves of the flight
        [("velocity", 5000.0), ("altitude", 5000.0), ("thrust", 5000.0),
         ("velocity", 0.0), ("altitude", 0.0), ("thrust", 0.0)],
        [("velocity", 5000.0), ("velocity", 0.0)],
        [("velocity", 0.0), ("velocity", 5000.0), ("velocity", 0.0)],
        [("altitude", 2.147483648e9), ("thrust", 2.147483648e9), ("altitude", 0.0)],
    ],
)  # fmt: skip
def test_odd_stamps_far_ahead_and_unset_do_not_silence_the_monitor(odd):
    """The node's fuzz found this: stamped inputs get a valid sample stamped far ahead (accepted:
    a gap), then one with an unset stamp (0 s), then the flight goes on; density (Float64,
    stamped on arrival) never had an odd stamp. Whatever the monitor makes of the odd samples
    (a reset or not), the ticks must be assessed again within 2 x (inputs.stale_timeout_s +
    inputs.filter_window_s) of the flight's return, not STALE for ever."""
    cfg = config_from_parameters({})
    mon = Monitor(cfg)
    ss = list(soak_samples(100_000, 102_000))  # 1000 s .. 1020 s, 4 inputs at 100 Hz
    half = len(ss) // 2
    for i, s in enumerate(ss[:half]):
        mon.push(s)
        if i % 100 == 99:
            mon.advance(s.t)
    value = {"velocity": 300.0, "altitude": 8000.0, "thrust": 0.0}
    for name, stamp in odd:
        mon.push(Sample(stamp, Signal(name), value[name]))
    after = []
    for i, s in enumerate(ss[half:]):
        after += mon.push(s)
        if i % 100 == 99:
            after += mon.advance(s.t)
    back = ss[half].t + 2.0 * (cfg.stale_timeout_s + cfg.filter_window_s) + 2.0 / cfg.rate_hz
    late = [a for a in after if a.t > back]
    levels = Counter((a.level.name, a.reason) for a in late)
    status = {n: s.rejected for n, s in mon.input_status(ss[-1].t).items()}
    assert late, "no tick after the odd samples"
    assert all(a.level is not Level.STALE for a in late), (levels, status, mon.resets)
    assert mon.internal_errors == 0
