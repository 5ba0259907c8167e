"""The warning level and its reason: from the assessed coefficients and forecast to a verdict.

Levels (``warnings.*``): STALE (a required input older than ``inputs.stale_timeout_s``, not enough
data yet, or an unusable estimate) > ERROR (c <= 0; the envelope grows now, c' + 2bc < 0 for
``debounce_s``; horizon ratio > ``error_ratio``) > WARN (a critical altitude, or the near edge
of its 5-95 % band from ``vehicle.tolerance.*`` (:mod:`.band`), within ``warn_time_s``; c
turning <= 0 within the horizon; effective damping ratio r/√c < ``warn_damping_ratio``;
horizon ratio > ``warn_ratio``) > OK ("marginal" below
``marginal_damping_ratio``). The frozen damping ratio b/(2√c) never drives a level.

Hysteresis of the level (``warnings.hold_s``, one mechanism for every reason)
    Each reason is a rule with a *set* test (the thresholds above) and a *hold* test, the same
    condition with its threshold moved by a margin towards the safe side: ratio thresholds
    (``warn_ratio``, ``error_ratio``) divided by h = ``regime.hysteresis``; the critical-altitude
    time ``warn_time_s`` times h; the damping thresholds on the effective damping ratio ζ_eff =
    r/√c (0 for "growing", ``warn_damping_ratio`` for "low damping") raised by
    δ = (h − 1) · ``warn_damping_ratio`` (so growth is clear only once c' + 2bc >= 4 c^{3/2} δ,
    i.e. above +δ relative to its scale 4 c^{3/2}); c <= 0 now and c <= 0 within the horizon
    have no scale and hold exactly as they set. The level shown is the most severe rule that
    sets (a raise is immediate, on the tick it sets). It comes down only when no rule of the
    shown level or above has held for ``hold_s`` of ticks in a row; it then steps to the most
    severe level whose rules still hold (or set), and that level's own hold starts. While a level
    is held, the reason and message are those of its last tick that set it, with a note. A tick
    that is not assessed (STALE) forgets the held level. ``hold_s`` = 0 switches the hysteresis
    off: the level follows the set tests tick by tick.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from .config import MonitorConfig
from .types import Level, Regime

__all__ = ["REASONS", "Conditions", "GrowthDebounce", "LevelHold", "Verdict", "verdict"]

REASONS: dict[str, str] = {
    "stale_input": "STALE: a required input is older than inputs.stale_timeout_s (or never came)",
    "warming_up": "STALE: not enough samples in the filter window yet",
    "invalid_estimate": "STALE: the filtered state is not usable (V <= 0, no density, ...)",
    "internal_error": "STALE: the monitor failed on this tick (a bug: please report)",
    "statically_unstable": "ERROR: c <= 0, the angle of attack diverges without oscillating",
    "envelope_growing": "ERROR: c' + 2bc < 0 for warnings.debounce_s: the envelope grows now",
    "envelope_forecast_high": "ERROR: the envelope at the horizon exceeds warnings.error_ratio",
    "critical_altitude_ahead": (
        "WARN: a critical altitude (or the near edge of its vehicle.tolerance band) within "
        "warnings.warn_time_s"
    ),
    "statically_unstable_ahead": "WARN: c turns <= 0 within the forecast horizon",
    "low_damping": "WARN: effective damping ratio below warnings.warn_damping_ratio",
    "envelope_forecast_rising": "WARN: the envelope at the horizon exceeds warnings.warn_ratio",
    "marginal_damping": "OK: damped, effective damping ratio below marginal_damping_ratio",
    "ok": "OK: the pitch oscillation is damped",
    "reset": "STALE: the monitor was reset on request (a new flight); waiting for new data",
    "inactive": "STALE: the managed monitor is inactive (lifecycle); not assessed",
    "model_mismatch": "WARN: an identified derivative differs from the vehicle file's by more "
    "than identification.k_sigma bounds for identification.debounce_s",
}

# (level, reason key, message)
Verdict = tuple[Level, str, str]


class GrowthDebounce:
    """Debounced envelope growth (Sonin-Pólya: c' + 2bc < 0 with c > 0): the condition must
    hold for ``warnings.debounce_s`` before it is set, and be clear as long before it is reset."""

    __slots__ = ("growing", "since")

    def __init__(self) -> None:
        self.growing = False
        self.since: float | None = None

    def clear(self) -> None:
        """Forget a change in progress (a tick that was not assessed)."""
        self.since = None

    def update(self, tk: float, raw: bool, debounce_s: float) -> bool:
        if raw != self.growing:
            if self.since is None:
                self.since = tk
            if tk - self.since >= debounce_s - 1e-12:
                self.growing = raw
                self.since = None
        else:
            self.since = None
        return self.growing


@dataclass(slots=True)
class Conditions:
    """What the verdict is made from at one tick (SI; NaN where undefined). (Slots: a fifth of
    a NamedTuple's attribute cost, read some ten times a tick.)"""

    regime: Regime
    y: float  # altitude, m
    growing: bool  # debounced c' + 2bc < 0 with c > 0
    c: float  # 1/s^2
    r: float  # envelope rate, 1/s
    zeta_eff: float  # effective damping ratio r/sqrt(c)
    ratio: float  # predicted envelope at the horizon / now
    y_crit: float  # critical altitude, m
    t_crit: float  # time to reach it, s
    t_unstable: float  # time c turns <= 0 within the horizon, s
    # the band of vehicle.tolerance.* (NaN without one)
    y_low: float = math.nan  # 5 % critical altitude, m
    y_high: float = math.nan  # 95 % critical altitude, m
    t_band: float = math.nan  # earliest time to reach the band, s (0 inside it)


@dataclass(frozen=True, slots=True)
class _Thresholds:
    """Where the rules' thresholds are for a test (module doc): the ``warnings.*`` values to set;
    moved by the margin (ratios divided by h, the time multiplied, δ added to the damping
    thresholds) to hold. Computed once per configuration."""

    error_ratio: float  # the horizon ratio above which ERROR
    warn_time_s: float  # a critical altitude (or its band) within this: WARN, s
    growing_damping: float  # ζ_eff below which the growth holds (0 to set: then only `growing`)
    warn_damping: float  # ζ_eff below which WARN low damping
    warn_ratio: float  # the horizon ratio above which WARN
    marginal_damping: float  # ζ_eff below which OK marginal (no margin)


def _thresholds(cfg: MonitorConfig, factor: float, damping: float) -> _Thresholds:
    """The thresholds of ``cfg`` moved by a margin: ``factor`` 1, ``damping`` 0 to set; h, δ to
    hold."""
    return _Thresholds(
        cfg.error_ratio / factor,
        cfg.warn_time_s * factor,
        damping,
        cfg.warn_damping_ratio + damping,
        cfg.warn_ratio / factor,
        cfg.marginal_damping_ratio,
    )


def _hold_thresholds(cfg: MonitorConfig) -> _Thresholds:
    h = cfg.hysteresis
    return _thresholds(cfg, h, (h - 1.0) * cfg.warn_damping_ratio)


# The rules in order of precedence (the first that sets gives the level and the reason; their
# tests in this order in _first); the last, "ok", always sets.
_RULES: tuple[tuple[Level, str], ...] = (
    (Level.ERROR, "statically_unstable"),
    (Level.ERROR, "envelope_growing"),
    (Level.ERROR, "envelope_forecast_high"),
    (Level.WARN, "critical_altitude_ahead"),
    (Level.WARN, "statically_unstable_ahead"),
    (Level.WARN, "low_damping"),
    (Level.WARN, "envelope_forecast_rising"),
    (Level.OK, "marginal_damping"),
    (Level.OK, "ok"),
)


def _first(x: Conditions, th: _Thresholds) -> int:
    """The first rule of :data:`_RULES` whose test passes at thresholds ``th`` (its index): the
    one that sets (``th`` to set), or the most severe that holds (``th`` to hold)."""
    c, zeta_eff, ratio = x.c, x.zeta_eff, x.ratio
    if not c > 0.0:
        return 0  # statically_unstable
    growth = th.growing_damping
    if x.growing or (growth > 0.0 and zeta_eff < growth):
        return 1  # envelope_growing
    if ratio > th.error_ratio:
        return 2  # envelope_forecast_high
    warn_time_s = th.warn_time_s
    if 0.0 <= x.t_crit <= warn_time_s or 0.0 <= x.t_band <= warn_time_s:
        return 3  # critical_altitude_ahead
    if not math.isnan(x.t_unstable):
        return 4  # statically_unstable_ahead
    if zeta_eff < th.warn_damping:
        return 5  # low_damping
    if ratio > th.warn_ratio:
        return 6  # envelope_forecast_rising
    if zeta_eff < th.marginal_damping:
        return 7  # marginal_damping
    return 8  # ok


def _first_set(x: Conditions, cfg: MonitorConfig, th: _Thresholds) -> Verdict:
    """The first rule that sets at thresholds ``th``, with its message."""
    level, reason = _RULES[_first(x, th)]
    return level, reason, _MESSAGES[reason](x, cfg)


def _unstable(x: Conditions, cfg: MonitorConfig) -> str:
    return (
        f"Statically unstable: c = {x.c:.3g} 1/s^2 <= 0, the angle of attack diverges "
        "without oscillating."
    )


def _growing(x: Conditions, cfg: MonitorConfig) -> str:
    where = ""
    if x.regime is Regime.COASTING_DESCENT and math.isfinite(x.y_crit) and x.y < x.y_crit:
        where = f", below the critical altitude {x.y_crit:.0f} m"
    return (
        f"Pitch oscillation growing{where}: envelope rate {x.r:.3g} 1/s, effective damping "
        f"ratio {x.zeta_eff:.3f}."
    )


def _forecast_ratio(x: Conditions, cfg: MonitorConfig) -> str:
    return f"Pitch oscillation predicted to grow {x.ratio:.1f} times within {cfg.horizon_s:.0f} s."


def _critical_altitude(x: Conditions, cfg: MonitorConfig) -> str:
    ascent = x.regime is Regime.COASTING_ASCENT
    rate = "climb" if ascent else "sink"
    if ascent:
        then = "above it the pitch oscillation stops and the vehicle may tumble."
    else:
        then = "below it the pitch oscillation grows."
    if math.isnan(x.t_band) and math.isnan(x.y_high):
        return (
            f"Critical altitude {x.y_crit:.0f} m in {x.t_crit:.0f} s at the present {rate} "
            f"rate: {then}"
        )
    return _band_message(x, rate, then)


def _unstable_ahead(x: Conditions, cfg: MonitorConfig) -> str:
    return (
        f"Static stability lost within {x.t_unstable:.1f} s on the present trajectory "
        "(c turns negative)."
    )


def _low_damping(x: Conditions, cfg: MonitorConfig) -> str:
    return (
        f"Pitch damping low: effective damping ratio {x.zeta_eff:.3f} (below "
        f"{cfg.warn_damping_ratio:g})."
    )


def _marginal(x: Conditions, cfg: MonitorConfig) -> str:
    return f"Pitch oscillation damped but marginal: effective damping ratio {x.zeta_eff:.3f}."


def _damped(x: Conditions, cfg: MonitorConfig) -> str:
    return f"Pitch oscillation damped: effective damping ratio {x.zeta_eff:.3f}."


# The one sentence of each reason at a tick
_MESSAGES: dict[str, Callable[[Conditions, MonitorConfig], str]] = {
    "statically_unstable": _unstable,
    "envelope_growing": _growing,
    "envelope_forecast_high": _forecast_ratio,
    "critical_altitude_ahead": _critical_altitude,
    "statically_unstable_ahead": _unstable_ahead,
    "low_damping": _low_damping,
    "envelope_forecast_rising": _forecast_ratio,
    "marginal_damping": _marginal,
    "ok": _damped,
}


def _alt(y: float) -> str:
    return "none" if math.isnan(y) else f"{y:.0f} m"


def _band_message(x: Conditions, rate: str, then: str) -> str:
    """The critical-altitude warning with the tolerance band (5-95 %)."""
    edge = x.y_low if x.regime is Regime.COASTING_ASCENT else x.y_high
    if x.t_band == 0.0:
        when = "now inside the band"
    elif math.isnan(x.t_band):
        when = "the band is behind"
    else:
        when = f"its near edge {_alt(edge)} in {x.t_band:.0f} s"
    nominal = (
        f"{x.y_crit:.0f} m in {x.t_crit:.0f} s"
        if not math.isnan(x.t_crit)
        else f"{_alt(x.y_crit)} (not ahead)"
    )
    return (
        f"Critical altitude {nominal} at the present {rate} rate, 5-95 % band "
        f"{_alt(x.y_low)} to {_alt(x.y_high)} ({when}): {then}"
    )


def verdict(cfg: MonitorConfig, x: Conditions) -> Verdict:
    """The most severe rule that sets at this tick (no hysteresis; the order of the module doc)."""
    return _first_set(x, cfg, _thresholds(cfg, 1.0, 0.0))


class LevelHold:
    """The hysteresis of the level (module doc): raises at once, comes down after ``hold_s``
    of ticks on which no rule of the shown level or above held (with its margin)."""

    __slots__ = ("_cfg", "_hold", "_notes", "_set", "clear_since", "shown")

    def __init__(self) -> None:
        self.shown: Verdict | None = None  # the level shown, with its last setting verdict
        self.clear_since: float | None = None  # first tick of the present clear run, s
        self._cfg: MonitorConfig | None = None  # the configuration of the thresholds below

    def clear(self) -> None:
        """Forget the held level (a tick that was not assessed)."""
        self.shown = None
        self.clear_since = None

    def _configure(self, cfg: MonitorConfig) -> None:
        """The thresholds to set and to hold, and the note of a held level, of ``cfg``."""
        self._cfg = cfg
        self._set = _thresholds(cfg, 1.0, 0.0)
        self._hold = _hold_thresholds(cfg)
        self._notes = {
            lv: f" Held at {lv.name} until its cause has been clear by its margin for "
            f"warnings.hold_s = {cfg.hold_s:g} s."
            for lv in Level
        }

    def update(self, tk: float, cfg: MonitorConfig, x: Conditions) -> tuple[Level, str, str, bool]:
        """The verdict shown at tick ``tk`` (s), and whether it is held above this tick's own."""
        if cfg is not self._cfg:
            self._configure(cfg)
        now = _first_set(x, cfg, self._set)
        hold_s = cfg.hold_s
        shown = self.shown
        if hold_s <= 0.0 or shown is None or now[0] >= shown[0]:
            self.shown = now
            self.clear_since = None
            return (*now, False)
        # The most severe rule that holds: its level, if above this tick's own (else none holds
        # above it), and its reason and message if the level steps down to it.
        holding, reason = _RULES[_first(x, self._hold)]
        if holding > now[0] and holding >= shown[0]:
            self.clear_since = None
        elif self.clear_since is None:
            self.clear_since = tk
        if self.clear_since is not None and tk - self.clear_since >= hold_s - 1e-9:
            # Step down to the most severe level that still holds (or sets); its hold starts.
            self.clear_since = None
            if holding <= now[0]:
                self.shown = now
                return (*now, False)
            self.shown = (holding, reason, _MESSAGES[reason](x, cfg))
        level, reason, message = self.shown
        return level, reason, message + self._notes[level], True
