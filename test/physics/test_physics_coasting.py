"""Eq 10 and its solutions (Allen's Bessel form, the exact Kummer form) against direct integration,
and Eq 10 against Eq 4 (with Eqs 5-6) mapped through Y(t)."""

import math

import numpy as np
import pytest
from physics_helpers import bounded_start, eq10_rhs, integrate
from scipy import special
from vehicles import PROBE, SLENDER, UNSTABLE

from pitchstab_ros.physics import (
    allen_constants,
    allen_solution,
    b_coefficient,
    c_coefficient,
    coasting_constants,
    kummer_solution,
)

BETA = 1.0 / 7000.0
RHO0 = 1.225


def test_coasting_constants_signs_follow_paper():
    # descent: delta0 < 0; usual vehicle k1 < 0; high drag k1 > 0; C_m_alpha > 0 gives k1+k2 < 0
    k1, k2, _k3, d0 = coasting_constants(SLENDER, RHO0, BETA, math.radians(-60))
    assert d0 < 0 and k1 < 0 and k2 > 0
    k1, k2, _k3, d0 = coasting_constants(PROBE, RHO0, BETA, math.radians(-45))
    assert d0 < 0 and k1 > 0 and k2 > 0
    k1, k2, _k3, d0 = coasting_constants(UNSTABLE, RHO0, BETA, math.radians(30))
    assert d0 > 0 and k1 + k2 < 0


def test_coasting_constants_vectorised():
    g = np.radians([-60.0, -30.0, 30.0, 60.0])
    k1, k2, k3, d0 = coasting_constants(SLENDER, RHO0, BETA, g)
    for i, gi in enumerate(g):
        s = coasting_constants(SLENDER, RHO0, BETA, float(gi))
        assert all(isinstance(v, float) for v in s)
        np.testing.assert_allclose([k1[i], k2[i], k3[i], d0[i]], s, rtol=1e-15)


@pytest.mark.parametrize(
    ("vehicle", "gamma_deg", "y0"),
    [(PROBE, -45.0, 40000.0), (SLENDER, -60.0, 30000.0), (SLENDER, 40.0, 0.0)],
)
def test_eq10_matches_eq4_mapped_through_Y(vehicle, gamma_deg, y0):
    """Integrate Eq 4 with b, c from Eqs 5-6 along the gravity-free coasting path in time, and
    Eq 10 in Y with the constants of Eqs 11-14 from the same state: they must agree."""
    g0 = math.radians(gamma_deg)
    sg = math.sin(g0)
    m, S = vehicle.mass, vehicle.reference_area
    V0 = 3000.0 if gamma_deg < 0 else 800.0

    def rhs(t, s):
        V, y, a, ad = s
        rho = RHO0 * math.exp(-BETA * y)
        Vdot = -0.5 * rho * V * V * S * vehicle.CD / m
        ydot = V * sg
        rdot = -BETA * rho * ydot
        b = b_coefficient(vehicle, V, rho, 0.0)
        c = c_coefficient(vehicle, V, rho, 0.0, Vdot, rdot, 0.0)
        return [Vdot, ydot, ad, -b * ad - c * a]

    # stop after the altitude changed by 12 km
    def done(t, s):
        return abs(s[1] - y0) - 12000.0

    done.terminal = True
    sol_t = integrate(rhs, (0.0, 1e4), [V0, y0, 0.01, 0.0], dense=True, events=done)
    t_end = sol_t.t[-1]
    ts = np.linspace(0.0, t_end, 60)
    V, y, a, ad = sol_t.sol(ts)
    Y = BETA * y
    a_Y = ad / (BETA * V * sg)  # dα/dY = α̇ / (β V sin γ0)
    k1, k2, k3, _ = coasting_constants(vehicle, RHO0, BETA, g0)
    sol_Y = integrate(eq10_rhs(k1, k2, k3), (Y[0], Y[-1]), [a[0], a_Y[0]], dense=True)
    aY = sol_Y.sol(Y)
    scale = np.max(np.abs(a))
    assert np.max(np.abs(aY[0] - a)) < 1e-7 * scale
    assert np.max(np.abs(aY[1] - a_Y)) < 1e-7 * np.max(np.abs(a_Y))


ALLEN_EXACT_CASES = [
    # (k1, k2): k3 = k1^2 makes Allen's form exact
    (3.0, 200.0),  # ascent-like, oscillatory
    (-2.0, 80.0),  # k1 < 0
    (1.0, -6.0),  # k1 + k2 < 0: (I0, K0) branch
    (2.0, -2.0),  # k1 + k2 = 0: w'' = 0
]


@pytest.mark.parametrize(("k1", "k2"), ALLEN_EXACT_CASES)
@pytest.mark.parametrize(("C1", "C2"), [(1.0, 0.0), (0.3, -0.7)])
def test_allen_exact_when_k3_equals_k1_squared(k1, k2, C1, C2):
    k3 = k1 * k1
    Y = np.linspace(0.5, 6.0, 80)
    ref0 = allen_solution(Y[0], k1, k2, C1, C2)
    # initial slope by an independent central difference of the closed form's value... no: by the
    # Bessel derivative identities written here
    s = k1 + k2
    x = math.exp(-Y[0])
    E = math.exp(k1 * x)
    if s > 0:
        z = 2 * math.sqrt(s) * math.exp(-Y[0] / 2)
        bes = C1 * special.j0(z) + C2 * special.y0(z)
        dbes = (C1 * special.j1(z) + C2 * special.y1(z)) * z / 2
    elif s < 0:
        z = 2 * math.sqrt(-s) * math.exp(-Y[0] / 2)
        bes = C1 * special.i0(z) + C2 * special.k0(z)
        dbes = (-C1 * special.i1(z) + C2 * special.k1(z)) * z / 2
    else:
        bes, dbes = C1 + C2 * Y[0], C2
    a0 = E * bes
    ad0 = E * (dbes - k1 * x * bes)
    assert abs(ref0 - a0) <= 1e-13 * max(1.0, abs(a0))
    sol = integrate(eq10_rhs(k1, k2, k3), (Y[0], Y[-1]), [a0, ad0], t_eval=Y)
    closed = allen_solution(Y, k1, k2, C1, C2)
    assert np.max(np.abs(closed - sol.y[0])) < 1e-9 * np.max(np.abs(sol.y[0]))


def test_allen_has_phase_error_when_k3_differs():
    """Allen's form is approximate when k3 != k1^2: the test set-up must see it (§11)."""
    k1, k2, k3 = 3.0, 200.0, 40.0
    Y = np.linspace(0.0, 6.0, 200)
    Ytop, a, aY = bounded_start(k1, k2, k3)
    sol = integrate(eq10_rhs(k1, k2, k3), (Ytop, 0.0), [a, aY], dense=True)
    exact = sol.sol(Y)[0]
    allen = allen_solution(Y, k1, k2, 1.0, 0.0)
    err = np.max(np.abs(allen - exact))
    assert err > 1e-3  # visible phase error
    # ... of the size §11 predicts at sea level: |k1^2 - k3|/(3 sqrt(k1+k2)) rad of phase
    assert err < 5 * abs(k1 * k1 - k3) / (3 * math.sqrt(k1 + k2)) * np.max(np.abs(exact))


def test_allen_constants_reproduce_initial_state():
    k1, k2 = 2.5, 150.0
    Y0, a0, aY0 = 1.2, 0.02, -0.05
    C1, C2 = allen_constants(Y0, a0, aY0, k1, k2)
    h = 1e-6
    val = allen_solution(Y0, k1, k2, C1, C2)
    slope = (allen_solution(Y0 + h, k1, k2, C1, C2) - allen_solution(Y0 - h, k1, k2, C1, C2)) / (
        2 * h
    )
    assert val == pytest.approx(a0, rel=1e-12)
    assert slope == pytest.approx(aY0, rel=1e-7)


KUMMER_CASES = [
    (2.0, 50.0, 1.0),  # k3 < k1^2: kappa real
    (2.0, 50.0, 10.0),  # k3 > k1^2: kappa imaginary
    (-3.0, 120.0, 30.0),  # k1 < 0, imaginary kappa
    (1.0, -30.0, 0.5),  # k1 + k2 < 0, non-oscillatory (a > 1/2)
    (2.0, 50.0, 4.0),  # k3 = k1^2: Allen limit
    (0.5, 400.0, -20.0),  # k3 < 0
]


@pytest.mark.parametrize(("k1", "k2", "k3"), KUMMER_CASES)
def test_kummer_is_the_bounded_solution_of_eq10(k1, k2, k3):
    Ytop, a, aY = bounded_start(k1, k2, k3, alpha_E=0.7)
    Y = np.linspace(0.0, 5.0, 41)
    sol = integrate(eq10_rhs(k1, k2, k3), (Ytop, 0.0), [a, aY], dense=True)
    ref = sol.sol(Y)[0]
    got = kummer_solution(Y, k1, k2, k3, alpha_E=0.7)
    assert np.max(np.abs(got - ref)) < 1e-8 * np.max(np.abs(ref))


def test_kummer_realistic_probe_descent():
    k1, k2, k3, _ = coasting_constants(PROBE, RHO0, BETA, math.radians(-45))
    Y = np.linspace(2.5, 5.0, 15)
    Ytop, a, aY = bounded_start(k1, k2, k3)
    sol = integrate(eq10_rhs(k1, k2, k3), (Ytop, 2.5), [a, aY], dense=True)
    ref = sol.sol(Y)[0]
    got = kummer_solution(Y, k1, k2, k3)
    assert np.max(np.abs(got - ref)) < 1e-7 * np.max(np.abs(ref))


def test_kummer_scalar_returns_float():
    v = kummer_solution(3.0, 2.0, 50.0, 10.0)
    assert isinstance(v, float)
