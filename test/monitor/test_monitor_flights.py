"""The monitor on synthetic telemetry of flights whose answer the physics core knows.

Truth: straight-path point-mass flights integrated with DOP853 (test/monitor/monitor_flights.py);
the core's b, c, critical altitudes at the true state; Eq 4 integrated along the true trajectory
for the envelope. Tolerances are stated at each assertion.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from monitor_flights import (
    LIGHT_DAMPED,
    RATES,
    config_for,
    constant_acceleration_flight,
    integrate_alpha,
    peaks,
    samples,
    straight_flight,
)

from pitchstab_ros import physics
from pitchstab_ros.monitor import (
    Level,
    Monitor,
    Regime,
    Sample,
    Signal,
    config_from_parameters,
)

BETA_TRUE = 1.0 / 7400.0  # not the 7000 m fallback: the monitor must fit it
FAST = {k: 100.0 for k in RATES}


def run(cfg, ss):
    mon = Monitor(cfg)
    out = []
    for s in ss:
        out.extend(mon.push(s))
    assert mon.internal_errors == 0
    return mon, out


def truth_bc(veh, fl):
    b = physics.b_coefficient(veh, fl.V, fl.rho, fl.T)
    c = physics.c_coefficient(veh, fl.V, fl.rho, fl.T, fl.V_dot, fl.rho_dot, fl.T_dot)
    return b, c, np.gradient(c, fl.t)


def idx(fl, t):
    i = int(np.argmin(np.abs(fl.t - t)))
    assert abs(fl.t[i] - t) < 1e-9
    return i


def assessed(out):
    return [a for a in out if a.level is not Level.STALE]


# ------------------------------------------------------------------ scenarios
@pytest.fixture(scope="module")
def ascent():
    """Finned missile after burnout, coasting up at 60 deg from 10 km at 1500 m/s."""
    cfg = config_for("finned_missile", **{"inputs.thrust.required": False})
    fl = straight_flight(cfg.vehicle, 1500.0, 10000.0, math.radians(60.0), 45.0, beta=BETA_TRUE)
    mon, out = run(cfg, samples(fl, signals=("velocity", "altitude", "density")))
    return cfg, fl, mon, out


@pytest.fixture(scope="module")
def probe():
    """High-drag entry probe descending at -45 deg from 60 km at 6 km/s (k1 > 0)."""
    cfg = config_for("reentry_probe", **{"inputs.filter_window_s": 0.2})
    fl = straight_flight(
        cfg.vehicle, 6000.0, 60000.0, math.radians(-45.0), 20.0, dt=0.001, beta=BETA_TRUE
    )
    mon, out = run(cfg, samples(fl, rates=FAST))
    return cfg, fl, mon, out


@pytest.fixture(scope="module")
def slender():
    """Slender cone descending at -60 deg from 50 km at 5 km/s (k1 < 0: stays damped)."""
    cfg = config_for("slender_reentry", **{"inputs.filter_window_s": 0.3})
    fl = straight_flight(
        cfg.vehicle, 5000.0, 50000.0, math.radians(-60.0), 11.0, dt=0.001, beta=BETA_TRUE
    )
    mon, out = run(cfg, samples(fl, rates=FAST))
    return cfg, fl, mon, out


@pytest.fixture(scope="module")
def accel():
    """Lightly damped missile in level flight at 3 km, 300 m/s + 20 m/s^2 (Eq 8 thrust)."""
    cfg = config_from_parameters(LIGHT_DAMPED)
    fl = constant_acceleration_flight(cfg.vehicle, 300.0, 20.0, 3000.0, 12.0)
    mon, out = run(cfg, samples(fl))
    return cfg, fl, mon, out


# ------------------------------------------------------------------ coefficients = core
@pytest.mark.parametrize(
    ("scenario", "tol_bc"),
    [("ascent", 5e-4), ("probe", 2e-5), ("slender", 2e-5), ("accel", 1e-10)],
)
def test_b_c_equal_the_core_without_noise(request, scenario, tol_bc):
    """Exact inputs: b, c within tol_bc relative (the quadratic filter is exact for the
    constant-acceleration flight; elsewhere the cubic term over the window is the residue)."""
    cfg, fl, _mon, out = request.getfixturevalue(scenario)
    b, c, _c_dot = truth_bc(cfg.vehicle, fl)
    got = assessed(out)
    assert len(got) > 0.9 * len(out)
    for a in got:
        i = idx(fl, a.t)
        assert a.b == pytest.approx(b[i], rel=tol_bc)
        assert a.c == pytest.approx(c[i], rel=tol_bc)
        assert a.mu == pytest.approx(float(cfg.vehicle.mu(fl.rho[i])), rel=tol_bc)
        assert a.sonin_indicator == pytest.approx(a.c_dot + 2 * a.b * a.c)
        assert a.natural_frequency == pytest.approx(math.sqrt(a.c))
        assert a.damping_ratio == pytest.approx(a.b / (2 * math.sqrt(a.c)))
        assert a.envelope_rate == pytest.approx(a.sonin_indicator / (4 * a.c))
        assert a.effective_damping_ratio == pytest.approx(a.envelope_rate / math.sqrt(a.c))


@pytest.mark.parametrize("scenario", ["ascent", "probe", "slender", "accel"])
def test_c_dot_matches_finite_differences_of_the_true_c(request, scenario):
    """ċ (Eq 6 differentiated along the quadratic fits) against np.gradient of the core's c(t)
    on the 1-2 ms truth grid: within 0.5 % (+ 1e-3 of max |ċ|, for the zero crossings)."""
    cfg, fl, _mon, out = request.getfixturevalue(scenario)
    _b, _c, c_dot = truth_bc(cfg.vehicle, fl)
    scale = float(np.max(np.abs(c_dot)))
    for a in assessed(out):
        want = c_dot[idx(fl, a.t)]
        assert abs(a.c_dot - want) <= 5e-3 * abs(want) + 1e-3 * scale


def test_b_c_with_noise_within_stated_tolerance():
    """Noise: V 0.5 m/s, altitude 3 m, density 0.3 % (50 Hz, 1 s window). b within 1 %,
    c within 2 %, over the ascent's first 25 s (where c is not vanishingly small)."""
    cfg = config_for("finned_missile", **{"inputs.thrust.required": False})
    fl = straight_flight(cfg.vehicle, 1500.0, 10000.0, math.radians(60.0), 25.0, beta=BETA_TRUE)
    ss = samples(
        fl,
        noise={"velocity": 0.5, "altitude": 3.0},
        rel_noise={"density": 3e-3},
        signals=("velocity", "altitude", "density"),
        seed=42,
    )
    _mon, out = run(cfg, ss)
    b, c, _ = truth_bc(cfg.vehicle, fl)
    eb = [abs(a.b / b[idx(fl, a.t)] - 1) for a in assessed(out)]
    ec = [abs(a.c / c[idx(fl, a.t)] - 1) for a in assessed(out)]
    assert max(eb) < 0.01, max(eb)
    assert max(ec) < 0.02, max(ec)


# ------------------------------------------------------------------ regimes
def test_regimes(ascent, probe, slender, accel):
    for fx, want in (
        (ascent, Regime.COASTING_ASCENT),
        (probe, Regime.COASTING_DESCENT),
        (slender, Regime.COASTING_DESCENT),
        (accel, Regime.CONSTANT_ACCELERATION),
    ):
        got = {a.regime for a in assessed(fx[3])}
        assert got == {want}
    for a in assessed(accel[3]):
        assert math.isnan(a.k1) and math.isnan(a.critical_altitude_m)


def test_powered_climb_is_general_and_its_envelope_follows_eq4():
    """Constant thrust 3x drag, climbing at 30 deg: GENERAL; the Liouville/WKB envelope along
    the extrapolated trajectory matches the integrated Eq 4 peaks within 3 % over 3 s."""
    cfg = config_from_parameters({**LIGHT_DAMPED, "forecast.horizon_s": 3.0})
    veh = cfg.vehicle
    gam = math.radians(30.0)
    fl = straight_flight(veh, 400.0, 2000.0, gam, 6.0, thrust=2500.0)
    _mon, out = run(cfg, samples(fl))
    assert {a.regime for a in assessed(out)} == {Regime.GENERAL}
    a = next(a for a in out if abs(a.t - 4.0) < 1e-9)
    i = idx(fl, a.t)
    t, al = integrate_alpha(veh, a.t, fl.V[i], fl.y[i], gam, 3.0, thrust=2500.0)
    tp, ap = peaks(t, al)
    pred = np.interp(tp - a.t, a.envelope_time, a.envelope)
    ratio = (ap / ap[0]) / (pred / pred[0])
    assert np.max(np.abs(ratio - 1)) < 0.03, ratio


# ------------------------------------------------------------------ critical altitudes
def core_critical(veh, gamma0, beta=BETA_TRUE, rho0=1.225):
    k1, k2, k3, _ = physics.coasting_constants(veh, rho0, beta, gamma0)
    if gamma0 > 0:
        return (
            physics.critical_altitude_ascent(k1, k2, beta, "exact"),
            physics.critical_altitude_ascent(k1, k2, beta, "paper"),
            None,
        )
    return tuple(
        physics.critical_altitude_descent(k1, k2, k3, beta, m) for m in ("exact", "eq18", "allen")
    )


def converged(out, fl, window_m):
    """Assessments made once the vehicle has crossed a whole atmosphere-fit window."""
    y0 = fl.y[0]
    return [a for a in assessed(out) if abs(a.altitude - y0) > window_m]


def test_descent_critical_altitude_within_20_m(probe):
    cfg, fl, _mon, out = probe
    ye, y18, ya = core_critical(cfg.vehicle, math.radians(-45.0))
    got = converged(out, fl, cfg.fit_window_m)
    assert len(got) > 50
    for a in got:
        assert a.beta == pytest.approx(BETA_TRUE, rel=1e-3)
        assert a.critical_altitude_m == pytest.approx(ye, abs=20.0)
        assert a.critical_altitude_paper_m == pytest.approx(y18, abs=20.0)
        assert a.critical_altitude_allen_m == pytest.approx(ya, abs=20.0)
        assert a.k1 > 0


def test_ascent_critical_altitude_within_20_m(ascent):
    cfg, fl, _mon, out = ascent
    ye, yp, _ = core_critical(cfg.vehicle, math.radians(60.0))
    got = converged(out, fl, cfg.fit_window_m)
    assert len(got) > 100
    for a in got:
        assert a.critical_altitude_m == pytest.approx(ye, abs=20.0)
        assert a.critical_altitude_paper_m == pytest.approx(yp, abs=20.0)
        assert math.isnan(a.critical_altitude_allen_m)


def test_critical_altitude_with_noise_within_400_m():
    """Noise V 1 m/s, altitude 5 m, density 0.5 % at 100 Hz, descending at 4.2 km/s: the descent
    critical altitude within 400 m (rms about 60 m): the β error of the fit over the 5 km window,
    extrapolated 35 km down to y*, dominates."""
    cfg = config_for("reentry_probe", **{"inputs.filter_window_s": 0.3})
    fl = straight_flight(
        cfg.vehicle, 6000.0, 60000.0, math.radians(-45.0), 11.0, dt=0.001, beta=BETA_TRUE
    )
    ss = samples(
        fl, rates=FAST, noise={"velocity": 1.0, "altitude": 5.0}, rel_noise={"density": 5e-3}
    )
    _mon, out = run(cfg, ss)
    ye = core_critical(cfg.vehicle, math.radians(-45.0))[0]
    got = converged(out, fl, cfg.fit_window_m)
    assert len(got) > 30
    err = np.array([a.critical_altitude_m - ye for a in got])
    assert np.max(np.abs(err)) < 400.0, err
    assert np.sqrt(np.mean(err**2)) < 120.0, err


def test_time_to_critical_is_at_the_present_climb_rate(ascent, probe):
    for cfg, fl, _mon, out in (ascent, probe):
        for a in converged(out, fl, cfg.fit_window_m):
            if math.isnan(a.time_to_critical_s):
                continue
            i = idx(fl, a.t)
            want = (a.critical_altitude_m - fl.y[i]) / (fl.V[i] * math.sin(fl.gamma0))
            assert a.time_to_critical_s == pytest.approx(want, rel=1e-3, abs=0.01)


# ------------------------------------------------------------------ warnings
def first(out, pred):
    return next((a for a in out if pred(a)), None)


def test_descent_warns_before_the_critical_altitude_and_errors_below_it(probe):
    cfg, fl, _mon, out = probe
    ye = core_critical(cfg.vehicle, math.radians(-45.0))[0]
    t_cross = float(np.interp(-ye, -fl.y, fl.t))  # y decreasing
    warn = first(out, lambda a: a.reason == "critical_altitude_ahead")
    assert warn is not None and warn.level is Level.WARN
    assert warn.t < t_cross - 5.0
    assert "Critical altitude" in warn.message and "sink rate" in warn.message
    err = first(out, lambda a: a.level is Level.ERROR)
    assert err is not None and err.reason == "envelope_growing"
    # The envelope turns at y* (Sonin-Pólya); ERROR after the debounce, within one tick.
    assert t_cross + cfg.debounce_s - 0.01 <= err.t <= t_cross + cfg.debounce_s + 0.2
    assert all(a.level is Level.ERROR for a in out if a.t > err.t + 0.5)
    assert "below the critical altitude" in err.message


def test_ascent_warns_before_the_critical_altitude_and_errors_when_the_envelope_grows(ascent):
    cfg, fl, _mon, out = ascent
    ye = core_critical(cfg.vehicle, math.radians(60.0))[0]
    t_cross = float(np.interp(ye, fl.y, fl.t))
    warn = first(out, lambda a: a.reason == "critical_altitude_ahead")
    assert warn is not None and warn.t < t_cross - 10.0
    assert "climb rate" in warn.message and "tumble" in warn.message
    b, c, c_dot = truth_bc(cfg.vehicle, fl)
    sonin = physics.sonin_indicator(b, c, c_dot)
    t_grow = float(fl.t[np.argmax(sonin < 0)])  # the true envelope starts to grow here
    err = first(out, lambda a: a.level is Level.ERROR)
    assert err is not None and err.reason == "envelope_growing"
    assert t_grow + cfg.debounce_s - 0.1 <= err.t <= t_grow + cfg.debounce_s + 0.25
    assert all(a.level is not Level.ERROR for a in out if a.t < t_grow)


def test_slender_descent_stays_damped(slender):
    _cfg, _fl, _mon, out = slender
    got = assessed(out)
    assert got and all(a.level is Level.OK for a in got)
    assert {a.reason for a in got} <= {"ok", "marginal_damping"}
    assert all(math.isnan(a.critical_altitude_m) and a.k1 < 0 for a in got)
    assert all(a.envelope_ratio_at_horizon < 1.0 for a in got)


def test_frozen_damping_ratio_never_drives_the_level(probe):
    """The probe's frozen damping ratio b/(2√c) is below 0.02 long before y*; the level is only
    WARN for the critical altitude ahead, never for low frozen damping."""
    _cfg, _fl, _mon, out = probe
    low = [a for a in assessed(out) if a.damping_ratio < 0.02 and a.effective_damping_ratio > 0.02]
    assert low
    assert all(a.reason in ("critical_altitude_ahead", "ok", "marginal_damping") for a in low)


# ------------------------------------------------------------------ envelope forecasts
def envelope_vs_truth(a, fl, veh, **kw):
    i = idx(fl, a.t)
    t, al = integrate_alpha(veh, a.t, fl.V[i], fl.y[i], fl.gamma0, a.envelope_time[-1], **kw)
    tp, ap = peaks(t, al)
    pred = np.interp(tp - a.t, a.envelope_time, a.envelope)
    return (ap / ap[0]) / (pred / pred[0])


def test_coasting_descent_envelope_follows_eq4(probe):
    """Eq 10 WKB in closed form along the coasting path vs Eq 4 integrated on the true path:
    the relative envelope at every |alpha| peak over the 10 s horizon within 1 %."""
    cfg, fl, _mon, out = probe
    for t0 in (2.0, 6.0):
        a = first(out, lambda a, t0=t0: abs(a.t - t0) < 1e-9)
        r = envelope_vs_truth(a, fl, cfg.vehicle, beta=BETA_TRUE)
        assert r.size > 20
        assert np.max(np.abs(r - 1)) < 0.01, np.max(np.abs(r - 1))


def test_constant_acceleration_envelope_follows_eq4(accel):
    """Eq 29 × Coulomb amplitude vs Eq 4 integrated at constant acceleration: within 1 %."""
    cfg, fl, _mon, out = accel
    a = first(out, lambda a: abs(a.t - 1.5) < 1e-9)
    r = envelope_vs_truth(a, fl, cfg.vehicle, A=20.0, beta=1.0 / 7000.0)
    assert r.size > 50
    assert np.max(np.abs(r - 1)) < 0.01, np.max(np.abs(r - 1))
    assert a.envelope_ratio_at_horizon == pytest.approx(a.envelope[-1] / a.envelope[0])


def test_envelope_arrays_have_the_configured_points(probe):
    cfg, _fl, _mon, out = probe
    a = assessed(out)[-1]
    assert a.envelope_time.shape == a.envelope.shape == (cfg.points,)
    assert a.envelope_time[-1] == cfg.horizon_s and a.envelope[0] == 1.0
    with pytest.raises(ValueError):
        a.envelope[0] = 2.0  # read-only: assessments are shared with the shells


# ------------------------------------------------------------------ measured alpha
def test_measured_alpha_scales_the_envelope_and_scores_the_forecast():
    cfg = config_from_parameters(
        {**LIGHT_DAMPED, "inputs.alpha.enabled": True, "forecast.horizon_s": 4.0}
    )
    veh = cfg.vehicle
    fl = constant_acceleration_flight(veh, 300.0, 20.0, 3000.0, 10.0)
    t_al, al = integrate_alpha(veh, 0.0, 300.0, 3000.0, 0.0, 10.0, A=20.0, alpha0=0.02, n=5001)
    ss = samples(fl)
    alpha = [
        Sample(float(t), Signal.ALPHA, float(x)) for t, x in zip(t_al[::10], al[::10], strict=True)
    ]
    merged = sorted(ss + alpha, key=lambda s: (s.t, s.signal.value))
    _mon, out = run(cfg, merged)
    got = assessed(out)
    assert got
    late = [a for a in got if a.t > 3.0]
    for a in late:
        assert a.envelope[0] == pytest.approx(a.alpha_amplitude)  # rad, scaled by |alpha| now
        tp, ap = peaks(t_al, al)
        k = np.flatnonzero(tp <= a.t)[-1]
        # The half-range over the last period: between the last two half-cycle peaks (less
        # the 50 Hz sampling of the peaks, cos(ω·10 ms) ≈ 0.985).
        lo, hi = min(ap[k], ap[k - 1]), max(ap[k], ap[k - 1])
        assert 0.97 * lo <= a.alpha_amplitude <= 1.01 * hi
    assert late[-1].forecast_scored > 20
    assert late[-1].forecast_score < 0.1  # |ln(measured/predicted)| at a 1 s lead


# ------------------------------------------------------------------ atmosphere sources
def _standard_flight(veh, V0, y0, gamma0, t_end, dt=0.002):
    """Coasting through the US 1976 atmosphere (not exponential) with exact rates."""
    from scipy.integrate import solve_ivp

    m, S, CD = veh.mass, veh.reference_area, veh.CD
    sg = math.sin(gamma0)

    def rho_of(y):
        return float(physics.standard_atmosphere(y)[2])

    def rhs(_t, s):
        return [-0.5 * rho_of(s[1]) * s[0] ** 2 * S * CD / m, s[0] * sg]

    t = np.round(np.arange(0.0, t_end + 0.5 * dt, dt), 9)
    sol = solve_ivp(rhs, (0, t[-1]), [V0, y0], method="DOP853", rtol=1e-11, atol=1e-9, t_eval=t)
    V, y = sol.y
    Tk, p, rho = physics.standard_atmosphere(y)
    h = 0.01
    drho_dy = (physics.standard_atmosphere(y + h)[2] - physics.standard_atmosphere(y - h)[2]) / (
        2 * h
    )
    return t, V, y, rho, p, Tk, -0.5 * rho * V * V * S * CD / m, drho_dy * V * sg


@pytest.mark.parametrize("source", ["standard", "pressure_temperature"])
def test_density_from_the_standard_atmosphere_or_p_and_T(source):
    """ρ from the physics core's standard atmosphere at the altitude fit, or from p/(R T) of the
    pressure and temperature fits: ρ and b within 1e-5, c within 1e-4 of the core at the truth;
    within one filter window of the 11 km tropopause (a kink in T(y)) within 1e-2."""
    cfg = config_for(
        "finned_missile",
        **{"inputs.thrust.required": False, "atmosphere.source": source},
    )
    veh = cfg.vehicle
    gam = math.radians(-30.0)
    t, V, y, rho, p, Tk, Vd, rd = _standard_flight(veh, 800.0, 14000.0, gam, 14.0)
    ss = []
    for i in range(0, t.size, 10):  # 50 Hz
        ss += [Sample(t[i], Signal.VELOCITY, V[i]), Sample(t[i], Signal.ALTITUDE, y[i])]
        if source == "pressure_temperature":
            ss += [
                Sample(t[i], Signal.PRESSURE, p[i]),
                Sample(t[i], Signal.TEMPERATURE, Tk[i] - 273.15),
            ]
    _mon, out = run(cfg, ss)
    got = assessed(out)
    assert len(got) > 100
    near = 0
    for a in got:
        i = int(np.argmin(np.abs(t - a.t)))
        b = physics.b_coefficient(veh, V[i], rho[i], 0.0)
        c = physics.c_coefficient(veh, V[i], rho[i], 0.0, Vd[i], rd[i], 0.0)
        kink = abs(y[i] - 11000.0) < abs(V[i] * math.sin(gam)) * cfg.filter_window_s + 1.0
        near += kink
        tol = (1e-2, 1e-2, 1e-2) if kink else (1e-5, 1e-5, 1e-4)
        assert a.rho == pytest.approx(rho[i], rel=tol[0])
        assert a.b == pytest.approx(b, rel=tol[1])
        assert a.c == pytest.approx(c, rel=tol[2])
    assert 0 < near <= 2 * cfg.rate_hz * cfg.filter_window_s + 2


def test_fixed_flight_path_angle_and_scale_height():
    cfg = config_for(
        "reentry_probe",
        **{
            "inputs.filter_window_s": 0.2,
            "flight.flight_path_angle": -0.7,
            "atmosphere.scale_height": 7400.0,
        },
    )
    fl = straight_flight(
        cfg.vehicle, 6000.0, 60000.0, math.radians(-45.0), 4.0, dt=0.001, beta=BETA_TRUE
    )
    _mon, out = run(cfg, samples(fl, rates=FAST))
    got = assessed(out)
    assert got
    assert all(a.gamma0 == -0.7 and a.beta == 1.0 / 7400.0 for a in got)
    k1, k2, k3, _ = physics.coasting_constants(cfg.vehicle, 1.225, BETA_TRUE, -0.7)
    want = physics.critical_altitude_descent(k1, k2, k3, BETA_TRUE)
    assert all(a.critical_altitude_m == pytest.approx(want, abs=1.0) for a in got)
