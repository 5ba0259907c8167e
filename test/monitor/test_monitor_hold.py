"""The hysteresis of the warning level (warnings.hold_s): a raise is immediate, a level comes down
only after its cause has been clear, by its margin, for hold_s; no flicker on the demo flight."""

from __future__ import annotations

import itertools
import math

import pytest

from pitchstab_ros.monitor import Level, Monitor, Regime, Sample, Signal, config_from_parameters
from pitchstab_ros.monitor.verdict import Conditions, GrowthDebounce, LevelHold

NAN = math.nan
CFG = config_from_parameters({})  # hold_s 2.0, hysteresis 1.5, warn_damping_ratio 0.02


def cond(growing=False, zeta=0.5, ratio=1.0, c=1.0, t_crit=NAN, t_unstable=NAN):
    return Conditions(
        Regime.GENERAL, 5000.0, growing, c, zeta, zeta, ratio, NAN, t_crit, t_unstable
    )


def run(hold, cfg, seq):
    """seq: (t, Conditions) in time order -> [(t, level, reason, held)]."""
    out = []
    for t, x in seq:
        level, reason, message, held = hold.update(t, cfg, x)
        assert message and (("Held at" in message) == held)
        out.append((t, level, reason, held))
    return out


def ticks(t0, t1, rate=10.0):
    return [k / rate for k in range(round(t0 * rate), round(t1 * rate))]


def changes(levels):
    return sum(1 for a, b in itertools.pairwise(levels) if a != b)


def test_defaults_and_validation():
    assert CFG.hold_s == 2.0
    assert config_from_parameters({"warnings.hold_s": 0}).hold_s == 0.0
    with pytest.raises(ValueError, match=r"warnings\.hold_s"):
        config_from_parameters({"warnings.hold_s": -1.0})


def test_the_level_comes_down_after_hold_s_not_before():
    seq = [(t, cond(growing=True, zeta=-0.01)) for t in ticks(0.0, 1.0)]
    seq += [(t, cond(zeta=0.5)) for t in ticks(1.0, 5.0)]  # clear by far from t = 1.0
    out = run(LevelHold(), CFG, seq)
    for t, level, reason, held in out:
        if t < 1.0:
            assert (level, reason, held) == (Level.ERROR, "envelope_growing", False), t
        elif t < 3.0 - 1e-9:  # clear for less than hold_s
            assert (level, reason, held) == (Level.ERROR, "envelope_growing", True), t
        else:
            assert (level, reason, held) == (Level.OK, "ok", False), t


@pytest.mark.parametrize("hold_s", [0.5, 2.0, 7.3])
def test_the_hold_is_hold_s_long(hold_s):
    cfg = config_from_parameters({"warnings.hold_s": hold_s})
    seq = [(t, cond(ratio=10.0)) for t in ticks(0.0, 2.0)]
    seq += [(t, cond()) for t in ticks(2.0, 20.0)]
    out = run(LevelHold(), cfg, seq)
    down = next(t for t, level, _r, _h in out if level is Level.OK)
    assert down == pytest.approx(2.0 + math.ceil(hold_s * 10.0 - 1e-9) / 10.0)


def test_a_raise_is_immediate_also_while_a_level_is_held():
    hold = LevelHold()
    seq = [(t, cond(zeta=0.01)) for t in ticks(0.0, 1.0)]  # WARN low_damping
    seq += [(t, cond(zeta=0.5)) for t in ticks(1.0, 2.0)]  # clearing, WARN held
    seq += [(2.0, cond(growing=True, zeta=-0.01))]  # ERROR on this very tick
    seq += [(t, cond(zeta=0.5)) for t in ticks(2.1, 3.0)]
    seq += [(3.0, cond(ratio=100.0))]  # ERROR again (another reason) while ERROR is held
    out = run(hold, CFG, seq)
    assert out[0][1:] == (Level.WARN, "low_damping", False)
    assert all(o[1] is Level.WARN and o[3] for o in out if 1.0 <= o[0] < 2.0)
    at2 = next(o for o in out if o[0] == 2.0)
    assert at2[1:] == (Level.ERROR, "envelope_growing", False)
    assert out[-1][1:] == (Level.ERROR, "envelope_forecast_high", False)


def test_a_cause_clear_without_its_margin_keeps_the_level():
    """Growth (ζ_eff < 0) is clear only above δ = (h − 1)·warn_damping_ratio = 0.01; low damping
    only above warn_damping_ratio·h = 0.03; ratios only below threshold / h."""
    seq = [(t, cond(growing=True, zeta=-0.01)) for t in ticks(0.0, 1.0)]
    seq += [(t, cond(zeta=0.008)) for t in ticks(1.0, 11.0)]  # WARN by the set test, not clear
    seq += [(t, cond(zeta=0.025)) for t in ticks(11.0, 21.0)]  # ERROR clear; WARN not by 0.03
    seq += [(t, cond(zeta=0.04)) for t in ticks(21.0, 30.0)]  # clear
    out = dict((t, (lv, r, h)) for t, lv, r, h in run(LevelHold(), CFG, seq))
    assert all(out[t][0] is Level.ERROR for t in ticks(1.0, 13.0))
    assert out[12.9] == (Level.ERROR, "envelope_growing", True)
    assert out[13.0] == (Level.WARN, "low_damping", True)  # 2 s after 11.0: down one level
    assert all(out[t] == (Level.WARN, "low_damping", True) for t in ticks(13.0, 23.0))
    assert out[23.0] == (Level.OK, "marginal_damping", False)
    # Ratios: 4 is below error_ratio 5 but above 5/1.5: ERROR stays; 3 lets it come down.
    seq = [(t, cond(ratio=8.0)) for t in ticks(0.0, 1.0)]
    seq += [(t, cond(ratio=4.0)) for t in ticks(1.0, 10.0)]
    seq += [(t, cond(ratio=3.0)) for t in ticks(10.0, 13.0)]
    out = dict((t, (lv, r, h)) for t, lv, r, h in run(LevelHold(), CFG, seq))
    assert all(out[t] == (Level.ERROR, "envelope_forecast_high", True) for t in ticks(1.0, 12.0))
    assert out[12.0] == (Level.WARN, "envelope_forecast_rising", False)
    # The critical altitude: WARN until it is more than warn_time_s·h = 45 s ahead, for hold_s.
    seq = [(0.0, cond(t_crit=20.0)), (0.1, cond(t_crit=40.0)), (0.2, cond(t_crit=50.0))]
    seq += [(t, cond(t_crit=50.0)) for t in ticks(0.3, 3.0)]
    out = run(LevelHold(), CFG, seq)
    assert [o[1] for o in out[:2]] == [Level.WARN, Level.WARN] and out[1][3]
    assert next(o[0] for o in out if o[1] is Level.OK) == pytest.approx(2.2)


def test_hovering_sonin_indicator_changes_the_level_at_most_once():
    """c' + 2bc hovering about zero (ζ_eff ±0.002, the sign flipping every 0.7 s) after a growth:
    one ERROR, not a flicker; with hold_s 0 the same conditions flicker (the test can fail)."""

    def levels(cfg):
        hold, growth = LevelHold(), GrowthDebounce()
        out = []
        for t in ticks(0.0, 30.0):
            zeta = -0.02 if t < 5.0 else (0.002 if int((t - 5.0) / 0.7) % 2 else -0.002)
            growing = growth.update(t, zeta < 0.0, cfg.debounce_s)
            out.append(hold.update(t, cfg, cond(growing=growing, zeta=zeta))[0])
        return out

    held = levels(CFG)
    assert changes(held) <= 1
    assert held[-1] is Level.ERROR
    assert changes(levels(config_from_parameters({"warnings.hold_s": 0.0}))) > 10


def test_hold_s_zero_follows_the_set_tests_tick_by_tick():
    cfg = config_from_parameters({"warnings.hold_s": 0.0})
    xs = [cond(ratio=8.0), cond(), cond(zeta=0.01), cond(), cond(growing=True, zeta=-0.1), cond()]
    out = run(LevelHold(), cfg, list(zip(ticks(0.0, 0.6), xs, strict=True)))
    assert [o[1] for o in out] == [Level.ERROR, Level.OK, Level.WARN, Level.OK, Level.ERROR,
                                   Level.OK]  # fmt: skip
    assert not any(o[3] for o in out)


def test_an_unassessed_tick_forgets_the_held_level():
    hold = LevelHold()
    hold.update(0.0, CFG, cond(ratio=8.0))
    assert hold.update(0.1, CFG, cond())[0] is Level.ERROR
    hold.clear()  # a STALE tick
    assert hold.update(0.2, CFG, cond())[:2] == (Level.OK, "ok")


# ---------------------------------------------------------------- in the monitor
def _level_flight(mon, t0, t1, out, rate=50.0):
    for k in range(round(t0 * rate), round(t1 * rate)):
        t = k / rate
        for sig, v in ((Signal.VELOCITY, 250.0), (Signal.ALTITUDE, 5000.0),
                       (Signal.DENSITY, 0.7), (Signal.THRUST, 3000.0)):  # fmt: skip
            out += mon.push(Sample(t, sig, v))


def test_monitor_holds_statically_unstable_for_hold_s_after_c_turns_positive():
    """A vehicle made statically unstable at 5 s (ERROR on the next tick) and stable again at
    10 s: ERROR stays, held, until the tick at 10 + hold_s, then OK."""
    stable = config_from_parameters({})
    unstable = config_from_parameters({"vehicle.Cm_alpha": 0.5})
    mon = Monitor(stable)
    out = []
    _level_flight(mon, 0.0, 5.0, out)
    mon.reconfigure(unstable)
    _level_flight(mon, 5.0, 10.0, out)
    mon.reconfigure(stable)
    _level_flight(mon, 10.0, 16.0, out)
    assert mon.internal_errors == 0
    by_t = {round(a.t, 6): a for a in out}
    assessed = [a for a in out if a.level is not Level.STALE]
    assert all(a.level is Level.OK for a in assessed if a.t < 4.95)
    # The ticks up to 5.0 were complete before the reconfiguration (samples stamped 4.98).
    first_err = next(a for a in out if a.level is Level.ERROR)
    assert first_err.reason == "statically_unstable" and not first_err.level_held
    assert 4.95 < first_err.t <= 5.05
    for a in out:
        if first_err.t <= a.t < 9.95:
            assert (a.level, a.reason, a.level_held) == (Level.ERROR, "statically_unstable", False)
    # c > 0 again from the first tick computed after 10 s.
    t_clear = next(a.t for a in out if a.t > 9.9 and a.c > 0.0)
    for a in out:
        if t_clear <= a.t < t_clear + CFG.hold_s - 1e-9:
            assert (a.level, a.reason, a.level_held) == (Level.ERROR, "statically_unstable", True)
    down = by_t[round(t_clear + CFG.hold_s, 6)]
    assert down.level is Level.OK and not down.level_held


@pytest.mark.timeout(300)
def test_demo_flight_does_not_flicker_between_error_and_warn():
    """The demo's reentry_probe: c' + 2bc hovers about zero from 91 s on; the level used to go
    ERROR -> WARN -> ERROR -> WARN -> ERROR there. With the default hold_s it stays ERROR from the
    first ERROR on; the first WARN and ERROR (the lead times) are the same as without hold."""
    from pitchstab_ros.sim.validate import validate_scenario

    new = validate_scenario("reentry_probe", keep_assessments=True)
    old = validate_scenario("reentry_probe", keep_assessments=True,
                            overrides={"warnings.hold_s": 0.0})  # fmt: skip
    after = [a.level for a in new.assessments if a.t >= new.first_error_t]
    assert changes(after) == 0
    late = [a.level for a in new.assessments if a.t >= 85.0]
    assert changes(late) <= 1
    assert changes([a.level for a in old.assessments if a.t >= 85.0]) >= 3  # the flicker
    assert new.first_warn_t == old.first_warn_t and new.first_error_t == old.first_error_t
    assert new.level_changes < old.level_changes
