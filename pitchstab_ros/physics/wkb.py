"""Envelope indicators for arbitrary b(t), c(t): Sonin-Pólya, WKB and Liouville (§5, §7, §8)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from . import _checks, kernels


def _bcc(b: ArrayLike, c: ArrayLike, c_dot: ArrayLike):
    """Validated b (1/s), c (1/s^2) and c_dot = dc/dt (1/s^3), each finite."""
    return (
        _checks.finite("b", b, "1/s"),
        _checks.finite("c", c, "1/s^2"),
        _checks.finite("c_dot", c_dot, "1/s^3"),
    )


def sonin_indicator(b: ArrayLike, c: ArrayLike, c_dot: ArrayLike):
    """The Sonin-Pólya indicator ċ + 2bc of α̈ + bα̇ + cα = 0 (§5), 1/s^3.

    ``b`` (1/s), ``c`` (1/s^2), ``c_dot`` (dc/dt, 1/s^3): array_like, broadcast; a float for
    scalar inputs. With c > 0 the relative maxima of |α| decrease where the indicator is > 0
    and increase where it is < 0: a negative value means the envelope grows.
    """
    return _checks.out(kernels.sonin_indicator(*_bcc(b, c, c_dot)))


def envelope_rate(b: ArrayLike, c: ArrayLike, c_dot: ArrayLike):
    """WKB decay rate of the envelope r = b/2 + ċ/(4c) = (ċ + 2bc)/(4c), 1/s (§8).

    ``b``, ``c``, ``c_dot`` as in :func:`sonin_indicator`. r > 0: the envelope shrinks as
    exp(−∫r dt); r < 0: it grows. Undefined where c <= 0 (no oscillation): None for scalar
    input, NaN at those elements for array input (documented; every other input must be
    finite).
    """
    scalar_in = all(np.ndim(a) == 0 for a in (b, c, c_dot))
    b, c, c_dot = _bcc(b, c, c_dot)
    if scalar_in:
        return kernels.envelope_rate(float(b), float(c), float(c_dot)) if c > 0.0 else None
    b, c, c_dot = np.broadcast_arrays(b, c, c_dot)
    ok = c > 0.0
    r = np.full(b.shape, np.nan)
    r[ok] = kernels.envelope_rate(b[ok], c[ok], c_dot[ok])
    return r


def wkb_envelope(t: ArrayLike, b: ArrayLike, c: ArrayLike, b_dot: ArrayLike | None = None):
    """WKB envelope |α|/α0 from sampled b(t), c(t) (§7).

    Simple form: (c(t0)/c(t))^{1/4} exp(−½∫_{t0}^{t} b dt). Liouville form (when ``b_dot`` is
    given): c replaced by Ω² = c − b²/4 − ḃ/2. The integral is a cumulative trapezoid, so the
    samples must resolve b. Any monotonic independent variable works (time, or Y = βy in
    descent, where it decreases).

    Parameters
    ----------
    t : array_like
        Strictly monotonic samples of the independent variable (s, or any other).
    b : array_like
        Damping coefficient at ``t`` (1/s), same length (or a scalar).
    c : array_like
        Stiffness at ``t`` (1/s^2), same length (or a scalar); must be > 0 everywhere.
    b_dot : array_like, optional
        db/dt at ``t`` (1/s^2); selects the Liouville form.

    Returns
    -------
    ndarray
        |α|/α0 at ``t``, 1 at the first sample.

    Raises
    ------
    ValueError
        If c (or Ω²) <= 0 at some sample: WKB is undefined there (the vehicle does not
        oscillate; use the exact forms or the static-instability check).
    """
    t = _checks.finite("t", t)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"t must be a 1-D array of at least 2 samples, got shape {t.shape}")
    dt = np.diff(t)
    if not (np.all(dt > 0.0) or np.all(dt < 0.0)):
        raise ValueError("t must be strictly monotonic; sort the samples and drop duplicates")
    b = np.broadcast_to(_checks.finite("b", b, "1/s"), t.shape)
    c = np.broadcast_to(_checks.finite("c", c, "1/s^2"), t.shape)
    if b_dot is None:
        omega2 = c
        label = "c"
    else:
        bd = np.broadcast_to(_checks.finite("b_dot", b_dot, "1/s^2"), t.shape)
        omega2 = kernels.liouville_omega2(b, c, bd)
        label = "Omega^2 = c - b^2/4 - b_dot/2"
    _checks.positive_along(
        label,
        omega2,
        "t",
        t,
        "the WKB envelope",
        "the motion is not oscillatory there: use the exact solutions or the c <= 0 check",
    )
    return np.exp(kernels.wkb_log_envelope(t, b, omega2))
