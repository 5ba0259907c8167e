"""The local least-squares filter: value, rate and second derivative of each input at a tick.

Filter (documented lag)
    Each input is fitted at t_k by a local polynomial (degree ``inputs.filter_degree``, 2 by
    default) in least squares over the samples stamped in [t_k − W, t_k], W =
    ``inputs.filter_window_s`` (extended back to the last degree + 2 samples, at most 5 W, when
    the window holds fewer), and evaluated at t_k: value, rate and second derivative. This is a
    causal Savitzky-Golay filter on irregular stamps. With degree 2 it has no lag and no bias on
    signals up to quadratic in time; a third derivative j of the signal leaves errors of
    −j W³/120 on the value and −j W²/10 on the rate (uniform samples). With degree 1 the rate is
    the mean slope over the window, i.e. the rate W/2 ago (a lag of W/2), and the value is off by
    −ẍ W²/12. Noise: the rate variance is σ² times the (2,2) element of the inverse normal matrix
    of the window's stamps, about 192 σ²/(N W²) for N uniform samples (tested against that
    prediction). Density and pressure are fitted in the log (exact for an exponential atmosphere
    at a constant climb rate); velocity, altitude, temperature and thrust linearly.
"""

from __future__ import annotations

from bisect import bisect_left, bisect_right
from collections.abc import Sequence

import numpy as np

from pitchstab_ros.physics import native

from .channel import Channel

__all__ = ["Fit", "moment_sums_numpy", "solve_fit", "window_fits"]

# The compiled moment sums (pitchstab_ros.physics.native), or None: numpy's
_kernel = native.KERNEL

# np.concatenate without its __array_function__ dispatch (plain float64 arrays here)
_concatenate = getattr(np.concatenate, "_implementation", np.concatenate)

# A fit at the tick: (value, first and second time derivative, samples used, their span s).
Fit = tuple[float, float, float, int, float]


def solve_fit(S: Sequence[float], n: int, deg: int, invW: float) -> tuple[float, float, float]:
    """Least squares x ≈ a0 + a1 s + a2 s² from the moment sums; returns (x, x', x'') in time.

    ``S`` = (Σs, Σs², Σs³, Σs⁴, Σx, Σxs, Σxs²) over the ``n`` samples, s = (t − t_k)/W;
    ``invW`` = 1/W (1/s). A singular system falls back to a lower degree.
    """
    S1, S2, S3, S4, B0, B1, B2 = S
    return _solve(B0, S1, S2, S3, S4, B1, B2, float(n), deg, invW)


def _solve(
    B0: float,
    S1: float,
    S2: float,
    S3: float,
    S4: float,
    B1: float,
    B2: float,
    S0: float,
    deg: int,
    invW: float,
) -> tuple[float, float, float]:
    """:func:`solve_fit` on the sums in the order of the rows of :func:`window_fits`."""
    if deg >= 2:
        inv = _cofactors(S0, S1, S2, S3, S4)
        if inv is not None:
            return _apply(inv, B0, B1, B2, invW)
        deg = 1
    if deg == 1:
        det = S0 * S2 - S1 * S1
        if abs(det) > 1e-9 * abs(S0 * S2):
            a0 = (S2 * B0 - S1 * B1) / det
            a1 = (S0 * B1 - S1 * B0) / det
            return a0, a1 * invW, 0.0
    return B0 / S0, 0.0, 0.0


# The cofactors of the 3x3 normal matrix and its determinant, or None when (nearly) singular.
_Cofactors = tuple[float, float, float, float, float, float, float] | None


def _cofactors(S0: float, S1: float, S2: float, S3: float, S4: float) -> _Cofactors:
    """Cramer's rule for the 3x3 normal equations (well conditioned: s in [-5, 0]): the
    cofactors and det of [[S0, S1, S2], [S1, S2, S3], [S2, S3, S4]]; None when det <= 1e-9 ×
    the product of its diagonal (then a lower degree)."""
    c00 = S2 * S4 - S3 * S3
    c01 = S2 * S3 - S1 * S4
    c02 = S1 * S3 - S2 * S2
    det = S0 * c00 + S1 * c01 + S2 * c02
    if not abs(det) > 1e-9 * abs(S0 * S2 * S4):
        return None
    return c00, c01, c02, S0 * S4 - S2 * S2, S1 * S2 - S0 * S3, S0 * S2 - S1 * S1, det


def _apply(
    inv: tuple[float, ...], B0: float, B1: float, B2: float, invW: float
) -> tuple[float, float, float]:
    """(x, x', x'') of the quadratic fit from the cofactors and the sums Σx, Σxs, Σxs²."""
    c00, c01, c02, c11, c12, c22, det = inv
    a0 = (c00 * B0 + c01 * B1 + c02 * B2) / det
    a1 = (c01 * B0 + c11 * B1 + c12 * B2) / det
    a2 = (c02 * B0 + c12 * B1 + c22 * B2) / det
    return a0, a1 * invW, 2.0 * a2 * invW * invW


def window_fits(channels: Sequence[Channel], tk: float, W: float, deg: int) -> dict[str, Fit]:
    """The local polynomial of every channel at ``tk`` (s) over the window ``W`` (s), degree
    ``deg``: the moment sums of every window in one numpy pass (:func:`moment_sums_numpy`);
    inputs sampled at the same stamps share the solution of their (identical) normal matrix.
    With the compiled kernel (pitchstab_ros.physics.native) its ``window_fit`` does all of
    this per channel, the same operations (this function is its specification)."""
    kernel = _kernel
    if kernel is not None:  # the same in C, channel by channel: window, sums and _solve
        return kernel.window_fits(channels, tk, W, deg)
    invW = 1.0 / W
    nmin = deg + 2
    fits: dict[str, Fit] = {}
    segs: list[tuple[Channel, int, int]] = []
    for ch in channels:
        ts = ch.ts
        hi = bisect_right(ts, tk)
        lo = bisect_left(ts, tk - W, 0, hi)
        if hi - lo < nmin:
            lo = max(bisect_left(ts, tk - 5.0 * W, 0, hi), hi - nmin, 0)
        if hi == lo:
            # Nothing within 5 W (a sparse input): hold its last value.
            fits[ch.name] = (float(ch.xb[hi - 1]), 0.0, 0.0, 1, 0.0)
            continue
        segs.append((ch, lo, hi))
    if not segs:
        return fits
    sums = moment_sums_numpy(segs, tk, invW)
    key, inv = None, None
    for (ch, lo, hi), row in zip(segs, sums, strict=True):
        n = hi - lo
        span = ch.ts[hi - 1] - ch.ts[lo]
        d = deg if deg < n else n - 1
        if d == 2:
            B0, S1, S2, S3, S4, B1, B2 = row
            if key != (n, S1, S2, S3, S4):  # the last channel's stamps: its cofactors
                key, inv = (n, S1, S2, S3, S4), _cofactors(float(n), S1, S2, S3, S4)
            if inv is not None:
                fits[ch.name] = (*_apply(inv, B0, B1, B2, invW), n, span)
                continue
        fits[ch.name] = (*_solve(*row, float(n), d, invW), n, span)
    return fits


def moment_sums_numpy(
    segs: Sequence[tuple[Channel, int, int]], tk: float, invW: float
) -> list[list[float]]:
    """(Σx, Σs, Σs², Σs³, Σs⁴, Σxs, Σxs²) of each segment (channel, lo, hi) of samples [lo, hi),
    s = (t − tk) invW, in one numpy pass: the specification of the compiled ``moment_sums``."""
    starts, pos = [], 0
    for _ch, lo, hi in segs:
        starts.append(pos)
        pos += hi - lo
    # rows: x, s = (t - tk)/W, s², s³, s⁴, x s, x s² (every product as before, bit for bit)
    M = np.empty((7, pos))
    _concatenate([ch.xtb[:, lo:hi] for ch, lo, hi in segs], axis=1, out=M[:2])  # (values, stamps)
    x, s, s2 = M[0], M[1], M[2]  # (no iteration)
    np.subtract(s, tk, s)
    np.multiply(s, invW, s)
    np.multiply(s, s, out=s2)
    s_s2 = M[1:3]  # two rows at once, broadcast: (s³, s⁴) = (s, s²) s², (x s, x s²) = (s, s²) x
    np.multiply(s_s2, s2, out=M[3:5])
    np.multiply(s_s2, x, out=M[5:7])
    return np.add.reduceat(M, starts, axis=1).T.tolist()
