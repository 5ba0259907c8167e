"""The in-flight identification (monitor/identify.py) against independent computations: an exact
solution of Eq 4 fitted in batch by scipy's Savitzky-Golay derivatives and numpy's lstsq, the
spread of the estimates over noise realisations, and a simulated flight with known derivatives."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.signal import savgol_filter

from pitchstab_ros.monitor.identify import (
    IDENTIFICATION_LABELS,
    Identification,
    Identifier,
    correlation_of,
    fourier_fit,
    identified_constants,
    window,
)
from pitchstab_ros.physics import kernels as K  # noqa: N812
from pitchstab_ros.physics.vehicle import Vehicle

# A stiff, lightly damped vehicle at constant V, rho (T = 0): b, c constant.
VEHICLE = Vehicle(
    mass=100.0,
    pitch_inertia=10.0,
    reference_area=0.05,
    reference_length=1.0,
    CL_alpha=10.0,
    CD=0.3,
    Cm_alpha=-0.6,
    Cm_alphadot=-0.5,
    Cm_q=-2.0,
)
V, RHO = 500.0, 0.2
RATE = 100.0


def _flight(vk, n_s=30.0, noise=0.0, seed=0, amp=0.05):
    """Samples of the exact solution of Eq 4 with b, c of the physics kernels (Eqs 5, 6)."""
    b = float(K.b_coefficient(vk, V, RHO, 0.0))
    c = float(K.c_coefficient(vk, V, RHO, 0.0, 0.0, 0.0, 0.0))
    wd = math.sqrt(c - 0.25 * b * b)
    t = np.arange(0.0, n_s, 1.0 / RATE)
    a = amp * np.exp(-0.5 * b * t) * np.cos(wd * t)
    a = a + noise * np.random.default_rng(seed).standard_normal(t.size)
    return t, a, b, c


def _identify(vk, t, a, forgetting=0.9, tick_hz=10.0):
    idf = Identifier(forgetting_factor=forgetting, min_excitation=4.0)
    wn = math.sqrt(float(K.c_coefficient(vk, V, RHO, 0.0, 0.0, 0.0, 0.0)))
    state = (V, 0.0, 0.0, RHO, 0.0, 0.0, 0.0, 0.0, 0.0)
    out = []
    for k in range(1, int(t[-1] * tick_hz) + 1):
        out.append(idf.update(t, a, k / tick_hz, state, vk, wn))
    return out


def test_exact_solution_identified_and_agrees_with_a_batch_fit():
    """Noise-free Eq 4: the derivatives to 1e-3; b and c from them equal a batch least-squares
    fit of α̈ + bα̇ + cα = 0 on scipy's Savitzky-Golay derivatives of the same samples."""
    vk = VEHICLE.constants
    t, a, b, c = _flight(vk, n_s=8.0)
    last = _identify(vk, t, a)[-1]
    assert last.identifiable and last.converged
    assert last.Cm_alpha == pytest.approx(-0.6, rel=1e-3)
    assert last.Cm_damping == pytest.approx(-2.5, rel=1e-3)
    dt = 1.0 / RATE
    ad = savgol_filter(a, 21, 5, deriv=1, delta=dt)
    add = savgol_filter(a, 21, 5, deriv=2, delta=dt)
    sl = slice(20, -20)
    (b_batch, c_batch), *_ = np.linalg.lstsq(np.column_stack((ad[sl], a[sl])), -add[sl], rcond=None)
    vi = identified_constants(vk, last)
    b_id = float(K.b_coefficient(vi, V, RHO, 0.0))
    c_id = float(K.c_coefficient(vi, V, RHO, 0.0, 0.0, 0.0, 0.0))
    assert b_batch == pytest.approx(b, rel=5e-3)
    assert c_batch == pytest.approx(c, rel=2e-3)
    assert b_id == pytest.approx(b_batch, rel=5e-3)
    assert c_id == pytest.approx(c_batch, rel=3e-3)


def test_noisy_estimate_bounds_cover_the_truth_and_match_the_spread():
    """α noise of 2 % of the amplitude over 40 seeds: the estimates' spread is what the
    corrected σ says (within a factor 1.6), and the truth lies inside ±2σ at >= 85 % of seeds."""
    vk = VEHICLE.constants
    est, sig = [], []
    for seed in range(40):
        t, a, _b, _c = _flight(vk, n_s=3.0, noise=0.001, seed=seed)
        last = _identify(vk, t, a, forgetting=0.8)[-1]  # the shipped forgetting factor
        assert last.identifiable
        est.append((last.Cm_alpha, last.Cm_damping))
        sig.append((last.sigma_Cm_alpha, last.sigma_Cm_damping))
    est_a, sig_a = np.array(est), np.array(sig)
    truth = np.array([-0.6, -2.5])
    spread = est_a.std(axis=0)
    typical = np.median(sig_a, axis=0)
    assert np.all(typical / spread < 1.6) and np.all(spread / typical < 1.6)
    inside = np.all(np.abs(est_a - truth) <= 2.0 * sig_a, axis=1)
    assert inside.mean() >= 0.85


def test_noise_only_is_not_identifiable():
    """α that is only noise: nothing identified (NaN), the excitation below the minimum; the
    same for an oscillation smaller than its noise."""
    vk = VEHICLE.constants
    t = np.arange(0.0, 10.0, 1.0 / RATE)
    rng = np.random.default_rng(3)
    for a in (0.002 * rng.standard_normal(t.size), _flight(vk, 10.0, 0.002, 4, amp=0.002)[1]):
        last = _identify(vk, t, a)[-1]
        assert not last.identifiable and not last.converged
        assert math.isnan(last.Cm_alpha) and math.isnan(last.sigma_Cm_damping)
        assert last.excitation < 4.0
        assert last.alpha_noise_std == pytest.approx(0.002, rel=0.25)


def test_fourier_fit_uncorrelated_is_ordinary_least_squares():
    """Uncorrelated residuals (C = I): θ and its covariance are numpy lstsq's of the real and
    imaginary parts, with s² (XᵀX)⁻¹."""
    rng = np.random.default_rng(1)
    n = 40
    phi = rng.normal(size=(n, 3)) + 1j * rng.normal(size=(n, 3))
    phi[:, 1] *= 30.0
    y = phi @ np.array([1.5, -0.2, 3.0]) + 0.1 * (rng.normal(size=n) + 1j * rng.normal(size=n))
    theta, cov, _cond = fourier_fit(phi, y, np.eye(n))
    X = np.vstack((phi.real, phi.imag))
    Y = np.concatenate((y.real, y.imag))
    ref, res, *_ = np.linalg.lstsq(X, Y, rcond=None)
    s2 = float(res[0]) / (2 * n - 3)
    np.testing.assert_allclose(theta, ref, rtol=1e-10)
    np.testing.assert_allclose(cov, s2 * np.linalg.inv(X.T @ X), rtol=1e-9)


def test_fourier_fit_coloured_bound_matches_monte_carlo():
    """White noise transformed with the window (forgetting and ramp) at neighbouring multiples
    of the phase (computed here sample by sample): the transforms correlate, the uncorrelated
    bound is off by more than 25 %, the bound with :func:`correlation_of` within 15 % of the
    spread over 300 realisations."""
    rng = np.random.default_rng(7)
    f = 0.8
    beta = -math.log(f) / (2.0 * math.pi)
    kappa = np.linspace(0.55, 1.8, 26)
    psi = np.arange(-60.0, 0.0, 0.05)  # phase relative to now, rad
    z = window(psi, beta)[:, None] * np.exp(-1j * np.multiply.outer(psi, kappa)) * 0.05
    phi = np.column_stack((1.0 / (1.0 + 1j * (kappa - 1.0) * 8.0), 1j * kappa, np.ones(26)))
    est, sig, white = [], [], []
    for _ in range(300):
        y = phi @ np.array([1.0, 2.0, 0.5]) + rng.normal(size=psi.size) @ z * 0.3
        theta, cov, _ = fourier_fit(phi, y, correlation_of(kappa, beta))
        _t0, cov0, _ = fourier_fit(phi, y, np.eye(26))
        est.append(theta[0])
        sig.append(math.sqrt(cov[0, 0]))
        white.append(math.sqrt(cov0[0, 0]))
    spread = float(np.std(est))
    assert abs(float(np.median(white)) / spread - 1.0) > 0.25
    assert float(np.median(sig)) == pytest.approx(spread, rel=0.15)


def test_labels_and_vector():
    """The topic's labels, and the vector in their order (flags 0/1, then mismatch, pitch rate
    used and the damping resolution, NaN unless given)."""
    ident = Identification(-0.6, -2.5, 0.01, 0.5, 12.0, True, True, 1.5, 0.002)
    assert IDENTIFICATION_LABELS[:4] == (
        "Cm_alpha",
        "Cm_q_plus_Cm_alphadot",
        "sigma_Cm_alpha",
        "sigma_Cm_q_plus_Cm_alphadot",
    )
    assert IDENTIFICATION_LABELS[9:] == ("model_mismatch", "pitch_rate_used", "damping_resolution")
    assert ident.vector(True)[:11] == [-0.6, -2.5, 0.01, 0.5, 12.0, 1.0, 1.0, 1.5, 0.002, 1.0, 0.0]
    assert math.isnan(ident.vector(True)[11])
    with_q = ident._replace(pitch_rate=True)
    assert with_q.vector(resolution=1.75) == [
        -0.6, -2.5, 0.01, 0.5, 12.0, 1.0, 1.0, 1.5, 0.002, 0.0, 1.0, 1.75
    ]  # fmt: skip
    assert len(ident.vector()) == len(IDENTIFICATION_LABELS)


def test_identified_vehicle_sets_the_more_severe_level():
    """A converged identification that says the damping is negative (C_mq + C_mα̇ far positive)
    while the file says damped: the level is the identified vehicle's (its own rules on its own
    b and c, computed here independently with the physics kernels), the message says so, the
    mismatch flag is set after the debounce; the file's OK verdict is kept when the identified
    vehicle agrees."""
    from monitor_flights import config_for

    from pitchstab_ros.monitor.estimate import State
    from pitchstab_ros.monitor.forecast import ForecastGrid
    from pitchstab_ros.monitor.identified import IdentificationTrack
    from pitchstab_ros.monitor.types import Level, Regime

    cfg = config_for(
        "finned_missile",
        **{"inputs.alpha.enabled": True, "identification.enabled": True, "warnings.hold_s": 0.0},
    )
    vk = cfg.vehicle.constants
    st = State()
    st.V, st.V_d, st.V_dd, st.y, st.y_d = 600.0, 0.0, 0.0, 10000.0, 0.0
    st.rho, st.l1, st.l2, st.T, st.T_d, st.T_dd = 0.41, 0.0, 0.0, 0.0, 0.0, 0.0
    grid = ForecastGrid(cfg.horizon_s, cfg.points)
    frame = (Regime.GENERAL, 0.0, 1.225, 1.0 / 7000.0, 5.0)
    shown = (Level.OK, "ok", "Pitch oscillation damped.", False)
    empty = (np.empty(0), np.empty(0))
    for d_id, expect_raise in ((+60.0, True), (vk.Cm_q + vk.Cm_alphadot, False)):
        track = IdentificationTrack()
        ident = Identification(vk.Cm_alpha, d_id, 1e-4, 0.1, 50.0, True, True, 1.0, 1e-3)
        track.identifier.update = lambda *args, ident=ident: ident  # a fixed estimate
        for k in range(20):
            (level, reason, message, _held), extra = track.assess(
                k / 10.0, cfg, empty, vk, st, grid, 1e-3, frame, shown
            )
        vi = identified_constants(vk, ident)
        b_id = float(K.b_coefficient(vi, st.V, st.rho, 0.0))
        assert extra["identified"] is True
        if expect_raise:
            assert b_id < 0.0  # the identified vehicle is undamped: its envelope grows
            assert level is Level.ERROR and message.startswith("Identified vehicle: ")
            assert reason in ("envelope_growing", "envelope_forecast_high")
            assert extra["identification"][9] == 1.0  # model_mismatch, behind the ERROR
        else:
            assert b_id > 0.0
            assert (level, reason, message) == shown[:3]
            assert extra["identification"][9] == 0.0


def _with_q(vk, t, a, b, c, noise_q=0.0, seed=0):
    """q = α̇ + aα of the exact solution (Eq 2 without gravity, T = 0: γ̇ = aα, §2)."""
    wd = math.sqrt(c - 0.25 * b * b)
    env = 0.05 * np.exp(-0.5 * b * t)
    ad = env * (-0.5 * b * np.cos(wd * t) - wd * np.sin(wd * t))
    q = ad + vk.A4 * RHO * V * a
    return q + noise_q * np.random.default_rng([seed, 1]).standard_normal(t.size)


def test_pitch_rate_moment_equation_exact_and_tighter():
    """With the measured q the moment equation (Eq 3) is fitted: noise-free, both derivatives to
    2e-3 (the complementary filter's trapezoid rule, (ωh)²/12) and the pitch_rate flag set; with
    α noise 0.001 rad and gyro noise 0.002 rad/s over 20
    seeds the damping's spread is at most 0.6 of the α-only one's, and the truth is inside ±2σ
    at >= 85 % of seeds."""
    vk = VEHICLE.constants
    t, a, b, c = _flight(vk, n_s=4.0)
    q = _with_q(vk, t, a, b, c)
    idf = Identifier(0.8, 4.0)
    wn = math.sqrt(c)
    state = (V, 0.0, 0.0, RHO, 0.0, 0.0, 0.0, 0.0, 0.0)
    for k in range(1, 41):
        last = idf.update(t, a, k / 10.0, state, vk, wn, (t, q))
    assert last.pitch_rate and last.identifiable and last.converged
    assert last.Cm_alpha == pytest.approx(-0.6, rel=2e-3)
    assert last.Cm_damping == pytest.approx(-2.5, rel=2e-3)
    est_q, sig_q, est_a = [], [], []
    for seed in range(20):
        t, a, b, c = _flight(vk, n_s=4.0, noise=0.001, seed=seed)
        q = _with_q(vk, t, a, b, c, 0.002, seed)
        iq, ia = Identifier(0.8, 4.0), Identifier(0.8, 4.0)
        for k in range(1, 41):
            lq = iq.update(t, a, k / 10.0, state, vk, wn, (t, q))
            la = ia.update(t, a, k / 10.0, state, vk, wn)
        est_q.append((lq.Cm_alpha, lq.Cm_damping))
        sig_q.append((lq.sigma_Cm_alpha, lq.sigma_Cm_damping))
        est_a.append(la.Cm_damping)
    est_q, sig_q = np.array(est_q), np.array(sig_q)
    assert est_q[:, 1].std() <= 0.6 * np.std(est_a)
    inside = np.all(np.abs(est_q - np.array([-0.6, -2.5])) <= 2.0 * sig_q, axis=1)
    assert inside.mean() >= 0.85


def test_a_kick_in_q_is_left_out(monkeypatch):
    """A pitch kick (q steps by 0.3 rad/s at t = 2 s: an impulsive moment that Eq 3 does not hold
    across; α goes on from the new α̇) in the middle of the record: the estimate with the kick
    is the one of the same flight without it to 0.5 %; with the kick detector and the misfit
    jump's restart off it is not."""
    from pitchstab_ros.monitor import identify, identify_block

    vk = VEHICLE.constants
    t, a, b, c = _flight(vk, n_s=4.0)
    q = _with_q(vk, t, a, b, c)
    wn = math.sqrt(c)
    wd = math.sqrt(c - 0.25 * b * b)
    state = (V, 0.0, 0.0, RHO, 0.0, 0.0, 0.0, 0.0, 0.0)
    after = t >= 2.005
    tau = t[after] - 2.005
    a0 = 0.05 * math.exp(-0.5 * b * 2.005) * math.cos(wd * 2.005)
    ad0 = (
        0.05
        * math.exp(-0.5 * b * 2.005)
        * (-0.5 * b * math.cos(wd * 2.005) - wd * math.sin(wd * 2.005))
    )
    B = (ad0 + 0.3 + 0.5 * b * a0) / wd  # α̇ jumps by Δq, α is continuous
    env = np.exp(-0.5 * b * tau)
    a_kick, q_kick = a.copy(), q.copy()
    a_kick[after] = env * (a0 * np.cos(wd * tau) + B * np.sin(wd * tau))
    ad = env * (
        (-0.5 * b * a0 + wd * B) * np.cos(wd * tau) - (wd * a0 + 0.5 * b * B) * np.sin(wd * tau)
    )
    q_kick[after] = ad + vk.A4 * RHO * V * a_kick[after]

    def last_of(aa, qq):
        idf = Identifier(0.8, 4.0)
        for k in range(1, 41):
            last = idf.update(t, aa, k / 10.0, state, vk, wn, (t, qq))
        return last

    plain, kicked = last_of(a, q), last_of(a_kick, q_kick)
    assert kicked.identifiable
    assert kicked.Cm_damping == pytest.approx(plain.Cm_damping, rel=0.005)
    assert kicked.Cm_alpha == pytest.approx(plain.Cm_alpha, rel=0.005)
    monkeypatch.setattr(identify_block, "KICK", math.inf)
    monkeypatch.setattr(identify, "_JUMP", math.inf)
    assert abs(last_of(a_kick, q_kick).Cm_damping / plain.Cm_damping - 1.0) > 0.5


@pytest.mark.parametrize("with_q", [False, True])
def test_coarse_sampling_is_exact(with_q):
    """α (and q) at 20 Hz, ωh ≈ 0.43 (the slender re-entry's last seconds at 100 Hz): noise-free,
    both derivatives to 3e-3 with q (1.5e-2 with α alone). The differences' gains are undone
    per exponential of the window (its decaying terms have their own, :func:`difference_gain_of`)
    and the complementary filter is Tustin's rule prewarped at ω; with the gain of e^(−iκψ)
    alone and the plain trapezoid the damping was 2.3 % off with q."""
    vk = VEHICLE.constants
    t, a, b, c = _flight(vk, n_s=4.0)
    q = _with_q(vk, t, a, b, c)
    t, a, q = t[::5], a[::5], q[::5]
    wn = math.sqrt(c)
    assert 0.4 < wn * (t[1] - t[0]) < 0.5
    state = (V, 0.0, 0.0, RHO, 0.0, 0.0, 0.0, 0.0, 0.0)
    idf = Identifier(0.8, 4.0)
    for k in range(1, 41):
        last = idf.update(t, a, k / 10.0, state, vk, wn, (t, q) if with_q else None)
    assert last.identifiable and last.pitch_rate is with_q
    tol = 3e-3 if with_q else 1.5e-2  # (α alone: the window's rise from the start remains)
    assert last.Cm_alpha == pytest.approx(-0.6, rel=tol)
    assert last.Cm_damping == pytest.approx(-2.5, rel=tol)


def test_difference_gain_of_undoes_the_central_differences():
    """Σ e^(st_i)·(x_(i+1) − x_(i−1))/(2h)·h times the first gain, and the second difference's
    sum times the second, equal the exact integrals ∫e^(st)ẋ dt and ∫e^(st)ẍ dt (by parts, the
    boundary terms of the window removed: x vanishes at both ends), for decaying complex s."""
    from pitchstab_ros.monitor.identify_fit import difference_gain_of

    h = 0.01
    t = np.arange(0.0, 20.0 + h / 2, h)
    x = np.sin(math.pi * t / 20.0) ** 6 * np.cos(30.0 * t)  # vanishes smoothly at both ends
    for s in (-30j, 0.5 - 33j, 3.0 * 30.0 - 30j):
        e = np.exp(s * (t - 20.0))
        d1 = np.sum(e[1:-1] * (x[2:] - x[:-2]) / (2 * h)) * h
        d2 = np.sum(e[1:-1] * (x[2:] - 2 * x[1:-1] + x[:-2]) / h**2) * h
        exact1 = -s * np.sum(e * x) * h  # ∫e ẋ = −s∫e x (x = 0 at the ends)
        exact2 = s * s * np.sum(e * x) * h
        g1, g2 = difference_gain_of(np.array([s * h]))
        assert d1 * g1[0] == pytest.approx(exact1, rel=1e-6)
        assert d2 * g2[0] == pytest.approx(exact2, rel=1e-6)
        assert abs(d1 / exact1 - 1.0) > 1e-3  # the gain is needed


def test_excitation_is_the_oscillation_in_the_band_over_the_noise():
    """A constant-amplitude oscillation A cos(κ√c t) on a trim of 0.02 rad with white noise σ:
    the excitation is A/√2/σ to 15 % at κ = 0.7 .. 1.3 (α alone), the trim does not count
    (noise and trim alone: below 1), and with q it is A/√2 over the fused α's noise in the
    band, √(ω_c²σ² + σ_q²)/|a + ω_c + i√c|."""
    vk = VEHICLE.constants
    c = float(K.c_coefficient(vk, V, RHO, 0.0, 0.0, 0.0, 0.0))
    wn = math.sqrt(c)
    t = np.arange(0.0, 20.0, 1.0 / RATE)
    state = (V, 0.0, 0.0, RHO, 0.0, 0.0, 0.0, 0.0, 0.0)
    rng = np.random.default_rng(1)
    wc, k = 0.2 * wn, vk.A4 * RHO * V + 0.2 * wn
    for amp, sigma, kappa in ((0.01, 0.001, 1.0), (0.01, 0.001, 1.3), (0.01, 0.001, 0.7),
                              (0.003, 0.003, 1.0), (0.0, 0.002, 1.0)):  # fmt: skip
        w = kappa * wn
        a = amp * np.cos(w * t) + 0.02 + sigma * rng.standard_normal(t.size)
        q = -amp * w * np.sin(w * t) + vk.A4 * RHO * V * a + 0.002 * rng.standard_normal(t.size)
        for with_q in (False, True):
            idf = Identifier(0.8, 4.0)
            for j in range(1, 201):
                last = idf.update(t, a, j / 10.0, state, vk, wn, (t, q) if with_q else None)
            noise = math.hypot(wc * sigma, 0.002) / math.hypot(k, wn) if with_q else sigma
            expected = amp / math.sqrt(2.0) / noise
            if amp == 0.0:
                assert last.excitation < 1.0
            else:
                assert last.excitation == pytest.approx(expected, rel=0.15)


def test_expected_noise_power_of_the_stiffness_column():
    """The expected noise power of the stiffness column's transforms (the errors in the
    variables taken out of the normal matrix with q) against the realised one: the same 10 s
    flight identified with and without α noise, Σ_κ|N(κ)|² of the difference, its mean over 30
    noise realisations within 20 % of the expectation, α alone (k₁α, white) and with q (k₁α_f)."""
    from pitchstab_ros.monitor.identify import _RAMP_TERMS, KAPPA

    vk = VEHICLE.constants
    t, a, b, c = _flight(vk, n_s=10.0)
    q = _with_q(vk, t, a, b, c)
    wn = math.sqrt(c)
    state = (V, 0.0, 0.0, RHO, 0.0, 0.0, 0.0, 0.0, 0.0)
    for with_q, row in ((False, 1), (True, 6)):
        ratios = []
        for seed in range(30):
            noisy = a + 0.002 * np.random.default_rng(seed).standard_normal(a.size)
            pair = (Identifier(0.8, 4.0), Identifier(0.8, 4.0))
            for j in range(1, 101):
                for idf, x in zip(pair, (a, noisy), strict=True):
                    idf.update(t, x, j / 10.0, state, vk, wn, (t, q) if with_q else None)
            S = [p._alpha.S.reshape(-1, KAPPA.size, 4) @ _RAMP_TERMS for p in pair]
            n = S[1][row] - S[0][row]
            _exc, power = pair[1]._excitation(S[1][row], S[1][5], 0.002, with_q)
            ratios.append(float(np.vdot(n, n).real) / power)
        assert np.mean(ratios) == pytest.approx(1.0, abs=0.2)


def test_misfit_jump_is_per_degree_of_freedom_and_waits_for_them():
    """The misfit jump's test (without q): with no more independent real equations than
    parameters + 1 the fit all but interpolates and its misfit is neither tested nor averaged
    (a near-zero first misfit made the next ordinary one a jump); the misfit is taken per
    residual degree of freedom, n/(n − p) times |y − Φθ|²/|y|²; the running mean is the plain
    mean of the first updates; a misfit beyond 10 times it restarts the sums."""
    idf = Identifier()
    y = np.ones(26, dtype=complex)

    def jumped(mis, n_real):
        return idf._jumped(y, y * (1.0 - math.sqrt(mis)), n_real, 3)

    assert not jumped(1e-6, 2.65) and idf._misfit is None
    assert not jumped(1e-2, 4.0) and idf._misfit is None
    assert not jumped(1e-3, 6.0)
    assert idf._misfit == pytest.approx(2e-3)  # 6/(6 − 3) × 1e-3
    assert not jumped(3e-3, 9.0)
    assert idf._misfit == pytest.approx(0.5 * (2e-3 + 4.5e-3))  # the plain mean of two
    idf._alpha.S[:] = 1.0
    typ = idf._misfit
    assert not jumped(0.99 * 10.0 * typ * 6.0 / 9.0, 9.0)
    assert idf._alpha.S.any()
    assert jumped(10.0 * idf._misfit, 9.0)
    assert not idf._alpha.S.any() and idf._misfit is None and idf._cycles == 0.0


def test_arc_phase_runs_on_without_a_kink():
    """The file's phase between updates (identify_fit.arc_phase) against φ = ∫√c dt of a √c
    that doubles every 4 s (the re-entry probe's first cycle), integrated by scipy's quad: at
    each update the phase and its rate from both sides agree (no kink: a kink leaked the α
    noise's second difference into the band), and between updates the cubic is within 1e-4
    rad of the true phase where the mean rate alone is 30 times off."""
    from scipy.integrate import quad

    from pitchstab_ros.monitor.identify_fit import arc_phase

    def omega(t):
        return 0.5 * 2.0 ** (t / 4.0)

    def phase(t):
        return quad(omega, 0.0, t, epsabs=1e-13, epsrel=1e-13)[0]

    ticks = np.arange(10.0, 14.01, 0.5)
    arcs = []
    for t0, t1 in itertools.pairwise(ticks):
        dphi = phase(t1) - phase(t0)
        arcs.append((t1, (t1 - t0, dphi, omega(t0), omega(t1), dphi / (t1 - t0))))
    h = 1e-6
    for (t1, arc), (t2, nxt) in itertools.pairwise(arcs):
        left = arc_phase(np.array([t1 - h, t1]), t1, arc)
        right = arc_phase(np.array([t1, t1 + h]), t2, nxt) + (phase(t2) - phase(t1))
        assert abs(left[1]) < 1e-15 and abs(right[0]) < 1e-12
        assert (left[1] - left[0]) / h == pytest.approx((right[1] - right[0]) / h, rel=1e-5)
    worst = worst_linear = 0.0
    for t1, arc in arcs:
        tt = np.linspace(t1 - arc[0], t1, 41)
        true = np.array([phase(x) for x in tt]) - phase(t1)
        worst = max(worst, float(np.abs(arc_phase(tt, t1, arc) - true).max()))
        worst_linear = max(worst_linear, float(np.abs((tt - t1) * arc[4] - true).max()))
    assert worst < 1e-4 and worst_linear > 30.0 * worst
    flat = (0.5, 1.0, 10.0, 2.0, 2.0)  # an end's rate beyond 3 times the mean: linear
    np.testing.assert_allclose(arc_phase(np.array([0.7, 1.0]), 1.0, flat), [-0.6, 0.0], rtol=1e-15)


def test_factors_exponential_between_updates():
    """identify_signal.factor_slopes / factors_along: a factor of one sign at both updates is
    the exponential through both (ρ along a descent; the chord was Δ²/8 above it), exactly;
    one that changes sign (or is 0 at an end) goes linearly."""
    from pitchstab_ros.monitor.identify_signal import factor_slopes, factors_along

    prev = np.array([2.0, -3.0, 1.0, 0.0, 5.0, -1.0])
    coef = np.array([2.5, -2.0, -1.0, 1.0, 5.0, -1.5])
    span = 0.4
    tau = np.linspace(-span, 0.0, 9)
    got = factors_along(coef, factor_slopes(coef, prev, span), tau, np.empty((6, tau.size)))
    x = tau / span + 1.0  # 0 at the last update, 1 now
    for row in (0, 1, 4, 5):
        np.testing.assert_allclose(got[row], prev[row] * (coef[row] / prev[row]) ** x, rtol=1e-13)
    for row in (2, 3):
        np.testing.assert_allclose(got[row], prev[row] + (coef[row] - prev[row]) * x, atol=1e-15)
    still = factor_slopes(coef, prev, 0.0)  # the first update: the factors held
    np.testing.assert_array_equal(factors_along(coef, still, tau, np.empty((6, 9))),
                                  np.repeat(coef[:, None], 9, axis=1))  # fmt: skip
