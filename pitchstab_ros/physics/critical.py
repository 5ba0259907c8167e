"""Critical altitudes of coasting flight (Eqs 17-18 and the exact Sonin root).

Scalar inputs return a Python float, or None where the paper has no critical altitude.
Array inputs return an ndarray with NaN where there is none (documented, so that a monitor can
publish "NaN where none"); all inputs must be finite.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from . import _checks

J0_FIRST_ZERO_Y0 = 0.8935769662791675  # first zero of Y0 (A&S Table 9.5: 0.89357 69663)
ASCENT_FACTOR_EXACT = (2.0 / J0_FIRST_ZERO_Y0) ** 2  # (2/j)^2 = 5.009519...
ASCENT_FACTOR_PAPER = 5.0


def _result(values: np.ndarray, scalar_in: bool):
    if scalar_in:
        v = float(values.reshape(-1)[0])
        return None if math.isnan(v) else v
    return values


def critical_altitude_ascent(k1: ArrayLike, k2: ArrayLike, beta: ArrayLike, method: str = "exact"):
    """Altitude above which a coasting ascent stops oscillating (Eq 17).

    .. math:: y = β^{−1} \\ln[(2/j)^2 (k_1 + k_2)]

    with j = 0.8935769663 the first zero of Y0 (``method="exact"``), or the paper's factor 5
    (``method="paper"``, about 0.0019/β ≈ 13 m lower). Above it α grows linearly in Y
    (tumbling). Result is measured from the reference altitude of ρ0 and may be negative.

    Parameters
    ----------
    k1, k2 : array_like
        Constants of Eq 10 (ascent, δ0 > 0).
    beta : array_like
        Inverse scale height, 1/m (> 0).
    method : {"exact", "paper"}

    Returns
    -------
    float, None or ndarray
        y_crit, m. None (scalar) / NaN (array) when k1 + k2 <= 0: no oscillation at all.
    """
    scalar_in = all(np.ndim(a) == 0 for a in (k1, k2, beta))
    k1 = _checks.finite("k1", k1)
    k2 = _checks.finite("k2", k2)
    beta = _checks.positive("beta", beta, "1/m", "fit beta to the measured density")
    if method == "exact":
        factor = ASCENT_FACTOR_EXACT
    elif method == "paper":
        factor = ASCENT_FACTOR_PAPER
    else:
        raise ValueError(f"method must be 'exact' or 'paper', got {method!r}")
    s = np.broadcast_to(k1 + k2, np.broadcast(k1, k2, beta).shape)
    ok = s > 0.0
    y = np.full(s.shape, np.nan)
    y[ok] = np.log(factor * s[ok]) / np.broadcast_to(beta, s.shape)[ok]  # Eq 17
    return _result(y, scalar_in)


def sonin_polynomial(X: ArrayLike, k1: float, k2: float, k3: float):
    """P(X) = e^{3Y}(C' + 2BC) of Eq 10 with X = e^Y (§5): P < 0 means the envelope grows.

    ' is d/dY; B = 2k1 e^{−Y}, C = k2 e^{−Y} + k3 e^{−2Y}.
    """
    X = _checks.positive("X", X, "(X = exp(beta*y))")
    k1 = _checks.scalar("k1", k1)
    k2 = _checks.scalar("k2", k2)
    k3 = _checks.scalar("k3", k3)
    return _checks.out(-k2 * X**2 + (4.0 * k1 * k2 - 2.0 * k3) * X + 4.0 * k1 * k3)


def critical_altitude_descent(
    k1: ArrayLike, k2: ArrayLike, k3: ArrayLike, beta: ArrayLike, method: str = "exact"
):
    """Altitude below which the pitch envelope grows in a coasting descent (§5, Eq 18).

    - ``"exact"``: the largest root of P(X) (Sonin-Pólya),
      X* = 2k1 − k3/k2 + √(4k1² + (k3/k2)²), y* = β^{−1} ln X*.
    - ``"eq18"``: y = β^{−1} ln(4k1 − k3/k2), the paper's second approximation.
    - ``"allen"``: y = β^{−1} ln(4k1), Allen's first approximation.

    Parameters
    ----------
    k1, k2, k3 : array_like
        Constants of Eq 10 (descent, δ0 < 0).
    beta : array_like
        Inverse scale height, 1/m (> 0).
    method : {"exact", "eq18", "allen"}

    Returns
    -------
    float, None or ndarray
        y*, m above the reference altitude of ρ0. None (scalar) / NaN (array) when there is no
        critical altitude: k1 <= 0 (the envelope shrinks all the way down, §5), or k2 <= 0
        (statically unstable at altitude, c < 0: no oscillation whose envelope could turn), or
        for "eq18" when 4k1 − k3/k2 <= 0.
    """
    scalar_in = all(np.ndim(a) == 0 for a in (k1, k2, k3, beta))
    k1 = _checks.finite("k1", k1)
    k2 = _checks.finite("k2", k2)
    k3 = _checks.finite("k3", k3)
    beta = _checks.positive("beta", beta, "1/m", "fit beta to the measured density")
    if method not in ("exact", "eq18", "allen"):
        raise ValueError(f"method must be 'exact', 'eq18' or 'allen', got {method!r}")
    shape = np.broadcast(k1, k2, k3, beta).shape
    k1, k2, k3, beta = (np.broadcast_to(a, shape) for a in (k1, k2, k3, beta))
    ok = (k1 > 0.0) & (k2 > 0.0)
    X = np.full(shape, np.nan)
    eps = np.where(ok, k3 / np.where(k2 == 0.0, 1.0, k2), 0.0)
    if method == "exact":
        X[ok] = 2.0 * k1[ok] - eps[ok] + np.sqrt(4.0 * k1[ok] ** 2 + eps[ok] ** 2)  # §5 X*
    elif method == "eq18":
        X[ok] = 4.0 * k1[ok] - eps[ok]  # Eq 18
    else:
        X[ok] = 4.0 * k1[ok]  # Allen
    good = ok & (X > 0.0)
    y = np.full(shape, np.nan)
    y[good] = np.log(X[good]) / beta[good]
    return _result(y, scalar_in)
