"""Regular and irregular Coulomb wave functions F0(η, ρ), G0(η, ρ) and their ρ-derivatives.

scipy has none and mpmath's ``coulombg`` costs milliseconds a point, so the fast path here is:

- ρ >= P(η) = 25 + 4|η|: the asymptotic expansion of H⁺ = G0 + iF0 (DLMF 33.11.1),
  e^{iθ} Σ (a)_k (b)_k / (k! (2iρ)^k), a = 1 + iη, b = iη, θ = ρ − η ln 2ρ + arg Γ(1 + iη),
  summed to the smallest term (below 1e-16 there);
- ρ < P: the Coulomb equation w'' + (1 − 2η/ρ) w = 0 propagated down from P, exactly as a
  linear ODE, with 6-stage Gauss-Legendre collocation (order 12) on steps of at most
  min(0.75, ρ/4, 0.75/√|1 − 2η/ρ|), the output points being step ends;
- ρ <= 1: F0 and F0' from their power series (DLMF 33.6.1), F0 = C0(η) Σ A_k ρ^k.

Accuracy (test/physics/test_coulomb.py, against mpmath): |error| <= 1e-11·max(1, |F0|, |G0|)
for η in [−0.5, 2] and ρ in [1e-3, 1e3]. |η| > 10 falls back to mpmath (slow, documented).
``method="mpmath"`` is the full-accuracy reference (mpmath ``coulombf``/``coulombg``, with
F0' = (1/ρ + η)F0 − √(1+η²)F1, A&S 14.2.2).
"""

from __future__ import annotations

import functools
import math

import mpmath
import numpy as np
from numpy.typing import ArrayLike
from scipy import special

from . import _checks, kernels

FAST_ETA_MAX = 10.0
_GL_S = 6
_gl_x, _gl_w = np.polynomial.legendre.leggauss(_GL_S)
_GL_C = 0.5 * (_gl_x + 1.0)  # nodes on [0, 1]
_GL_B = 0.5 * _gl_w


def _gl_matrix() -> np.ndarray:
    """Collocation matrix a_ij = ∫_0^{c_i} ℓ_j(s) ds of Gauss-Legendre collocation."""
    s = _GL_S
    V = np.vander(_GL_C, s, increasing=True)  # V[i, k] = c_i^k
    # ℓ_j(x) = Σ_k coef[k, j] x^k, with V @ coef = I
    coef = np.linalg.solve(V, np.eye(s))
    powers = np.arange(1, s + 1)
    integ = (_GL_C[:, None] ** powers[None, :]) / powers[None, :]  # ∫_0^{c_i} x^k dx
    return integ @ coef


_GL_A = _gl_matrix()


def _asymptotic_coefficients(eta: float, rho_min: float) -> list[complex]:
    """c_k = (a)_k (b)_k / k! of DLMF 33.11.1, up to the smallest term at rho_min (< 1e-17)."""
    a, b = 1.0 + 1j * eta, 1j * eta
    coefs = [1.0 + 0j]
    c = 1.0 + 0j
    size = 1.0
    for k in range(400):
        c = c * (a + k) * (b + k) / (k + 1)
        term = abs(c) / (2.0 * rho_min) ** (k + 1)
        if term > size:  # the asymptotic series turned: rho_min is too small for it
            break
        coefs.append(c)
        size = term
        if term < 1e-17:
            break
    return coefs


def _asymptotic(eta: float, rho: np.ndarray):
    """F0, G0, F0', G0' from the asymptotic series of H⁺ (DLMF 33.11.1), valid for large ρ."""
    sigma0 = float(np.imag(special.loggamma(1.0 + 1j * eta)))
    theta = rho - eta * np.log(2.0 * rho) + sigma0
    coefs = _asymptotic_coefficients(eta, float(np.min(rho)))
    x = 1.0 / (2j * rho)
    S = np.full(rho.shape, coefs[-1], dtype=np.complex128)
    T = np.full(rho.shape, (len(coefs) - 1) * coefs[-1], dtype=np.complex128)
    for k in range(len(coefs) - 2, -1, -1):  # Horner for S = Σ c_k x^k and T = Σ k c_k x^k
        S = S * x + coefs[k]
        T = T * x + k * coefs[k]
    dS = -T / rho
    phase = np.exp(1j * theta)
    H = phase * S
    dH = phase * (1j * (1.0 - eta / rho) * S + dS)
    return H.imag, H.real, dH.imag, dH.real


def _series_F(eta: float, rho: np.ndarray):
    """F0 and F0' from the power series in ρ (DLMF 33.6.1), for ρ <= 2."""
    x = 2.0 * math.pi * eta
    C0 = math.sqrt(x / math.expm1(x)) if eta != 0.0 else 1.0
    # F0/C0 = Σ a_n ρ^n, a_1 = 1, a_2 = η, a_n = (2η a_{n-1} − a_{n-2}) / (n(n−1))
    r_max = float(np.max(rho))
    coefs = [0.0, 1.0, eta]
    for n in range(3, 120):
        coefs.append((2.0 * eta * coefs[-1] - coefs[-2]) / (n * (n - 1)))
        if n > 8 and (abs(coefs[-1]) + abs(coefs[-2])) * r_max ** (n - 1) < 1e-18:
            break
    c = np.array(coefs)
    F = np.polynomial.polynomial.polyval(rho, c)
    dF = np.polynomial.polynomial.polyval(rho, c[1:] * np.arange(1, c.size))
    return C0 * F, C0 * dF


def _propagators(eta: float, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
    """2x2 propagators of [w, w'] from p0 to p1 (arrays) for w'' + (1 − 2η/p) w = 0."""
    h = p1 - p0
    pts = p0[:, None] + h[:, None] * _GL_C[None, :]
    q = 1.0 - 2.0 * eta / pts  # (N, s)
    A = _GL_A
    # (I + h^2 A Q A) v = w0' 1 − h w0 A Q 1 ;  u = w0 1 + h A v
    AQ = A[None, :, :] * q[:, None, :]
    M = np.eye(_GL_S)[None] + (h**2)[:, None, None] * (AQ @ A)
    ones = np.ones(_GL_S)
    rhs_w0 = -(h[:, None]) * (AQ @ ones)  # w0 = 1, w0' = 0
    rhs_dw0 = np.broadcast_to(ones, rhs_w0.shape)  # w0 = 0, w0' = 1
    rhs = np.stack([rhs_w0, rhs_dw0], axis=-1)
    v = np.linalg.solve(M, rhs)  # (N, s, 2)
    u0 = np.stack([np.ones_like(rhs_w0), np.zeros_like(rhs_w0)], axis=-1)
    u = u0 + h[:, None, None] * (A[None] @ v)
    bw = _GL_B[None, :, None]
    w1 = np.array([1.0, 0.0])[None, :] + h[:, None] * np.sum(bw * v, axis=1)
    dw1 = np.array([0.0, 1.0])[None, :] - h[:, None] * np.sum(bw * q[:, :, None] * u, axis=1)
    return np.stack([w1, dw1], axis=1)  # (N, 2, 2): [[w1 from w0, from w0'], [dw1 ...]]


def _grid_down(eta: float, top: float, bottom: float) -> list[float]:
    """Step ends from ``top`` down to below ``bottom`` with the step-size rule of the module doc."""
    nodes = [top]
    p = top
    while p > bottom:
        q = abs(1.0 - 2.0 * eta / p)
        h = min(0.75, 0.25 * p, 0.75 / math.sqrt(q) if q > 0.0 else 0.75)
        p = p - h
        nodes.append(p)
    return nodes


@functools.lru_cache(maxsize=64)
def _inner_table(eta: float, bottom: float):
    """(nodes descending, states [F, G, F', G'] at the nodes) from P(η) down below ``bottom``."""
    top = 25.0 + 4.0 * abs(eta)
    nodes = np.array(_grid_down(eta, top, bottom))
    P = _propagators(eta, nodes[:-1], nodes[1:]).reshape(-1, 4).tolist()
    f0, g0, df0, dg0 = (float(v[0]) for v in _asymptotic(eta, np.array([top])))
    rows = [(f0, df0, g0, dg0)]
    for a, b, c, d in P:
        f0, df0 = a * f0 + b * df0, c * f0 + d * df0
        g0, dg0 = a * g0 + b * dg0, c * g0 + d * dg0
        rows.append((f0, df0, g0, dg0))
    states = np.array(rows).reshape(-1, 2, 2)  # [[F, G]?] -> see below
    # states[i] = [[F, F'], [G, G']] ; reorder to columns: S = [[F, G], [F', G']]
    return nodes, np.ascontiguousarray(np.transpose(states, (0, 2, 1)))


def _fast(eta: float, rho: np.ndarray):
    F = np.empty_like(rho)
    G = np.empty_like(rho)
    dF = np.empty_like(rho)
    dG = np.empty_like(rho)
    top = 25.0 + 4.0 * abs(eta)
    outer = rho >= top
    if np.any(outer):
        F[outer], G[outer], dF[outer], dG[outer] = _asymptotic(eta, rho[outer])
    inner = ~outer
    if np.any(inner):
        r = rho[inner]
        bottom = 2.0 ** math.floor(math.log2(float(np.min(r))))  # cache key: a power of 2
        nodes, states = _inner_table(eta, bottom)
        # nearest node at or above each target (nodes descend)
        idx = np.searchsorted(-nodes, -r, side="right") - 1
        idx = np.clip(idx, 0, nodes.size - 1)
        P = _propagators(eta, nodes[idx], r)  # (n, 2, 2)
        S = P @ states[idx]  # [[F, G], [F', G']]
        F[inner], G[inner], dF[inner], dG[inner] = S[:, 0, 0], S[:, 0, 1], S[:, 1, 0], S[:, 1, 1]
        small = inner & (rho <= 1.0)
        if np.any(small):
            F[small], dF[small] = _series_F(eta, rho[small])
    return F, G, dF, dG


def _mp(eta: float, rho: np.ndarray):
    flat = rho.reshape(-1).tolist()
    res = np.empty((len(flat), 4))
    s = mpmath.sqrt(1 + mpmath.mpf(eta) ** 2)
    for i, r in enumerate(flat):
        f0 = mpmath.coulombf(0, eta, r)
        g0 = mpmath.coulombg(0, eta, r)
        f1 = mpmath.coulombf(1, eta, r)
        g1 = mpmath.coulombg(1, eta, r)
        k = 1 / mpmath.mpf(r) + eta
        df0, dg0 = k * f0 - s * f1, k * g0 - s * g1  # A&S 14.2.2
        res[i] = (float(f0), float(g0), float(df0), float(dg0))
    return tuple(res[:, j].reshape(rho.shape) for j in range(4))


def coulomb_fg(eta: float, rho: ArrayLike, method: str = "fast"):
    """F0(η, ρ), G0(η, ρ), F0'(η, ρ), G0'(η, ρ) (derivatives with respect to ρ).

    Parameters
    ----------
    eta : float
        Sommerfeld parameter η (η0 of Eq 27), dimensionless.
    rho : array_like
        ρ > 0 (p = λ0 u² of Eq 24), dimensionless.
    method : {"fast", "mpmath"}
        "fast": see the module doc (|η| <= 10; larger |η| uses mpmath). "mpmath": reference.

    Returns
    -------
    F0, G0, dF0, dG0 : float or ndarray
        The Wronskian dF0·G0 − F0·dG0 = 1.
    """
    eta = _checks.scalar("eta", eta)
    rho = _checks.positive("rho", rho, "(Coulomb argument)")
    if method not in ("fast", "mpmath"):
        raise ValueError(f"method must be 'fast' or 'mpmath', got {method!r}")
    flat = rho.reshape(-1)
    use_mp = method == "mpmath" or abs(eta) > FAST_ETA_MAX
    vals = _mp(eta, flat) if use_mp else _fast(eta, flat)
    return tuple(_checks.out(v.reshape(rho.shape)) for v in vals)


def coulomb_amplitude_wkb(eta: float, rho: ArrayLike):
    """Liouville/WKB Coulomb amplitude A(ρ) = √(F0² + G0²) ≈ (1 − 2η/ρ)^{−1/4} (§6, §7).

    The slowly varying amplitude of the Coulomb functions (A → 1 as ρ → ∞): the exact envelope
    of Eq 23 is R·A(p)·(Eq 29). Relative error about 1e-3 at ρ = 3 for small η, falling as
    ρ grows; a closed form for many points where :func:`coulomb_fg` costs too much.

    Parameters
    ----------
    eta : float
        Sommerfeld parameter η (η0 of Eq 27), dimensionless.
    rho : array_like
        ρ (p = λ0 u² of Eq 24), dimensionless; ρ > 2η (outside the classically forbidden
        region).

    Returns
    -------
    float or ndarray
        A, dimensionless.

    Raises
    ------
    ValueError
        Where ρ <= 2η: 1 − 2η/ρ <= 0 and the WKB amplitude does not exist (use coulomb_fg).
    """
    eta = _checks.scalar("eta", eta)
    rho = _checks.positive("rho", rho, "(Coulomb argument)")
    if np.any(rho <= 2.0 * eta):
        bad = rho[rho <= 2.0 * eta].reshape(-1)[0]
        raise ValueError(
            f"rho must be > 2*eta = {2.0 * eta!r} for the WKB Coulomb amplitude, got {bad!r}: "
            "there 1 - 2*eta/rho <= 0 (classically forbidden); use coulomb_fg"
        )
    return _checks.out(kernels.coulomb_amplitude_wkb(eta, rho))
