"""The monitor's hand-written fits against the library they stand in for (numbers to round-off)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pitchstab_ros import physics
from pitchstab_ros.monitor.estimate import fit_beta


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
