"""Tick timing: which forecast ticks exist, when one is complete, when one is released.

Tick k is at t_k = k / ``forecast.rate_hz`` (sim time). It is *complete* when every used input
(the required ones, and alpha when enabled) has a sample stamped >= t_k, and it is computed only
from samples stamped <= t_k: the result does not depend on how the topics interleave on arrival.
The first tick is the first t_k at or after the latest first stamp of the used inputs.
:meth:`Monitor.advance` (the node's clock) releases ticks that cannot complete because an input
has gone silent for ``inputs.stale_timeout_s``.

The index arithmetic is exact in floating point: k / rate is compared with the stamps themselves,
so a stamp exactly on a tick is on it.
"""

from __future__ import annotations

import math

__all__ = ["MAX_PENDING_TICKS", "first_tick", "last_tick_at", "rescaled_tick"]

MAX_PENDING_TICKS = 2000  # most ticks emitted by one call (a huge gap or a wrong clock)


def first_tick(t: float, rate: float) -> int:
    """The smallest k with k / rate >= t (``t`` in s, ``rate`` in Hz)."""
    k = math.ceil(t * rate)
    while k / rate < t:
        k += 1
    return k


def last_tick_at(t: float, rate: float) -> int:
    """The largest k with k / rate <= t."""
    k = math.floor(t * rate)
    while (k + 1) / rate <= t:
        k += 1
    while k / rate > t:
        k -= 1
    return k


def rescaled_tick(k: int, old_rate: float, new_rate: float) -> int:
    """The next tick index at ``new_rate`` that is not before tick ``k`` at ``old_rate``."""
    return first_tick(k / old_rate, new_rate)
