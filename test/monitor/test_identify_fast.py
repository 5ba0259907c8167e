"""The identification's fast path (monitor/identify.py, identify_block.py, identify_fit.py) against
the estimator as it was before it was made faster (identify_reference.py, pitchstab_ros at
b11f50f): every tick's estimate of simulated flights with and without q, with the right and
wrong vehicle files, the same to 1e-8 relative (the sums are only reordered: a cumulative product
for the test functions, one matrix product for the kernel, the 3 × 3 algebra by cofactors), the
flags identical; and its pieces against their direct forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from identify_reference import ReferenceIdentifier
from identify_reference import difference_gain_of as reference_gains
from identify_reference import fourier_fit as reference_fit

from pitchstab_ros.monitor import Monitor
from pitchstab_ros.monitor.identify_block import test_functions
from pitchstab_ros.monitor.identify_fit import (
    KAPPA,
    correlation_of,
    difference_gain_of,
    fourier_fit,
)
from pitchstab_ros.sim.scenario import load_scenario
from pitchstab_ros.sim.sensors import SensorSpec, monitor_samples, sample_sensors
from pitchstab_ros.sim.validate import monitor_config_for
from pitchstab_ros.sim.validate_identification import (
    ALPHA_NOISE_RAD,
    ALPHA_RATE_HZ,
    GYRO_NOISE_RAD_S,
)

RTOL = 1e-8
FLAGS = ("converged", "identifiable", "pitch_rate")


def _close(new, ref, field):
    if field in FLAGS:
        assert new == ref, field
        return
    if field == "covariance":
        scale = math.sqrt(abs(ref[0] * ref[2])) if math.isfinite(ref[0] * ref[2]) else 0.0
        for x, y in zip(new, ref, strict=True):
            _close(x, y, "")
        if math.isfinite(ref[1]):
            assert abs(new[1] - ref[1]) <= RTOL * scale, (new, ref)
        return
    if math.isnan(ref):
        assert math.isnan(new), (field, new, ref)
    else:
        assert new == pytest.approx(ref, rel=RTOL, abs=0.0), field


@pytest.mark.parametrize(
    ("scenario", "with_q", "key", "factor", "seed"),
    [
        ("reentry_probe", False, None, 1.0, 1),
        ("reentry_probe", True, "vehicle.Cm_alpha", 0.7, 2),
        ("constant_speed", True, "vehicle.Cm_q", 3.0, 3),
        ("constant_speed", False, "vehicle.Cm_alpha", 1.3, 4),
        ("slender_reentry", False, "vehicle.Cm_q", 0.3, 5),
    ],
)
def test_every_tick_as_before(scenario, with_q, key, factor, seed):
    """The Monitor's identifier and the reference fed the same arguments at every tick of a
    seeded flight: the same identification to 1e-8 (and at least one identifiable tick)."""
    sc = load_scenario(scenario)
    specs = dict(sc.sensors)
    specs["alpha"] = SensorSpec(ALPHA_RATE_HZ, ALPHA_NOISE_RAD)
    over: dict[str, object] = {"inputs.alpha.enabled": True, "identification.enabled": True}
    if with_q:
        specs["pitch_rate"] = SensorSpec(ALPHA_RATE_HZ, GYRO_NOISE_RAD_S)
        over["inputs.pitch_rate.enabled"] = True
    if key is not None:
        v = sc.vehicle
        over[key] = (v.Cm_q if key == "vehicle.Cm_q" else v.Cm_alpha) * factor
    mon = Monitor(monitor_config_for(sc, over))
    idf = mon._ident.identifier
    ref = ReferenceIdentifier(idf.forgetting_factor, idf.min_excitation)
    fast = idf.update
    pairs = []

    def both(t, x, tk, state, vk, omega, q=None):
        ref.forgetting_factor, ref.min_excitation = idf.forgetting_factor, idf.min_excitation
        got = fast(t, x, tk, state, vk, omega, q)
        pairs.append((got, ref.update(t.copy(), x.copy(), tk, state, vk, omega, q)))
        return got

    idf.update = both
    for s in monitor_samples(sample_sensors(sc.simulate(), specs, seed)):
        mon.push(s)
    assert mon.internal_errors == 0
    for got, want in pairs:  # (compared here: the tick would count an assertion as an error)
        for field, a, b in zip(got._fields, got, want, strict=True):
            _close(a, b, field)
    assert len(pairs) > 100 and any(got.identifiable for got, _w in pairs)


def test_fourier_fit_as_the_direct_form():
    """fourier_fit with the noise shape given apart, the errors-in-variables Gram and the
    Bartlett taper against the reference's direct products (C = diag(λ) corr diag(λ)ᴴ)."""
    rng = np.random.default_rng(3)
    n = KAPPA.size
    corr = correlation_of(KAPPA, 0.03)
    k = np.abs(np.subtract.outer(np.arange(2 * n) // 2, np.arange(2 * n) // 2))
    taper = np.maximum(0.0, 1.0 - k / 4.0)
    for _ in range(20):
        phi = rng.normal(size=(n, 3)) + 1j * rng.normal(size=(n, 3))
        phi[:, 1] *= 30.0
        y = phi @ np.array([1.5, -0.2, 3.0]) + 0.1 * (rng.normal(size=n) + 1j * rng.normal(size=n))
        lam = rng.normal(size=n) + 1j * rng.normal(size=n)
        gram = np.zeros((3, 3))
        gram[0, 0] = 0.1 * float(np.vdot(phi[:, 0], phi[:, 0]).real)
        got = fourier_fit(phi, y, corr, taper, 9.0, gram, lam)
        want = reference_fit(phi, y, lam[:, None] * corr * lam.conj()[None, :], taper, 9.0, gram)
        for a, b in zip(got, want, strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-11, atol=0.0)
        # the noise floor: below the residuals' power nothing changes, above it the bound
        # is the floor's (an exact fit: no residual at all, the bound the floor's alone)
        assert fourier_fit(phi, y, corr, taper, 9.0, gram, lam, 1e-12)[1] == pytest.approx(
            got[1], rel=1e-12
        )
        exact = phi @ got[0]
        floored = fourier_fit(phi, exact, corr, None, 9.0, gram, lam, 0.25)
        want = reference_fit(phi, exact, lam[:, None] * corr * lam.conj()[None, :], None, 9.0,
                             gram, 0.25)  # fmt: skip
        np.testing.assert_allclose(floored[1], want[1], rtol=1e-11, atol=1e-300)
        assert np.all(np.diag(floored[1]) > 0.0)
    singular = np.ones((n, 3), dtype=complex)
    assert fourier_fit(singular, y, corr) is None
    assert reference_fit(singular, y, corr) is None


def test_difference_gains_and_test_functions_as_the_direct_form():
    """The difference gains (also where |z| < 1e-8: the limit 1) and the test functions
    e^(−iκψ) by the cumulative product against numpy's direct forms."""
    s = (0.03 + np.arange(4.0))[None, :] - 1j * KAPPA[:, None]
    for x in (0.0, 1e-12, 1e-3, 0.2, 1.5):
        z = (s * x).ravel()
        for a, b in zip(difference_gain_of(z), reference_gains(z), strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-14, atol=0.0)
    psi = np.linspace(-300.0, 0.0, 997)
    direct = np.exp(np.multiply.outer(psi, -1j * KAPPA))
    np.testing.assert_allclose(test_functions(psi), direct, rtol=0.0, atol=1e-11)
