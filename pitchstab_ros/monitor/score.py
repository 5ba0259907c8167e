"""The measured alpha amplitude and the forecast's score against it.

With ``inputs.alpha.enabled`` the envelope is scaled by the measured amplitude (half the peak to
peak of alpha over one period 2π/ω, clamped to 0.05-10 s) and every forecast is scored when it
matures: the EWMA (weight 0.1) of |ln(measured / predicted)| at a lead of min(horizon, 1 s).
The queue of pending forecasts is bounded (4096).
"""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right
from collections import deque

import numpy as np

from .channel import Channel

__all__ = ["ForecastScore", "alpha_amplitude"]

_NAN = math.nan
_TWO_PI = 2.0 * math.pi


def alpha_amplitude(ch: Channel, tk: float, omega: float, stale_s: float) -> float:
    """Half the peak-to-peak of alpha (rad) over one period of ``omega`` (rad/s) before ``tk``;
    NaN when alpha is older than ``stale_s`` (s) or has fewer than 3 samples in the period."""
    ts = ch.ts
    hi = bisect_right(ts, tk)
    if hi == 0 or tk - ts[hi - 1] > stale_s:
        return _NAN
    period = _TWO_PI / omega if omega > 0.0 else 1.0
    period = min(max(period, 0.05), 10.0)
    lo = bisect_left(ts, tk - period, 0, hi)
    if hi - lo < 3:
        return _NAN
    seg = ch.xb[lo:hi]
    return 0.5 * (float(seg.max()) - float(seg.min()))


class ForecastScore:
    """Pending forecasts (maturity time s, predicted amplitude rad) and their running score."""

    __slots__ = ("pending", "score", "scored")

    def __init__(self) -> None:
        self.pending: deque[tuple[float, float]] = deque(maxlen=4096)
        self.score = _NAN
        self.scored = 0

    def update(
        self, tk: float, amp: float, env_rel: np.ndarray | None, i_lead: int, lead: float
    ) -> None:
        """Score the forecasts maturing by ``tk`` against ``amp``; queue this tick's one (the
        relative envelope at point ``i_lead``, ``lead`` s ahead)."""
        pend = self.pending
        while pend and pend[0][0] <= tk + 1e-9:
            _t, pred = pend.popleft()
            if amp > 0.0 and pred > 0.0:
                err = abs(math.log(amp / pred))
                self.score = err if self.scored == 0 else 0.9 * self.score + 0.1 * err
                self.scored += 1
        if amp > 0.0 and env_rel is not None:
            e = float(env_rel[i_lead])
            if math.isfinite(e):
                pend.append((tk + lead, amp * e))
