"""The filter: exact on polynomials, its documented lag, its rate noise as least squares says."""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right

import numpy as np
import pytest

from pitchstab_ros.monitor import Level, Monitor, Sample, Signal, config_from_parameters

RATE = 50.0


def V_of(t):
    return 300.0 + 5.0 * t + 0.3 * t * t


def stream(t_end, V=V_of, noise_V=0.0, seed=0):
    """Velocity (quadratic), altitude (climbing 50 m/s), log-linear density, linear thrust."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(int(t_end * RATE) + 1):
        t = k / RATE
        out += [
            Sample(t, Signal.VELOCITY, V(t) + noise_V * float(rng.standard_normal())),
            Sample(t, Signal.ALTITUDE, 5000.0 + 50.0 * t),
            Sample(t, Signal.DENSITY, 0.7 * math.exp(-0.002 * t)),
            Sample(t, Signal.THRUST, 1000.0 + 10.0 * t),
        ]
    return out


def run(cfg, ss):
    mon = Monitor(cfg)
    out = []
    for s in ss:
        out.extend(mon.push(s))
    assert mon.internal_errors == 0
    return [a for a in out if a.level is not Level.STALE]


def test_quadratic_filter_is_exact_on_polynomials():
    out = run(config_from_parameters({}), stream(20.0))
    assert len(out) > 150
    for a in out:
        t = a.t
        assert pytest.approx(V_of(t), rel=1e-12) == a.V
        assert a.V_dot == pytest.approx(5.0 + 0.6 * t, rel=1e-9)
        assert a.climb_rate == pytest.approx(50.0, rel=1e-9)
        assert a.altitude == pytest.approx(5000.0 + 50.0 * t, rel=1e-12)
        assert a.rho == pytest.approx(0.7 * math.exp(-0.002 * t), rel=1e-12)
        assert a.rho_dot == pytest.approx(-0.002 * a.rho, rel=1e-8)
        assert pytest.approx(1000.0 + 10.0 * t, rel=1e-12) == a.T
        assert a.T_dot == pytest.approx(10.0, rel=1e-9)


def test_linear_filter_lags_half_a_window():
    """Degree 1: the rate is the mean slope over the window, i.e. the rate W/2 ago."""
    W = 1.0
    out = run(config_from_parameters({"inputs.filter_degree": 1}), stream(20.0))
    out = [a for a in out if a.t >= W]  # a full window of data
    assert len(out) > 150
    for a in out:
        # Within half a sample interval (a boundary stamp in or out of the window).
        assert abs(a.V_dot - (5.0 + 0.6 * (a.t - W / 2))) <= 0.6 * 0.5 / RATE + 1e-9


def _predicted_std(tk_list, stamps, W, sigma):
    """std of the value and rate of the degree-2 fit evaluated at the window end, from the
    least-squares covariance σ²(XᵀX)⁻¹ of the actual sample times of each window."""
    var_v, var_r = [], []
    for tk in tk_list:
        hi = bisect_right(stamps, tk)
        lo = bisect_left(stamps, tk - W, 0, hi)
        s = (np.asarray(stamps[lo:hi]) - tk) / W
        X = np.vstack([np.ones_like(s), s, s * s]).T
        cov = np.linalg.inv(X.T @ X)
        var_v.append(cov[0, 0])
        var_r.append(cov[1, 1] / W**2)
    return sigma * math.sqrt(np.mean(var_v)), sigma * math.sqrt(np.mean(var_r))


def test_rate_noise_matches_the_least_squares_prediction():
    """White noise σ = 0.5 m/s on V at 50 Hz, 1 s window, 300 s: the std of V̇ (and of V)
    within 20 % of σ·sqrt((XᵀX)⁻¹), and the mean error ~0 (within 4 std/sqrt(windows))."""
    sigma, W, T_END = 0.5, 1.0, 300.0
    cfg = config_from_parameters({"inputs.filter_window_s": W})
    out = run(cfg, stream(T_END, noise_V=sigma, seed=1234))
    out = [a for a in out if a.t > W + 0.5]
    err_r = np.array([a.V_dot - (5.0 + 0.6 * a.t) for a in out])
    err_v = np.array([a.V - V_of(a.t) for a in out])
    stamps = [k / RATE for k in range(int(T_END * RATE) + 1)]
    pv, pr = _predicted_std([a.t for a in out], stamps, W, sigma)
    assert pr == pytest.approx(sigma * math.sqrt(192.0 / (RATE * W)) / W, rel=0.1)  # continuum
    assert np.std(err_r) == pytest.approx(pr, rel=0.2), (np.std(err_r), pr)
    assert np.std(err_v) == pytest.approx(pv, rel=0.2), (np.std(err_v), pv)
    n_windows = (T_END - W) / W
    assert abs(np.mean(err_r)) < 4 * pr / math.sqrt(n_windows)
    assert abs(np.mean(err_v)) < 4 * pv / math.sqrt(n_windows)
    print(f"V_dot noise: measured {np.std(err_r):.4f}, predicted {pr:.4f} m/s^2")


def test_sparse_input_extends_the_window_and_irregular_stamps_work():
    """Altitude at 2 Hz with jittered stamps (fewer than degree + 2 samples per 1 s window): the
    fit takes the last 4 samples (at most 5 W back) and stays exact on a linear climb."""
    rng = np.random.default_rng(5)
    ss = [s for s in stream(20.0) if s.signal is not Signal.ALTITUDE]
    t = 0.0
    while t < 20.0:
        ss.append(Sample(t, Signal.ALTITUDE, 5000.0 + 50.0 * t))
        t += 0.5 + float(rng.uniform(-0.1, 0.1))
    ss.sort(key=lambda s: s.t)
    out = run(config_from_parameters({}), ss)
    assert len(out) > 150
    for a in out:
        assert a.climb_rate == pytest.approx(50.0, rel=1e-9)
        assert a.altitude == pytest.approx(5000.0 + 50.0 * a.t, rel=1e-12)
