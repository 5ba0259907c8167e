"""What a recorded angle-of-attack history actually did: its envelope, when it grew, when it stopped.

Used to score forecasts against the truth (the simulator's ``truth/alpha``, or a measured alpha)
in the demo summary, the replay report and the validation tests. Pure numpy.
"""

from __future__ import annotations

import numpy as np


def envelope_peaks(t: np.ndarray, alpha: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) and values (rad) of the relative maxima of ``|alpha|`` between zero crossings.

    One peak per half cycle: the largest ``|alpha|`` between two successive sign changes. These are
    the points where the Sonin-Polya function f = alpha^2 + alpha'^2/c equals alpha^2 (EQUATIONS §5).
    """
    t = np.asarray(t, dtype=float)
    a = np.asarray(alpha, dtype=float)
    if t.shape != a.shape or t.ndim != 1:
        raise ValueError(f"t and alpha must be 1-D of equal length, got {t.shape} and {a.shape}")
    ok = np.isfinite(t) & np.isfinite(a)
    t, a = t[ok], a[ok]
    if t.size < 3:
        return np.empty(0), np.empty(0)
    sign = np.signbit(a)
    cuts = np.flatnonzero(sign[1:] != sign[:-1]) + 1
    bounds = np.concatenate(([0], cuts, [a.size]))
    tp, ap = [], []
    # Interior half cycles only: the first and last segments are cut off by the record.
    for lo, hi in zip(bounds[1:-2], bounds[2:-1], strict=True):
        if hi - lo < 2:
            continue
        i = lo + int(np.argmax(np.abs(a[lo:hi])))
        tp.append(t[i])
        ap.append(abs(a[i]))
    return np.asarray(tp), np.asarray(ap)


def envelope_growth_onset(t: np.ndarray, alpha: np.ndarray, run: int = 3) -> float | None:
    """Time (s) from which the envelope of ``alpha`` keeps growing, or None if it never does.

    The onset is the last envelope minimum before ``run`` consecutive increasing peaks that are
    not followed by a decrease again: the envelope's final turn from shrinking to growing.
    """
    tp, ap = envelope_peaks(t, alpha)
    if ap.size < run + 1:
        return None
    grows = np.diff(ap) > 0
    # Trailing stretch of growth: from the last non-growing step on.
    not_growing = np.flatnonzero(~grows)
    start = 0 if not_growing.size == 0 else int(not_growing[-1]) + 1
    if grows.size - start < run:
        return None
    return float(tp[start])


def last_zero_crossing(t: np.ndarray, alpha: np.ndarray) -> float | None:
    """Time (s) of the last sign change of ``alpha`` (linear interpolation), or None if none.

    In a coasting ascent, alpha stops oscillating above the critical altitude (Eq 17): this is
    where the record shows it.
    """
    t = np.asarray(t, dtype=float)
    a = np.asarray(alpha, dtype=float)
    ok = np.isfinite(t) & np.isfinite(a)
    t, a = t[ok], a[ok]
    idx = np.flatnonzero(np.signbit(a[1:]) != np.signbit(a[:-1]))
    if idx.size == 0:
        return None
    i = int(idx[-1])
    if a[i + 1] == a[i]:
        return float(t[i])
    return float(t[i] - a[i] * (t[i + 1] - t[i]) / (a[i + 1] - a[i]))
