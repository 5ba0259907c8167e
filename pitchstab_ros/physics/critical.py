"""Critical altitudes of coasting flight (Eqs 17-18 and the exact Sonin root).

Scalar inputs return a Python float, or None where the paper has no critical altitude.
Array inputs return an ndarray with NaN where there is none (documented, so that a monitor can
publish "NaN where none"); all inputs must be finite.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from . import _checks, kernels
from .kernels import ASCENT_FACTOR_EXACT, ASCENT_FACTOR_PAPER, J0_FIRST_ZERO_Y0

__all__ = [
    "ASCENT_FACTOR_EXACT",
    "ASCENT_FACTOR_PAPER",
    "J0_FIRST_ZERO_Y0",
    "critical_altitude_ascent",
    "critical_altitude_descent",
    "sonin_polynomial",
]


def _call(kernel, args: tuple, method: str):
    """The kernel on Python floats when every input is a scalar (float or None out), else on
    the broadcast arrays (ndarray with NaN where none)."""
    if all(np.ndim(a) == 0 for a in args):
        return kernel(*(float(a) for a in args), method)
    return kernel(*np.broadcast_arrays(*args), method)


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
    k1 = _checks.finite("k1", k1)
    k2 = _checks.finite("k2", k2)
    beta = _checks.positive("beta", beta, "1/m", "fit beta to the measured density")
    if method not in ("exact", "paper"):
        raise ValueError(f"method must be 'exact' or 'paper', got {method!r}")
    return _call(kernels.critical_altitude_ascent, (k1, k2, beta), method)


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
    k1 = _checks.finite("k1", k1)
    k2 = _checks.finite("k2", k2)
    k3 = _checks.finite("k3", k3)
    beta = _checks.positive("beta", beta, "1/m", "fit beta to the measured density")
    if method not in ("exact", "eq18", "allen"):
        raise ValueError(f"method must be 'exact', 'eq18' or 'allen', got {method!r}")
    return _call(kernels.critical_altitude_descent, (k1, k2, k3, beta), method)
