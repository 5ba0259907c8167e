"""What a recorded angle-of-attack history did: its envelope, when it turned, when it stopped.

One definition, used to score forecasts against the truth (the simulator's ``truth/alpha`` or a
measured alpha) by the demo summary, the validation (``pitchstab_ros.sim.validate``) and the
simulator's flight analysis. Pure numpy.
"""

from __future__ import annotations

import itertools
from typing import NamedTuple

import numpy as np

TRUTH_EVENTS = ("diverges", "envelope_turn", "stops_oscillating", "none")
QUIET_HALF_CYCLES = 1.0  # "stops oscillating": no zero crossing for this many last half cycles


class TruthEvent(NamedTuple):
    """``kind`` (one of :data:`TRUTH_EVENTS`) and its time ``t`` (s; None for ``none``)."""

    kind: str
    t: float | None


def _finite(t: np.ndarray, alpha: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(t, dtype=float)
    a = np.asarray(alpha, dtype=float)
    if t.shape != a.shape or t.ndim != 1:
        raise ValueError(f"t and alpha must be 1-D of equal length, got {t.shape} and {a.shape}")
    ok = np.isfinite(t) & np.isfinite(a)
    return t[ok], a[ok]


def _crossings(a: np.ndarray) -> np.ndarray:
    return np.flatnonzero(np.signbit(a[1:]) != np.signbit(a[:-1]))


def envelope_peaks(t: np.ndarray, alpha: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) and values (rad) of the relative maxima of ``|alpha|`` between zero crossings.

    One peak per half cycle: the largest ``|alpha|`` between two successive sign changes. These
    are the points where the Sonin-Polya function f = alpha^2 + alpha'^2/c equals alpha^2
    (docs/equations.md §5).
    """
    t, a = _finite(t, alpha)
    if t.size < 3:
        return np.empty(0), np.empty(0)
    bounds = np.concatenate(([0], _crossings(a) + 1, [a.size]))
    tp, ap = [], []
    # Interior half cycles only: the first and last segments are cut off by the record.
    for lo, hi in itertools.pairwise(bounds[1:-1]):
        if hi - lo < 2:
            continue
        i = lo + int(np.argmax(np.abs(a[lo:hi])))
        tp.append(t[i])
        ap.append(abs(a[i]))
    return np.asarray(tp), np.asarray(ap)


def cycle_envelope(t: np.ndarray, alpha: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The envelope per cycle: the mean of two successive half-cycle peaks (times and values).

    Averaging a positive and a negative peak cancels a slow offset of alpha (the trim that
    gravity gives it as the path bends), which would otherwise make the peaks zig-zag.
    """
    tp, ap = envelope_peaks(t, alpha)
    if ap.size < 2:
        return tp, ap
    return 0.5 * (tp[1:] + tp[:-1]), 0.5 * (ap[1:] + ap[:-1])


def envelope_turn_index(ap: np.ndarray, run: int = 3) -> int | None:
    """Index of the first envelope value that is the smallest so far and is followed by ``run``
    strictly increasing values (the envelope's first turn from shrinking to growing), or None.
    """
    ap = np.asarray(ap, dtype=float)
    running_min = np.minimum.accumulate(ap) if ap.size else ap
    for i in range(ap.size - run):
        if ap[i] <= running_min[i] and np.all(np.diff(ap[i : i + run + 1]) > 0.0):
            return i
    return None


def envelope_turn(t: np.ndarray, alpha: np.ndarray, run: int = 3) -> float | None:
    """Time (s) where the envelope of ``alpha`` first turns from shrinking to sustained growth.

    On :func:`cycle_envelope`, by :func:`envelope_turn_index`: the end of the long shrinking phase
    of a descent below its critical altitude (Eq 18). A later shrink and regrowth does not move it.
    None when the envelope never turns.
    """
    tc, ac = cycle_envelope(t, alpha)
    i = envelope_turn_index(ac, run)
    return None if i is None else float(tc[i])


def last_zero_crossing(t: np.ndarray, alpha: np.ndarray) -> float | None:
    """Time (s) of the last sign change of ``alpha`` (linear interpolation), or None if none.

    In a coasting ascent, alpha stops oscillating above the critical altitude (Eq 17): this is
    where the record shows it.
    """
    t, a = _finite(t, alpha)
    idx = _crossings(a)
    if idx.size == 0:
        return None
    i = int(idx[-1])
    if a[i + 1] == a[i]:
        return float(t[i])
    return float(t[i] - a[i] * (t[i + 1] - t[i]) / (a[i + 1] - a[i]))


def classify_truth(t: np.ndarray, alpha: np.ndarray) -> TruthEvent:
    """What ``alpha`` did, in this order of precedence:

    - ``diverges``: fewer than two zero crossings and ``|alpha|`` ends more than twice its start
      (c <= 0: no oscillation); the growth starts with the record, ``t`` = its first time;
    - ``envelope_turn``: the envelope turns from shrinking to growing (:func:`envelope_turn`);
    - ``stops_oscillating``: after its last zero crossing ``|alpha|`` grows to the end of the
      record, for longer than :data:`QUIET_HALF_CYCLES` of the last half cycle: alpha drifts
      without oscillating (tumbling), as in a coasting ascent above its critical altitude
      (Eq 17); ``t`` is the last zero crossing;
    - ``none``: damped throughout.
    """
    t, a = _finite(t, alpha)
    if t.size < 3:
        return TruthEvent("none", None)
    crossings = _crossings(a)
    if crossings.size < 2:
        if abs(a[-1]) > 2.0 * max(abs(a[0]), 1e-12):
            return TruthEvent("diverges", float(t[0]))
        return TruthEvent("none", None)
    turn = envelope_turn(t, a)
    if turn is not None:
        return TruthEvent("envelope_turn", turn)
    last = last_zero_crossing(t, a)
    last_half_cycle = float(t[crossings[-1]] - t[crossings[-2]])
    tail = np.abs(a[crossings[-1] + 1 :])
    if (
        last is not None
        and t[-1] - last > QUIET_HALF_CYCLES * last_half_cycle
        and tail.size >= 3
        and int(np.argmax(tail)) >= tail.size - 2
    ):
        return TruthEvent("stops_oscillating", last)
    return TruthEvent("none", None)
