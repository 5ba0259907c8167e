"""Sonin indicator, envelope rate, and the WKB/Liouville envelope against integrated envelopes."""

import math

import numpy as np
import pytest
from physics_helpers import bounded_start, eq10_rhs, integrate, local_maxima
from vehicles import MISSILE

from pitchstab_ros.physics import (
    b_coefficient,
    c_coefficient,
    envelope_rate,
    level_flight_thrust,
    sonin_indicator,
    wkb_envelope,
)


def test_indicator_and_rate_definitions():
    assert sonin_indicator(0.5, 4.0, -1.0) == pytest.approx(3.0)
    assert envelope_rate(0.5, 4.0, -1.0) == pytest.approx(3.0 / 16.0)
    assert envelope_rate(0.5, 0.0, 1.0) is None
    assert envelope_rate(0.5, -2.0, 1.0) is None
    r = envelope_rate(np.array([0.5, 0.5]), np.array([4.0, -1.0]), 0.0)
    assert r[0] == pytest.approx(0.25) and math.isnan(r[1])


V0, RHO0, A = 300.0, 1.0, 80.0


def _coefficients(t):
    """Level flight at constant acceleration: b, c from Eqs 5-6 with the thrust of Eq 8."""
    v = MISSILE
    mu0 = v.mu(RHO0)
    V = V0 + A * t
    T = level_flight_thrust(v, V, RHO0, A)
    Tdot = 2 * v.mass * mu0 * v.CD * V * A / v.reference_length
    return b_coefficient(v, V, RHO0, T), c_coefficient(v, V, RHO0, T, A, 0.0, Tdot)


def _thrusting_case():
    v = MISSILE
    K_b = v.CL_alpha + v.CD - v.sigma * (v.Cm_alphadot + v.Cm_q)
    t = np.linspace(0.0, 5.0, 20001)
    b, c = _coefficients(t)
    b_dot = (A / v.reference_length) * v.mu(RHO0) * K_b - A * A / (V0 + A * t) ** 2  # Eq 20
    return t, b, c, b_dot


def _integrated_peaks(t):
    def rhs(tt, s):
        b, c = _coefficients(tt)
        return [s[1], -b * s[1] - c * s[0]]

    sol = integrate(rhs, (t[0], t[-1]), [1.0, 0.0], t_eval=t)
    return local_maxima(t, np.abs(sol.y[0]))


def test_wkb_tracks_envelope_of_thrusting_flight():
    t, b, c, b_dot = _thrusting_case()
    tp, peaks = _integrated_peaks(t)
    assert peaks.size > 30
    for env in (wkb_envelope(t, b, c), wkb_envelope(t, b, c, b_dot=b_dot)):
        ratio = peaks / np.interp(tp, t, env)
        # the envelope shape is followed within 0.5 % (§11) over a 4x growth of c
        assert np.ptp(ratio) / np.mean(ratio) < 5e-3
    # ... while the damping factor alone (no c^(-1/4)) is far off: the test can fail
    bare = np.exp(-0.5 * np.concatenate([[0], np.cumsum(0.5 * (b[1:] + b[:-1]) * np.diff(t))]))
    ratio = peaks / np.interp(tp, t, bare)
    assert np.ptp(ratio) / np.mean(ratio) > 0.1


def test_wkb_in_Y_for_a_high_drag_descent():
    """Eq 10 in the decreasing variable Y: B = 2k1 e^{-Y}, C = k2 e^{-Y} + k3 e^{-2Y}."""
    k1, k2, k3 = 6.0, 10000.0, -100.0
    Ytop, a, aY = bounded_start(k1, k2, k3)
    Y = np.linspace(2.5, 0.0, 60001)
    sol = integrate(eq10_rhs(k1, k2, k3), (Ytop, 0.0), [a, aY], dense=True)
    alpha = sol.sol(Y)[0]
    x = np.exp(-Y)
    B, C, B_dot = 2 * k1 * x, k2 * x + k3 * x * x, -2 * k1 * x
    env = wkb_envelope(Y, B, C, b_dot=B_dot)
    Yp, peaks = local_maxima(Y[::-1], np.abs(alpha[::-1]))
    ratio = peaks / np.interp(Yp, Y[::-1], env[::-1])
    assert peaks.size > 20
    assert np.ptp(ratio) / np.mean(ratio) < 5e-3
    # the envelope grows below the critical altitude (k1 > 0): WKB sees that too
    assert env[-1] > env[np.argmin(env)] * 2


def test_wkb_rejects_nonoscillatory_samples():
    t = np.linspace(0, 1, 5)
    with pytest.raises(ValueError, match="c must be > 0"):
        wkb_envelope(t, 0.1, np.array([1.0, 1.0, 0.0, 1.0, 1.0]))
    with pytest.raises(ValueError, match="Omega"):
        wkb_envelope(t, 4.0, 1.0, b_dot=0.0)
    with pytest.raises(ValueError, match="monotonic"):
        wkb_envelope(np.array([0.0, 1.0, 1.0]), 0.1, 1.0)
    with pytest.raises(ValueError, match="at least 2"):
        wkb_envelope(np.array([0.0]), 0.1, 1.0)
