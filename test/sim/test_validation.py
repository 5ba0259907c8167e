"""Validation against the truth: the monitor on each scenario's noisy sensors vs the true α.

Every scenario of ``config/scenarios/`` is flown by the nonlinear simulation (Eqs 1-3, with
gravity unless the scenario says otherwise), its sensors sampled with their seeded noise and fed
to the monitor as the node and the replay configure it (``config/pitchstab.yaml`` + the vehicle
file); :func:`pitchstab_ros.sim.validate.validate_scenario` then measures the verdicts against the
true α (see its module docstring for how the envelope turn and the last zero are found). The
expected values are the truth of the simulation; only the tolerances below are chosen, and each
says why. ``python -m pitchstab_ros.sim.validate`` prints the measured values.
"""

from __future__ import annotations

import functools
import math

import pytest

from pitchstab_ros.sim.scenario import load_scenario, scenario_names
from pitchstab_ros.sim.validate import ValidationResult, main, validate_scenario

pytestmark = pytest.mark.slow  # more than a few seconds: scheduled early (conftest)

# What each shipped scenario is for (issue 4). A new scenario must be put in one of these.
DESCENT = "reentry_probe"  # through the envelope-growth altitude (§5, Sonin root X*)
ASCENT = "coasting_ascent"  # through the ascent critical altitude (Eq 17)
DAMPED = ("slender_reentry", "constant_acceleration", "constant_speed")
UNSTABLE = "unstable_body"  # C_m_alpha > 0

# -- tolerances --------------------------------------------------------------------------------
# The monitor's forecast is the straight-path theory (§3, §5) at the path angle it estimates
# (asin(ẏ/V)). On the real, gravity-curved path the envelope against altitude shifts by 0.1-6 %
# (docs/equations.md §11). At the first WARN the probe is still at its entry angle (-20.6 deg) while
# gravity steepens its path to -23 deg by the turn, so the forecast is high; measured over
# seeds 0-19: +0.5 to +1.5 km (+1.6 to +4.7 %), seed 7: +1.38 km (+4.4 %). Gravity-free
# (g = 0), the same flight gives -0.2 to +0.5 km. A factor or sign error in X* (2k1 for 4k1:
# +ln 2/β = 4.9 km; the ascent form: 104 km) fails it.
DESCENT_FORECAST_AT_WARN_REL = 0.06
# When the probe reaches the true turn the forecast is made with the path angle of then, so
# the straight-path error is only what the path does over the last cycles. What is left: the
# scale-height fit (about ±0.5 % of 1/β, ±0.15 km), the turn's resolution on the peak sequence
# (the envelope is flat to 0.1 % over ±2 half cycles, ±0.4 s at 0.8 km/s) and the filters.
# Measured over seeds 0-19: +0.10 to +0.26 km (seed 7: +0.17 km).
DESCENT_FORECAST_AT_TURN_M = 750.0
# The shipped coasting ascent starts on the exact Y0 branch (Eq 10 integrated down from
# z = 0.05, sim.analysis.y0_branch_initial_state): its last zero is Eq 17's altitude to 4 m in the
# linear gravity-free limit; gravity (+0.25 km), the nonlinear terms at |α| ~ 0.1 rad
# (-0.37 km) and the monitor's noise remain. Measured over seeds 0-7: -0.08 to +0.38 km at the
# first WARN, +0.20 to +0.37 km at the last zero. Starting on Allen's E*Y0 instead (not a
# solution of Eq 10 when k3 != k1^2) puts the last zero 1.55 km high and fails it; so do Eq 17
# with (2/j)^2 replaced by 1 (-12.7 km), the first zero of J0 for j, or the descent root X*.
ASCENT_EXACT_BRANCH_M = 750.0
# WARN lead before the true event. The probe warns when the forecast altitude is less than
# warn_time_s = 30 s ahead; the forecast is close to the truth, so the lead is about 30 s
# (measured over seeds 0-19: 29.9 to 30.5 s; seed 7: 29.9 s). 20 s leaves the forecast error
# of DESCENT_FORECAST_AT_WARN_REL at the sink rate (~2 km at 0.4 km/s = 5 s) and the fit noise.
MIN_LEAD_DESCENT_S = 20.0
# The ascent starts only 19.9 s below its last zero: WARN comes on the first assessed tick
# (t = 0.5 s), lead 19.4 s in every seed. 10 s: at least half the flight before α stops.
MIN_LEAD_ASCENT_S = 10.0
# ERROR (envelope growing, c' + 2bc < 0 debounced 0.5 s) against the true turn of the probe:
# measured +0.4 to +0.8 s over seeds 0-19. The true turn is only sharp to about ±0.5 s (the
# envelope is within 0.1 % of its minimum from 37.9 s to 38.9 s); earlier than 1.5 s before it
# the envelope still shrinks (a false alarm), later than 2 s after it is a late detection.
ERROR_AT_TURN_WINDOW_S = (-1.5, 2.0)
# The statically unstable body: ERROR on the first assessed tick (measured: 0 ticks after the
# warm-up of half a filter window, t = 0.5 s, every seed); at most one tick later, and within
# 1 s of the start.
UNSTABLE_MAX_TICKS_AFTER_WARMUP = 1
UNSTABLE_MAX_ERROR_T_S = 1.0
# "No ERROR" only means something if the monitor assessed the flight: at least this fraction of
# the ticks must be real verdicts (not STALE). Measured: all but the 5 warm-up ticks (>= 96 %).
MIN_ASSESSED_FRACTION = 0.95
# The probe's true envelope must really grow below the turn for the comparison to mean anything
# (measured: x 2.58).
MIN_TRUE_GROWTH = 1.5
# Noise seeds checked besides each scenario's own (the one of its bag).
EXTRA_SEEDS = (1, 2)


@functools.cache
def _validated(name: str, seed: int | None = None) -> ValidationResult:
    return validate_scenario(name, seed=seed)


def _seeds(name: str) -> list[int]:
    return [load_scenario(name).seed, *EXTRA_SEEDS]


def _stale_ticks(r: ValidationResult) -> int:
    return sum(n for k, n in r.verdicts.items() if k.startswith("STALE"))


def test_every_shipped_scenario_has_a_validation():
    assert set(scenario_names()) == {DESCENT, ASCENT, UNSTABLE, *DAMPED}


@pytest.mark.parametrize(
    ("name", "event"),
    [
        (DESCENT, "envelope_turn"),
        (ASCENT, "stops_oscillating"),
        (UNSTABLE, "diverges"),
        *((n, "none") for n in DAMPED),
    ],
)
def test_the_truth_shows_what_the_scenario_is_for(name, event):
    r = _validated(name)
    assert r.truth_event == event, f"{name}: true alpha {r.truth_event}, expected {event}"
    if event == "envelope_turn":
        assert r.envelope_growth > MIN_TRUE_GROWTH, f"{name}: grows x{r.envelope_growth:.2f}"


@pytest.mark.parametrize("seed", _seeds(DESCENT))
def test_descent_forecast_at_first_warn_is_where_the_true_envelope_turns(seed):
    r = _validated(DESCENT, seed)
    err = r.forecast_error_at_first_warn
    assert math.isfinite(err), f"no forecast at the first WARN (t = {r.first_warn_t})"
    assert abs(err) <= DESCENT_FORECAST_AT_WARN_REL * r.truth_altitude, (
        f"forecast {r.forecast_at_first_warn:.0f} m at the first WARN (t = "
        f"{r.first_warn_t:.1f} s), true turn {r.truth_altitude:.0f} m: {err:+.0f} m"
    )


@pytest.mark.parametrize("seed", _seeds(DESCENT))
def test_descent_forecast_when_reaching_the_turn(seed):
    r = _validated(DESCENT, seed)
    err = r.forecast_error_at_truth
    assert abs(err) <= DESCENT_FORECAST_AT_TURN_M, (
        f"forecast {r.forecast_at_truth:.0f} m at the true turn {r.truth_altitude:.0f} m "
        f"(t = {r.truth_t:.1f} s): {err:+.0f} m"
    )


@pytest.mark.parametrize("seed", _seeds(ASCENT))
def test_ascent_forecast_is_where_alpha_stops_oscillating(seed):
    r = _validated(ASCENT, seed)
    assert r.truth_event == "stops_oscillating"
    for label, fc in (("first WARN", r.forecast_at_first_warn), ("last zero", r.forecast_at_truth)):
        err = fc - r.truth_altitude
        assert abs(err) <= ASCENT_EXACT_BRANCH_M, (
            f"forecast {fc:.0f} m at the {label}, true last zero {r.truth_altitude:.0f} m: "
            f"{err:+.0f} m"
        )


@pytest.mark.parametrize(
    ("name", "seed", "min_lead"),
    [(DESCENT, s, MIN_LEAD_DESCENT_S) for s in _seeds(DESCENT)]
    + [(ASCENT, s, MIN_LEAD_ASCENT_S) for s in _seeds(ASCENT)],
)
def test_warn_comes_before_the_true_growth(name, seed, min_lead):
    r = _validated(name, seed)
    assert r.first_warn_reason == "critical_altitude_ahead"
    assert r.warn_lead_s >= min_lead, (
        f"{name}: first WARN at t = {r.first_warn_t:.1f} s, true {r.truth_event} at "
        f"t = {r.truth_t:.1f} s: lead {r.warn_lead_s:.1f} s < {min_lead} s"
    )
    # Nothing worse than WARN before the true event in the descent (the envelope still shrinks).
    if name == DESCENT:
        assert r.first_error_t > r.first_warn_t


@pytest.mark.parametrize("seed", _seeds(DESCENT))
def test_descent_error_comes_when_the_true_envelope_turns(seed):
    r = _validated(DESCENT, seed)
    assert r.first_error_reason == "envelope_growing"
    lo, hi = ERROR_AT_TURN_WINDOW_S
    dt = r.first_error_t - r.truth_t
    assert lo <= dt <= hi, (
        f"first ERROR at t = {r.first_error_t:.1f} s, true turn at t = {r.truth_t:.1f} s: "
        f"{dt:+.1f} s"
    )


@pytest.mark.parametrize("name", DAMPED)
def test_no_error_in_the_damped_scenarios(name):
    r = _validated(name)
    assessed = r.ticks - _stale_ticks(r)
    assert assessed >= MIN_ASSESSED_FRACTION * r.ticks, f"{name}: {r.verdicts}"
    assert r.error_ticks == 0, (
        f"{name}: first ERROR at t = {r.first_error_t:.1f} s ({r.first_error_reason}); {r.verdicts}"
    )


@pytest.mark.parametrize("name", DAMPED)
def test_no_false_warning_in_the_damped_scenarios(name):
    r = _validated(name)  # bags/README.md: "No WARN, no ERROR"
    assert r.warn_ticks == 0, (
        f"{name}: first WARN at t = {r.first_warn_t:.1f} s ({r.first_warn_reason}); {r.verdicts}"
    )


@pytest.mark.parametrize("seed", _seeds(UNSTABLE))
def test_error_at_once_for_the_statically_unstable_body(seed):
    r = _validated(UNSTABLE, seed)
    assert r.first_error_reason == "statically_unstable"
    assert 0 <= r.error_ticks_after_warmup <= UNSTABLE_MAX_TICKS_AFTER_WARMUP, (
        f"first ERROR {r.error_ticks_after_warmup} ticks after the first assessed one "
        f"(t = {r.first_assessed_t:.1f} s)"
    )
    assert r.first_error_t <= UNSTABLE_MAX_ERROR_T_S
    # ... and it stays ERROR to the end of the flight.
    assert r.error_ticks == r.ticks - r.error_ticks_after_warmup - _stale_ticks(r)


def test_main_prints_the_table(capsys):
    assert main([UNSTABLE]) == 0
    out = capsys.readouterr().out
    assert UNSTABLE in out
    assert "diverges" in out
    assert "statically_unstable" in out


def test_main_prints_the_identification_table(capsys):
    """``--identification N``: the identification's table of validate_identification, for the
    scenarios given (every wrong file caught on constant_speed, the right one not)."""
    assert main(["constant_speed", "--identification", "1"]) == 0
    rows = [ln.split() for ln in capsys.readouterr().out.splitlines()]
    table = {" ".join(r[1:3]): r for r in rows if r and r[0] == "constant_speed"}
    assert {"Cm_q x0.3", "Cm_q x3", "Cm_alpha x1.3", "Cm_alpha x0.7"} <= set(table), table
    for case in ("Cm_q x0.3", "Cm_alpha x1.3"):
        assert table[case][4] == "1/1", table[case]  # mismatch raised on the one seed
    with pytest.raises(SystemExit) as e:
        main(["--identification", "0"])
    assert e.value.code == 2
    with pytest.raises(SystemExit) as e:  # options it would ignore are refused, not dropped
        main(["--identification", "1", "--param", "warnings.hold_s=0.0"])
    assert e.value.code == 2
