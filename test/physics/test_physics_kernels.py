"""The unvalidated kernels of pitchstab_ros/physics/kernels.py (the one home of each formula).

Three kinds of check:
- each kernel equals the validated public function that wraps it, on random valid inputs, on
  both of its paths (Python floats, as the monitor's tick calls it, and numpy arrays), with the
  same None / NaN where there is no answer;
- each kernel against an independent reference: the paper's form of the equation written out
  here from docs/equations.md (the kernels regroup it), direct integration (solve_ivp DOP853), the
  Sonin-Pólya energy theorem by finite differences, mpmath-checked Coulomb functions, or
  published US 1976 values. Kernels not referenced here are held by the integration tests of
  their public functions (listed in ``test_every_kernel_has_an_independent_test``);
- floats in give Python floats out (the monitor's assessments carry them).
"""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest
from physics_helpers import bounded_start, eq10_rhs, integrate, local_maxima
from scipy import special
from vehicles import MISSILE

from pitchstab_ros import physics
from pitchstab_ros.physics import kernels as K  # noqa: N812

RTOL = 1e-12


def _vehicles(rng: np.random.Generator, n: int = 20):
    for _ in range(n):
        yield physics.Vehicle(
            mass=float(rng.uniform(1.0, 5e4)),
            pitch_inertia=float(rng.uniform(0.1, 1e6)),
            reference_area=float(rng.uniform(1e-3, 10.0)),
            reference_length=float(rng.uniform(0.05, 20.0)),
            CL_alpha=float(rng.uniform(-1.0, 20.0)),
            CD=float(rng.uniform(0.0, 3.0)),
            Cm_alpha=float(rng.uniform(-20.0, 2.0)),
            Cm_alphadot=float(rng.uniform(-50.0, 5.0)),
            Cm_q=float(rng.uniform(-500.0, 5.0)),
        )


def _close(got, want, scale=None, rtol=RTOL):
    got, want = np.asarray(got, float), np.asarray(want, float)
    scale = np.maximum(np.abs(want), 1e-300) if scale is None else scale
    assert np.all(np.abs(got - want) <= rtol * scale), np.max(np.abs(got - want) / scale)


# ----------------------------------------------------- the paper's forms (docs/equations.md)
def _mu_paper(v, rho):
    return rho * v.reference_area * v.reference_length / (2.0 * v.mass)  # Eq 7


def _b_paper(v, V, rho, T):
    """Eq 5 as printed in docs/equations.md §2."""
    L, m, s = v.reference_length, v.mass, v.sigma
    return (V / L) * _mu_paper(v, rho) * (v.CL_alpha - s * (v.Cm_alphadot + v.Cm_q)) + T / (m * V)


def _c_paper(v, V, rho, T, Vd, rd, Td):
    """Eq 6 as printed in docs/equations.md §2, and the sum of the magnitudes of its terms."""
    L, m, s, mu = v.reference_length, v.mass, v.sigma, _mu_paper(v, rho)
    terms = [
        -((V / L) ** 2) * mu * s * v.Cm_alpha,
        -((V / L) ** 2) * mu * s * v.Cm_q * mu * v.CL_alpha,
        -((V / L) ** 2) * mu * s * v.Cm_q * T * L / (m * V * V),
        (V / L) * mu * v.CL_alpha * Vd / V,
        (V / L) * mu * v.CL_alpha * rd / rho,
        -(T / (m * V)) * (Vd / V),
        Td / (m * V),
    ]
    return sum(terms), sum(np.abs(t) for t in terms)


def _random_states(rng: np.random.Generator, n: int = 64):
    """n random (V, rho, T, V_dot, rho_dot, T_dot), SI, over the whole flight envelope; T and
    T_dot are 0 in some (the kernels skip their terms then)."""
    V = rng.uniform(1.0, 1.2e4, n)
    rho = 10 ** rng.uniform(-9, 0.3, n)
    T = np.where(rng.random(n) < 0.3, 0.0, rng.uniform(-1e3, 1e7, n))
    Vd = rng.normal(0, 200, n)
    rd = rho * rng.normal(0, 1.0, n)
    Td = np.where(rng.random(n) < 0.5, 0.0, rng.normal(0, 1e5, n))
    return V, rho, T, Vd, rd, Td


def test_coefficients_equal_the_paper_form_of_eqs_5_to_8():
    rng = np.random.default_rng(20250101)
    for v in _vehicles(rng):
        k = v.constants
        assert K.VehicleConstants.of(v) is k and v.constants is k  # computed once per vehicle
        V, rho, T, Vd, rd, Td = _random_states(rng)
        _close(K.mu(k, rho), _mu_paper(v, rho))
        _close(K.b_coefficient(k, V, rho, T), _b_paper(v, V, rho, T))
        want, scale = _c_paper(v, V, rho, T, Vd, rd, Td)  # c may cancel between its terms
        _close(K.c_coefficient(k, V, rho, T, Vd, rd, Td), want, scale)
        mu = _mu_paper(v, rho)
        L, m = v.reference_length, v.mass
        _close(K.a_coefficient(k, V, rho, T), (V / L) * mu * v.CL_alpha + T / (m * V))  # §2
        thrust = m * V * (Vd / V + (V / L) * mu * v.CD)  # Eq 8
        _close(
            K.level_flight_thrust(k, V, rho, Vd), thrust, m * (np.abs(Vd) + V * V / L * mu * v.CD)
        )


def test_b_and_c_equal_physics_on_arrays_and_floats():
    rng = np.random.default_rng(20250102)
    for v in _vehicles(rng):
        k = K.VehicleConstants.of(v)
        V, rho, T, Vd, rd, Td = _random_states(rng)
        _close(K.b_coefficient(k, V, rho, T), physics.b_coefficient(v, V, rho, T))
        _, scale = _c_paper(v, V, rho, T, Vd, rd, Td)
        want = physics.c_coefficient(v, V, rho, T, Vd, rd, Td)
        _close(K.c_coefficient(k, V, rho, T, Vd, rd, Td), want, scale)
        for i in range(4):  # the float path (scalar thrust 0 skips terms), as the tick calls it
            args = (float(V[i]), float(rho[i]), 0.0, float(Vd[i]), float(rd[i]), 0.0)
            got = K.c_coefficient(k, *args)
            assert type(got) is float
            assert got == pytest.approx(
                physics.c_coefficient(v, *args), rel=1e-12, abs=1e-12 * float(scale[i])
            )
            got = K.b_coefficient(k, args[0], args[1], 0.0)
            assert type(got) is float
            assert got == pytest.approx(physics.b_coefficient(v, args[0], args[1], 0.0), rel=RTOL)
            assert v.mu(args[1]) == pytest.approx(_mu_paper(v, args[1]), rel=RTOL)


def _coasting_paper(v, rho0, beta, gamma0):
    """Eqs 11-14 as printed in docs/equations.md §3."""
    L, s = v.reference_length, v.sigma
    bls = beta * L * math.sin(gamma0)
    delta0 = _mu_paper(v, rho0) / bls  # Eq 14
    k1 = 0.5 * delta0 * (v.CL_alpha - v.CD - s * (v.Cm_alphadot + v.Cm_q))  # Eq 11
    k2 = delta0 * (-s * v.Cm_alpha / bls - v.CL_alpha)  # Eq 12
    k3 = delta0**2 * v.CL_alpha * (-v.CD - s * v.Cm_q)  # Eq 13
    return k1, k2, k3, delta0


def test_coasting_constants_and_critical_altitudes_equal_physics_and_the_paper():
    rng = np.random.default_rng(7)
    for v in _vehicles(rng):
        k = K.VehicleConstants.of(v)
        ks, betas = [], []
        for _ in range(5):
            rho0 = float(rng.uniform(0.1, 3.0))
            beta = 1.0 / float(rng.uniform(5000.0, 9000.0))
            g = float(rng.choice([-1, 1]) * rng.uniform(0.05, math.pi / 2))
            got = K.coasting_constants(k, rho0, beta, g)
            assert all(type(a) is float for a in got)
            want = physics.coasting_constants(v, rho0, beta, g)
            for a, b, c in zip(got, want, _coasting_paper(v, rho0, beta, g), strict=True):
                assert a == pytest.approx(b, rel=RTOL, abs=1e-300)
                assert a == pytest.approx(c, rel=RTOL, abs=1e-300)
            k1, k2, k3, _ = want
            ks.append((k1, k2, k3))
            betas.append(beta)
            for m in ("exact", "paper"):
                w = physics.critical_altitude_ascent(k1, k2, beta, m)
                gk = K.critical_altitude_ascent(k1, k2, beta, m)
                assert (gk is None) == (w is None)
                if w is not None:
                    assert type(gk) is float
                    assert gk == pytest.approx(w, rel=RTOL, abs=1e-9)
            for m in ("exact", "eq18", "allen"):
                w = physics.critical_altitude_descent(k1, k2, k3, beta, m)
                gk = K.critical_altitude_descent(k1, k2, k3, beta, m)
                assert (gk is None) == (w is None)
                if w is not None:
                    assert type(gk) is float
                    assert gk == pytest.approx(w, rel=RTOL, abs=1e-9)
            # independent: Eq 17 with j from scipy, the largest root of P(X) (§5) by numpy
            if k1 + k2 > 0.0:
                j = special.y0_zeros(1)[0][0].real
                y17 = math.log((2.0 / j) ** 2 * (k1 + k2)) / beta
                assert K.critical_altitude_ascent(k1, k2, beta) == pytest.approx(y17, rel=1e-13)
            if k1 > 0.0 and k2 > 0.0:
                X = max(r.real for r in np.roots([-k2, 4 * k1 * k2 - 2 * k3, 4 * k1 * k3]))
                y = K.critical_altitude_descent(k1, k2, k3, beta)
                assert math.exp(y * beta) == pytest.approx(X, rel=1e-9)
                assert K.critical_altitude_descent(k1, k2, k3, beta, "allen") == pytest.approx(
                    math.log(4 * k1) / beta, rel=1e-14
                )
        # the array path of the kernels: NaN exactly where the float path says None
        k1a, k2a, k3a = (np.array(c) for c in zip(*ks, strict=True))
        ba = np.array(betas)
        for m in ("exact", "paper"):
            arr = K.critical_altitude_ascent(k1a, k2a, ba, m)
            for i, (k1, k2, _k3) in enumerate(ks):
                f = K.critical_altitude_ascent(k1, k2, betas[i], m)
                assert math.isnan(arr[i]) if f is None else arr[i] == pytest.approx(f, rel=1e-15)
        for m in ("exact", "eq18", "allen"):
            arr = K.critical_altitude_descent(k1a, k2a, k3a, ba, m)
            for i, (k1, k2, k3) in enumerate(ks):
                f = K.critical_altitude_descent(k1, k2, k3, betas[i], m)
                assert math.isnan(arr[i]) if f is None else arr[i] == pytest.approx(f, rel=1e-15)


def _acceleration_paper(v, V0, rho0, A):
    """Eqs 24-27 and Eq 31 as printed in docs/equations.md §6 (η0 by its first form in Eq 27)."""
    L, s, mu0 = v.reference_length, v.sigma, _mu_paper(v, rho0)
    g = mu0 * V0**2 / (A * L)
    b0 = g * (v.CL_alpha + v.CD - s * (v.Cm_alphadot + v.Cm_q))  # Eq 25
    c0 = (
        mu0 * V0**4 / (A * L) ** 2 * (-s * v.Cm_alpha - mu0 * s * v.Cm_q * (v.CL_alpha + v.CD))
    )  # Eq 26
    e0 = g * (v.CL_alpha + v.CD - s * v.Cm_q)
    disc = c0 - b0 * b0 / 4
    lam0 = 0.5 * math.sqrt(disc) if disc > 0 else None  # Eq 24
    eta0 = g * (-s * v.Cm_alphadot) * 0.25 / math.sqrt(disc) if disc > 0 else None  # Eq 27
    b1 = (mu0 * V0 / L) * (v.CL_alpha + v.CD - s * (v.Cm_alphadot + v.Cm_q))  # Eq 31
    c1 = (V0 / L) ** 2 * mu0 * (-s * v.Cm_alpha - mu0 * s * v.Cm_q * (v.CL_alpha + v.CD))
    return (b0, c0, e0, lam0, eta0), (b1, c1)


def test_constant_acceleration_and_velocity_equal_physics_and_the_paper():
    rng = np.random.default_rng(11)
    for v in _vehicles(rng):
        k = K.VehicleConstants.of(v)
        for _ in range(5):
            V0 = float(rng.uniform(10, 3000))
            rho0 = float(rng.uniform(0.01, 1.5))
            A = float(rng.choice([-1, 1]) * rng.uniform(0.1, 100))
            got = K.constant_acceleration_parameters(k, V0, rho0, A)
            want = physics.constant_acceleration_parameters(v, V0, rho0, A)
            paper, (pb1, pc1) = _acceleration_paper(v, V0, rho0, A)
            for a, b, p in zip(got, want, paper, strict=True):
                assert (a is None) == (b is None) == (p is None)
                if b is not None:
                    assert type(a) is float
                    assert a == pytest.approx(b, rel=1e-15)
                    # eta0 = (b0 - e0)/(8 lambda0) cancels: compare at the scale of b0
                    assert a == pytest.approx(p, rel=1e-11, abs=1e-12 * abs(paper[0]))
            b1, c1 = K.constant_velocity_coefficients(k, V0, rho0)
            wb, wc = physics.constant_velocity_coefficients(v, V0, rho0)
            assert type(b1) is float and type(c1) is float
            assert b1 == pytest.approx(wb, rel=RTOL) and b1 == pytest.approx(pb1, rel=RTOL)
            assert c1 == pytest.approx(wc, rel=RTOL) and c1 == pytest.approx(pc1, rel=1e-11)
            u = np.linspace(0.9, 1.1, 50)
            with np.errstate(over="ignore", under="ignore"):
                ref = np.exp(-(u * u - 1.0) * want[0] / 4.0) / u  # Eq 29 as printed
            ok = np.isfinite(ref) & (ref > 1e-300)
            got = K.log_envelope_constant_acceleration(u, want[0])
            assert np.allclose(got[ok], np.log(ref[ok]), rtol=1e-12, atol=1e-12)
            assert type(K.log_envelope_constant_acceleration(1.3, want[0])) is float


def test_eq30_envelope_tracks_integrated_constant_speed_peaks():
    """ln|α|/α0 = −b1 t/2 (Eq 30): the peaks of an integrated Eq 4 at constant b1, c1 sit at a
    constant ratio to it (same phase each period)."""
    v = MISSILE
    b1, c1 = K.constant_velocity_coefficients(v.constants, 400.0, 1.0)
    assert 0.0 < b1 < math.sqrt(c1)
    t = np.linspace(0.0, 6.0 / b1, 40001)
    sol = integrate(
        lambda _t, s: [s[1], -b1 * s[1] - c1 * s[0]], (0.0, t[-1]), [1.0, 0.0], t_eval=t
    )
    tp, peaks = local_maxima(t, np.abs(sol.y[0]))
    assert peaks.size > 10 and peaks[-1] < 0.1 * peaks[0]  # it really decays
    ratio = peaks / np.exp(K.log_envelope_constant_velocity(tp, b1))
    assert np.ptp(ratio) / np.mean(ratio) < 1e-4
    wrong = peaks / np.exp(-b1 * tp)  # a wrong rate is seen
    assert np.ptp(wrong) / np.mean(wrong) > 0.5


# ---------------------------------------------------------------- §5, §7, §8
def test_indicators_and_wkb_equal_physics():
    rng = np.random.default_rng(3)
    for _ in range(50):
        b, c, cd = float(rng.normal()), float(rng.uniform(0.01, 100)), float(rng.normal(0, 10))
        s = K.sonin_indicator(b, c, cd)
        assert type(s) is float and s == physics.sonin_indicator(b, c, cd)
        r = K.envelope_rate(b, c, cd)
        assert type(r) is float and r == physics.envelope_rate(b, c, cd)
    t = np.linspace(0.0, 10.0, 200)
    b = 0.3 + 0.05 * np.sin(t)
    c = 40.0 + 3.0 * t
    bd = 0.05 * np.cos(t)
    om2 = K.liouville_omega2(b, c, bd)
    _close(om2, c - b * b / 4 - bd / 2)  # §7 as printed
    assert K.liouville_omega2(0.5, 4.0, 1.0) == 4.0 - 0.0625 - 0.5
    _close(np.exp(K.wkb_log_envelope(t, b, c)), physics.wkb_envelope(t, b, c))
    _close(np.exp(K.wkb_log_envelope(t, b, c, float(t[1] - t[0]))), physics.wkb_envelope(t, b, c))
    _close(np.exp(K.wkb_log_envelope(t, b, om2)), physics.wkb_envelope(t, b, c, b_dot=bd))
    # decreasing independent variable (descent in Y), non-uniform steps
    td = np.sort(rng.uniform(0.0, 10.0, 200))[::-1]
    bdd, cdd = 0.3 + 0.05 * np.sin(td), 40.0 + 3.0 * td
    simple = (cdd[0] / cdd) ** 0.25  # §7 as printed, with the trapezoid of −½∫b written here
    simple *= np.exp(
        -0.5 * np.concatenate([[0.0], np.cumsum(0.5 * (bdd[1:] + bdd[:-1]) * np.diff(td))])
    )
    _close(np.exp(K.wkb_log_envelope(td, bdd, cdd)), simple)


def test_sonin_indicator_is_the_rate_of_the_sonin_energy():
    """§5: f = y² + y'²/c along a solution of y'' + b y' + c y = 0 has f' = −y'²(ċ + 2bc)/c²;
    f' here by central differences of an integrated solution."""

    def b(t):
        return 0.1 + 0.3 * np.sin(t)  # changes sign: the envelope grows at times

    def c(t):
        return 20.0 + 5.0 * np.cos(0.7 * t)

    def c_dot(t):
        return -3.5 * np.sin(0.7 * t)

    sol = integrate(
        lambda t, s: [s[1], -b(t) * s[1] - c(t) * s[0]], (0.0, 12.0), [1.0, 0.0], dense=True
    )
    t = np.linspace(0.5, 11.5, 300)
    h = 1e-4

    def f(tt):
        y, yd = sol.sol(tt)
        return y * y + yd * yd / c(tt)

    f_dot = (f(t + h) - f(t - h)) / (2 * h)
    yd = sol.sol(t)[1]
    want = -yd * yd * K.sonin_indicator(b(t), c(t), c_dot(t)) / c(t) ** 2
    assert np.max(np.abs(f_dot - want)) < 1e-6 * np.max(np.abs(want))
    assert np.any(want > 0.0) and np.any(want < 0.0)  # both signs occur: the test can fail


def test_envelope_rate_is_the_decay_rate_of_the_wkb_envelope():
    """§8: r = b/2 + ċ/(4c) is −d/dt ln of the simple WKB envelope (by differences)."""
    t = np.linspace(0.0, 10.0, 20001)
    b = 0.3 + 0.2 * np.sin(t)
    c = 20.0 + 5.0 * np.cos(0.7 * t)
    c_dot = -3.5 * np.sin(0.7 * t)
    ln_env = np.log(physics.wkb_envelope(t, b, c))
    rate = -np.gradient(ln_env, t)
    r = K.envelope_rate(b, c, c_dot)
    assert np.max(np.abs(rate[1:-1] - r[1:-1])) < 1e-6 * np.max(np.abs(r))


# ---------------------------------------------------------------- closed forms new to physics
def test_coasting_wkb_envelope_is_the_liouville_form_of_eq10():
    """exp(k1 x) Q^{-1/4} equals physics.wkb_envelope of Eq 10's B, C in Y (trapezoid error)."""
    k1, k2, k3 = 6.2, 1.3e5, -119.0
    Y = np.linspace(2.0, 4.0, 400)
    x = np.exp(-Y)
    B, C, Bd = 2 * k1 * x, k2 * x + k3 * x * x, -2 * k1 * x  # Eq 10 coefficients and dB/dY
    lnE, Q = K.coasting_log_envelope(x, k1, k2, k3)
    _close(Q, (k1 + k2) * x + (k3 - k1 * k1) * x * x)  # §3 normal form
    want = physics.wkb_envelope(Y, B, C, b_dot=Bd)
    assert np.max(np.abs(np.exp(lnE - lnE[0]) / want - 1.0)) < 1e-5
    _close(physics.coasting_wkb_envelope(Y, k1, k2, k3), np.exp(lnE - lnE[0]))


def test_coasting_wkb_envelope_tracks_integrated_eq10_peaks():
    """Eq 10 integrated down from its bounded solution: the peaks of |α| follow the closed-form
    envelope within 0.5 % (§7, §11), the bare exp(k1 e^{-Y}) factor alone does not."""
    k1, k2, k3 = 6.0, 10000.0, -100.0
    Ytop, a, aY = bounded_start(k1, k2, k3)
    Y = np.linspace(2.5, 0.0, 60001)
    sol = integrate(eq10_rhs(k1, k2, k3), (Ytop, 0.0), [a, aY], dense=True)
    alpha = sol.sol(Y)[0]
    env = physics.coasting_wkb_envelope(Y, k1, k2, k3)
    assert env[0] == 1.0
    Yp, peaks = local_maxima(Y[::-1], np.abs(alpha[::-1]))
    assert peaks.size > 20
    ratio = peaks / np.interp(Yp, Y[::-1], env[::-1])
    assert np.ptp(ratio) / np.mean(ratio) < 5e-3
    bare = peaks / np.exp(k1 * np.exp(-Yp))
    assert np.ptp(bare) / np.mean(bare) > 0.05


def test_coasting_wkb_envelope_nan_and_errors():
    x = np.exp(-np.array([-3.0, 0.0, 3.0]))
    lnE, Q = K.coasting_log_envelope(x, 1.0, -3.0, 0.5)  # k1 + k2 < 0: Q < 0 high up
    assert np.array_equal(np.isnan(lnE), ~(Q > 0.0)) and np.isnan(lnE[-1])
    with pytest.raises(ValueError, match="does not oscillate"):
        physics.coasting_wkb_envelope(-np.log(x), 1.0, -3.0, 0.5)
    with pytest.raises(ValueError, match="1-D"):
        physics.coasting_wkb_envelope(np.ones((2, 2)), 6.0, 100.0, -1.0)


def test_coulomb_amplitude_wkb_tracks_the_exact_amplitude():
    """A(p) = sqrt(F0^2 + G0^2) against physics.coulomb_fg (mpmath-checked; Liouville accuracy)."""
    for eta in (1e-3, 0.05, 0.3):
        p = np.linspace(3.0, 60.0, 80)
        F, G, _dF, _dG = physics.coulomb_fg(eta, p)
        exact = np.hypot(F, G)
        approx = K.coulomb_amplitude_wkb(eta, p)
        assert np.max(np.abs(approx / exact - 1.0)) < 2e-3 * (1 + 10 * eta)
        _close(physics.coulomb_amplitude_wkb(eta, p), approx)
        # the amplitude differs from 1 by more than the approximation error: the test can fail
        assert np.max(np.abs(exact - 1.0)) > 10 * np.max(np.abs(approx / exact - 1.0))
    assert np.isnan(K.coulomb_amplitude_wkb(1.0, np.array([1.0]))[0])  # p < 2 eta
    with pytest.raises(ValueError, match="forbidden"):
        physics.coulomb_amplitude_wkb(1.0, [1.0, 5.0])
    assert isinstance(physics.coulomb_amplitude_wkb(0.3, 5.0), float)


# ---------------------------------------------------------------- atmosphere
def test_log_density_equals_physics_and_us1976():
    rng = np.random.default_rng(9)
    p = rng.uniform(1.0, 1.2e5, 40)
    T = rng.uniform(-120.0, 60.0, 40)
    want = np.log(physics.density_from_pressure_temperature(p, T))
    got = [
        K.log_density_from_pressure_temperature(math.log(a), b) for a, b in zip(p, T, strict=True)
    ]
    assert all(type(g) is float for g in got)
    _close(got, want)
    _close(K.log_density_from_pressure_temperature(np.log(p), T), want)
    # US 1976 Table I (kinetic = molecular-scale temperature below 80 km): T K, p Pa, rho kg/m^3
    for T_K, p_Pa, rho in ((288.150, 1.01325e5, 1.2250), (216.650, 5.5293e3, 8.8910e-2)):
        lr = K.log_density_from_pressure_temperature(math.log(p_Pa), T_K - 273.15)
        assert math.exp(lr) == pytest.approx(rho, rel=1e-4)


def test_every_kernel_has_an_independent_test():
    """Kernels checked elsewhere only through the public function that calls them, against
    direct integration: named here so a new kernel cannot go unnoticed."""
    held_elsewhere = {
        "lambda0_squared": "test_physics_acceleration: coulomb_solution, eq28_solution vs Eq 19",
    }
    here = {
        "mu", "a_coefficient", "b_coefficient", "c_coefficient", "level_flight_thrust",
        "coasting_constants", "critical_altitude_ascent", "critical_altitude_descent",
        "coasting_log_envelope", "constant_acceleration_parameters",
        "constant_velocity_coefficients", "log_envelope_constant_velocity",
        "log_envelope_constant_acceleration", "coulomb_amplitude_wkb", "sonin_indicator",
        "envelope_rate", "liouville_omega2", "wkb_log_envelope",
        "log_density_from_pressure_temperature",
    }  # fmt: skip
    kernels = {
        n
        for n, f in vars(K).items()
        if callable(f) and not n.startswith("_") and getattr(f, "__module__", "") == K.__name__
    }
    kernels.discard("VehicleConstants")
    assert kernels == here | set(held_elsewhere), kernels ^ (here | set(held_elsewhere))


def test_kernels_know_nothing_of_the_vehicle():
    """The kernels import nothing of physics.vehicle (no cycle): the vehicle side builds the
    constants (Vehicle.constants) from numbers through VehicleConstants.derive."""
    tree = ast.parse(Path(K.__file__).read_text(encoding="utf-8"))
    imported = {
        (n.module or "") + ":" + a.name
        for n in ast.walk(tree)
        if isinstance(n, ast.ImportFrom)
        for a in n.names
    } | {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    assert not any("vehicle" in name.lower() for name in imported), imported
    v = MISSILE
    fields = {f: getattr(v.constants, f) for f in ("m", "L", "S", "sigma", "CL_alpha", "CD")}
    fields |= {f: getattr(v.constants, f) for f in ("Cm_alpha", "Cm_alphadot", "Cm_q")}
    assert K.VehicleConstants.derive(**fields) == v.constants
    assert fields["sigma"] == v.sigma == 100.0 * 0.2**2 / 7.5  # Eq 14
