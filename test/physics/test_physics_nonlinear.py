"""The linear Eq 4 (b, c from Eqs 5-6) against the nonlinear Eqs 1-3 with g = 0, and the last line
of Eq 6 against ȧ by finite differences."""

import math

import numpy as np
import pytest
from physics_helpers import integrate
from vehicles import MISSILE, PROBE

from pitchstab_ros.physics import (
    a_coefficient,
    b_coefficient,
    c_coefficient,
    level_flight_thrust,
)

BETA, RHO0 = 1.0 / 7000.0, 1.225


def _nonlinear(vehicle, gamma0, rho_of_y, thrust_of_t, alpha0, V0, y0, t):
    """Eqs 1-3 with W = 0, state [V, γ, α, q, y]; α(0) = α0, α̇(0) = 0."""
    v = vehicle
    m, I, S, L = v.mass, v.pitch_inertia, v.reference_area, v.reference_length

    def gamma_dot(V, a, rho, T):
        return (0.5 * rho * V * V * S * v.CL_alpha * a + T * math.sin(a)) / (m * V)  # Eq 2

    def rhs(tt, s):
        V, g, a, q, y = s
        rho = rho_of_y(y)
        T = thrust_of_t(tt)
        Vd = (-0.5 * rho * V * V * S * v.CD + T * math.cos(a)) / m  # Eq 1
        gd = gamma_dot(V, a, rho, T)
        ad = q - gd
        qd = (0.5 * rho * V * V * S * L / I) * (
            v.Cm_alpha * a + (L / V) * v.Cm_alphadot * ad + (L / V) * v.Cm_q * q
        )  # Eq 3
        return [Vd, gd, ad, qd, V * math.sin(gamma0 + g)]

    q0 = gamma_dot(V0, alpha0, rho_of_y(y0), thrust_of_t(0.0))
    sol = integrate(rhs, (t[0], t[-1]), [V0, 0.0, alpha0, q0, y0], t_eval=t)
    return sol.y[2]


def _linear(vehicle, gamma0, rho_of_y, thrust_of_t, thrust_dot_of_t, V0, y0, t):
    """Eq 4 along the nominal straight path (α = 0), state [V, y, α, α̇], α(0) = 1."""
    v = vehicle

    def rhs(tt, s):
        V, y, a, ad = s
        rho = rho_of_y(y)
        T = thrust_of_t(tt)
        Vd = (-0.5 * rho * V * V * v.reference_area * v.CD + T) / v.mass
        yd = V * math.sin(gamma0)
        rd = (rho_of_y(y + 1e-3 * yd) - rho_of_y(y - 1e-3 * yd)) / 2e-3 if yd else 0.0
        b = b_coefficient(v, V, rho, T)
        c = c_coefficient(v, V, rho, T, Vd, rd, thrust_dot_of_t(tt))
        return [Vd, yd, ad, -b * ad - c * a]

    sol = integrate(rhs, (t[0], t[-1]), [V0, y0, 1.0, 0.0], t_eval=t)
    return sol.y[2]


def _coasting_descent():
    def rho(y):
        return RHO0 * math.exp(-BETA * y)

    return dict(
        vehicle=PROBE,
        gamma0=math.radians(-45),
        rho_of_y=rho,
        thrust_of_t=lambda t: 0.0,
        thrust_dot_of_t=lambda t: 0.0,
        V0=2500.0,
        y0=30000.0,
        t=np.linspace(0.0, 8.0, 400),
    )


def _thrusting_level():
    v, V0, A, rho0 = MISSILE, 300.0, 80.0, 1.0
    mu0 = v.mu(rho0)
    L = v.reference_length
    return dict(
        vehicle=v,
        gamma0=0.0,
        rho_of_y=lambda y: rho0,
        thrust_of_t=lambda t: level_flight_thrust(v, V0 + A * t, rho0, A),
        thrust_dot_of_t=lambda t: 2 * v.mass * mu0 * v.CD * (V0 + A * t) * A / L,
        V0=V0,
        y0=1000.0,
        t=np.linspace(0.0, 3.0, 400),
    )


def _thrusting_climb():
    def rho(y):
        return RHO0 * math.exp(-BETA * y)

    return dict(
        vehicle=MISSILE,
        gamma0=math.radians(30),
        rho_of_y=rho,
        thrust_of_t=lambda t: 4000.0 + 500.0 * t,
        thrust_dot_of_t=lambda t: 500.0,
        V0=400.0,
        y0=2000.0,
        t=np.linspace(0.0, 3.0, 400),
    )


def _difference_ratio(k, alphas=(0.01, 0.001)):
    lin = _linear(**k)
    nl_args = {n: k[n] for n in ("vehicle", "gamma0", "rho_of_y", "thrust_of_t", "V0", "y0", "t")}
    diffs = []
    for alpha0 in alphas:
        nl = _nonlinear(alpha0=alpha0, **nl_args)
        diffs.append(np.max(np.abs(nl - alpha0 * lin)))
    assert diffs[0] < 2e-2 * alphas[0]  # small relative to α0
    return diffs[0] / diffs[1]


@pytest.mark.parametrize(
    ("case", "alphas"),
    [
        (_coasting_descent, (0.01, 0.001)),
        # the climb has a visible third-order part at 0.01 (ratio 146 there, 105 below)
        (_thrusting_climb, (0.001, 0.0001)),
    ],
)
def test_linear_eq4_differs_from_nonlinear_at_second_order(case, alphas):
    ratio = _difference_ratio(case(), alphas)
    assert 60.0 < ratio < 160.0, ratio  # ~100 when α0 drops 10x: second order in α0


def test_level_flight_difference_is_third_order():
    """γ0 = 0 at constant density: Eqs 1-3 are odd in α (T cos α, drag even), so the second-order
    terms vanish and the difference shrinks as α0³ (ratio ~1000)."""
    ratio = _difference_ratio(_thrusting_level())
    assert 600.0 < ratio < 1600.0, ratio


def test_eq6_last_line_is_a_dot():
    v = MISSILE
    L, m, S = v.reference_length, v.mass, v.reference_area

    def V(t):
        return 300.0 + 20.0 * t + 3.0 * math.sin(t)

    def rho(t):
        return 1.1 * math.exp(-0.1 * t)

    def T(t):
        return 5000.0 + 800.0 * t + 50.0 * t * t

    def a(t):  # γ̇ = a α: a = (V/L) μ C_Lα + T/(mV), written here from §2
        mu = rho(t) * S * L / (2 * m)
        return (V(t) / L) * mu * v.CL_alpha + T(t) / (m * V(t))

    h = 1e-4
    for t in (0.3, 1.7, 4.0):
        Vd = (V(t + h) - V(t - h)) / (2 * h)
        rd = (rho(t + h) - rho(t - h)) / (2 * h)
        Td = (T(t + h) - T(t - h)) / (2 * h)
        a_dot_fd = (a(t + h) - a(t - h)) / (2 * h)
        last_line = c_coefficient(v, V(t), rho(t), T(t), Vd, rd, Td) - c_coefficient(
            v, V(t), rho(t), T(t), 0.0, 0.0, 0.0
        )
        assert last_line == pytest.approx(a_dot_fd, rel=1e-7)
        assert a_coefficient(v, V(t), rho(t), T(t)) == pytest.approx(a(t), rel=1e-14)
