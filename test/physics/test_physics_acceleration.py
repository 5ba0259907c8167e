"""Constant acceleration (Eqs 19-29) and constant speed (30-31) against direct integration of the
u-form of Eq 19 and of Eq 4 in time with b, c from Eqs 5-6 and the thrust of Eq 8."""

import math

import numpy as np
import pytest
from physics_helpers import integrate, local_maxima, u_form_rhs

from pitchstab_ros.physics import (
    Vehicle,
    b_coefficient,
    c_coefficient,
    constant_acceleration_parameters,
    constant_velocity_coefficients,
    constant_velocity_solution,
    coulomb_fg,
    coulomb_solution,
    envelope_constant_acceleration,
    eq28_solution,
    level_flight_thrust,
)

MISSILE = Vehicle(100.0, 75.0, 0.0314, 0.2, 12.0, 0.3, -6.0, -40.0, -400.0)
NO_ALPHADOT = Vehicle(100.0, 75.0, 0.0314, 0.2, 12.0, 0.3, -6.0, 0.0, -400.0)


def _u_grid(A):
    return np.linspace(1.0, 2.5, 200) if A > 0 else np.linspace(1.0, 0.3, 200)


def _integrate_u(b0, c0, e0, u):
    sol = integrate(u_form_rhs(b0, c0, e0), (u[0], u[-1]), [1.0, 0.0], t_eval=u)
    return sol.y[0]


@pytest.mark.parametrize("eta0", [-0.5, 0.0, 0.3, 1.0, 2.0])
@pytest.mark.parametrize(("b0", "c0"), [(2.0, 100.0), (-1.0, 3600.0), (0.5, 0.6), (8.0, 40.0)])
def test_coulomb_solution_solves_eq19(b0, c0, eta0):
    lam0 = 0.5 * math.sqrt(c0 - b0 * b0 / 4)
    e0 = b0 - 8 * lam0 * eta0  # Eq 27 inverted
    u = np.linspace(1.0, 2.5, 200) if b0 > 0 else np.linspace(1.0, 0.2, 200)
    ref = _integrate_u(b0, c0, e0, u)
    got = coulomb_solution(u, b0, c0, eta0)
    scale = np.max(np.abs(ref))
    assert np.max(np.abs(got - ref)) < 1e-9 * scale


@pytest.mark.parametrize("A", [60.0, -60.0])
def test_coulomb_solution_mpmath_path_agrees(A):
    b0, c0, _e0, _lam0, eta0 = constant_acceleration_parameters(MISSILE, 400.0, 1.0, A)
    u = _u_grid(A)[::20]
    fast = coulomb_solution(u, b0, c0, eta0)
    ref = coulomb_solution(u, b0, c0, eta0, method="mpmath")
    assert np.max(np.abs(fast - ref)) < 1e-10 * np.max(np.abs(ref))


@pytest.mark.parametrize("A", [40.0, -40.0, 200.0])
def test_eq4_in_time_with_thrust_of_eq8_matches_coulomb(A):
    """Eq 4 with b, c from Eqs 5-6, V = V0 + A t, T from Eq 8 (Ṫ = 2 m μ0 C_D V A / L written
    here), against the Coulomb solution at u = V/V0."""
    v = MISSILE
    V0, rho0 = 400.0, 1.0
    mu0 = rho0 * v.reference_area * v.reference_length / (2 * v.mass)
    t_end = 1.5 * V0 / A if A > 0 else 0.6 * V0 / -A

    def rhs(t, s):
        V = V0 + A * t
        T = v.mass * (A + mu0 * v.CD * V * V / v.reference_length)
        Tdot = 2 * v.mass * mu0 * v.CD * V * A / v.reference_length
        assert level_flight_thrust(v, V, rho0, A) == pytest.approx(T, rel=1e-13)
        b = b_coefficient(v, V, rho0, T)
        c = c_coefficient(v, V, rho0, T, A, 0.0, Tdot)
        return [s[1], -b * s[1] - c * s[0]]

    t = np.linspace(0.0, t_end, 300)
    sol = integrate(rhs, (0.0, t_end), [1.0, 0.0], t_eval=t)
    b0, c0, _e0, lam0, eta0 = constant_acceleration_parameters(v, V0, rho0, A)
    assert lam0 is not None
    got = coulomb_solution((V0 + A * t) / V0, b0, c0, eta0)
    assert np.max(np.abs(got - sol.y[0])) < 1e-8 * np.max(np.abs(sol.y[0]))


@pytest.mark.parametrize(("b0", "c0"), [(2.0, 100.0), (-1.0, 400.0), (6.0, 5.0), (4.0, 4.0)])
def test_eq28_solves_eq19_with_eta0_zero(b0, c0):
    """(6, 5) is overdamped (no λ0) and (4, 4) critically damped: the continued Eq 28."""
    u = np.linspace(1.0, 2.0, 150) if b0 > 0 else np.linspace(1.0, 0.4, 150)
    ref = _integrate_u(b0, c0, b0, u)  # η0 = 0 <=> e0 = b0
    got = eq28_solution(u, b0, c0)
    assert np.max(np.abs(got - ref)) < 1e-9 * np.max(np.abs(ref))


def test_eq28_equals_coulomb_at_eta0_zero_and_differs_otherwise():
    b0, c0 = 2.0, 400.0
    u = np.linspace(1.0, 2.0, 100)
    assert np.max(np.abs(eq28_solution(u, b0, c0) - coulomb_solution(u, b0, c0, 0.0))) < 1e-11
    diff = np.max(np.abs(eq28_solution(u, b0, c0) - coulomb_solution(u, b0, c0, 0.3)))
    assert diff > 1e-2  # §11: using (28) when η0 != 0 costs a visible error


def test_overdamped_has_no_lambda0_and_no_coulomb_solution():
    heavy_damping = Vehicle(100.0, 75.0, 0.0314, 0.2, 12.0, 0.3, -0.001, -40.0, -4000.0)
    b0, c0, _e0, lam0, eta0 = constant_acceleration_parameters(heavy_damping, 400.0, 1.0, 50.0)
    assert lam0 is None and eta0 is None
    assert c0 < b0 * b0 / 4
    with pytest.raises(ValueError, match="overdamped"):
        coulomb_solution([1.0, 1.5], b0, c0, 0.0)
    # the same condition at constant speed: b1^2 > 4 c1
    b1, c1 = constant_velocity_coefficients(heavy_damping, 400.0, 1.0)
    assert b1 * b1 > 4 * c1


def test_parameters_match_their_definitions():
    """Eqs 24-27 and the link b0 = b(0) V0/A − 1 (OCR note 14), η0 two ways (Eq 27)."""
    v, V0, rho0, A = MISSILE, 400.0, 1.0, 50.0
    b0, c0, e0, lam0, eta0 = constant_acceleration_parameters(v, V0, rho0, A)
    T0 = level_flight_thrust(v, V0, rho0, A)
    assert b0 == pytest.approx(b_coefficient(v, V0, rho0, T0) * V0 / A - 1.0, rel=1e-12)
    mu0 = v.mu(rho0)
    s = v.sigma
    K_b = v.CL_alpha + v.CD - s * (v.Cm_alphadot + v.Cm_q)
    K_c = -s * v.Cm_alpha - mu0 * s * v.Cm_q * (v.CL_alpha + v.CD)
    eta_alt = (-s * v.Cm_alphadot) / (4 * math.sqrt(K_c / mu0 - K_b * K_b / 4))
    assert eta0 == pytest.approx(eta_alt, rel=1e-10)
    assert lam0 == pytest.approx(0.5 * math.sqrt(c0 - b0 * b0 / 4), rel=1e-15)
    # the u-form coefficient of α equals c V0²/A² (Eq 21 against Eq 6)
    for u in (1.0, 1.7):
        V = u * V0
        T = level_flight_thrust(v, V, rho0, A)
        Tdot = 2 * v.mass * mu0 * v.CD * V * A / v.reference_length
        c = c_coefficient(v, V, rho0, T, A, 0.0, Tdot)
        assert c * V0 * V0 / (A * A) == pytest.approx(c0 * u * u + e0 - 1 / (u * u), rel=1e-11)


@pytest.mark.parametrize("eta0", [0.0, 0.3])
def test_envelope_bounds_the_solution(eta0):
    """|α|/α0 <= R A(p) (Eq 29) with equality once per half cycle (§6, Cauchy-Schwarz)."""
    b0, c0 = 2.0, 900.0
    lam0 = 0.5 * math.sqrt(c0 - b0 * b0 / 4)
    e0 = b0 - 8 * lam0 * eta0
    u = np.linspace(1.0, 2.0, 6000)
    alpha = _integrate_u(b0, c0, e0, u)
    F, G, dF, dG = coulomb_fg(eta0, np.array([lam0]))
    h = (1 + b0 / 2) / (2 * lam0)
    C1 = h * G[0] - dG[0]
    C2 = dF[0] - h * F[0]
    Fp, Gp, _, _ = coulomb_fg(eta0, lam0 * u * u)
    env = math.hypot(C1, C2) * np.hypot(Fp, Gp) * envelope_constant_acceleration(u, b0)
    assert np.all(np.abs(alpha) <= env * (1 + 1e-9))
    _, peaks = local_maxima(u, np.abs(alpha) / env)
    assert peaks.size > 10 and np.min(peaks) > 0.999
    if eta0 == 0.0:
        assert math.hypot(C1, C2) == pytest.approx(math.sqrt(1 + h * h), rel=1e-10)


@pytest.mark.parametrize(("b1", "c1"), [(0.8, 25.0), (10.0, 4.0), (-0.2, 9.0)])
def test_constant_velocity_solution_solves_eq4(b1, c1):
    t = np.linspace(0.0, 6.0, 200)
    sol = integrate(lambda t, s: [s[1], -b1 * s[1] - c1 * s[0]], (0, 6.0), [1.0, 0.0], t_eval=t)
    got = constant_velocity_solution(t, b1, c1)
    assert np.max(np.abs(got - sol.y[0])) < 1e-9 * np.max(np.abs(sol.y[0]))


def test_constant_velocity_coefficients_equal_eq5_eq6_at_thrust_equal_drag():
    v, V0, rho0 = MISSILE, 500.0, 0.7
    b1, c1 = constant_velocity_coefficients(v, V0, rho0)
    D = 0.5 * rho0 * V0 * V0 * v.reference_area * v.CD
    assert b1 == pytest.approx(b_coefficient(v, V0, rho0, D), rel=1e-13)
    assert c1 == pytest.approx(c_coefficient(v, V0, rho0, D, 0.0, 0.0, 0.0), rel=1e-13)
    bb, cc = constant_velocity_coefficients(v, np.array([V0, 2 * V0]), rho0)
    assert bb[0] == pytest.approx(b1) and cc[1] == pytest.approx(4 * c1, rel=1e-12)
