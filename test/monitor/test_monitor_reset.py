"""A reset on request (``Monitor.reset``, the node's ``~/reset`` service): a new flight without a
restart. The run after it is exactly what a fresh monitor gives on the same samples, stragglers
stamped before the reset are rejected as ``before_reset``, and the reset is counted."""

from __future__ import annotations

import math

import pytest
from monitor_flights import config_for, samples, straight_flight
from test_monitor_robustness import key  # every field, bit for bit

from pitchstab_ros.monitor import REASONS, Assessment, Level, Monitor, Sample, Signal

T_RESET = 8.0  # s


@pytest.fixture(scope="module")
def flight():
    cfg = config_for("finned_missile")
    fl = straight_flight(cfg.vehicle, 1500.0, 10000.0, math.radians(60.0), 14.0)
    rates = {"velocity": 50.0, "altitude": 40.0, "density": 25.0, "thrust": 20.0}
    return cfg, samples(fl, rates=rates, offsets={"altitude": 0.011, "density": 0.007})


def feed(mon: Monitor, ss: list[Sample]) -> list[Assessment]:
    out: list[Assessment] = []
    for s in ss:
        out.extend(mon.push(s))
    return out


def test_reset_forgets_the_flight_and_the_run_after_it_is_a_fresh_start(flight):
    cfg, clean = flight
    before = [s for s in clean if s.t < T_RESET]
    after = [s for s in clean if s.t >= T_RESET]
    mon = Monitor(cfg)
    first = feed(mon, before)
    assert first and first[-1].level is not Level.STALE and first[-1].envelope.size
    held = sum(st.accepted for st in mon.input_status(T_RESET).values())
    assert held == len(before)  # fewer than the channels' capacity: all still held

    a = mon.reset(T_RESET, "test")
    assert (a.level, a.reason, a.t) == (Level.STALE, "reset", T_RESET)
    assert REASONS["reset"].split(":")[0] == "STALE"
    assert f"{held} samples and the forecast cleared" in a.message
    assert a.envelope.size == 0 and math.isnan(a.critical_altitude_m)
    assert mon.latest is a and mon.resets == 1

    # Stragglers of the old flight, late (every input, the last ones before the reset time),
    # interleaved with the new flight's first samples: never taken.
    stragglers = before[-8:]
    seq = [after[0], *stragglers, *after[1:]]
    out = feed(mon, seq)
    fresh = feed(Monitor(cfg), after)
    assert len(fresh) > 50
    assert [key(x) for x in out] == [key(x) for x in fresh]
    assert out[0].reason == "warming_up" and out[-1].level is not Level.STALE
    st = mon.input_status(14.0)
    rejected = {n: s.rejected.get("before_reset", 0) for n, s in st.items()}
    want = {n: sum(1 for s in stragglers if s.signal.value == n) for n in rejected}
    assert rejected == want and sum(want.values()) == len(stragglers)
    assert mon.resets == 1


def test_reset_before_any_data_and_twice():
    cfg = config_for("finned_missile")
    mon = Monitor(cfg)
    a = mon.reset(0.0)
    assert (a.level, a.reason) == (Level.STALE, "reset")
    assert "0 samples cleared" in a.message and "forecast" not in a.message
    b = mon.reset(2.5)
    assert b.t == 2.5 and mon.resets == 2
    # Before the second reset's time: rejected; from it on: taken.
    assert mon.push(Sample(2.0, Signal.VELOCITY, 900.0)) == []
    assert mon.push(Sample(2.5, Signal.VELOCITY, 900.0)) == []
    st = mon.input_status(2.5)["velocity"]
    assert st.rejected == {"before_reset": 1} and st.accepted == 1


def test_reset_then_silence_is_stale_as_on_a_fresh_start(flight):
    """After a reset with no new data the clock-driven ticks say which input is missing,
    exactly as a fresh monitor polled from the same time does."""
    cfg, clean = flight
    mon = Monitor(cfg)
    feed(mon, [s for s in clean if s.t < T_RESET])
    mon.reset(T_RESET)
    fresh = Monitor(cfg)
    for now in (T_RESET, T_RESET + 0.5 * cfg.stale_timeout_s, T_RESET + 3.0 * cfg.stale_timeout_s):
        got, want = mon.advance(now), fresh.advance(now)
        assert [key(x) for x in got] == [key(x) for x in want]
    assert got and got[-1].reason == "stale_input"


@pytest.mark.parametrize("polls", [0, 1, 3])
def test_a_poll_between_a_reset_and_the_first_inputs_does_not_add_a_tick(flight, polls):
    """The node polls ``advance(now)`` at 50 Hz; after a reset at a time between two ticks (the
    managed node's activation, a ``~/reset``) a poll may come before the new flight's first
    inputs. No tick falls before the reset's time: the ticks are those of a monitor whose
    first inputs came before any poll (a poll that started them at the clock's tick before the
    reset gave the live node one STALE tick more than the replay of the same inputs: found by
    the lifecycle test under load)."""
    cfg, clean = flight
    after = [s for s in clean if s.t >= T_RESET + 0.033]
    rate = cfg.rate_hz
    t_reset = after[0].t - 1e-3  # the reset, then the first inputs a millisecond later
    assert math.floor(t_reset * rate) < math.ceil(t_reset * rate)  # not on the tick grid

    def run(polls: int) -> list[Assessment]:
        mon = Monitor(cfg)
        feed(mon, [s for s in clean if s.t < T_RESET])
        mon.reset(t_reset)
        out: list[Assessment] = []
        for i in range(polls):
            out += mon.advance(t_reset + 2e-4 * i)
        return out + feed(mon, after)

    want = run(0)
    assert len(want) > 50 and want[0].t >= t_reset
    assert [key(x) for x in run(polls)] == [key(x) for x in want]


@pytest.mark.parametrize("t", [math.nan, -1.0, math.inf, "soon"])
def test_reset_time_must_be_a_stamp(t):
    mon = Monitor(config_for("finned_missile"))
    with pytest.raises(ValueError, match="reset time"):
        mon.reset(t)  # type: ignore[arg-type]
    assert mon.resets == 0
