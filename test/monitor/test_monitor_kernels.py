"""The monitor's unchecked tick-path kernels equal the physics functions they copy.

pitchstab_ros/monitor/_kernels.py repeats physics formulas without input validation (for the
100 µs tick budget); these tests keep the two from drifting apart, over random valid inputs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pitchstab_ros import physics
from pitchstab_ros.monitor import _kernels as K  # noqa: N812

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


def _close(got, want, scale=None):
    got, want = np.asarray(got, float), np.asarray(want, float)
    scale = np.maximum(np.abs(want), 1e-300) if scale is None else scale
    assert np.all(np.abs(got - want) <= RTOL * scale), np.max(np.abs(got - want) / scale)


def test_b_and_c_equal_physics_on_arrays_and_floats():
    rng = np.random.default_rng(20250101)
    for v in _vehicles(rng):
        k = K.VehicleConstants.of(v)
        n = 64
        V = rng.uniform(1.0, 1.2e4, n)
        rho = 10 ** rng.uniform(-9, 0.3, n)
        T = np.where(rng.random(n) < 0.3, 0.0, rng.uniform(-1e3, 1e7, n))
        Vd = rng.normal(0, 200, n)
        rd = rho * rng.normal(0, 1.0, n)
        Td = np.where(rng.random(n) < 0.5, 0.0, rng.normal(0, 1e5, n))
        _close(K.b_coefficient(k, V, rho, T), physics.b_coefficient(v, V, rho, T))
        # c may cancel between its terms: compare at the scale of its largest term.
        want = physics.c_coefficient(v, V, rho, T, Vd, rd, Td)
        scale = (
            np.abs(physics.c_coefficient(v, V, rho, np.abs(T), np.abs(Vd), np.abs(rd), np.abs(Td)))
            + np.abs(want)
            + (V / v.reference_length) ** 2 * v.mu(rho) * v.sigma * (abs(v.Cm_alpha) + 1.0)
        )
        _close(K.c_coefficient(k, V, rho, T, Vd, rd, Td), want, scale)
        for i in range(4):  # the float path (scalar thrust 0 skips terms)
            args = (float(V[i]), float(rho[i]), 0.0, float(Vd[i]), float(rd[i]), 0.0)
            assert K.c_coefficient(k, *args) == pytest.approx(
                physics.c_coefficient(v, *args), rel=1e-12, abs=1e-12 * float(scale[i])
            )
            assert K.b_coefficient(k, args[0], args[1], 0.0) == pytest.approx(
                physics.b_coefficient(v, args[0], args[1], 0.0), rel=RTOL
            )


def test_coasting_constants_and_critical_altitudes_equal_physics():
    rng = np.random.default_rng(7)
    for v in _vehicles(rng):
        k = K.VehicleConstants.of(v)
        for _ in range(5):
            rho0 = float(rng.uniform(0.1, 3.0))
            beta = 1.0 / float(rng.uniform(5000.0, 9000.0))
            g = float(rng.choice([-1, 1]) * rng.uniform(0.05, math.pi / 2))
            got = K.coasting_constants(k, rho0, beta, g)
            want = physics.coasting_constants(v, rho0, beta, g)
            for a, b in zip(got, want, strict=True):
                assert a == pytest.approx(b, rel=RTOL, abs=1e-300)
            k1, k2, k3, _ = want
            for m in ("exact", "paper"):
                w = physics.critical_altitude_ascent(k1, k2, beta, m)
                gk = K.critical_altitude_ascent(k1, k2, beta, m)
                assert (gk is None) == (w is None)
                if w is not None:
                    assert gk == pytest.approx(w, rel=RTOL, abs=1e-9)
            for m in ("exact", "eq18", "allen"):
                w = physics.critical_altitude_descent(k1, k2, k3, beta, m)
                gk = K.critical_altitude_descent(k1, k2, k3, beta, m)
                assert (gk is None) == (w is None)
                if w is not None:
                    assert gk == pytest.approx(w, rel=RTOL, abs=1e-9)


def test_constant_acceleration_and_velocity_equal_physics():
    rng = np.random.default_rng(11)
    for v in _vehicles(rng):
        k = K.VehicleConstants.of(v)
        for _ in range(5):
            V0 = float(rng.uniform(10, 3000))
            rho0 = float(rng.uniform(0.01, 1.5))
            A = float(rng.choice([-1, 1]) * rng.uniform(0.1, 100))
            got = K.constant_acceleration_parameters(k, V0, rho0, A)
            want = physics.constant_acceleration_parameters(v, V0, rho0, A)
            for a, b in zip(got, want, strict=True):
                assert (a is None) == (b is None)
                if b is not None:
                    assert a == pytest.approx(b, rel=1e-11)
            b1, c1 = K.constant_velocity_coefficients(k, V0, rho0)
            wb, wc = physics.constant_velocity_coefficients(v, V0, rho0)
            assert b1 == pytest.approx(wb, rel=RTOL)
            assert c1 == pytest.approx(wc, rel=RTOL)
            u = np.linspace(0.9, 1.1, 50)
            with np.errstate(over="ignore", under="ignore"):
                ref = physics.envelope_constant_acceleration(u, want[0])
            ok = np.isfinite(ref) & (ref > 1e-300)
            got = K.log_envelope_constant_acceleration(u, want[0])
            assert np.allclose(got[ok], np.log(ref[ok]), rtol=1e-12, atol=1e-12)


def test_indicators_and_wkb_equal_physics():
    rng = np.random.default_rng(3)
    for _ in range(50):
        b, c, cd = float(rng.normal()), float(rng.uniform(0.01, 100)), float(rng.normal(0, 10))
        assert K.sonin_indicator(b, c, cd) == pytest.approx(physics.sonin_indicator(b, c, cd))
        assert K.envelope_rate(b, c, cd) == pytest.approx(physics.envelope_rate(b, c, cd))
    t = np.linspace(0.0, 10.0, 200)
    b = 0.3 + 0.05 * np.sin(t)
    c = 40.0 + 3.0 * t
    bd = 0.05 * np.cos(t)
    om2 = c - 0.25 * b * b - 0.5 * bd
    _close(np.exp(K.wkb_log_envelope(t, b, c)), physics.wkb_envelope(t, b, c))
    _close(np.exp(K.wkb_log_envelope(t, b, c, float(t[1] - t[0]))), physics.wkb_envelope(t, b, c))
    _close(np.exp(K.wkb_log_envelope(t, b, om2)), physics.wkb_envelope(t, b, c, b_dot=bd))


def test_density_from_pressure_temperature_equals_physics():
    rng = np.random.default_rng(9)
    p = rng.uniform(1.0, 1.2e5, 40)
    T = rng.uniform(-120.0, 60.0, 40)
    want = np.log(physics.density_from_pressure_temperature(p, T))
    got = [
        K.log_density_from_pressure_temperature(math.log(a), b) for a, b in zip(p, T, strict=True)
    ]
    _close(got, want)


def test_coasting_wkb_envelope_is_the_liouville_form_of_eq10():
    """The closed form exp(k1 x) Q^{-1/4} equals physics.wkb_envelope of Eq 10's B, C in Y."""
    k1, k2, k3 = 6.2, 1.3e5, -119.0
    Y = np.linspace(2.0, 4.0, 400)  # descent: any monotonic direction works
    x = np.exp(-Y)
    B, C, Bd = 2 * k1 * x, k2 * x + k3 * x * x, -2 * k1 * x  # Eq 10 coefficients and dB/dY
    lnE, _Q = K.coasting_log_envelope(x, k1, k2, k3)
    want = physics.wkb_envelope(Y, B, C, b_dot=Bd)
    got = np.exp(lnE - lnE[0])
    assert np.max(np.abs(got / want - 1.0)) < 1e-5  # trapezoid of ∫B dY vs the exact integral


def test_coulomb_amplitude_wkb_tracks_the_exact_amplitude():
    """A(p) = sqrt(F0^2 + G0^2) against physics.coulomb_fg (Liouville accuracy, §7)."""
    for eta in (1e-3, 0.05, 0.3):
        p = np.linspace(3.0, 60.0, 80)
        F, G, _dF, _dG = physics.coulomb_fg(eta, p)
        exact = np.hypot(F, G)
        approx = K.coulomb_amplitude_wkb(eta, p)
        assert np.max(np.abs(approx / exact - 1.0)) < 2e-3 * (1 + 10 * eta)
    assert np.isnan(K.coulomb_amplitude_wkb(1.0, np.array([1.0]))[0])  # p < 2 eta
