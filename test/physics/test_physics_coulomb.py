"""The fast Coulomb functions against mpmath (coulombf, coulombg) across η0 and ρ."""

import math

import mpmath
import numpy as np
import pytest

from pitchstab_ros.physics import coulomb_fg

TOL = 1e-11  # stated accuracy: |error| <= 1e-11 * max(1, |F0|, |G0|)


def _mp_values(eta, rho):
    return np.array(
        [[float(mpmath.coulombf(0, eta, r)), float(mpmath.coulombg(0, eta, r))] for r in rho]
    ).T


@pytest.mark.parametrize("eta", [-0.5, -0.1, 0.0, 0.001, 0.3, 1.0, 1.7, 2.0])
def test_fast_matches_mpmath(eta):
    rho = np.concatenate([np.geomspace(1e-3, 1e3, 25), [0.5, 1.0, 2.0 * abs(eta) + 1e-3, 30.0]])
    ref = _mp_values(eta, rho)
    F, G, _dF, _dG = coulomb_fg(eta, rho)
    scale = np.maximum(1.0, np.maximum(np.abs(ref[0]), np.abs(ref[1])))
    assert np.max(np.abs(F - ref[0]) / scale) < TOL
    assert np.max(np.abs(G - ref[1]) / scale) < TOL


@pytest.mark.parametrize("eta", [-0.5, 0.3, 2.0])
def test_fast_derivatives_match_mpmath_differentiation(eta):
    """F0', G0' against mpmath numerical differentiation (independent of the A&S recurrence
    that method="mpmath" uses)."""
    rho = np.array([0.01, 0.7, 3.0, 12.0, 27.0, 150.0])
    _F, _G, dF, dG = coulomb_fg(eta, rho)
    for i, r in enumerate(rho.tolist()):
        rF = float(mpmath.diff(lambda x: mpmath.coulombf(0, eta, x), r))
        rG = float(mpmath.diff(lambda x: mpmath.coulombg(0, eta, x), r))
        scale = max(1.0, abs(rF), abs(rG))
        assert abs(dF[i] - rF) < TOL * scale and abs(dG[i] - rG) < TOL * scale


def test_eta_zero_is_sine_cosine():
    rho = np.linspace(0.01, 80.0, 500)
    F, G, dF, dG = coulomb_fg(0.0, rho)
    np.testing.assert_allclose(F, np.sin(rho), atol=1e-12)
    np.testing.assert_allclose(G, np.cos(rho), atol=1e-12)
    np.testing.assert_allclose(dF, np.cos(rho), atol=1e-12)
    np.testing.assert_allclose(dG, -np.sin(rho), atol=1e-12)


@pytest.mark.parametrize("eta", [-0.5, 0.4, 2.0, 5.0])
def test_wronskian_is_one(eta):
    rho = np.geomspace(0.05, 300.0, 300)
    F, G, dF, dG = coulomb_fg(eta, rho)
    W = dF * G - F * dG
    assert np.max(np.abs(W - 1.0)) < 1e-10


def test_large_eta_falls_back_to_mpmath():
    rho = np.array([5.0, 40.0])
    got = np.array(coulomb_fg(12.0, rho))
    assert got[0, 1] == pytest.approx(float(mpmath.coulombf(0, 12.0, 40.0)), rel=1e-12)


def test_shapes_and_scalars():
    F, G, dF, dG = coulomb_fg(0.3, 7.0)
    assert all(isinstance(v, float) for v in (F, G, dF, dG))
    F2, *_ = coulomb_fg(0.3, np.full((2, 3), 7.0))
    assert F2.shape == (2, 3) and F2[1, 2] == pytest.approx(F, rel=1e-15)
    assert math.isfinite(F)
