"""Bad input, staleness, resets, determinism, bounded memory and physics edge cases from live data.

Each bad-sample class has a defined outcome: rejected, counted per input and reason, and the
state is exactly what it would have been without it.
"""

from __future__ import annotations

import itertools
import math
import random
import tracemalloc

import numpy as np
import pytest
from monitor_flights import (
    config_for,
    constant_acceleration_flight,
    samples,
    straight_flight,
)

from pitchstab_ros.monitor import (
    CHANNEL_CAPACITY,
    REASONS,
    REJECT_REASONS,
    Assessment,
    Level,
    Monitor,
    Regime,
    Sample,
    Signal,
    config_from_parameters,
)
from pitchstab_ros.monitor.monitor import RESET_CONFIRM

V, Y, D, T, P, TEMP, A = (
    Signal.VELOCITY,
    Signal.ALTITUDE,
    Signal.DENSITY,
    Signal.THRUST,
    Signal.PRESSURE,
    Signal.TEMPERATURE,
    Signal.ALPHA,
)


def key(a: Assessment) -> tuple:
    """Every field of an assessment, bit for bit (NaN-safe: floats by their bytes)."""
    out = []
    for name in a.__dataclass_fields__:
        v = getattr(a, name)
        if isinstance(v, np.ndarray):
            out.append((v.shape, v.tobytes()))
        elif isinstance(v, float):
            out.append(np.float64(v).tobytes())
        else:
            out.append(v)
    return tuple(out)


@pytest.fixture(scope="module")
def flight():
    cfg = config_for("finned_missile")
    fl = straight_flight(cfg.vehicle, 1500.0, 10000.0, math.radians(60.0), 12.0)
    return cfg, fl


@pytest.fixture(scope="module")
def clean(flight):
    _cfg, fl = flight
    rates = {"velocity": 50.0, "altitude": 40.0, "density": 25.0, "thrust": 20.0}
    return samples(fl, rates=rates, offsets={"altitude": 0.011, "density": 0.007})


def feed(mon, ss):
    out = []
    for s in ss:
        out.extend(mon.push(s))
    return out


# ------------------------------------------------------------------ bad samples
BAD = [
    # (sample factory given a good stamp t, expected reason, input)
    (lambda t: Sample(t, V, math.nan), "nan", "velocity"),
    (lambda t: Sample(t, V, math.inf), "inf", "velocity"),
    (lambda t: Sample(t, Y, -math.inf), "inf", "altitude"),
    (lambda t: Sample(t, D, 0.0), "non_positive", "density"),
    (lambda t: Sample(t, D, -0.2), "non_positive", "density"),
    (lambda t: Sample(t, V, 0.0), "non_positive", "velocity"),
    (lambda t: Sample(t, V, -30.0), "non_positive", "velocity"),
    (lambda t: Sample(t, V, 3.0e5), "out_of_range", "velocity"),
    (lambda t: Sample(t, Y, 5.0e6), "out_of_range", "altitude"),
    (lambda t: Sample(t, D, 12.0), "out_of_range", "density"),
    (lambda t: Sample(t, T, 1.0e12), "out_of_range", "thrust"),
    (lambda t: Sample(t, Y, "high"), "not_a_number", "altitude"),  # type: ignore[arg-type]
    (lambda t: Sample(t, Y, None), "not_a_number", "altitude"),  # type: ignore[arg-type]
    (lambda t: Sample(math.nan, V, 100.0), "bad_stamp", "velocity"),
    (lambda t: Sample(-1.0, V, 100.0), "bad_stamp", "velocity"),
    (lambda t: Sample(math.inf, V, 100.0), "bad_stamp", "velocity"),
    (lambda t: Sample(t, P, 50000.0), "not_used", "pressure"),
    (lambda t: Sample(t, A, 0.01), "not_used", "alpha"),
]


def test_every_bad_sample_class_is_rejected_counted_and_changes_nothing(flight, clean):
    """Bad samples injected into a clean stream: counted per input and reason; the assessments
    are bit for bit those of the clean stream."""
    cfg, _fl = flight
    ref = [key(a) for a in feed(Monitor(cfg), clean)]
    rng = random.Random(7)
    dirty: list[Sample] = []
    want: dict[tuple[str, str], int] = {}
    last: dict[Signal, float] = {}
    for s in clean:
        dirty.append(s)
        last[s.signal] = s.t
        if rng.random() < 0.05:
            make, reason, name = BAD[rng.randrange(len(BAD))]
            dirty.append(make(s.t + 1e-4))
            want[(name, reason)] = want.get((name, reason), 0) + 1
        if rng.random() < 0.02 and s.signal in last:  # duplicate and slightly out of order
            dirty.append(Sample(s.t, s.signal, s.value))
            want[(s.signal.value, "duplicate")] = want.get((s.signal.value, "duplicate"), 0) + 1
            dirty.append(Sample(s.t - 0.05, s.signal, s.value))
            want[(s.signal.value, "out_of_order")] = (
                want.get((s.signal.value, "out_of_order"), 0) + 1
            )
    mon = Monitor(cfg)
    got = [key(a) for a in feed(mon, dirty)]
    assert got == ref
    status = mon.input_status(clean[-1].t)
    counted = {(n, r): c for n, s in status.items() for r, c in s.rejected.items()}
    assert counted == want
    # before_reset and jump_back need a sim reset: test_sim_reset_clears_the_state and
    # test_monitor_fuzz_volume's lone far-back stamps.
    assert {r for _n, r in want} >= set(REJECT_REASONS) - {"before_reset", "jump_back"}
    assert all(r in REJECT_REASONS for _n, r in counted)
    accepted = sum(s.accepted for s in status.values())
    assert accepted == len(clean)
    assert mon.internal_errors == 0


def test_unknown_signal_is_a_programming_error():
    mon = Monitor(config_from_parameters({}))
    with pytest.raises(ValueError, match="must be a Signal"):
        mon.push(Sample(1.0, "airspeed", 3.0))  # type: ignore[arg-type]
    assert mon.push(Sample(1.0, "velocity", 3.0)) == []  # type: ignore[arg-type]


# ------------------------------------------------------------------ staleness
def test_input_that_stops_goes_stale_via_advance(flight, clean):
    cfg, _fl = flight
    t_stop = 6.0
    ss = [s for s in clean if s.signal is not D or s.t <= t_stop]
    mon = Monitor(cfg)
    out = feed(mon, ss)
    assert out and out[-1].t <= t_stop + 1e-9  # ticks wait for the density
    assert mon.advance(t_stop + 0.5) == []  # late, not silent yet: no effect
    late = mon.advance(9.0)
    assert late and late[-1].t == pytest.approx(9.0)
    last = mon.input_status(9.0)["density"].last_stamp
    for a in late:
        if a.t - last > cfg.stale_timeout_s:
            assert a.level is Level.STALE and a.reason == "stale_input"
            assert "density" in a.message
        else:
            assert a.level is not Level.STALE
    assert mon.latest is late[-1]
    st = mon.input_status(9.0)["density"]
    assert st.required and st.age_s == pytest.approx(9.0 - st.last_stamp)
    assert mon.advance(9.05) == []  # no new tick yet
    assert len(mon.advance(9.3)) == 3


@pytest.mark.parametrize("rate_hz", [10.0, 4.0])
def test_stale_within_one_forecast_tick_of_the_timeout_when_polled(flight, clean, rate_hz):
    """The node calls advance(now) on every 50 Hz poll: the STALE tick of a silent input comes
    out by the poll after the first tick beyond its last stamp + stale_timeout_s, i.e. within
    one forecast tick (plus one poll) of the timeout; the polls before compute nothing."""
    cfg0, _fl = flight
    cfg = config_from_parameters({"forecast.rate_hz": rate_hz}, base=cfg0)
    t_stop = 6.0
    poll = 0.02  # s, the node's 50 Hz timer
    ss = [s for s in clean if s.signal is not D or s.t <= t_stop]
    mon = Monitor(cfg)
    assessed = 0
    real_tick = mon._tick

    def counting_tick(tk):
        nonlocal assessed
        assessed += 1
        return real_tick(tk)

    mon._tick = counting_tick
    stale_at = None  # (the poll's now, the first STALE assessment)
    i = 0
    for k in range(1, round(12.0 / poll)):
        now = k * poll
        while i < len(ss) and ss[i].t <= now:
            mon.push(ss[i])
            i += 1
        before = assessed
        out = mon.advance(now)
        assert len(out) == assessed - before  # a tick is computed only when it is emitted
        st = next((a for a in out if a.level is Level.STALE), None)
        if st is not None:
            stale_at = (now, st)
            break
        if now < mon.input_status(now)["density"].last_stamp + cfg.stale_timeout_s:
            assert out == []  # not silent for stale_timeout_s yet: nothing released
    assert stale_at is not None
    now, st = stale_at
    last = mon.input_status(now)["density"].last_stamp
    due = last + cfg.stale_timeout_s
    assert st.reason == "stale_input" and "density" in st.message
    assert due < st.t <= due + 1.0 / rate_hz + 1e-9  # the first tick beyond the timeout
    assert st.t <= now <= st.t + poll + 1e-9  # emitted by the first poll at or after it
    assert now - due <= 1.0 / rate_hz + poll + 1e-9
    assert mon.latest is st


def test_advance_has_no_effect_while_inputs_flow(flight, clean):
    cfg, _fl = flight
    mon = Monitor(cfg)
    n = 0
    for s in clean:
        n += len(mon.push(s))
        assert mon.advance(s.t) == []
    assert n > 100


def test_input_missing_entirely(flight, clean):
    cfg, _fl = flight
    mon = Monitor(cfg)
    assert feed(mon, [s for s in clean if s.signal is not D and s.t < 3.0]) == []
    out = mon.advance(3.0)
    assert out and all(a.level is Level.STALE for a in out)
    assert "no density data received" in out[-1].message.lower()
    # A monitor that never got anything still reports STALE when the clock runs.
    empty = Monitor(cfg)
    assert empty.advance(100.0) == []  # silent since 100 s: not yet for stale_timeout_s
    out = empty.advance(101.5)
    assert len(out) == 16 and all(a.level is Level.STALE for a in out)
    assert out[0].t == 100.0 and "no velocity data received" in out[0].message.lower()


def test_time_gap_in_one_input_is_stale_then_recovers(flight, clean):
    cfg, _fl = flight
    ss = [s for s in clean if not (s.signal is Y and 4.0 < s.t < 7.5)]
    mon = Monitor(cfg)
    out = feed(mon, ss)
    gap = [a for a in out if 5.0 + 0.05 < a.t < 7.5]
    assert gap and all(a.level is Level.STALE and "altitude" in a.message for a in gap)
    after = [a for a in out if a.t > 9.0]
    assert after and all(a.level is not Level.STALE for a in after)
    assert mon.input_status(12.0)["altitude"].gaps == 1
    ticks = [round(a.t * 10) for a in out]
    assert ticks == list(range(ticks[0], ticks[0] + len(ticks)))  # every tick, once


def test_huge_gap_or_clock_far_ahead_is_bounded(flight, clean):
    cfg, _fl = flight
    mon = Monitor(cfg)
    feed(mon, clean)
    out = mon.advance(1.0e7)  # a wall clock against sim stamps
    assert 0 < len(out) <= 2000 and mon.ticks_skipped > 0
    assert out[-1].level is Level.STALE and out[-1].t == pytest.approx(1.0e7)


def test_sim_reset_clears_the_state(flight, clean):
    """Stamps jumping back by more than inputs.reset_jump_s: a reset; the run after it gives
    exactly what a fresh monitor gives; stragglers from before it are rejected."""
    cfg, _fl = flight
    first = [s for s in clean if s.t < 8.0]
    second = [s for s in clean if s.t < 6.0]
    mon = Monitor(cfg)
    feed(mon, first)
    # A straggler of the old run arrives right after the first sample of the new run: the reset
    # is not confirmed yet (RESET_CONFIRM samples of one input on the earlier timeline), so it
    # joins the old run, which the reset then discards with everything else.
    straggler = Sample(7.99, Y, 22000.0)
    seq = [second[0], straggler, *second[1:]]
    out = feed(mon, seq)
    fresh = feed(Monitor(cfg), second)
    assert [key(a) for a in out] == [key(a) for a in fresh]
    assert mon.resets == 1
    # The held samples of the new run were taken after all: nothing is left counted as rejected.
    assert all(not st.rejected for st in mon.input_status(6.0).values()), RESET_CONFIRM


# ------------------------------------------------------------------ determinism
def test_same_sequence_twice_is_identical(flight, clean):
    cfg, _fl = flight
    a = [key(x) for x in feed(Monitor(cfg), clean)]
    b = [key(x) for x in feed(Monitor(cfg), clean)]
    assert a == b and len(a) > 100


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_interleaving_across_signals_does_not_matter(flight, clean, seed):
    """A random merge of the per-signal streams (each in order) gives identical assessments."""
    cfg, _fl = flight
    ref = [key(x) for x in feed(Monitor(cfg), clean)]
    per: dict[Signal, list[Sample]] = {}
    for s in clean:
        per.setdefault(s.signal, []).append(s)
    rng = random.Random(seed)
    queues = {k: list(reversed(v)) for k, v in per.items()}
    shuffled = []
    while queues:
        k = rng.choice(sorted(queues, key=lambda s: s.value))
        shuffled.append(queues[k].pop())
        if not queues[k]:
            del queues[k]
    # One input far behind the others (a whole second late) also gives the same answer.
    lagged = sorted(clean, key=lambda s: s.t + (1.0 if s.signal is Y else 0.0))
    assert [key(x) for x in feed(Monitor(cfg), shuffled)] == ref
    assert [key(x) for x in feed(Monitor(cfg), lagged)] == ref


# ------------------------------------------------------------------ memory
def test_memory_is_bounded():
    cfg = config_from_parameters({"inputs.thrust.required": False})
    mon = Monitor(cfg)

    def chunk(k0, n):
        for k in range(k0, k0 + n):
            t = k / 1000.0
            yield from (
                Sample(t, V, 300.0 + math.sin(t)),
                Sample(t, Y, 3000.0 + 10.0 * t),
                Sample(t, D, 0.9 * math.exp(-t / 700.0)),
            )

    # Trace from the start (objects allocated before tracing would count as never freed), fill
    # the buffers past their first compaction, then compare two equal phases of the buffers.
    tracemalloc.start()
    for s in chunk(0, 3 * CHANNEL_CAPACITY):
        mon.push(s)
    before = tracemalloc.take_snapshot()
    for s in chunk(3 * CHANNEL_CAPACITY, 6 * CHANNEL_CAPACITY):
        mon.push(s)
    after = tracemalloc.take_snapshot()
    tracemalloc.stop()
    grown = sum(st.size_diff for st in after.compare_to(before, "filename"))
    assert grown < 50_000, grown  # bytes, over 74k more samples and 24 s more of ticks
    for ch in mon._channels.values():
        assert ch.n <= 2 * CHANNEL_CAPACITY and len(ch.ts) == ch.n
    assert mon._hist_y.size <= 256


# ------------------------------------------------------------------ physics edge cases
def assert_defined(out, mon):
    assert mon.internal_errors == 0
    for a in out:
        assert a.level in Level and a.reason in REASONS and a.message
        assert isinstance(a.regime, Regime)
        for name in a.__dataclass_fields__:
            v = getattr(a, name)
            if isinstance(v, float):
                assert not math.isinf(v), name
            elif isinstance(v, np.ndarray):
                assert not np.any(np.isinf(v)), name


def test_statically_unstable_body_c_le_0_and_k1_plus_k2_le_0():
    cfg = config_for("unstable_body", **{"inputs.thrust.required": False})
    fl = straight_flight(cfg.vehicle, 600.0, 8000.0, math.radians(-30.0), 6.0)
    mon = Monitor(cfg)
    out = feed(mon, samples(fl, signals=("velocity", "altitude", "density")))
    assert_defined(out, mon)
    got = [a for a in out if a.level is not Level.STALE]
    assert got and all(a.level is Level.ERROR and a.reason == "statically_unstable" for a in got)
    assert all(a.c <= 0 and math.isnan(a.natural_frequency) for a in got)
    assert all(a.regime is Regime.COASTING_DESCENT and a.k1 + a.k2 <= 0 for a in got)
    assert all(math.isnan(a.critical_altitude_m) and a.envelope.size == 0 for a in got)


def test_overdamped_constant_acceleration_falls_back_to_the_general_envelope():
    cfg = config_from_parameters({"vehicle.Cm_q": -3000.0, "vehicle.Cm_alpha": -0.5})
    fl = constant_acceleration_flight(cfg.vehicle, 250.0, 10.0, 1000.0, 5.0)
    mon = Monitor(cfg)
    out = feed(mon, samples(fl))
    assert_defined(out, mon)
    got = [a for a in out if a.level is not Level.STALE]
    assert got and all(a.regime is Regime.CONSTANT_ACCELERATION for a in got)
    assert all(a.damping_ratio > 1.0 for a in got)  # no lambda0
    assert all(np.all(np.isfinite(a.envelope)) and a.envelope.size == cfg.points for a in got)
    assert all(a.level is Level.OK for a in got)


@pytest.mark.parametrize("gamma_deg", [0.0, 0.3, 2.0])
def test_near_level_flight_does_not_use_the_coasting_forms(gamma_deg):
    """γ0 near 0 (δ0 would blow up): constant acceleration (level) or general, never coasting."""
    cfg = config_for("finned_missile", **{"inputs.thrust.required": False})
    fl = straight_flight(cfg.vehicle, 400.0, 5000.0, math.radians(gamma_deg), 6.0)
    mon = Monitor(cfg)
    out = feed(mon, samples(fl, signals=("velocity", "altitude", "density")))
    assert_defined(out, mon)
    got = [a for a in out if a.level is not Level.STALE]
    want = Regime.CONSTANT_ACCELERATION if gamma_deg < 1.0 else Regime.GENERAL
    assert got and {a.regime for a in got} == {want}
    assert all(math.isnan(a.k1) and math.isnan(a.critical_altitude_m) for a in got)


def test_flat_altitude_falls_back_to_the_default_scale_height():
    cfg = config_from_parameters({})
    fl = constant_acceleration_flight(cfg.vehicle, 300.0, 5.0, 3000.0, 6.0)
    out = feed(Monitor(cfg), samples(fl))
    got = [a for a in out if a.level is not Level.STALE]
    assert got and all(a.beta == 1.0 / 7000.0 for a in got)
    cfg2 = config_from_parameters({"atmosphere.scale_height": 8000.0})
    out = feed(Monitor(cfg2), samples(fl))
    assert all(a.beta == 1.0 / 8000.0 for a in out if a.level is not Level.STALE)


def test_reconfigure_keeps_running(flight, clean):
    cfg, _fl = flight
    mon = Monitor(cfg)
    half = len(clean) // 2
    out = feed(mon, clean[:half])
    mon.reconfigure(
        config_from_parameters({"forecast.rate_hz": 4.0, "forecast.points": 20}, base=cfg)
    )
    out2 = feed(mon, clean[half:])
    assert out and out2
    dt = np.diff([a.t for a in out2])
    assert np.allclose(dt, 0.25)
    assert out2[0].t > out[-1].t
    assert all(a.envelope.size in (0, 20) for a in out2)
    assert mon.internal_errors == 0


def test_regime_hysteresis_does_not_chatter():
    """Climb angle wandering around regime.min_climb_angle (0.05 rad ± 0.006) and thrust/drag
    around regime.coasting_thrust_ratio (0.05 ± 0.02): at most one change of regime each."""
    cfg = config_from_parameters({})
    veh = cfg.vehicle
    ss = []
    y = 3000.0
    for k in range(0, 40 * 50 + 1):
        t = k / 50.0
        Vt = 300.0
        gam = 0.05 + 0.006 * math.sin(2 * math.pi * t / 3.0)
        rho = 0.9 * math.exp(-y / 7000.0)
        drag = 0.5 * rho * Vt * Vt * veh.reference_area * veh.CD
        thrust = drag * (0.05 + 0.02 * math.sin(2 * math.pi * t / 2.3))
        ss += [
            Sample(t, V, Vt),
            Sample(t, Y, y),
            Sample(t, D, rho),
            Sample(t, T, thrust),
        ]
        y += Vt * math.sin(gam) / 50.0
    out = [a for a in feed(Monitor(cfg), ss) if a.level is not Level.STALE]
    regimes = [a.regime for a in out]
    changes = sum(1 for a, b in itertools.pairwise(regimes) if a is not b)
    assert len(out) > 300
    assert changes <= 2, changes
