"""The monitor's hand-written fits against the libraries they stand in for (to round-off)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pitchstab_ros import physics
from pitchstab_ros.monitor.channel import Channel
from pitchstab_ros.monitor.estimate import fit_beta, median
from pitchstab_ros.monitor.filter import window_fits


def _library_beta(y, ln_rho, min_span):
    try:
        return physics.fit_exponential_atmosphere(y, np.exp(ln_rho), min_span=min_span)[1]
    except ValueError:
        return None


@pytest.mark.parametrize("seed", range(40))
def test_fit_beta_is_physics_fit_exponential_atmosphere(seed):
    """Random histories like the monitor's (up to 256 filtered points over a window, noise,
    outliers, the curvature of the standard atmosphere, flat or rising densities): the same β to
    round-off, and None exactly where the library raises."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 257))
    y0 = float(rng.uniform(-500.0, 80000.0))
    span = float(rng.choice([10.0, 100.0, 2000.0, 10000.0]))
    y = np.sort(y0 + span * rng.random(n))
    kind = seed % 4
    if kind == 0:  # exponential with noise
        ln_rho = math.log(1.2) - y / float(rng.uniform(5000.0, 9000.0))
        ln_rho = ln_rho + rng.normal(0.0, float(rng.choice([0.0, 1e-4, 1e-2])), n)
    elif kind == 1:  # the standard atmosphere (curved), a few outliers
        ln_rho = np.log(physics.standard_atmosphere(np.clip(y, 0.0, 84000.0))[2])
        bad = rng.random(n) < 0.05
        ln_rho = ln_rho + np.where(bad, rng.normal(0.0, 0.5, n), 0.0)
    elif kind == 2:  # flat or rising: no fit
        ln_rho = -1.0 + float(rng.choice([0.0, 1e-5])) * (y - y0) + rng.normal(0.0, 1e-3, n)
    else:  # heavy outliers
        ln_rho = -y / 7000.0 + np.where(rng.random(n) < 0.3, rng.normal(0.0, 2.0, n), 0.0)
    min_span = max(0.25 * span, 50.0)
    want = _library_beta(y, ln_rho, min_span)
    got = fit_beta(y, ln_rho, min_span)
    if want is None:
        assert got is None
    else:
        assert got is not None and got == pytest.approx(want, rel=1e-9, abs=1e-15)


def test_fit_beta_degenerate_cases():
    y = np.array([0.0, 1000.0, 2000.0])
    assert fit_beta(y, -y / 7000.0, 50.0) == pytest.approx(1.0 / 7000.0, rel=1e-12)
    assert fit_beta(y[:2], -y[:2] / 7000.0, 50.0) is None  # fewer than 3 points
    assert fit_beta(y, -y / 7000.0, 5000.0) is None  # span below min_span
    assert fit_beta(y, y / 7000.0, 50.0) is None  # density rising with altitude


@pytest.mark.parametrize(("t0", "deg"), [(0.0, 2), (1.0e6, 2), (3.0e8, 2), (1.0e6, 1)])
def test_window_fits_are_the_least_squares_fit_on_irregular_stamps(t0, deg):
    """The filter against numpy's least squares (lstsq) on a long flight with irregular stamps
    (jitter, gaps, bursts) and large absolute times (no cancellation): value, rate and second
    derivative at the tick, the window's sample count and span, the sparse-window extension."""
    rng = np.random.default_rng(int(t0) % 997 + deg)
    W = 0.7
    dt = rng.exponential(0.02, 40000)
    dt[rng.random(dt.size) < 0.002] = 2.0  # gaps of 2 s: windows with too few samples
    t = t0 + np.cumsum(dt)
    x = 3.0e4 + 250.0 * (t - t0) - 0.7 * (t - t0) ** 2 / 600.0 + rng.normal(0.0, 3.0, t.size)
    ch = Channel("altitude")
    for ti, xi in zip(t.tolist(), x.tolist(), strict=True):
        ch.append(ti, xi)  # the buffer is compacted on the way (2 x CHANNEL_CAPACITY)
    ts = np.asarray(ch.ts)
    xs = ch.xb[: ch.n]
    checked = 0
    worst = np.zeros(3)
    for tk in np.linspace(ts[0] + 5.0 * W, ts[-1], 300).tolist():
        got = window_fits([ch], tk, W, deg)["altitude"]
        hi = int(np.searchsorted(ts, tk, side="right"))
        lo = int(np.searchsorted(ts, tk - W, side="left"))
        if hi - lo < deg + 2:
            lo = max(int(np.searchsorted(ts, tk - 5.0 * W, side="left")), hi - deg - 2, 0)
        n = hi - lo
        assert got[3] == n and got[4] == pytest.approx(ts[hi - 1] - ts[lo], abs=1e-9)
        s = (ts[lo:hi] - tk) / W
        d = min(deg, n - 1)
        # A (nearly) singular window (e.g. 3 samples, two of them in one burst) is fitted at a
        # lower degree (solve_fit: det(AᵀA) <= 1e-9 × the product of its diagonal, Hadamard's
        # ratio): then the least squares of that degree.
        while d > 0:
            N = np.vander(s, d + 1, increasing=True).T @ np.vander(s, d + 1, increasing=True)
            if abs(np.linalg.det(N)) > 1e-9 * abs(np.prod(np.diag(N))):
                break
            d -= 1
        A = np.vander(s, d + 1, increasing=True)
        a = np.linalg.lstsq(A, xs[lo:hi], rcond=None)[0]
        want = (a[0], a[1] / W if d >= 1 else 0.0, 2.0 * a[2] / W**2 if d >= 2 else 0.0)
        cond = float(np.linalg.cond(A))
        # Normal equations against QR: round-off of cond(A)^2 eps, on the scale of x.
        scale = float(np.max(np.abs(xs[lo:hi])))
        err = (abs(got[0] - want[0]), abs(got[1] - want[1]) * W, abs(got[2] - want[2]) * W**2)
        worst = np.maximum(worst, np.array(err) / (scale * max(cond, 1.0) ** 2))
        checked += 1
    assert checked == 300
    print("worst relative errors (value, rate W, second derivative W^2):", worst)
    assert (worst <= 1e-13).all(), worst  # < 1000 eps


def test_median_is_numpy_median_bit_for_bit():
    rng = np.random.default_rng(3)
    for n in (1, 2, 3, 4, 5, 17, 128, 255, 256):
        for _ in range(100):
            a = rng.normal(size=n) * 10.0 ** rng.uniform(-6.0, 6.0)
            if n > 3:
                a[: n // 3] = a[n // 3]  # ties
            got = median(a)
            assert type(got) is float
            assert got == float(np.median(a))
