"""The tolerance band against flights of vehicles drawn from the tolerances (sim/validate_band).

A few seeds of the descent (reentry_probe) and the ascent (coasting_ascent, flown with g = 0:
gravity's own shift of the ascent's last zero is beyond the coefficients, see the module doc of
validate_band) through the nonlinear simulation and the monitor. The band is a 5-95 % interval,
so 90 % of true vehicles fall in it when the theory is exact; the theory's own error (the
nonlinear terms at |alpha| ~ 0.1 rad move the ascent's last zero by about -0.4 km) costs a few
per cent. The assertion: the number of covered flights is above the 1 % point of a binomial
with p = 0.80 (so a band calibrated as the 50-seed runs measure, 82-88 %, fails it with a
probability below 1 %; a band of half its width, ~55 % coverage, passes with a probability below
1e-3). The band's calibration itself (the true vehicle's own critical altitude in the band) is
held to the same bound with p = 0.85.

Gravity's shift itself (docs/equations.md §5.1) is checked on one well-damped draw: the trim
flight against Eq 4 with the gravity forcing, and the split of alpha into oscillation and trim
against the simulated last zero.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.stats import binom

from pitchstab_ros.physics.coefficients import b_coefficient, c_coefficient
from pitchstab_ros.sim.dynamics import G0
from pitchstab_ros.sim.scenario import load_scenario
from pitchstab_ros.sim.validate import main
from pitchstab_ros.sim.validate_band import (
    DEFAULT_TOLERANCES,
    band_flight,
    band_summary,
    flown_scenario,
    trim_split,
    trim_twin,
    true_vehicle,
)

pytestmark = pytest.mark.slow  # more than a few seconds: scheduled early (conftest)

DESCENT_SEEDS = range(8)
ASCENT_SEEDS = range(14)


def _bound(n: int, p: float) -> int:
    """The 1 % point of Binomial(n, p): fewer covered flights than this has probability < 1 %."""
    return int(binom.ppf(0.01, n, p))


def test_the_nominal_vehicle_flies_the_scenario_unchanged():
    for name in ("coasting_ascent", "reentry_probe"):
        sc = load_scenario(name)
        fl = flown_scenario(sc, sc.vehicle)
        assert fl.vehicle == sc.vehicle
        assert math.isclose(fl.initial.alpha0, sc.initial.alpha0, rel_tol=1e-9)
        if sc.initial.alpha_dot0 is not None:
            assert math.isclose(fl.initial.alpha_dot0, sc.initial.alpha_dot0, rel_tol=1e-9)
    sc = load_scenario("coasting_ascent")
    v = true_vehicle(sc.vehicle, DEFAULT_TOLERANCES, 3)
    assert v != sc.vehicle and v.mass == sc.vehicle.mass
    moved = flown_scenario(sc, v, gravity=False)
    assert moved.initial.alpha0 != sc.initial.alpha0  # on the drawn vehicle's Y0 branch
    assert moved.model.gravity is False and moved.vehicle == v


def test_band_covers_the_true_onset():
    flights = [band_flight("reentry_probe", s, DEFAULT_TOLERANCES) for s in DESCENT_SEEDS]
    flights += [
        band_flight("coasting_ascent", s, DEFAULT_TOLERANCES, gravity=False) for s in ASCENT_SEEDS
    ]
    with_onset = [f for f in flights if f.truth_event in ("envelope_turn", "stops_oscillating")]
    assert len(with_onset) >= len(flights) - 2
    covered = sum(f.covered for f in with_onset)
    assert covered >= _bound(len(with_onset), 0.80), [
        (f.name, f.seed, f.truth_altitude, f.low, f.high) for f in with_onset if not f.covered
    ]
    assert sum(f.theory_covered for f in flights) >= _bound(len(flights), 0.85)
    for f in with_onset:
        assert f.low < f.nominal < f.high
        assert 1000.0 < f.width < 6000.0  # the ±10 % / ±50 % tolerances: km-wide bands
    s = band_summary(with_onset[: len(DESCENT_SEEDS)])
    assert s.name == "reentry_probe" and s.covered == sum(f.covered for f in with_onset[:8])
    assert s.oscillations == 0  # the descent has no split (its onset is the envelope's turn)
    for f in flights[len(DESCENT_SEEDS) :]:  # g = 0: no trim, the split is the truth
        if f.truth_event == "stops_oscillating":
            assert f.oscillation == f.truth_altitude == f.trim_model


def test_cli_prints_the_band_table(capsys):
    assert main(["--band", "1", "coasting_ascent", "--param", "vehicle.tolerance.Cm_q=0.3"]) == 0
    out = capsys.readouterr().out
    assert "coasting_ascent" in out and "coverage" in out and "Cm_q 0.3" in out
    with pytest.raises(SystemExit) as e:
        main(["--band", "0"])
    assert e.value.code == 2


# A well-damped draw (C_mq 1.75 x nominal): its oscillation is small at the critical altitude, so
# gravity's trim moves the last zero of alpha by kilometres (docs/equations.md §5.1).
DAMPED_SEED = 6


def test_the_trim_twin_is_the_gravity_forced_response_of_eq4():
    """The twin's alpha against Eq 4 driven by the gravity forcing of §5.1, integrated here from
    rest along the twin's own state (b, c of Eqs 5-6 from the physics core)."""
    sc = load_scenario("coasting_ascent")
    veh = true_vehicle(sc.vehicle, DEFAULT_TOLERANCES, DAMPED_SEED)
    twin = trim_twin(flown_scenario(sc, veh))
    assert twin.initial.alpha0 == 0.0 and twin.initial.alpha_dot0 == 0.0
    traj = twin.simulate()
    t = np.linspace(0.0, traj.t_end, 8001)
    s = traj.sample(t)
    b = np.asarray(b_coefficient(veh, s.V, s.rho, s.T))  # Eq 5
    c = np.asarray(c_coefficient(veh, s.V, s.rho, s.T, s.V_dot, s.rho_dot, s.T_dot))  # Eq 6
    L = veh.reference_length
    mu = s.rho * veh.reference_area * L / (2.0 * veh.mass)  # Eq 7
    sigma = veh.mass * L * L / veh.pitch_inertia
    w = G0 * np.cos(s.theta) / s.V  # the path's gravity turn rate g cos θ / V
    w_dot = -G0 * (np.sin(s.theta) * s.theta_dot / s.V + np.cos(s.theta) * s.V_dot / s.V**2)
    f = w_dot - (s.V / L) * mu * sigma * veh.Cm_q * w  # §5.1

    def rhs(x: float, u: np.ndarray) -> list[float]:
        bi, ci, fi = (float(np.interp(x, t, a)) for a in (b, c, f))
        return [u[1], fi - bi * u[1] - ci * u[0]]

    sol = solve_ivp(rhs, (0.0, t[-1]), [0.0, 0.0], t_eval=t, rtol=1e-10, atol=1e-13)
    assert sol.success
    peak = float(np.max(np.abs(s.alpha)))
    assert peak > 0.01  # the trim is not negligible (rad)
    assert float(np.max(np.abs(sol.y[0] - s.alpha))) < 1e-5 * peak
    still = trim_twin(flown_scenario(sc, veh, gravity=False)).simulate()
    assert float(np.max(np.abs(still.sample(t[t < still.t_end]).alpha))) == 0.0


def test_the_trim_split_explains_the_ascent_last_zero():
    """With gravity the last zero of alpha of the damped draw is kilometres above where its
    oscillation stops (which is within the theory's straight-path error, under 1 km, of the
    true vehicle's Eq 17); the first-order model of the split puts it within 200 m of the
    simulated one."""
    f = band_flight("coasting_ascent", DAMPED_SEED, DEFAULT_TOLERANCES)
    assert f.truth_event == "stops_oscillating"
    assert not f.covered and f.truth_altitude > f.high  # the miss of the band
    assert abs(f.oscillation - f.theory) < 1000.0 < f.truth_altitude - f.theory - 1000.0
    assert f.truth_altitude - f.oscillation > 2000.0
    assert abs(f.trim_model - f.truth_altitude) < 200.0
    sc = load_scenario("coasting_ascent")
    split = trim_split(
        flown_scenario(sc, true_vehicle(sc.vehicle, DEFAULT_TOLERANCES, DAMPED_SEED))
    )
    assert split.trim > 0.0 > split.slope_oscillation  # the trim delays the zero: upwards
    assert split.oscillation_altitude == f.oscillation
    s = band_summary([f])
    assert s.oscillations == 1 and s.oscillation_covered == int(f.oscillation_covered)
    assert s.median_trim_shift == f.truth_altitude - f.oscillation
