"""One input's accepted samples: acceptance, rejection reasons, sim-reset detection, health.

Bad samples (counted per input and reason, see :data:`REJECT_REASONS`; the state keeps the last
valid values, or goes STALE): a non-numeric value, a stamp that is not finite or < 0, NaN, ±inf,
V, ρ or p <= 0, a value outside :data:`BOUNDS`, a duplicate or earlier stamp than the input's
last, an input not used by this configuration. A stamp more than ``inputs.reset_jump_s`` before
its input's last one starts a sim reset once :data:`RESET_CONFIRM` such samples of that input
came in a row, in order, without gaps (a lone odd stamp, e.g. an unset header, is only rejected as
``jump_back``): then all state is cleared (counted in ``resets``), and the inputs' stragglers
from before the reset are rejected (``before_reset``) until each input delivers its first sample
of the new run. Stamps beyond :data:`MAX_STAMP_S` are rejected as ``bad_stamp``.

Memory is bounded: each input keeps at most 2 × :data:`CHANNEL_CAPACITY` samples (a window
holding more uses the latest).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

__all__ = [
    "BOUNDS",
    "CHANNEL_CAPACITY",
    "MAX_STAMP_S",
    "REJECT_REASONS",
    "RESET_CONFIRM",
    "Channel",
    "InputStatus",
    "confirm_reset",
    "value_rejection",
]

CHANNEL_CAPACITY = 4096
MAX_STAMP_S = 1e11  # s (3170 years): beyond any sim or epoch clock; larger stamps are rejected
RESET_CONFIRM = 3  # consecutive samples of one input on the earlier timeline that make a reset

_INF = math.inf
_NAN = math.nan

# Physical bounds of accepted samples: (low, high, low is exclusive). Beyond them a sample is
# absurd (a unit error, a broken sensor) and rejected as "out_of_range" ("non_positive" for an
# exclusive 0 low).
BOUNDS: dict[str, tuple[float, float, bool]] = {
    "velocity": (0.0, 2.0e4, True),  # m/s; re-entry from the Moon is ~11 km/s
    "altitude": (-1.0e3, 1.0e6, False),  # m
    "density": (0.0, 3.0, True),  # kg/m^3; sea level 1.225
    "pressure": (0.0, 2.0e5, True),  # Pa; sea level 101325
    "temperature": (-200.0, 2000.0, False),  # deg C, static
    "thrust": (-1.0e8, 1.0e8, False),  # N; small negative values are sensor noise about 0
    "alpha": (-math.pi, math.pi, False),  # rad
    "pitch_rate": (-100.0, 100.0, False),  # rad/s; gyros saturate near 35 rad/s (2000 deg/s)
}

REJECT_REASONS: tuple[str, ...] = (
    "not_a_number",  # the value or stamp is not a real number
    "bad_stamp",  # stamp not finite, < 0, or beyond MAX_STAMP_S
    "nan",
    "inf",
    "non_positive",  # V, rho or p <= 0
    "out_of_range",  # beyond BOUNDS
    "duplicate",  # the same stamp as the input's last sample
    "out_of_order",  # earlier than the input's last sample (by less than reset_jump_s)
    "before_reset",  # a straggler from before a sim reset or a requested one
    "not_used",  # the input is not used by the present configuration
    "jump_back",  # far earlier than the input's last sample, not (yet) confirmed as a reset
)


@dataclass(frozen=True)
class InputStatus:
    """Health of one input at time ``now``: for diagnostics."""

    name: str
    required: bool
    last_stamp: float  # s, NaN if none yet
    age_s: float  # s since the last accepted sample, inf if none
    rate_hz: float  # recent accepted sample rate, 0 if unknown
    accepted: int
    rejected: dict[str, int]  # reason -> count (REJECT_REASONS)
    gaps: int = 0  # accepted samples that followed a silence longer than stale_timeout_s
    used: bool = True


def value_rejection(t: float, x: float, bounds: tuple[float, float, bool]) -> str | None:
    """Why a sample (stamp ``t`` s, value ``x`` SI) is rejected on its own, or None."""
    if not (t >= 0.0 and t <= MAX_STAMP_S):
        return "bad_stamp"
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf"
    lo, hi, lo_excl = bounds
    if lo_excl and x <= lo:
        return "non_positive"
    if x < lo or x > hi:
        return "out_of_range"
    return None


class Channel:
    """The accepted samples of one input: a bounded buffer, stamps also in a list for bisect."""

    __slots__ = (
        "_t",
        "_x",
        "accepted",
        "awaiting_epoch",
        "bounds",
        "first_t",
        "gaps",
        "jump",
        "last_t",
        "log",
        "n",
        "name",
        "rejected",
        "ts",
        "used",
        "xtb",
    )

    def __init__(self, name: str) -> None:
        self.name = name
        self.bounds = BOUNDS[name]
        self.log = name in ("density", "pressure")  # stored as ln
        self.accepted = 0
        self.rejected: dict[str, int] = {}
        self.gaps = 0
        self.used = True  # used by the monitor's configuration (set by the monitor)
        # values and stamps in the two rows of one array: a window of both is one slice
        self.xtb = np.empty((2, 2 * CHANNEL_CAPACITY))
        self._x, self._t = self.xtb[0], self.xtb[1]  # the rows as views, made once
        self.clear()

    def clear(self) -> None:
        self.ts: list[float] = []
        self.n = 0
        self.first_t = _NAN
        self.last_t = -_INF
        self.awaiting_epoch = False
        self.jump: list[tuple[float, float]] = []  # samples on an earlier timeline, unconfirmed

    def append(self, t: float, x: float) -> None:
        n = self.n
        if n == 2 * CHANNEL_CAPACITY:
            c = CHANNEL_CAPACITY
            self.xtb[:, :c] = self.xtb[:, c:]
            del self.ts[:c]
            n = c
        self._x[n] = x
        self._t[n] = t
        self.ts.append(t)
        self.n = n + 1
        if self.last_t == -_INF:
            self.first_t = t
        self.last_t = t

    @property
    def xb(self) -> np.ndarray:
        """The values buffer (a view; the first :attr:`n` are the samples, SI or ln)."""
        return self.xtb[0]

    @property
    def tb(self) -> np.ndarray:
        """The stamps buffer (a view; the first :attr:`n` are the samples' stamps, s)."""
        return self.xtb[1]

    def reject(self, reason: str) -> None:
        self.rejected[reason] = self.rejected.get(reason, 0) + 1

    def status(self, now: float, required: bool, used: bool) -> InputStatus:
        """Health at ``now`` (s, the clock of the stamps): stamp, age, recent rate, counts."""
        has = self.n > 0
        rate = 0.0
        if self.n >= 2:
            i0 = max(0, self.n - 64)
            dt = self.ts[-1] - self.ts[i0]
            if dt > 0.0:
                rate = (self.n - 1 - i0) / dt
        return InputStatus(
            name=self.name,
            required=required,
            last_stamp=self.last_t if has else _NAN,
            age_s=(now - self.last_t) if has else _INF,
            rate_hz=rate,
            accepted=self.accepted,
            rejected=dict(self.rejected),
            gaps=self.gaps,
            used=used,
        )


def confirm_reset(
    channels: Iterable[Channel], ch: Channel, t: float, x: float, stale_s: float
) -> list[tuple[float, str, float]] | None:
    """A stamp ``t`` far before ``ch``'s last one: None while unconfirmed (rejected as
    ``jump_back``), else the held samples of every input on the new timeline, in time order.

    A reset is confirmed once :data:`RESET_CONFIRM` such samples came in a row, in order and
    without a gap longer than ``stale_s`` (so an unset stamp followed by the flight is not a run).
    The held samples are then no longer counted as rejected.
    """
    if ch.jump and not ch.jump[-1][0] < t <= ch.jump[-1][0] + stale_s:
        ch.jump.clear()  # the new timeline runs forward, without a gap
    ch.jump.append((t, x))
    if len(ch.jump) < RESET_CONFIRM:
        ch.reject("jump_back")
        return None
    channels = tuple(channels)
    held = sorted((tj, c.name, xj) for c in channels for tj, xj in c.jump)
    for c in channels:  # the held samples are not rejected after all
        if c.jump:
            left = c.rejected.get("jump_back", 0) - len(c.jump) + (c is ch)
            if left > 0:
                c.rejected["jump_back"] = left
            else:
                c.rejected.pop("jump_back", None)
    return held
