"""The monitor engine: samples in, an :class:`Assessment` per forecast tick out; deterministic.

:class:`Monitor` holds the state between ticks and runs each tick through its parts, one module
each: sample acceptance and reset detection (:mod:`.channel`), tick timing (:mod:`.ticks`), the
local least-squares filter (:mod:`.filter`), density, b, c, ċ, γ0 and β (:mod:`.estimate`), the
regime (:mod:`.regime`), the envelope forecasts (:mod:`.forecast`), the alpha amplitude and the
forecast score (:mod:`.score`) and the level with its reason (:mod:`.verdict`). Each module's
docstring says what its part computes and how.
"""

from __future__ import annotations

import dataclasses
import math
from bisect import bisect_right
from operator import attrgetter

import numpy as np

from pitchstab_ros.physics import kernels as K  # noqa: N812

from . import ticks as _ticks
from .band import band_for_config
from .channel import (
    BOUNDS,
    CHANNEL_CAPACITY,
    MAX_STAMP_S,
    REJECT_REASONS,
    RESET_CONFIRM,
    Channel,
    InputStatus,
    confirm_reset,
    value_rejection,
)
from .config import MonitorConfig
from .estimate import (
    AtmosphereFit,
    GammaFilter,
    State,
    coefficients,
    density,
    out_of_bounds,
    standard_table,
)
from .filter import Fit, window_fits
from .forecast import LN_ENV_MAX, ForecastGrid, coasting_band, regime_forecast
from .identified import NO_IDENTIFICATION, IdentificationTrack
from .messages import INPUT_NAMES
from .regime import RegimeTracker
from .score import ForecastScore, alpha_amplitude
from .ticks import MAX_PENDING_TICKS
from .types import Assessment, Level, Regime, Sample, Signal
from .verdict import REASONS, Conditions, GrowthDebounce, LevelHold

__all__ = [
    "BOUNDS",
    "CHANNEL_CAPACITY",
    "MAX_STAMP_S",
    "REASONS",
    "REJECT_REASONS",
    "RESET_CONFIRM",
    "InputStatus",
    "Monitor",
]

_INF = math.inf
_NAN = math.nan
_STALE = Level.STALE  # (a module constant: an enum member's lookup costs 0.05 µs)
_LAST_T = attrgetter("last_t")
_EMPTY = np.empty(0)
_EMPTY.flags.writeable = False

_FIELDS = dataclasses.fields(Assessment)
# The identification's fields, the last ones: their defaults, or identified.py's values
_IDENTIFICATION_DEFAULTS: dict[str, object] = {
    f.name: f.default for f in _FIELDS[[f.name for f in _FIELDS].index("identified") :]
}


def _assessment(values: dict[str, object]) -> Assessment:
    """Build an :class:`Assessment` without the frozen dataclass's per-field ``__setattr__``
    (6 µs of a 100 µs tick): ``values`` (a new dict of every field, in the order of the
    dataclass) becomes its ``__dict__``."""
    a = object.__new__(Assessment)
    object.__setattr__(a, "__dict__", values)
    return a


def _simple(tk: float, level: Level, reason: str, message: str) -> Assessment:
    return Assessment(tk, level, reason, message, envelope_time=_EMPTY, envelope=_EMPTY)


class Monitor:
    """The stateful pitch-stability engine (see the module docs of its parts).

    Parameters
    ----------
    config : MonitorConfig
        Validated configuration (:func:`config_from_parameters`).

    Attributes
    ----------
    latest : Assessment or None
        The last assessment emitted.
    required_inputs : tuple[str, ...]
        Inputs without which the level is STALE.
    used_inputs : tuple[str, ...]
        Inputs the ticks wait for (required, and alpha when enabled).
    resets, ticks_skipped, internal_errors : int
        Sim resets seen; ticks not emitted because more than 2000 were pending at once (a huge gap
        or a clock far ahead of the stamps); ticks that failed internally (should stay 0).
    """

    def __init__(self, config: MonitorConfig) -> None:
        self._std_table: tuple[np.ndarray, np.ndarray] | None = None
        self._channels: dict[str, Channel] = {n: Channel(n) for n in INPUT_NAMES}
        self._by_signal: dict[object, Channel] = {}
        for n in INPUT_NAMES:
            self._by_signal[Signal(n)] = self._channels[n]
            self._by_signal[n] = self._channels[n]
        self.latest: Assessment | None = None
        self.resets = 0
        self.ticks_skipped = 0
        self.internal_errors = 0
        self._apply_config(config)
        self._reset_state()

    # ------------------------------------------------------------------ configuration, state
    def _apply_config(self, config: MonitorConfig) -> None:
        self.config = config
        self._vk = K.VehicleConstants.of(config.vehicle)
        self._band = band_for_config(config, self._vk)  # None: no tolerances, no band
        self.required_inputs = config.required_inputs
        self.used_inputs = config.used_inputs
        self._used = frozenset(self.used_inputs)
        for name, ch in self._channels.items():
            ch.used = name in self._used
        self._used_ch = tuple(self._channels[n] for n in self.used_inputs)
        self._req_ch = tuple(self._channels[n] for n in self.required_inputs)
        self._rate = float(config.rate_hz)
        self._W = float(config.filter_window_s)
        self._deg = int(config.filter_degree)
        self._nmin = self._deg + 2
        self._stale = float(config.stale_timeout_s)
        self._grid = ForecastGrid(config.horizon_s, config.points)
        src = config.atmosphere_source
        self._fit_names = ("velocity", "altitude") + (
            ("density",)
            if src == "density"
            else ("pressure", "temperature")
            if src == "pressure_temperature"
            else ()
        ) + (("thrust",) if config.thrust_required else ())  # fmt: skip
        self._fit_ch = tuple(self._channels[n] for n in self._fit_names)
        self._h = 1e-3 * self._W  # stencil of c_dot, s
        if src == "standard" and self._std_table is None:
            self._std_table = standard_table()
        self._hd = 0.25 * self._W  # stencil of derived density, s

    def reconfigure(self, config: MonitorConfig) -> None:
        """Apply new parameters without a restart; samples, regime and history are kept."""
        old_rate = self._rate
        self._apply_config(config)
        if self._next_k is not None and self._rate != old_rate:
            self._next_k = _ticks.rescaled_tick(self._next_k, old_rate, self._rate)
        self._set_next(self._next_k)
        self._score.pending.clear()

    def _reset_state(self) -> None:
        for ch in self._channels.values():
            ch.clear()
        self._set_next(None)
        self._epoch_t0: float | None = None  # first stamp or clock seen since start or reset
        self._reset_t = -_INF
        self._floor_t = -_INF  # a requested reset's time: samples stamped before it are stragglers
        self._regime = RegimeTracker()
        self._growth = GrowthDebounce()
        self._hold = LevelHold()
        self._gamma = GammaFilter()
        self._atmos = AtmosphereFit()
        self._score = ForecastScore()
        self._ident = IdentificationTrack()

    @property
    def _hist_y(self) -> np.ndarray:
        """The atmosphere history's altitudes (for the memory tests)."""
        return self._atmos.hist_y

    def _reset(self, t: float) -> None:
        self.resets += 1
        self._reset_state()
        self._reset_t = t
        for ch in self._channels.values():
            ch.awaiting_epoch = True

    def reset(self, t: float, reason: str = "requested") -> Assessment:
        """Start a new flight at ``t`` (s, the clock of the stamps) on request: forget the samples,
        fits, forecast, regime, level hold and forecast score, as for a sim reset (counted in
        ``resets``). Samples stamped before ``t`` that come late are rejected as ``before_reset``;
        the ticks then start as on a fresh start (warming up). Returns the STALE ``reset``
        assessment that says so (also :attr:`latest`); ``reason`` is named in its message.
        Raises ValueError for a ``t`` that is not a valid stamp."""
        try:
            t = float(t)
        except (TypeError, ValueError):
            raise ValueError(f"reset time must be a number of seconds, got {t!r}") from None
        if not (0.0 <= t <= MAX_STAMP_S):
            raise ValueError(f"reset time must be in [0, {MAX_STAMP_S:g}] s, got {t!r}")
        samples = sum(c.n for c in self._channels.values())  # held in the buffers
        had_forecast = self.latest is not None and self.latest.envelope.size > 0
        self.resets += 1
        self._reset_state()
        self._floor_t = t
        cleared = f"{samples} samples" + (" and the forecast" if had_forecast else "")
        a = _simple(
            t,
            Level.STALE,
            "reset",
            f"Reset ({reason}): {cleared} cleared; waiting for new data: "
            "pitch stability not assessed.",
        )
        self.latest = a
        return a

    def _jump_back(self, ch: Channel, t: float, x: float) -> list[Assessment]:
        """A stamp far before the input's last one: a sim reset once confirmed
        (:func:`.channel.confirm_reset`); the held samples then go into the new run in order."""
        held = confirm_reset(self._channels.values(), ch, t, x, self._stale)
        if held is None:
            return []
        self._reset(ch.jump[0][0])
        out: list[Assessment] = []
        for tj, name, xj in held:
            out += self.push(Sample(tj, Signal(name), xj))
        return out

    # ------------------------------------------------------------------ input
    def push(self, sample: Sample) -> list[Assessment]:
        """Take one sample; return the assessments of the ticks it completed (usually none).

        Bad samples are rejected and counted (see :data:`REJECT_REASONS`); never raises for a
        bad value or stamp. Raises ValueError only for a ``signal`` that is not a :class:`Signal`.
        """
        return self.push_value(sample.signal, sample.t, sample.value)

    def push_value(self, signal: Signal | str, t: float, value: float) -> list[Assessment]:
        """:meth:`push` of ``Sample(t, signal, value)`` without building the Sample (2 µs of
        a 4 µs push): the replay's per-message path. ``signal`` is a :class:`Signal` or its
        value (an input name)."""
        ch = self._by_signal.get(signal)
        if ch is None:
            raise ValueError(
                f"sample.signal must be a Signal ({[s.value for s in Signal]}), got {signal!r}"
            )
        try:
            t = float(t)
            x = float(value)
        except (TypeError, ValueError):
            ch.reject("not_a_number")
            return []
        lo, hi, lo_excl = ch.bounds
        # The accepted case in one test (NaN and ±inf fail the comparisons); any other goes
        # through value_rejection for its reason.
        if not (
            (lo < x if lo_excl else lo <= x) and x <= hi and 0.0 <= t <= MAX_STAMP_S and ch.used
        ):
            ch.reject(value_rejection(t, x, ch.bounds) or "not_used")
            return []
        if t < self._floor_t:
            ch.reject("before_reset")
            return []
        last = ch.last_t
        if t <= last:
            if t == last:
                ch.reject("duplicate")
                return []
            if last - t <= self.config.reset_jump_s:
                ch.reject("out_of_order")
                return []
            return self._jump_back(ch, t, x)
        if ch.jump:
            ch.jump.clear()
        if ch.awaiting_epoch and t > self._reset_t + self.config.reset_jump_s:
            ch.reject("before_reset")
            return []
        ch.awaiting_epoch = False
        if t - last > self._stale and last > -_INF:
            ch.gaps += 1
        ch.append(t, math.log(x) if ch.log else x)
        ch.accepted += 1
        if self._epoch_t0 is None:
            self._epoch_t0 = t
        if self._next_k is None:
            if not self._start_ticks():
                return []
        elif t < self._next_t:
            return []
        m = min(map(_LAST_T, self._used_ch))
        if m == -_INF:  # an input has not come yet (ticks were started by the clock)
            return []
        return self._run_ticks(_ticks.last_tick_at(m, self._rate), release=False, now=m)

    def advance(self, now: float) -> list[Assessment]:
        """Clock-driven: emit the ticks up to ``now`` (s, the node clock, sim time) that cannot
        complete because an input has been silent for longer than ``inputs.stale_timeout_s``
        (level STALE when it is a required one). No effect while the inputs flow. Cheap when
        nothing is due (a comparison with the next tick's time; a few µs when a tick is due but
        an input is only late), so the node may call it on every poll: the STALE tick then comes
        out within one forecast tick of the timeout."""
        try:
            now = float(now)
        except (TypeError, ValueError):
            return []
        if not (now >= 0.0 and now <= MAX_STAMP_S):
            return []
        if self._epoch_t0 is None:
            self._epoch_t0 = now
        rate = self._rate
        if now < self._next_t:  # (False while no tick is started: NaN)
            return []  # the next tick is not due: the common case of a 50 Hz poll
        if self._next_k is None:
            present = [c.first_t for c in self._used_ch if c.n > 0]
            k = _ticks.first_tick(max(present), rate) if present else math.floor(now * rate)
            if self._floor_t > -_INF:  # after a reset: no tick before its time (the old flight's)
                k = max(k, _ticks.first_tick(self._floor_t, rate))
            self._set_next(max(k, math.floor(now * rate) - MAX_PENDING_TICKS + 1))
        return self._run_ticks(_ticks.last_tick_at(now, rate), release=True, now=now)

    def _start_ticks(self) -> bool:
        firsts = []
        for c in self._used_ch:
            if c.n == 0:
                return False
            firsts.append(c.first_t)
        self._set_next(_ticks.first_tick(max(firsts), self._rate))
        return True

    def _run_ticks(self, k_end: int, release: bool, now: float) -> list[Assessment]:
        k = self._next_k
        if k is None or k_end < k:
            return []
        if k_end - k + 1 > MAX_PENDING_TICKS:
            skip = k_end - k + 1 - MAX_PENDING_TICKS
            self.ticks_skipped += skip
            k += skip
        out: list[Assessment] = []
        rate = self._rate
        while k <= k_end:
            tk = k / rate
            if release:
                # An input that never came is silent since the first stamp (or clock) seen.
                t0 = self._epoch_t0 if self._epoch_t0 is not None else now
                lacking = [c for c in self._used_ch if c.last_t < tk]
                if lacking and any(now - (c.last_t if c.n else t0) <= self._stale for c in lacking):
                    break  # an input is late, not silent: wait for it
            out.append(self._tick(tk))
            k += 1
        self._set_next(k)
        return out

    def _set_next(self, k: int | None) -> None:
        """The next tick ``k`` (None: not started) and its time ``k / rate`` (s; NaN)."""
        self._next_k = k
        self._next_t = _NAN if k is None else k / self._rate

    # ------------------------------------------------------------------ status
    def input_status(self, now: float) -> dict[str, InputStatus]:
        """Per input (the used ones, and any other that received samples): stamp, age, rate,
        accepted and rejected counts. ``now`` in s (the clock of the stamps)."""
        out: dict[str, InputStatus] = {}
        for name in INPUT_NAMES:
            ch = self._channels[name]
            used = name in self._used
            if not used and ch.accepted == 0 and not ch.rejected:
                continue
            out[name] = ch.status(now, name in self.required_inputs, used)
        return out

    # ------------------------------------------------------------------ the tick
    def _tick(self, tk: float) -> Assessment:
        stale = []
        for ch in self._req_ch:
            ts = ch.ts
            # the last stamp <= tk: nearly always the last or the one before (else bisection)
            if ts and ts[-1] <= tk:
                age = tk - ts[-1]
            elif len(ts) > 1 and ts[-2] <= tk:
                age = tk - ts[-2]
            else:
                i = bisect_right(ts, tk)
                age = _INF if i == 0 else tk - ts[i - 1]
            if age > self._stale:
                stale.append((ch.name, age))
        if stale:
            a = self._stale_assessment(tk, stale)
        else:
            try:
                a = self._assess(tk)
            except Exception as exc:  # an onboard monitor must not crash on data; counted
                self.internal_errors += 1
                a = _simple(
                    tk,
                    Level.STALE,
                    "internal_error",
                    f"Internal error of the monitor ({type(exc).__name__}: {exc}); "
                    "pitch stability not assessed.",
                )
        if a.level is _STALE:
            self._hold.clear()  # not assessed: the held level is forgotten
        self.latest = a
        return a

    def _stale_assessment(self, tk: float, stale: list[tuple[str, float]]) -> Assessment:
        parts = [
            f"no {n} data received" if age == _INF else f"no {n} data for {age:.1f} s"
            for n, age in stale
        ]
        msg = "; ".join(parts)
        self._growth.clear()
        return _simple(
            tk,
            Level.STALE,
            "stale_input",
            msg[0].upper() + msg[1:] + ": pitch stability not assessed.",
        )

    def _warming(self, tk: float, f: dict[str, Fit]) -> str | None:
        """Why the fits are not usable yet (fewer than degree + 2 samples, or less than half a
        window since the input's first sample), or None."""
        for ch in self._fit_ch:
            n = f[ch.name][3]
            if n < self._nmin or tk - ch.first_t < 0.5 * self._W:
                return f"{ch.name} has {n} samples over {tk - ch.first_t:.2f} s"
        return None

    def _unassessed(self, tk: float, reason: str, message: str) -> Assessment:
        self._growth.clear()
        return _simple(tk, Level.STALE, reason, message)

    @np.errstate(all="ignore")  # as a decorator: half the cost of a `with` per tick (3 µs)
    def _assess(self, tk: float) -> Assessment:
        f = window_fits(self._fit_ch, tk, self._W, self._deg)
        warm = self._warming(tk, f)
        if warm is not None:
            return self._unassessed(
                tk, "warming_up", f"Collecting data ({warm}): pitch stability not assessed yet."
            )
        dens = density(self.config.atmosphere_source, f, self._hd, self._std_table)
        if isinstance(dens, str):
            return self._unassessed(
                tk, "invalid_estimate", f"Density unusable: {dens}; stability not assessed."
            )
        st = State()
        st.V, st.V_d, st.V_dd = f["velocity"][:3]
        st.y, st.y_d = f["altitude"][:2]
        l0, st.l1, st.l2 = dens
        st.rho = math.exp(l0) if l0 < 700.0 else _INF
        if self.config.thrust_required:
            st.T, st.T_d, st.T_dd = f["thrust"][:3]
        else:
            st.T = st.T_d = st.T_dd = 0.0
        # One finiteness test for all (a sum of finite values that overflows is rejected too).
        total = st.V + st.V_d + st.V_dd + st.y + st.y_d + st.rho + st.l1 + st.l2
        if not math.isfinite(total + st.T + st.T_d + st.T_dd):
            return self._unassessed(
                tk, "invalid_estimate", "Filtered state not finite: stability not assessed."
            )
        bad = out_of_bounds(st)
        if bad is not None:
            return self._unassessed(
                tk, "invalid_estimate", f"Filtered {bad}: stability not assessed."
            )
        return self._assess_state(tk, st)

    def _forecast(
        self, regime: Regime, st: State, c: float, gamma0: float, rho0: float, beta: float
    ) -> tuple[tuple[float, ...], np.ndarray | None, float]:
        """(k1, k2, k3, y_exact, y_paper, y_allen, t_crit), the ln relative envelope (or None)
        and the time c turns <= 0 (s, NaN) of this tick's regime."""
        return regime_forecast(regime, self._vk, self._grid, st, c, gamma0, rho0, beta)

    def _flight_path_angle(self, tk: float, st: State) -> float:
        """γ0 (rad): ``flight.flight_path_angle`` when fixed, else asin of the low-passed ẏ/V."""
        cfg = self.config
        if cfg.flight_path_angle is not None:
            return cfg.flight_path_angle
        q = st.y_d / st.V  # clamped to [-1, 1] as max(-1.0, min(1.0, q)), without the calls
        q = q if q < 1.0 else 1.0
        return math.asin(self._gamma.update(tk, q if q > -1.0 else -1.0, cfg.gamma_filter_s))

    def _assess_state(self, tk: float, st: State) -> Assessment:
        cfg = self.config
        vk = self._vk
        b, c, c_dot = coefficients(vk, st, self._h)
        gamma0 = self._flight_path_angle(tk, st)
        rho0, beta = self._atmos.update(st.y, st.rho, cfg)
        regime = self._regime.update(cfg, vk, st, gamma0)
        sonin = K.sonin_indicator(b, c, c_dot)
        if c > 0.0:
            wn = math.sqrt(c)
            zeta = b / (2.0 * wn)
            r = K.envelope_rate(b, c, c_dot)
            zeta_eff = r / wn
            if not math.isfinite(r + zeta + zeta_eff):  # c so small the quotients overflow
                zeta = zeta if math.isfinite(zeta) else _NAN
                r = zeta_eff = _NAN
        else:
            wn = zeta = r = zeta_eff = _NAN
        crit, lnenv, t_unstable = self._forecast(regime, st, c, gamma0, rho0, beta)
        k1, k2, k3, y_ex, y_paper, y_allen, t_crit = crit
        band = coasting_band(self._band, regime, st, rho0, beta, gamma0)
        env_rel = None
        ratio = _NAN
        if lnenv is not None:
            if np.fmax.reduce(lnenv) > LN_ENV_MAX:  # (NaN ignored; half the cost of the cap)
                np.minimum(lnenv, LN_ENV_MAX, out=lnenv)  # NaN stays NaN
            env_rel = np.exp(lnenv, out=lnenv)  # lnenv is this tick's own array
            ratio = env_rel.item(-1)
        amp = _NAN
        if cfg.alpha_enabled:
            amp = alpha_amplitude(self._channels["alpha"], tk, wn if c > 0.0 else 0.0, self._stale)
            self._score.update(tk, amp, env_rel, self._grid.i_lead, self._grid.lead)
        envelope = env_time = _EMPTY
        if env_rel is not None:
            envelope = env_rel * amp if amp > 0.0 else env_rel
            envelope.setflags(write=False)  # (cheaper than through .flags)
            env_time = self._grid.tau
        growing = self._growth.update(tk, c > 0.0 and sonin < 0.0, cfg.debounce_s)
        level, reason, message, held = self._hold.update(
            tk,
            cfg,
            Conditions(
                regime, st.y, growing, c, r, zeta_eff, ratio, y_ex, t_crit, t_unstable, *band
            ),
        )
        extra = NO_IDENTIFICATION
        if cfg.ident_enabled and cfg.alpha_enabled:
            frame = (regime, gamma0, rho0, beta, wn)
            (level, reason, message, held), extra = self._identify(
                tk, st, frame, (level, reason, message, held)
            )
        return _assessment(
            {
                "t": tk,
                "level": level,
                "reason": reason,
                "message": message,
                "regime": regime,
                "b": b,
                "c": c,
                "c_dot": c_dot,
                "damping_ratio": zeta,
                "natural_frequency": wn,
                "sonin_indicator": sonin,
                "envelope_rate": r,
                "effective_damping_ratio": zeta_eff,
                "mu": K.mu(vk, st.rho),
                "k1": k1,
                "k2": k2,
                "k3": k3,
                "critical_altitude_m": y_ex,
                "critical_altitude_paper_m": y_paper,
                "critical_altitude_allen_m": y_allen,
                "time_to_critical_s": t_crit,
                "envelope_ratio_at_horizon": ratio,
                "envelope_time": env_time,
                "envelope": envelope,
                "V": st.V,
                "V_dot": st.V_d,
                "altitude": st.y,
                "climb_rate": st.y_d,
                "rho": st.rho,
                "rho_dot": st.rho * st.l1,
                "T": st.T,
                "T_dot": st.T_d,
                "gamma0": gamma0,
                "rho0": rho0 if math.isfinite(rho0) else _NAN,
                "beta": beta,
                "alpha_amplitude": amp,
                "forecast_score": self._score.score,
                "forecast_scored": self._score.scored,
                "level_held": held,
                "critical_altitude_low_m": band[0],
                "critical_altitude_high_m": band[1],
                "time_to_critical_low_s": band[2],
                **_IDENTIFICATION_DEFAULTS,
                **extra,
            }
        )

    def _identify(self, tk: float, st: State, frame: tuple, verdict: tuple) -> tuple:
        """The identification's verdict (the more severe of the file's and the identified
        vehicle's) and its Assessment fields (monitor/identified.py), from the α (and q) data."""
        ch = self._channels["alpha"]
        q = self._channels["pitch_rate"] if self.config.pitch_rate_enabled else None
        return self._ident.assess(
            tk, self.config, (ch.tb[: ch.n], ch.xb[: ch.n]), self._vk, st, self._grid, self._h,
            frame, verdict, None if q is None else (q.tb[: q.n], q.xb[: q.n]),
        )  # fmt: skip
