"""Critical altitudes (Eqs 17-18, exact Sonin root) against where integrated solutions of Eq 10
actually stop oscillating (ascent) and where their envelope actually turns (descent)."""

import math

import numpy as np
import pytest
from physics_helpers import bounded_start, eq10_rhs, integrate
from scipy import optimize, special

from pitchstab_ros.physics import critical_altitude_ascent, critical_altitude_descent

BETA = 1.0 / 7000.0


@pytest.mark.parametrize(("k1", "k2"), [(3.0, 200.0), (15.8, 100.7), (-1.0, 40.0), (0.0, 5.0)])
def test_ascent_critical_altitude_is_last_zero_of_pure_Y0_solution(k1, k2):
    """With k3 = k1^2, α = Y0(z) e^{k1 e^{-Y}} solves Eq 10 exactly; its last zero as Y grows
    must be at the predicted Y = ln((2/j)^2 (k1+k2))."""
    k3 = k1 * k1
    s = k1 + k2
    Y_pred = critical_altitude_ascent(k1, k2, BETA) * BETA
    Y_start = Y_pred - 5.0  # z = 2 sqrt(s) e^{-Y/2} about 11 j there: several zeros to pass
    z = 2 * math.sqrt(s) * math.exp(-Y_start / 2)
    E = math.exp(k1 * math.exp(-Y_start))
    a0 = E * special.y0(z)
    aY0 = E * (special.y1(z) * z / 2 - k1 * math.exp(-Y_start) * special.y0(z))

    def zero(Y, st):
        return st[0]

    sol = integrate(eq10_rhs(k1, k2, k3), (Y_start, Y_pred + 6.0), [a0, aY0], events=zero)
    zeros = sol.t_events[0]
    assert zeros.size >= 3
    assert abs(zeros[-1] - Y_pred) < 1e-7
    # the paper's factor 5 is 0.0019 lower in Y (about 13 m at beta = 1/7000)
    y_paper = critical_altitude_ascent(k1, k2, BETA, method="paper")
    assert (Y_pred - y_paper * BETA) == pytest.approx(math.log(5.009519 / 5.0), abs=2e-6)
    # and no further zero: alpha grows monotonically after
    assert abs(sol.y[0, -1]) > 1.0


def test_ascent_none_without_oscillation():
    assert critical_altitude_ascent(1.0, -1.0, BETA) is None
    assert critical_altitude_ascent(1.0, -3.0, BETA) is None
    out = critical_altitude_ascent(np.array([1.0, 1.0]), np.array([-3.0, 10.0]), BETA)
    assert math.isnan(out[0]) and out[1] == pytest.approx(math.log(5.0095190 * 11.0) / BETA)


def _sonin_energy_min(k1, k2, k3, Y_lo, Y_hi):
    """Y where f = α² + α_Y²/C of an integrated solution of Eq 10 is least (§5)."""
    Ytop, a, aY = bounded_start(k1, k2, k3)
    sol = integrate(eq10_rhs(k1, k2, k3), (Ytop, Y_lo - 0.5), [a, aY], dense=True)

    def f(Y):
        al, alY = sol.sol(Y)
        C = k2 * math.exp(-Y) + k3 * math.exp(-2 * Y)
        return al * al + alY * alY / C

    grid = np.linspace(Y_lo, Y_hi, 2001)
    fg = np.array([f(y) for y in grid])
    i = int(np.argmin(fg))
    res = optimize.minimize_scalar(
        f,
        bounds=(grid[max(i - 2, 0)], grid[min(i + 2, grid.size - 1)]),
        method="bounded",
        options={"xatol": 1e-9},
    )
    return res.x, fg


@pytest.mark.parametrize(
    ("k1", "k2", "k3"),
    [
        (2.0, 40.0, -30.0),  # large |k3/k2|: the three forms differ
        (2.0, 60.0, 25.0),
        (6.2, 500.0, -119.0),
    ],
)
def test_descent_critical_altitude_is_sonin_energy_minimum(k1, k2, k3):
    y_exact = critical_altitude_descent(k1, k2, k3, BETA)
    Y_star = y_exact * BETA
    Y_min, fg = _sonin_energy_min(k1, k2, k3, Y_star - 1.0, Y_star + 1.0)
    assert abs(Y_min - Y_star) < 2e-4
    # f really turns: larger at both ends than at the minimum
    assert fg[0] > 1.001 * fg.min() and fg[-1] > 1.001 * fg.min()
    # the approximations are measurably off by the predicted ΔY (§5)
    eps = k3 / k2
    Y18 = critical_altitude_descent(k1, k2, k3, BETA, method="eq18") * BETA
    Yal = critical_altitude_descent(k1, k2, k3, BETA, method="allen") * BETA
    assert Y_star - Y18 == pytest.approx(eps * eps / (16 * k1 * k1), rel=0.2)
    assert Yal - Y_star == pytest.approx(k3 / (4 * k1 * k2), rel=0.2, abs=1e-4)
    if abs(Y_star - Y18) > 5e-3:
        assert abs(Y_min - Y_star) < 0.2 * abs(Y_min - Y18)


def test_descent_none_cases():
    assert critical_altitude_descent(-1.0, 100.0, 5.0, BETA) is None  # k1 < 0, k3 > 0
    assert critical_altitude_descent(-1.0, 100.0, -5.0, BETA) is None  # k1 < 0, k3 < 0
    assert critical_altitude_descent(0.0, 100.0, 5.0, BETA) is None
    assert critical_altitude_descent(1.0, -100.0, 5.0, BETA) is None  # statically unstable
    assert critical_altitude_descent(1.0, 100.0, 1000.0, BETA, method="eq18") is None
    for m in ("exact", "eq18", "allen"):
        v = critical_altitude_descent(2.0, 40.0, -30.0, BETA, method=m)
        assert isinstance(v, float)


def test_descent_vectorised_with_nan_where_none():
    k1 = np.array([2.0, -1.0, 6.2])
    out = critical_altitude_descent(k1, 40.0, -30.0, BETA)
    assert math.isnan(out[1])
    assert out[0] == pytest.approx(critical_altitude_descent(2.0, 40.0, -30.0, BETA), rel=1e-15)
    # exact root written out: X* = 2k1 - k3/k2 + sqrt(4k1^2 + (k3/k2)^2)
    X = 2 * 6.2 + 30 / 40 + math.sqrt(4 * 6.2**2 + (30 / 40) ** 2)
    assert out[2] == pytest.approx(math.log(X) / BETA, rel=1e-14)


def test_bad_method():
    with pytest.raises(ValueError, match="method"):
        critical_altitude_ascent(1.0, 2.0, BETA, method="fast")
    with pytest.raises(ValueError, match="method"):
        critical_altitude_descent(1.0, 2.0, 3.0, BETA, method="paper")
