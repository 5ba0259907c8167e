"""The forecast tick's window fits and coasting envelope as they were before they were made
faster (pitchstab_ros at 56941ec), kept unchanged as the reference of
test_monitor_tick_fast.py."""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right
from collections.abc import Sequence

import numpy as np

from pitchstab_ros.monitor.channel import Channel
from pitchstab_ros.monitor.estimate import State
from pitchstab_ros.monitor.forecast import ForecastGrid
from pitchstab_ros.physics import kernels as K  # noqa: N812

Fit = tuple[float, float, float, int, float]
_INF = math.inf
_Z_MIN = 1.5


def solve_fit(S: Sequence[float], n: int, deg: int, invW: float) -> tuple[float, float, float]:
    """Least squares x ≈ a0 + a1 s + a2 s² from the moment sums; returns (x, x', x'') in time.

    ``S`` = (Σs, Σs², Σs³, Σs⁴, Σx, Σxs, Σxs²) over the ``n`` samples, s = (t − t_k)/W;
    ``invW`` = 1/W (1/s). A singular system falls back to a lower degree.
    """
    S1, S2, S3, S4, B0, B1, B2 = S
    S0 = float(n)
    if deg >= 2:
        # 3x3 normal equations by Cramer's rule (well conditioned: s in [-5, 0]).
        m00, m01, m02, m11, m12, m22 = S0, S1, S2, S2, S3, S4
        c00 = m11 * m22 - m12 * m12
        c01 = m02 * m12 - m01 * m22
        c02 = m01 * m12 - m02 * m11
        det = m00 * c00 + m01 * c01 + m02 * c02
        if abs(det) > 1e-9 * abs(S0 * S2 * S4):
            c11 = m00 * m22 - m02 * m02
            c12 = m01 * m02 - m00 * m12
            c22 = m00 * m11 - m01 * m01
            a0 = (c00 * B0 + c01 * B1 + c02 * B2) / det
            a1 = (c01 * B0 + c11 * B1 + c12 * B2) / det
            a2 = (c02 * B0 + c12 * B1 + c22 * B2) / det
            return a0, a1 * invW, 2.0 * a2 * invW * invW
        deg = 1
    if deg == 1:
        det = S0 * S2 - S1 * S1
        if abs(det) > 1e-9 * abs(S0 * S2):
            a0 = (S2 * B0 - S1 * B1) / det
            a1 = (S0 * B1 - S1 * B0) / det
            return a0, a1 * invW, 0.0
    return B0 / S0, 0.0, 0.0


def window_fits(channels: Sequence[Channel], tk: float, W: float, deg: int) -> dict[str, Fit]:
    """The local polynomial of every channel at ``tk`` (s) over the window ``W`` (s), degree
    ``deg``: one numpy pass for all."""
    invW = 1.0 / W
    nmin = deg + 2
    fits: dict[str, Fit] = {}
    segs, seg_ch, starts = [], [], []
    pos = 0
    for ch in channels:
        ts = ch.ts
        hi = bisect_right(ts, tk)
        lo = bisect_left(ts, tk - W, 0, hi)
        if hi - lo < nmin:
            lo = max(bisect_left(ts, tk - 5.0 * W, 0, hi), hi - nmin, 0)
        n = hi - lo
        if n == 0:
            # Nothing within 5 W (a sparse input): hold its last value.
            fits[ch.name] = (float(ch.xb[hi - 1]), 0.0, 0.0, 1, 0.0)
            continue
        segs.append(ch.xtb[:, lo:hi])  # (values, stamps)
        seg_ch.append((ch, n, ts[hi - 1] - ts[lo]))
        starts.append(pos)
        pos += n
    if seg_ch:
        # rows: x, s = (t - tk)/W, s², s³, s⁴, x s, x s² (every product as before, bit for bit)
        M = np.empty((7, pos))
        np.concatenate(segs, axis=1, out=M[:2])
        s = M[1]
        s -= tk
        s *= invW
        np.multiply(s, s, out=M[2])
        np.multiply(M[1:3], M[2], out=M[3:5])  # s³ = s s², s⁴ = s² s²
        np.multiply(M[1:3], M[0], out=M[5:7])  # x s, x s²
        sums = np.add.reduceat(M, starts, axis=1).T.tolist()
        for (ch, n, span), (B0, S1, S2, S3, S4, B1, B2) in zip(seg_ch, sums, strict=True):
            x, xd, xdd = solve_fit((S1, S2, S3, S4, B0, B1, B2), n, min(deg, n - 1), invW)
            fits[ch.name] = (x, xd, xdd, n, span)
    return fits


def envelope_coasting(
    vk: K.VehicleConstants,
    grid: ForecastGrid,
    st: State,
    gamma0: float,
    beta: float,
    rho0: float,
    k: tuple[float, float, float],
) -> np.ndarray:
    """ln of the relative envelope along the coasting path (Eq 10 WKB), k = (k1, k2, k3)."""
    k1, k2, k3 = k
    tau = grid.tau
    sin_g = math.sin(gamma0)
    dY_total = beta * st.V * sin_g * grid.horizon_s  # Eq 9, dY/dt = βV sin γ0
    if not (abs(dY_total) > 1e-12):
        return np.zeros(tau.shape)
    # Y grid over the horizon (|ΔY| <= β|ẏ|H: V only falls when coasting), e = e^{−ΔY}.
    e = np.exp(grid.unit * -dY_total)
    # Gravity-free coasting (§3): d ln V/dY = −μ C_D/(βL sin γ0), μ = μ_now e^{−ΔY}, so
    # ln V = ln V_now + κ(e − 1), κ = C_D μ_now/(βL sin γ0); dt/dY = 1/(βV sin γ0) > 0.
    kappa = vk.CD * st.rho * vk.mu_per_rho / (beta * vk.L * sin_g)
    dtdY = np.multiply(e, -kappa)
    np.exp(dtdY, out=dtdY)  # × e^κ/(βV sin γ0) below, with the trapezoid's step
    t_of = np.empty(e.shape)
    t_of[0] = 0.0
    np.add(dtdY[1:], dtdY[:-1], out=t_of[1:])
    np.add.accumulate(t_of, out=t_of)  # the cumulative trapezoid (np.cumsum costs 3x more)
    t_of *= (math.exp(kappa) / (beta * sin_g * st.V)) * (0.5 * dY_total / (e.size - 1))
    x = np.interp(tau, t_of, e)
    x_now = st.rho / rho0
    x *= x_now  # e^{−Y} along the path in time
    if dY_total < 0.0:
        np.minimum(x, max(1.0, x_now), out=x)  # the path ends at y = 0 (ground): held there
    s = k1 + k2
    x_min = _Z_MIN * _Z_MIN / (4.0 * s) if s > 0.0 else _INF  # z >= _Z_MIN
    lnE, Q = K.coasting_log_envelope(x, k1, k2, k3)
    if float(Q.min()) > 0.0 and float(x.min()) >= x_min:
        lnE -= lnE[0]
        return lnE
    valid = (Q > 0.0) & (x >= x_min)
    if not valid.any():
        return np.zeros(tau.shape)
    # Hold the last valid value where WKB fails (near/above the ascent critical altitude);
    # before the first valid point (entering from above) hold 1.
    idx = np.where(valid, np.arange(valid.size), -1)
    np.maximum.accumulate(idx, out=idx)
    ref = lnE[int(np.argmax(valid))]
    return np.where(idx >= 0, lnE[np.maximum(idx, 0)] - ref, 0.0)
