"""The measured signals' side of the in-flight identification (:mod:`.identify`): the factors of
the equation error at a tick's filtered state, and one signal's carried samples with its
transform sums.

Stated in docs/equations.md, "In-flight identification". Pure numpy and the physics kernels'
vehicle constants.
"""

from __future__ import annotations

import math

import numpy as np

from pitchstab_ros.physics import kernels as K  # noqa: N812

from .identify_fit import _RAMP_TERMS, KAPPA

__all__ = ["SignalSums", "factor_slopes", "factors_along", "ratio_of", "tick_coefficients"]


def ratio_of(vk: K.VehicleConstants) -> float:
    """r = C_mq/(C_mq + C_mα̇) of a vehicle (1 when the sum is 0)."""
    d = vk.Cm_q + vk.Cm_alphadot
    return vk.Cm_q / d if d != 0.0 else 1.0


def tick_coefficients(vk: K.VehicleConstants, state: tuple[float, ...]) -> np.ndarray:
    """(b₀, c₀, (hσ/L)ρV², hσρV, the C_mq part of c per D, hσρV·a) at a tick's filtered state
    (V, V̇, V̈, ρ, l₁, l₂, T, Ṫ, T̈; SI, l₁ = d ln ρ/dt): the factors of the equation error
    (module doc; Eqs 5, 6 and §2's a)."""
    V, Vd, _Vdd, rho, l1, _l2, T, Td, _Tdd = state
    h = vk.S / (2.0 * vk.m)
    hs = h * vk.sigma
    mV = vk.m * V
    a = vk.A4 * rho * V + T / mV  # Eq 5 without the moment derivatives; §2's a
    c0 = vk.A4 * rho * (Vd + V * l1) - T * Vd / (mV * V) + Td / mV  # Eq 6, ȧ
    g = hs * rho * V  # the damping derivative's factor in Eq 5
    c_q = ratio_of(vk) * (h * hs * vk.CL_alpha * rho * V * V + hs * T / vk.m) * rho  # Eq 6
    return np.array((a, c0, hs / vk.L * rho * V * V, g, c_q, g * a))


def factor_slopes(coef: np.ndarray, prev: np.ndarray, span: float) -> tuple[np.ndarray, np.ndarray]:
    """(linear slope, 1/s² …, log slope, 1/s) of each factor of :func:`tick_coefficients` from
    the last update's ``prev`` to this one's ``coef``, ``span`` s apart: a factor of the same
    sign at both ends goes exponentially (log slope ln(coef/prev)/span, linear slope 0), any
    other linearly. ρ (and so the factors ρV², ρV) is exponential in time along a descent: the
    chord of an exponential lies above it by Δ²/8 of its value mid-way (Δ = the log change over
    the span), which was C_mα 0.8 % low on the slender re-entry (ρ ×1.25 from update to
    update) and 0.2 % on the probe, noise-free with the true state."""
    lin = [0.0] * coef.size
    log = [0.0] * coef.size
    if span > 0.0:  # (on the six floats: faster than numpy on so few)
        for i, (c, p) in enumerate(zip(coef.tolist(), prev.tolist(), strict=True)):
            if c * p > 0.0:  # (not where an end is 0: the ratio would be 0 or infinite)
                log[i] = math.log(c / p) / span
            else:
                lin[i] = (c - p) / span
    return np.array(lin), np.array(log)


def factors_along(
    coef: np.ndarray, slope: tuple[np.ndarray, np.ndarray], tau: np.ndarray, out: np.ndarray
) -> np.ndarray:
    """The factors at the times ``tau`` (s) from the update (rows of ``coef``, ``slope`` of
    :func:`factor_slopes`) into ``out`` (len(coef) × len(tau))."""
    lin, log = slope
    np.multiply.outer(log, tau, out=out)
    np.exp(out, out=out)
    out *= coef[:, None]
    if lin.any():
        out += np.multiply.outer(lin, tau)
    return out


class SignalSums:
    """One measured signal's carried samples (the last three stamps and values, for the
    differences across ticks) and its transform sums."""

    __slots__ = ("S", "restarted", "start", "t", "x")

    def __init__(self, channels: int, S: np.ndarray | None = None) -> None:
        self.t = np.empty(0)
        self.x = np.empty(0)
        if S is None:  # (or rows of a larger array the sums share, updated in place)
            S = np.zeros((channels, KAPPA.size * _RAMP_TERMS.size), dtype=complex)
        self.S = S
        self.start = 0.0  # the first stamp of a run (after a gap), s ...
        self.restarted = False  # ... just set

    def take(
        self, t: np.ndarray, x: np.ndarray, tk: float, gap: float, keep: int
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """The carried and new samples up to ``tk`` (s) after the last gap longer than ``gap``
        (s), or None when fewer than ``keep`` + 1; the last ``keep`` are carried on."""
        last = self.t[-1] if self.t.size else -math.inf
        lo = int(np.searchsorted(t, last, side="right"))
        hi = int(np.searchsorted(t, tk, side="right"))
        if hi <= lo:
            return None
        tt = np.concatenate((self.t, t[lo:hi]))
        xx = np.concatenate((self.x, x[lo:hi]))
        if not self.t.size:
            self.start, self.restarted = float(tt[0]), True
        dt = tt[1:] - tt[:-1]
        if dt.size and float(dt.max()) > gap:
            i = int(np.flatnonzero(dt > gap)[-1]) + 1
            tt, xx = tt[i:], xx[i:]
            self.start, self.restarted = float(tt[0]), True
        self.t, self.x = tt[-keep:], xx[-keep:]
        if tt.size <= keep:
            return None
        return tt, xx

    def clear(self) -> None:
        self.t = np.empty(0)
        self.x = np.empty(0)
        self.S[:] = 0.0
        self.start, self.restarted = 0.0, False
