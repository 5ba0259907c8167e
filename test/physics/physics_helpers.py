"""Independent references for the physics tests: direct integration of the ODEs the closed forms
solve (scipy solve_ivp, DOP853, rtol 1e-11), written here from docs/equations.md, not from the
code. The test vehicles are in ``test/vehicles.py``."""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

RTOL = 1e-11
ATOL = 1e-14


def integrate(fun, t_span, y0, t_eval=None, dense=False, events=None, max_step=np.inf):
    sol = solve_ivp(
        fun,
        t_span,
        y0,
        method="DOP853",
        rtol=RTOL,
        atol=ATOL,
        t_eval=t_eval,
        dense_output=dense,
        events=events,
        max_step=max_step,
    )
    assert sol.success, sol.message
    return sol


def eq10_rhs(k1, k2, k3):
    """Eq 10: α_YY + 2k1 e^{−Y} α_Y + (k2 e^{−Y} + k3 e^{−2Y}) α = 0."""

    def f(Y, s):
        x = math.exp(-Y)
        return [s[1], -2.0 * k1 * x * s[1] - (k2 * x + k3 * x * x) * s[0]]

    return f


def bounded_start(k1, k2, k3, alpha_E=1.0):
    """(Y_top, α, α_Y) on the bounded solution of Eq 10, from its Frobenius series in s = e^{−Y}.

    s α_ss + (1 − 2k1 s) α_s + (k2 + k3 s) α = 0, so
    (n+1)² a_{n+1} = (2k1 n − k2) a_n − k3 a_{n−1}.
    """
    scale = max(abs(k1), abs(k2), math.sqrt(abs(k3)), 1.0)
    s = 1e-3 / scale
    a = [alpha_E, -k2 * alpha_E]
    for n in range(1, 30):
        a.append(((2.0 * k1 * n - k2) * a[n] - k3 * a[n - 1]) / (n + 1) ** 2)
    alpha = sum(c * s**n for n, c in enumerate(a))
    alpha_Y = -sum(n * c * s**n for n, c in enumerate(a))
    return -math.log(s), alpha, alpha_Y


def u_form_rhs(b0, c0, e0):
    """Eq 19 in u: α'' + (b0 u + 1/u) α' + (c0 u² + e0 − u^{−2}) α = 0."""

    def f(u, s):
        return [s[1], -(b0 * u + 1.0 / u) * s[1] - (c0 * u * u + e0 - 1.0 / (u * u)) * s[0]]

    return f


def local_maxima(x, y):
    """x positions and values of the interior local maxima of y (sampled)."""
    i = np.where((y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:]))[0] + 1
    return x[i], y[i]
