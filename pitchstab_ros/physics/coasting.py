"""Coasting flight in an exponential atmosphere: Eq 10, its constants and its solutions (9-16).

With T = 0, ρ = ρ0 e^{−Y}, Y = βy and dY/dt = βV sin γ0 (Eq 9), the pitch equation in Y is

    α_YY + 2k1 e^{−Y} α_Y + (k2 e^{−Y} + k3 e^{−2Y}) α = 0                       (Eq 10)
"""

from __future__ import annotations

import math

import mpmath
import numpy as np
from numpy.typing import ArrayLike
from scipy import special

from . import _checks, kernels
from .vehicle import Vehicle, constants_of


def coasting_constants(vehicle: Vehicle, rho0: ArrayLike, beta: ArrayLike, gamma0: ArrayLike):
    """The constants k1, k2, k3 and δ0 of Eq 10 (Eqs 11-14).

    Parameters
    ----------
    vehicle : Vehicle
    rho0 : array_like
        Density at y = 0 of the exponential atmosphere ρ = ρ0 e^{−βy}, kg/m^3 (> 0).
    beta : array_like
        Inverse scale height β, 1/m (> 0; about 1/7000 in the lower atmosphere).
    gamma0 : array_like
        Steady flight-path angle, rad, positive up; 0 < |γ0| <= π/2 (level flight has no
        Eq 10: use the constant-speed or constant-acceleration forms).

    Returns
    -------
    k1, k2, k3, delta0 : float or ndarray
        Dimensionless. δ0 has the sign of γ0 (descent: δ0 < 0).
    """
    k = constants_of(vehicle)
    rho0 = _checks.density("rho0", rho0)
    beta = _checks.positive("beta", beta, "1/m", "fit beta to the measured density")
    gamma0 = _checks.finite("gamma0", gamma0, "rad")
    if np.any(np.abs(gamma0) > 0.5 * math.pi):
        bad = gamma0[np.abs(gamma0) > 0.5 * math.pi].reshape(-1)[0]
        raise ValueError(
            f"gamma0 must be within [-pi/2, pi/2] rad, got {bad!r}; it is in radians, not degrees"
        )
    sin_g = np.sin(gamma0)
    if np.any(np.abs(sin_g) < 1e-9):
        raise ValueError(
            "gamma0 must not be 0 (level flight): Eq 10 needs a climb or a descent; "
            "use constant_velocity_coefficients or constant_acceleration_parameters"
        )
    return tuple(_checks.out(a) for a in kernels.coasting_constants(k, rho0, beta, gamma0))


def _allen_args(Y: ArrayLike, k1: float, k2: float):
    Y = _checks.finite("Y", Y, "(Y = beta*y)")
    k1 = _checks.scalar("k1", k1)
    k2 = _checks.scalar("k2", k2)
    return Y, k1, k2, k1 + k2


def allen_solution(Y: ArrayLike, k1: float, k2: float, C1: float, C2: float = 0.0):
    """Allen's Bessel solution of Eq 10 (Eqs 15-16).

    .. math:: α = [C_1 J_0(z) + C_2 Y_0(z)]\\,e^{k_1 e^{−Y}},\\quad z = 2\\sqrt{k_1+k_2}\\,e^{−Y/2}

    Exact iff k3 = k1². When k1 + k2 < 0 the (I0, K0) branch is used, with
    z = 2√(−(k1+k2)) e^{−Y/2}: α = [C1 I0(z) + C2 K0(z)] e^{k1 e^{−Y}}. When k1 + k2 = 0 the
    normal form is w'' = 0 and α = (C1 + C2·Y) e^{k1 e^{−Y}}.

    Parameters
    ----------
    Y : array_like
        βy, dimensionless.
    k1, k2 : float
        Constants of Eq 10 (Eqs 11-12).
    C1, C2 : float
        Coefficients of the first (J0 / I0 / 1) and second (Y0 / K0 / Y) solutions, rad.
        Re-entry: C2 = 0 and α(Y→∞) = C1. Ascent: both from the initial state
        (:func:`allen_constants`).

    Returns
    -------
    float or ndarray
        α, rad (same units as C1, C2).
    """
    Y, k1, k2, s = _allen_args(Y, k1, k2)
    C1 = _checks.scalar("C1", C1, "rad")
    C2 = _checks.scalar("C2", C2, "rad")
    x = np.exp(-Y)
    if s > 0.0:
        z = 2.0 * math.sqrt(s) * np.exp(-0.5 * Y)  # Eq 16
        bes = C1 * special.j0(z)
        if C2 != 0.0:
            bes = bes + C2 * special.y0(z)
        alpha = bes * np.exp(k1 * x)  # Eq 15
    elif s < 0.0:
        z = 2.0 * math.sqrt(-s) * np.exp(-0.5 * Y)
        alpha = C1 * special.i0e(z) * np.exp(z + k1 * x)
        if C2 != 0.0:
            alpha = alpha + C2 * special.k0e(z) * np.exp(k1 * x - z)
    else:
        alpha = (C1 + C2 * Y) * np.exp(k1 * x)
    return _checks.out(alpha)


def allen_basis(Y: ArrayLike, k1: float, k2: float):
    """The two solutions of Allen's form and their Y-derivatives: (f1, f1_Y, f2, f2_Y).

    f1 = E·J0(z), f2 = E·Y0(z) (or I0, K0 when k1 + k2 < 0; 1, Y when k1 + k2 = 0), with
    E = exp(k1 e^{−Y}) and dα/dY = E[(C1 J1 + C2 Y1) z/2 − k1 e^{−Y}(C1 J0 + C2 Y0)] (§4).
    """
    Y, k1, k2, s = _allen_args(Y, k1, k2)
    x = np.exp(-Y)
    E = np.exp(k1 * x)
    if s > 0.0:
        z = 2.0 * math.sqrt(s) * np.exp(-0.5 * Y)
        b1, b1d = special.j0(z), special.j1(z) * z / 2.0
        b2, b2d = special.y0(z), special.y1(z) * z / 2.0
    elif s < 0.0:
        z = 2.0 * math.sqrt(-s) * np.exp(-0.5 * Y)
        b1, b1d = special.i0(z), -special.i1(z) * z / 2.0
        b2, b2d = special.k0(z), special.k1(z) * z / 2.0
    else:
        b1, b1d = np.ones_like(Y), np.zeros_like(Y)
        b2, b2d = Y, np.ones_like(Y)
    f1 = E * b1
    f2 = E * b2
    f1d = E * (b1d - k1 * x * b1)
    f2d = E * (b2d - k1 * x * b2)
    return tuple(_checks.out(a) for a in (f1, f1d, f2, f2d))


def allen_constants(Y0: float, alpha0: float, alpha_Y0: float, k1: float, k2: float):
    """C1, C2 of Allen's solution through α(Y0) = alpha0, dα/dY(Y0) = alpha_Y0.

    Parameters
    ----------
    Y0 : float
        βy at the initial state.
    alpha0 : float
        α at Y0, rad.
    alpha_Y0 : float
        dα/dY at Y0, rad (= α̇ / (βV sin γ0)).
    k1, k2 : float

    Returns
    -------
    C1, C2 : float
    """
    Y0 = _checks.scalar("Y0", Y0)
    a0 = _checks.scalar("alpha0", alpha0, "rad")
    ad0 = _checks.scalar("alpha_Y0", alpha_Y0, "rad")
    f1, f1d, f2, f2d = allen_basis(Y0, k1, k2)
    det = f1 * f2d - f2 * f1d
    if not math.isfinite(det) or det == 0.0:
        raise ValueError(
            f"Allen's basis is singular or overflows at Y0 = {Y0!r} (k1 + k2 = {k1 + k2!r}); "
            "start the fit at a higher altitude"
        )
    C1 = (a0 * f2d - f2 * ad0) / det
    C2 = (f1 * ad0 - a0 * f1d) / det
    return float(C1), float(C2)


def kummer_solution(Y: ArrayLike, k1: float, k2: float, k3: float, alpha_E: float = 1.0):
    """The exact solution of Eq 10 that is bounded as Y → ∞, with α(∞) = alpha_E (§4).

    .. math:: α = α_E\\,e^{(k_1 − κ)e^{−Y}}\\,M(a, 1, 2κe^{−Y}),\\quad
              κ = \\sqrt{k_1^2 − k_3},\\quad a = ½ − (k_1+k_2)/(2κ)

    κ is imaginary when k3 > k1²; the result is still real (the expression is even in κ).
    As κ → 0 it is Allen's solution with C2 = 0, which is used when |k1² − k3| is below
    1e-13 of k1² + |k3|. Evaluated with ``mpmath.hyp1f1`` point by point (about 0.1-1 ms a
    point: use it for references and short arrays; see bench/bench_physics.py).

    Parameters
    ----------
    Y : array_like
        βy, dimensionless.
    k1, k2, k3 : float
        Constants of Eq 10.
    alpha_E : float
        α at Y → ∞ (the top of the atmosphere), rad.

    Returns
    -------
    float or ndarray
        α, rad.
    """
    Yarr = _checks.finite("Y", Y, "(Y = beta*y)")
    k1 = _checks.scalar("k1", k1)
    k2 = _checks.scalar("k2", k2)
    k3 = _checks.scalar("k3", k3)
    aE = _checks.scalar("alpha_E", alpha_E, "rad")
    kappa2 = k1 * k1 - k3
    if abs(kappa2) <= 1e-13 * (k1 * k1 + abs(k3)):
        return allen_solution(Yarr, k1, k2, aE, 0.0)
    kappa = mpmath.sqrt(mpmath.mpf(kappa2))  # real or imaginary
    a = mpmath.mpf(0.5) - (mpmath.mpf(k1) + k2) / (2 * kappa)
    flat = Yarr.reshape(-1)
    res = np.empty(flat.shape, dtype=np.float64)
    for i, yv in enumerate(flat.tolist()):
        x = mpmath.exp(-mpmath.mpf(yv))
        val = mpmath.exp((k1 - kappa) * x) * mpmath.hyp1f1(a, 1, 2 * kappa * x)
        res[i] = float(mpmath.re(val))
    res *= aE
    if not np.all(np.isfinite(res)):
        raise ValueError(
            f"kummer_solution overflows float64 for k1={k1!r}, k2={k2!r}, k3={k3!r} "
            f"down to Y={float(flat.min())!r}; evaluate at higher Y"
        )
    return _checks.out(res.reshape(Yarr.shape))


def coasting_wkb_envelope(Y: ArrayLike, k1: float, k2: float, k3: float):
    r"""WKB envelope of Eq 10 in closed form, relative to its value at Y[0] (§7).

    .. math:: |α| ∝ \exp(k_1 e^{−Y})\,[(k_1+k_2)e^{−Y} + (k_3 − k_1^2)e^{−2Y}]^{−1/4}

    (Liouville form of Eq 10 in Y). Valid only where z = 2√(k1+k2) e^{−Y/2} ≫ 1: it fails near
    the ascent critical altitude (Eq 17), where the exact forms (:func:`allen_solution`,
    :func:`kummer_solution`) are needed.

    Parameters
    ----------
    Y : array_like
        1-D samples of βy (dimensionless), in either direction (descent: decreasing).
    k1, k2, k3 : float
        Constants of Eq 10 (Eqs 11-13).

    Returns
    -------
    ndarray
        |α|/|α|(Y[0]) along ``Y``, dimensionless (1 at the first sample).

    Raises
    ------
    ValueError
        Where (k1+k2)e^{−Y} + (k3 − k1²)e^{−2Y} <= 0 at some sample: Eq 10 does not oscillate
        there and the envelope is undefined.
    """
    Y = _checks.finite("Y", Y, "(Y = beta*y)")
    if Y.ndim != 1 or Y.size < 1:
        raise ValueError(f"Y must be a 1-D array of at least 1 sample, got shape {Y.shape}")
    k1 = _checks.scalar("k1", k1)
    k2 = _checks.scalar("k2", k2)
    k3 = _checks.scalar("k3", k3)
    lnE, Q = kernels.coasting_log_envelope(np.exp(-Y), k1, k2, k3)
    _checks.positive_along(
        "(k1+k2)e^-Y + (k3-k1^2)e^-2Y",
        Q,
        "Y",
        Y,
        "the WKB envelope of Eq 10",
        "Eq 10 does not oscillate there: use allen_solution or kummer_solution",
    )
    rel = np.exp(lnE - lnE[0])  # §7
    if not np.all(np.isfinite(rel)):
        raise ValueError(
            f"coasting_wkb_envelope overflows float64 for k1={k1!r}, k2={k2!r}, k3={k3!r} "
            f"down to Y={float(Y.min())!r}; evaluate over a shorter span of Y"
        )
    return rel
