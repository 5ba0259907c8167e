"""The monitor engine: samples in, an :class:`Assessment` per forecast tick out; deterministic.

Ticks
    Tick k is at t_k = k / ``forecast.rate_hz`` (sim time). It is *complete* when every used input
    (the required ones, and alpha when enabled) has a sample stamped >= t_k, and it is computed
    only from samples stamped <= t_k: the result does not depend on how the topics interleave on
    arrival. The first tick is the first t_k at or after the latest first stamp of the used
    inputs. :meth:`Monitor.advance` (the node's clock) releases ticks that cannot complete because
    an input has gone silent for ``inputs.stale_timeout_s``.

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

Derived quantities
    ρ: the density input, p/(R T) of the pressure and temperature fits, or the standard
    atmosphere at the altitude fit (``atmosphere.source``), with ρ̇, ρ̈ from a 3-point stencil of
    the physics function along the fitted polynomials. ċ: the central difference of Eq 6 along the
    fitted quadratics (so it uses V̈, ρ̈, T̈). γ0 = asin(ẏ/V) unless ``flight.flight_path_angle``
    is fixed, low-passed over ``flight.gamma_filter_s``. β: physics.fit_exponential_atmosphere
    (robust) of the filtered ln ρ against altitude at the ticks, decimated to 128 points per
    ``atmosphere.fit_window_m`` and fitted over that window around the present altitude, at most
    every 10 ticks (1/β = ``atmosphere.scale_height`` when fixed; 7000 m, or the fixed value, when
    the fit is degenerate: altitude span < window/4, or 1/β outside 1-100 km); ρ0 anchored at the
    present density, ρ0 = ρ e^{βy}. The standard atmosphere is tabulated in ln ρ every 5 m at
    start-up (physics.standard_atmosphere) and interpolated.

Regime (hysteresis factor ``regime.hysteresis`` h on every threshold)
    coasting when thrust/drag < ``regime.coasting_thrust_ratio`` (powered again above h times it);
    climbing/descending when |γ0| > ``regime.min_climb_angle`` (until below it / h); level when
    |γ0| < ``regime.level_angle`` (until above it · h). Coasting and climbing: COASTING_ASCENT /
    COASTING_DESCENT (Eq 10 forms). Level: CONSTANT_ACCELERATION (Eqs 19-31, A = V̇). Otherwise,
    or where those forms do not exist (overdamped, c <= 0), GENERAL.

Envelope forecast over ``forecast.horizon_s`` at ``forecast.points`` points (relative to now = 1,
or in rad times the measured alpha amplitude)
    coasting: the WKB envelope of Eq 10 in closed form, exp(k1 e^{−Y}) Q^{−1/4}, along Y(t) of the
    gravity-free coasting path (ln V linear in μ, Eq 9), held where z = 2√((k1+k2)e^{−Y}) < 1.5 (it
    fails near the ascent critical altitude: above it α stops oscillating); constant acceleration:
    Eq 29 × the Coulomb amplitude A(p)/A(λ0) (A ≈ (1 − 2η0/p)^{−1/4}), u = 1 + A t/V (>= 0.05);
    constant speed (|A| H < 1e-3 V): Eq 30; general: the Liouville (or simple, where Ω² <= 0)
    WKB envelope of b(t), c(t) along the extrapolated trajectory (V linear, >= 0.1 V; ln ρ
    linear; T linear, >= 0), NaN from the first point where c <= 0. A descending path is held at
    y = 0 (the ground) and the relative envelope is capped at e^690 (finite).

Levels (``warnings.*``): STALE (a required input older than ``inputs.stale_timeout_s``, not enough
data yet, or an unusable estimate) > ERROR (c <= 0; the envelope grows now, c' + 2bc < 0 for
``debounce_s``; horizon ratio > ``error_ratio``) > WARN (a critical altitude within
``warn_time_s``; c turning <= 0 within the horizon; effective damping ratio r/√c <
``warn_damping_ratio``; horizon ratio > ``warn_ratio``) > OK ("marginal" below
``marginal_damping_ratio``). The frozen damping ratio b/(2√c) never drives a level.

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
holding more uses the latest), the atmosphere history 256 points, the forecast score a short
queue.
"""

from __future__ import annotations

import dataclasses
import math
from bisect import bisect_left, bisect_right
from collections import deque
from dataclasses import dataclass

import numpy as np

from pitchstab_ros import physics
from pitchstab_ros.physics import Y_MAX_STANDARD, Y_MIN_STANDARD
from pitchstab_ros.physics import kernels as K  # noqa: N812

from .config import MonitorConfig
from .messages import INPUT_NAMES
from .types import Assessment, Level, Regime, Sample, Signal

__all__ = [
    "BOUNDS",
    "CHANNEL_CAPACITY",
    "REASONS",
    "REJECT_REASONS",
    "InputStatus",
    "Monitor",
]

CHANNEL_CAPACITY = 4096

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
    "before_reset",  # a straggler from before a sim reset
    "not_used",  # the input is not used by the present configuration
    "jump_back",  # far earlier than the input's last sample, not (yet) confirmed as a reset
)

REASONS: dict[str, str] = {
    "stale_input": "STALE: a required input is older than inputs.stale_timeout_s (or never came)",
    "warming_up": "STALE: not enough samples in the filter window yet",
    "invalid_estimate": "STALE: the filtered state is not usable (V <= 0, no density, ...)",
    "internal_error": "STALE: the monitor failed on this tick (a bug: please report)",
    "statically_unstable": "ERROR: c <= 0, the angle of attack diverges without oscillating",
    "envelope_growing": "ERROR: c' + 2bc < 0 for warnings.debounce_s: the envelope grows now",
    "envelope_forecast_high": "ERROR: the envelope at the horizon exceeds warnings.error_ratio",
    "critical_altitude_ahead": "WARN: a critical altitude within warnings.warn_time_s",
    "statically_unstable_ahead": "WARN: c turns <= 0 within the forecast horizon",
    "low_damping": "WARN: effective damping ratio below warnings.warn_damping_ratio",
    "envelope_forecast_rising": "WARN: the envelope at the horizon exceeds warnings.warn_ratio",
    "marginal_damping": "OK: damped, effective damping ratio below marginal_damping_ratio",
    "ok": "OK: the pitch oscillation is damped",
}

_INF = math.inf
_NAN = math.nan
_TWO_PI = 2.0 * math.pi
_EMPTY = np.empty(0)
_EMPTY.flags.writeable = False
MAX_STAMP_S = 1e11  # s (3170 years): beyond any sim or epoch clock; larger stamps are rejected
RESET_CONFIRM = 3  # consecutive samples of one input on the earlier timeline that make a reset
_MAX_PENDING_TICKS = 2000  # most ticks emitted by one call (a huge gap or a wrong clock)
_REFIT_TICKS = 10  # refit the atmosphere at most every this many ticks
_HIST_SIZE = 256  # points of the (altitude, ln density) history
_STD_GRID_M = 5.0  # spacing of the standard-atmosphere table, m
_HIST_POINTS_PER_WINDOW = 128
_Z_MIN = 1.5  # WKB of Eq 10 held below this z
_U_MIN = 0.05  # constant-acceleration forecast: V never below 5 % of now
_V_MIN_FRACTION = 0.1  # general forecast: V never below 10 % of now
_SCALE_HEIGHT_BOUNDS = (1000.0, 1.0e5)  # m, a plausible fitted 1/beta
_LN_ENV_MAX = 690.0  # the envelope ratio is capped at e^690 (~1e300): finite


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


class _Channel:
    """The accepted samples of one input: a bounded buffer, stamps also in a list for bisect."""

    __slots__ = (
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
        "tb",
        "ts",
        "xb",
    )

    def __init__(self, name: str) -> None:
        self.name = name
        self.bounds = BOUNDS[name]
        self.log = name in ("density", "pressure")  # stored as ln
        self.accepted = 0
        self.rejected: dict[str, int] = {}
        self.gaps = 0
        self.tb = np.empty(2 * CHANNEL_CAPACITY)
        self.xb = np.empty(2 * CHANNEL_CAPACITY)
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
            self.tb[:c] = self.tb[c:]
            self.xb[:c] = self.xb[c:]
            del self.ts[:c]
            n = c
        self.tb[n] = t
        self.xb[n] = x
        self.ts.append(t)
        self.n = n + 1
        if self.last_t == -_INF:
            self.first_t = t
        self.last_t = t

    def reject(self, reason: str) -> None:
        self.rejected[reason] = self.rejected.get(reason, 0) + 1


# A fit at the tick: (value, first and second time derivative, samples used, their span s).
_Fit = tuple[float, float, float, int, float]


def _solve_fit(S: list[float], n: int, deg: int, invW: float) -> tuple[float, float, float]:
    """Least squares x ≈ a0 + a1 s + a2 s² from the moment sums; returns (x, x', x'') in time."""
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


class _State:
    """Filtered state at a tick (SI): what the assessment is computed from."""

    __slots__ = (
        "T",
        "T_d",
        "T_dd",
        "V",
        "V_d",
        "V_dd",
        "l1",
        "l2",
        "rho",
        "y",
        "y_d",
    )


_ASSESSMENT_DEFAULTS: dict[str, object] = {
    f.name: f.default
    for f in dataclasses.fields(Assessment)
    if f.default is not dataclasses.MISSING
}


def _assessment(**values: object) -> Assessment:
    """Build an :class:`Assessment` without the frozen dataclass's per-field ``__setattr__``
    (6 µs of a 100 µs tick): defaults, then ``values``; every field without a default
    (t, level, reason, message) and the envelope arrays must be given."""
    a = object.__new__(Assessment)
    d = dict(_ASSESSMENT_DEFAULTS)
    d.update(values)
    a.__dict__.update(d)
    return a


_V_FLOOR = 0.01  # m/s: the linear theory needs a moving vehicle


def _out_of_bounds(st: _State) -> str | None:
    """What is wrong with a filtered state that left the physical bounds (50 % margin), or None.

    A local polynomial extrapolated from sparse or erratic stamps can leave the range its
    samples were in; such a state is not assessed.
    """
    checks = (
        ("speed", st.V, _V_FLOOR, 1.5 * BOUNDS["velocity"][1], "m/s"),
        ("density", st.rho, 1e-15, 1.5 * BOUNDS["density"][1], "kg/m^3"),
        ("altitude", st.y, 1.5 * BOUNDS["altitude"][0], 1.5 * BOUNDS["altitude"][1], "m"),
        ("thrust", st.T, 1.5 * BOUNDS["thrust"][0], 1.5 * BOUNDS["thrust"][1], "N"),
    )
    for what, v, lo, hi, unit in checks:
        if not lo <= v <= hi:
            return f"{what} {v:.4g} {unit} is outside [{lo:.3g}, {hi:.3g}] {unit}"
    return None


class Monitor:
    """The stateful pitch-stability engine (see the module doc for what it computes and how).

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
        self._channels: dict[str, _Channel] = {n: _Channel(n) for n in INPUT_NAMES}
        self._by_signal: dict[object, _Channel] = {}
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
        self.required_inputs = config.required_inputs
        self.used_inputs = config.used_inputs
        self._used = frozenset(self.used_inputs)
        self._used_ch = tuple(self._channels[n] for n in self.used_inputs)
        self._req_ch = tuple(self._channels[n] for n in self.required_inputs)
        self._rate = float(config.rate_hz)
        self._W = float(config.filter_window_s)
        self._deg = int(config.filter_degree)
        self._nmin = self._deg + 2
        self._stale = float(config.stale_timeout_s)
        tau = np.linspace(0.0, config.horizon_s, config.points)
        tau.flags.writeable = False
        self._tau = tau
        self._unit = np.linspace(0.0, 1.0, config.points)
        lead = min(config.horizon_s, 1.0)
        self._i_lead = round(lead / config.horizon_s * (config.points - 1))
        self._lead = float(tau[self._i_lead])
        src = config.atmosphere_source
        self._fit_names = ("velocity", "altitude") + (
            ("density",)
            if src == "density"
            else ("pressure", "temperature")
            if src == "pressure_temperature"
            else ()
        ) + (("thrust",) if config.thrust_required else ())  # fmt: skip
        self._fit_ch = tuple(self._channels[n] for n in self._fit_names)
        self._hist_step = config.fit_window_m / _HIST_POINTS_PER_WINDOW
        self._h = 1e-3 * self._W  # stencil of c_dot, s
        if src == "standard" and self._std_table is None:
            # ln ρ of the physics core's standard atmosphere, tabulated once (5 m; linear
            # interpolation error of ln ρ below 1e-8 between the layer kinks).
            grid = np.arange(Y_MIN_STANDARD, Y_MAX_STANDARD + 0.5 * _STD_GRID_M, _STD_GRID_M)
            self._std_table = (grid, np.log(physics.standard_atmosphere(grid)[2]))
        self._hd = 0.25 * self._W  # stencil of derived density, s

    def reconfigure(self, config: MonitorConfig) -> None:
        """Apply new parameters without a restart; samples, regime and history are kept."""
        old_rate = self._rate
        self._apply_config(config)
        if self._next_k is not None and self._rate != old_rate:
            t_next = self._next_k / old_rate
            k = math.ceil(t_next * self._rate)
            while k / self._rate < t_next:
                k += 1
            self._next_k = k
        self._score_pending.clear()

    def _reset_state(self) -> None:
        for ch in self._channels.values():
            ch.clear()
        self._next_k: int | None = None
        self._epoch_t0: float | None = None  # first stamp or clock seen since start or reset
        self._reset_t = -_INF
        self._powered: bool | None = None
        self._path: str | None = None  # "level", "mid", "steep"
        self._growing = False
        self._growing_since: float | None = None
        self._sin_g: float | None = None
        self._sin_g_t = -_INF
        self._hist_y = np.zeros(_HIST_SIZE)
        self._hist_l = np.zeros(_HIST_SIZE)
        self._hist_n = 0  # points written (the ring holds the last _HIST_SIZE)
        self._hist_last_y = _NAN
        self._hist_new = False
        self._ticks_since_fit = _REFIT_TICKS
        self._beta_fit: float | None = None
        self._score_pending: deque[tuple[float, float]] = deque(maxlen=4096)
        self._score = _NAN
        self._scored = 0

    def _reset(self, t: float) -> None:
        self.resets += 1
        self._reset_state()
        self._reset_t = t
        for ch in self._channels.values():
            ch.awaiting_epoch = True

    def _jump_back(self, ch: _Channel, t: float, x: float) -> list[Assessment]:
        """A stamp far before the input's last one: a sim reset once RESET_CONFIRM of them came
        in a row, in order and without a gap longer than ``inputs.stale_timeout_s`` (so an
        unset stamp followed by the flight is not a run); until then each is rejected
        (``jump_back``)."""
        if ch.jump and not ch.jump[-1][0] < t <= ch.jump[-1][0] + self._stale:
            ch.jump.clear()  # the new timeline runs forward, without a gap
        ch.jump.append((t, x))
        if len(ch.jump) < RESET_CONFIRM:
            ch.reject("jump_back")
            return []
        # Every input's samples on the new timeline, held so far, go into the new run in order.
        held = sorted((tj, c.name, xj) for c in self._channels.values() for tj, xj in c.jump)
        t_reset = ch.jump[0][0]
        for c in self._channels.values():  # the held samples are not rejected after all
            if c.jump:
                left = c.rejected.get("jump_back", 0) - len(c.jump) + (c is ch)
                if left > 0:
                    c.rejected["jump_back"] = left
                else:
                    c.rejected.pop("jump_back", None)
        self._reset(t_reset)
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
        ch = self._by_signal.get(sample.signal)
        if ch is None:
            raise ValueError(
                f"sample.signal must be a Signal ({[s.value for s in Signal]}), "
                f"got {sample.signal!r}"
            )
        try:
            t = float(sample.t)
            x = float(sample.value)
        except (TypeError, ValueError):
            ch.reject("not_a_number")
            return []
        if not (t >= 0.0 and t <= MAX_STAMP_S):
            ch.reject("bad_stamp")
            return []
        if math.isnan(x):
            ch.reject("nan")
            return []
        if math.isinf(x):
            ch.reject("inf")
            return []
        lo, hi, lo_excl = ch.bounds
        if lo_excl and x <= lo:
            ch.reject("non_positive")
            return []
        if x < lo or x > hi:
            ch.reject("out_of_range")
            return []
        if ch.name not in self._used:
            ch.reject("not_used")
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
        elif t < self._next_k / self._rate:
            return []
        m = min(c.last_t for c in self._used_ch)
        if m == -_INF:  # an input has not come yet (ticks were started by the clock)
            return []
        return self._run_ticks(self._last_k_at(m), release=False, now=m)

    def advance(self, now: float) -> list[Assessment]:
        """Clock-driven: emit the ticks up to ``now`` (s, the node clock, sim time) that cannot
        complete because an input has been silent for longer than ``inputs.stale_timeout_s``
        (level STALE when it is a required one). No effect while the inputs flow."""
        try:
            now = float(now)
        except (TypeError, ValueError):
            return []
        if not (now >= 0.0 and now <= MAX_STAMP_S):
            return []
        if self._epoch_t0 is None:
            self._epoch_t0 = now
        if self._next_k is None:
            present = [c.first_t for c in self._used_ch if c.n > 0]
            k = self._first_k(max(present)) if present else math.floor(now * self._rate)
            self._next_k = max(k, math.floor(now * self._rate) - _MAX_PENDING_TICKS + 1)
        return self._run_ticks(self._last_k_at(now), release=True, now=now)

    def _first_k(self, t: float) -> int:
        k = math.ceil(t * self._rate)
        while k / self._rate < t:
            k += 1
        return k

    def _last_k_at(self, t: float) -> int:
        k = math.floor(t * self._rate)
        while (k + 1) / self._rate <= t:
            k += 1
        while k / self._rate > t:
            k -= 1
        return k

    def _start_ticks(self) -> bool:
        firsts = []
        for c in self._used_ch:
            if c.n == 0:
                return False
            firsts.append(c.first_t)
        self._next_k = self._first_k(max(firsts))
        return True

    def _run_ticks(self, k_end: int, release: bool, now: float) -> list[Assessment]:
        k = self._next_k
        if k is None or k_end < k:
            return []
        if k_end - k + 1 > _MAX_PENDING_TICKS:
            skip = k_end - k + 1 - _MAX_PENDING_TICKS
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
        self._next_k = k
        return out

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
            has = ch.n > 0
            last = ch.last_t if has else _NAN
            age = (now - ch.last_t) if has else _INF
            rate = 0.0
            if ch.n >= 2:
                i0 = max(0, ch.n - 64)
                dt = ch.ts[-1] - ch.ts[i0]
                if dt > 0.0:
                    rate = (ch.n - 1 - i0) / dt
            out[name] = InputStatus(
                name=name,
                required=name in self.required_inputs,
                last_stamp=last,
                age_s=age,
                rate_hz=rate,
                accepted=ch.accepted,
                rejected=dict(ch.rejected),
                gaps=ch.gaps,
                used=used,
            )
        return out

    # ------------------------------------------------------------------ the tick
    def _tick(self, tk: float) -> Assessment:
        stale = []
        for ch in self._req_ch:
            i = bisect_right(ch.ts, tk)
            age = _INF if i == 0 else tk - ch.ts[i - 1]
            if age > self._stale:
                stale.append((ch.name, age))
        if stale:
            a = self._stale_assessment(tk, stale)
        else:
            try:
                with np.errstate(all="ignore"):
                    a = self._assess(tk)
            except Exception as exc:  # an onboard monitor must not crash on data; counted
                self.internal_errors += 1
                a = Assessment(
                    tk,
                    Level.STALE,
                    "internal_error",
                    f"Internal error of the monitor ({type(exc).__name__}: {exc}); "
                    "pitch stability not assessed.",
                    envelope_time=_EMPTY,
                    envelope=_EMPTY,
                )
        self.latest = a
        return a

    def _stale_assessment(self, tk: float, stale: list[tuple[str, float]]) -> Assessment:
        parts = [
            f"no {n} data received" if age == _INF else f"no {n} data for {age:.1f} s"
            for n, age in stale
        ]
        msg = "; ".join(parts)
        self._growing_since = None
        return Assessment(
            tk,
            Level.STALE,
            "stale_input",
            msg[0].upper() + msg[1:] + ": pitch stability not assessed.",
            envelope_time=_EMPTY,
            envelope=_EMPTY,
        )

    def _fits(self, tk: float) -> dict[str, _Fit]:
        """The local polynomial of every fitted input at ``tk`` (one numpy pass for all)."""
        W = self._W
        invW = 1.0 / W
        nmin = self._nmin
        fits: dict[str, _Fit] = {}
        seg_t, seg_x, seg_ch, starts = [], [], [], []
        pos = 0
        for ch in self._fit_ch:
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
            seg_t.append(ch.tb[lo:hi])
            seg_x.append(ch.xb[lo:hi])
            seg_ch.append((ch, n, ts[hi - 1] - ts[lo]))
            starts.append(pos)
            pos += n
        if seg_ch:
            M = np.empty((7, pos))
            s = M[0]
            np.concatenate(seg_t, out=s)
            s -= tk
            s *= invW
            xx = M[4]
            np.concatenate(seg_x, out=xx)
            np.multiply(s, s, out=M[1])
            np.multiply(M[1], s, out=M[2])
            np.multiply(M[1], M[1], out=M[3])
            np.multiply(xx, s, out=M[5])
            np.multiply(xx, M[1], out=M[6])
            sums = np.add.reduceat(M, starts, axis=1).T.tolist()
            deg = self._deg
            for (ch, n, span), S in zip(seg_ch, sums, strict=True):
                x, xd, xdd = _solve_fit(S, n, min(deg, n - 1), invW)
                fits[ch.name] = (x, xd, xdd, n, span)
        return fits

    def _density(self, tk: float, f: dict[str, _Fit]) -> tuple[float, float, float] | str:
        """(ln ρ, d ln ρ/dt, ½ d² ln ρ/dt²) at the tick, or a reason string if unusable."""
        src = self.config.atmosphere_source
        if src == "density":
            x, xd, xdd, _n, _s = f["density"]
            return x, xd, 0.5 * xdd
        hd = self._hd
        lr = []
        if src == "pressure_temperature":
            (p0, p1, p2, _n, _s), (T0, T1, T2, _n2, _s2) = f["pressure"], f["temperature"]
            for tau in (-hd, 0.0, hd):
                Tc = T0 + T1 * tau + 0.5 * T2 * tau * tau
                if not Tc > -273.15:
                    return f"no density (temperature {Tc:.4g} degC)"
                lr.append(
                    K.log_density_from_pressure_temperature(p0 + (p1 + 0.5 * p2 * tau) * tau, Tc)
                )
        else:
            y0, y1, y2, _n, _s = f["altitude"]
            grid, table = self._std_table  # type: ignore[misc]
            ys = [y0 + (y1 + 0.5 * y2 * tau) * tau for tau in (-hd, 0.0, hd)]
            if not (grid[0] <= min(ys) and max(ys) <= grid[-1]):
                return (
                    f"no density (altitude {y0:.0f} m outside the standard atmosphere "
                    f"[{grid[0]:.0f}, {grid[-1]:.0f}] m)"
                )
            lr = np.interp(ys, grid, table).tolist()
        if not all(math.isfinite(v) for v in lr):
            return "no density (non-finite)"
        return lr[1], (lr[2] - lr[0]) / (2.0 * hd), (lr[2] - 2.0 * lr[1] + lr[0]) / (2.0 * hd * hd)

    def _warming(self, tk: float, f: dict[str, _Fit]) -> str | None:
        """Why the fits are not usable yet (fewer than degree + 2 samples, or less than half a
        window since the input's first sample), or None."""
        for ch in self._fit_ch:
            n = f[ch.name][3]
            if n < self._nmin or tk - ch.first_t < 0.5 * self._W:
                return f"{ch.name} has {n} samples over {tk - ch.first_t:.2f} s"
        return None

    def _assess(self, tk: float) -> Assessment:
        cfg = self.config
        f = self._fits(tk)
        warm = self._warming(tk, f)
        if warm is not None:
            return self._simple(
                tk,
                Level.STALE,
                "warming_up",
                f"Collecting data ({warm}): pitch stability not assessed yet.",
            )
        dens = self._density(tk, f)
        if isinstance(dens, str):
            return self._simple(
                tk,
                Level.STALE,
                "invalid_estimate",
                f"Density unusable: {dens}; stability not assessed.",
            )
        st = _State()
        st.V, st.V_d, st.V_dd = f["velocity"][:3]
        st.y, st.y_d = f["altitude"][:2]
        l0, st.l1, st.l2 = dens
        st.rho = math.exp(l0) if l0 < 700.0 else _INF
        if cfg.thrust_required:
            st.T, st.T_d, st.T_dd = f["thrust"][:3]
        else:
            st.T = st.T_d = st.T_dd = 0.0
        # One finiteness test for all (a sum of finite values that overflows is rejected too).
        total = st.V + st.V_d + st.V_dd + st.y + st.y_d + st.rho + st.l1 + st.l2
        if not math.isfinite(total + st.T + st.T_d + st.T_dd):
            return self._simple(
                tk,
                Level.STALE,
                "invalid_estimate",
                "Filtered state not finite: stability not assessed.",
            )
        bad = _out_of_bounds(st)
        if bad is not None:
            return self._simple(
                tk,
                Level.STALE,
                "invalid_estimate",
                f"Filtered {bad}: stability not assessed.",
            )
        return self._assess_state(tk, st)

    def _simple(self, tk: float, level: Level, reason: str, message: str) -> Assessment:
        self._growing_since = None
        return Assessment(tk, level, reason, message, envelope_time=_EMPTY, envelope=_EMPTY)

    # ------------------------------------------------------------------ physics orchestration
    def _coefficients(self, st: _State) -> tuple[float, float, float]:
        """b, c and ċ at the tick: Eq 5, Eq 6 and its central difference along the fits."""
        vk = self._vk
        h = self._h
        V, Vd, Vdd = st.V, st.V_d, st.V_dd
        T, Td, Tdd = st.T, st.T_d, st.T_dd
        l1, l2 = st.l1, st.l2
        b = K.b_coefficient(vk, V, st.rho, T)
        c = K.c_coefficient(vk, V, st.rho, T, Vd, st.rho * l1, Td)
        cs = []
        for tau in (-h, h):
            V_t = V + Vd * tau + 0.5 * Vdd * tau * tau
            r_t = st.rho * math.exp(l1 * tau + l2 * tau * tau)
            T_t = T + Td * tau + 0.5 * Tdd * tau * tau
            cs.append(
                K.c_coefficient(
                    vk, V_t, r_t, T_t, Vd + Vdd * tau, r_t * (l1 + 2.0 * l2 * tau), Td + Tdd * tau
                )
            )
        c_dot = (cs[1] - cs[0]) / (2.0 * h)
        return b, c, c_dot

    def _atmosphere(self, st: _State) -> tuple[float, float]:
        """(ρ0, β): β fitted over the altitude window (or fixed / fallback), ρ0 = ρ e^{βy}."""
        cfg = self.config
        lr = math.log(st.rho)
        if not abs(st.y - self._hist_last_y) < self._hist_step:  # also when NaN (empty)
            i = self._hist_n % _HIST_SIZE
            self._hist_y[i] = st.y
            self._hist_l[i] = lr
            self._hist_n += 1
            self._hist_last_y = st.y
            self._hist_new = True
        self._ticks_since_fit += 1
        if cfg.scale_height is not None:
            beta = 1.0 / cfg.scale_height
        else:
            if self._hist_new and self._ticks_since_fit >= _REFIT_TICKS:
                self._ticks_since_fit = 0
                self._hist_new = False
                self._beta_fit = self._fit_beta(st.y)
            beta = self._beta_fit if self._beta_fit is not None else 1.0 / cfg.default_scale_height
        ex = beta * st.y
        rho0 = st.rho * math.exp(ex) if ex < 700.0 else _INF
        return rho0, beta

    def _fit_beta(self, y_now: float) -> float | None:
        """Robust fit (physics.fit_exponential_atmosphere) over the history points within
        atmosphere.fit_window_m of the present altitude; None if degenerate or implausible."""
        win = self.config.fit_window_m
        n = min(self._hist_n, _HIST_SIZE)
        ys = self._hist_y[:n]
        sel = np.abs(ys - y_now) <= win
        if np.count_nonzero(sel) < 3:
            return None
        try:
            _rho0, beta = physics.fit_exponential_atmosphere(
                ys[sel], np.exp(self._hist_l[:n][sel]), min_span=max(0.25 * win, 50.0)
            )
        except ValueError:
            return None
        lo, hi = _SCALE_HEIGHT_BOUNDS
        if not (lo <= 1.0 / beta <= hi):
            return None
        return beta

    def _sin_gamma(self, tk: float, sin_now: float) -> float:
        """Low-pass (time constant flight.gamma_filter_s) of sin γ0 = ẏ/V over the ticks."""
        tau = self.config.gamma_filter_s
        prev = self._sin_g
        if prev is None or tau <= 0.0 or tk <= self._sin_g_t:
            s = sin_now
        else:
            w = 1.0 - math.exp(-(tk - self._sin_g_t) / tau)
            s = prev + w * (sin_now - prev)
        self._sin_g, self._sin_g_t = s, tk
        return s

    def _regime(self, st: _State, gamma0: float) -> Regime:
        cfg = self.config
        hyst = cfg.hysteresis
        vk = self._vk
        drag = 0.5 * st.rho * st.V * st.V * vk.S * vk.CD
        q = st.T / drag if drag > 0.0 else (_INF if st.T > 0.0 else 0.0)
        r = cfg.coasting_thrust_ratio
        if self._powered is None:
            self._powered = q > r
        elif self._powered:
            self._powered = q >= r
        else:
            self._powered = q > r * hyst
        g = abs(gamma0)
        lvl, climb = cfg.level_angle, cfg.min_climb_angle
        p = self._path
        if p == "level":
            if g > lvl * hyst:
                p = "steep" if g > climb else "mid"
        elif p == "steep":
            if g < climb / hyst:
                p = "level" if g < lvl else "mid"
        else:
            p = "level" if g < lvl else "steep" if g > climb else "mid"
        self._path = p
        if p == "steep" and not self._powered:
            return Regime.COASTING_ASCENT if gamma0 > 0.0 else Regime.COASTING_DESCENT
        if p == "level":
            return Regime.CONSTANT_ACCELERATION
        return Regime.GENERAL

    def _envelope_coasting(self, st, gamma0, beta, rho0, k1, k2, k3) -> np.ndarray | None:
        """ln of the relative envelope along the coasting path (Eq 10 WKB), or None."""
        vk = self._vk
        sin_g = math.sin(gamma0)
        dY_total = beta * st.V * sin_g * self.config.horizon_s  # Eq 9, dY/dt = βV sin γ0
        if not (abs(dY_total) > 1e-12):
            return np.zeros(self._tau.shape)
        # Y grid over the horizon (|ΔY| <= β|ẏ|H: V only falls when coasting), e = e^{−ΔY}.
        e = np.exp(self._unit * -dY_total)
        # Gravity-free coasting (§3): d ln V/dY = −μ C_D/(βL sin γ0), μ = μ_now e^{−ΔY}, so
        # ln V = ln V_now + κ(e − 1), κ = C_D μ_now/(βL sin γ0); dt/dY = 1/(βV sin γ0) > 0.
        kappa = vk.CD * st.rho * vk.mu_per_rho / (beta * vk.L * sin_g)
        dtdY = np.exp(e * -kappa) * (math.exp(kappa) / (beta * sin_g * st.V))
        t_of = np.empty(e.shape)
        t_of[0] = 0.0
        np.cumsum(dtdY[1:] + dtdY[:-1], out=t_of[1:])
        t_of *= 0.5 * dY_total / (e.size - 1)
        x = np.interp(self._tau, t_of, e)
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
            return np.zeros(self._tau.shape)
        # Hold the last valid value where WKB fails (near/above the ascent critical altitude);
        # before the first valid point (entering from above) hold 1.
        idx = np.where(valid, np.arange(valid.size), -1)
        np.maximum.accumulate(idx, out=idx)
        ref = lnE[int(np.argmax(valid))]
        return np.where(idx >= 0, lnE[np.maximum(idx, 0)] - ref, 0.0)

    def _envelope_constant_acceleration(self, st: _State) -> np.ndarray | None:
        """ln of the relative envelope at constant acceleration (Eq 29 × A(p)) or speed (Eq 30)."""
        vk = self._vk
        V, A, H = st.V, st.V_d, self.config.horizon_s
        tau = self._tau
        if abs(A) * H < 1e-3 * V:
            b1, c1 = K.constant_velocity_coefficients(vk, V, st.rho)
            if not c1 > 0.25 * b1 * b1:
                return None  # overdamped or statically unstable: general WKB
            return K.log_envelope_constant_velocity(tau, b1)
        b0, _c0, _e0, lambda0, eta0 = K.constant_acceleration_parameters(vk, V, st.rho, A)
        if lambda0 is None or eta0 is None:
            return None
        u = np.maximum(1.0 + (A / V) * tau, _U_MIN)
        amp = K.coulomb_amplitude_wkb(eta0, lambda0 * u * u)
        if not np.all(np.isfinite(amp)):
            return None
        return K.log_envelope_constant_acceleration(u, b0) + np.log(amp / amp[0])  # Eq 29 × A(p)

    def _envelope_general(self, st: _State, rho0: float) -> tuple[np.ndarray, float]:
        """ln of the relative WKB envelope along the extrapolated trajectory; NaN from where
        c <= 0, whose time (s, or NaN) is returned too."""
        vk = self._vk
        tau = self._tau
        V, Vd = st.V, st.V_d
        Vmin = _V_MIN_FRACTION * V
        V_t = V + Vd * tau
        Vd_t: float | np.ndarray = Vd
        if V + Vd * tau[-1] < Vmin:  # decelerating to (almost) a stop within the horizon
            clampV = V_t < Vmin
            Vd_t = np.where(clampV, 0.0, Vd)
            V_t = np.where(clampV, Vmin, V_t)
        r_t = st.rho * np.exp(st.l1 * tau)
        rd_t = st.l1 * r_t
        rho_ground = max(rho0, st.rho)  # the path ends at y = 0 (ground): density held there
        if st.l1 > 0.0 and float(r_t[-1]) > rho_ground:
            ground = r_t > rho_ground
            r_t[ground] = rho_ground
            rd_t[ground] = 0.0
        T, Td = st.T, st.T_d
        T_t: float | np.ndarray = T
        Td_t: float | np.ndarray = Td if T > 0.0 else 0.0
        if T > 0.0 and Td != 0.0:
            T_t = T + Td * tau
            if T + Td * tau[-1] < 0.0:  # thrust running out within the horizon
                clampT = T_t < 0.0
                T_t = np.where(clampT, 0.0, T_t)
                Td_t = np.where(clampT, 0.0, Td)
        b_t = K.b_coefficient(vk, V_t, r_t, T_t)
        c_t = K.c_coefficient(vk, V_t, r_t, T_t, Vd_t, rd_t, Td_t)
        n = tau.size
        t_unstable = _NAN
        if not float(c_t.min()) > 0.0:
            n = int(np.argmax(~(c_t > 0.0)))
            t_unstable = float(tau[n])
            tau, b_t, c_t = tau[:n], b_t[:n], c_t[:n]
            if n < 2:
                out = np.full(self._tau.shape, np.nan)
                out[:n] = 0.0
                return out, t_unstable
        # Liouville Ω² = c − b²/4 − ḃ/2 (§7), ḃ by differences on the uniform grid.
        dt = float(tau[1] - tau[0])
        b_dot = np.empty(n)
        np.subtract(b_t[2:], b_t[:-2], out=b_dot[1:-1])
        b_dot[1:-1] *= 0.5 / dt
        b_dot[0] = (b_t[1] - b_t[0]) / dt
        b_dot[-1] = (b_t[-1] - b_t[-2]) / dt
        om2 = K.liouville_omega2(b_t, c_t, b_dot)
        if not float(om2.min()) > 0.0:
            om2 = c_t  # overdamped somewhere: the simple form
        ln_env = K.wkb_log_envelope(tau, b_t, om2, dt)
        if n < self._tau.size:
            out = np.full(self._tau.shape, np.nan)
            out[:n] = ln_env
            return out, t_unstable
        return ln_env, t_unstable

    def _alpha_amplitude(self, tk: float, omega: float) -> float:
        ch = self._channels["alpha"]
        ts = ch.ts
        hi = bisect_right(ts, tk)
        if hi == 0 or tk - ts[hi - 1] > self._stale:
            return _NAN
        period = _TWO_PI / omega if omega > 0.0 else 1.0
        period = min(max(period, 0.05), 10.0)
        lo = bisect_left(ts, tk - period, 0, hi)
        if hi - lo < 3:
            return _NAN
        seg = ch.xb[lo:hi]
        return 0.5 * (float(seg.max()) - float(seg.min()))

    def _score_forecast(self, tk: float, amp: float, env_rel: np.ndarray | None) -> None:
        pend = self._score_pending
        while pend and pend[0][0] <= tk + 1e-9:
            _t, pred = pend.popleft()
            if amp > 0.0 and pred > 0.0:
                err = abs(math.log(amp / pred))
                self._score = err if self._scored == 0 else 0.9 * self._score + 0.1 * err
                self._scored += 1
        if amp > 0.0 and env_rel is not None:
            e = float(env_rel[self._i_lead])
            if math.isfinite(e):
                pend.append((tk + self._lead, amp * e))

    def _assess_state(self, tk: float, st: _State) -> Assessment:
        cfg = self.config
        vk = self._vk
        b, c, c_dot = self._coefficients(st)
        if cfg.flight_path_angle is not None:
            gamma0 = cfg.flight_path_angle
        else:
            gamma0 = math.asin(self._sin_gamma(tk, max(-1.0, min(1.0, st.y_d / st.V))))
        rho0, beta = self._atmosphere(st)
        regime = self._regime(st, gamma0)
        mu = K.mu(vk, st.rho)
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
        k1 = k2 = k3 = _NAN
        y_ex = y_paper = y_allen = t_crit = _NAN
        lnenv: np.ndarray | None = None
        t_unstable = _NAN
        if regime in (Regime.COASTING_ASCENT, Regime.COASTING_DESCENT) and math.isfinite(rho0):
            k1, k2, k3, _delta0 = K.coasting_constants(vk, rho0, beta, gamma0)
            if regime is Regime.COASTING_ASCENT:
                ye = K.critical_altitude_ascent(k1, k2, beta, "exact")
                yp = K.critical_altitude_ascent(k1, k2, beta, "paper")
                ya = None
                if ye is not None and ye > st.y and st.y_d > 0.0:
                    t_crit = (ye - st.y) / st.y_d
            else:
                ye = K.critical_altitude_descent(k1, k2, k3, beta, "exact")
                yp = K.critical_altitude_descent(k1, k2, k3, beta, "eq18")
                ya = K.critical_altitude_descent(k1, k2, k3, beta, "allen")
                if ye is not None and ye < st.y and st.y_d < 0.0:
                    t_crit = (st.y - ye) / -st.y_d
            if not math.isfinite(t_crit):
                t_crit = _NAN
            y_ex = _NAN if ye is None else ye
            y_paper = _NAN if yp is None else yp
            y_allen = _NAN if ya is None else ya
            if c > 0.0:
                lnenv = self._envelope_coasting(st, gamma0, beta, rho0, k1, k2, k3)
        elif regime is Regime.CONSTANT_ACCELERATION and c > 0.0:
            lnenv = self._envelope_constant_acceleration(st)
        if lnenv is None and c > 0.0:
            lnenv, t_unstable = self._envelope_general(st, rho0)
        if lnenv is not None:
            np.minimum(lnenv, _LN_ENV_MAX, out=lnenv)  # NaN stays NaN
            env_rel = np.exp(lnenv)
            ratio = float(env_rel[-1])
        else:
            env_rel = None
            ratio = _NAN
        amp = _NAN
        if cfg.alpha_enabled:
            amp = self._alpha_amplitude(tk, wn if c > 0.0 else 0.0)
            self._score_forecast(tk, amp, env_rel)
        if env_rel is None:
            envelope = _EMPTY
            env_time = _EMPTY
        else:
            envelope = env_rel * amp if amp > 0.0 else env_rel
            envelope.flags.writeable = False
            env_time = self._tau

        # Debounced envelope growth (Sonin-Pólya: c' + 2bc < 0 with c > 0).
        raw = c > 0.0 and sonin < 0.0
        if raw != self._growing:
            if self._growing_since is None:
                self._growing_since = tk
            if tk - self._growing_since >= cfg.debounce_s - 1e-12:
                self._growing = raw
                self._growing_since = None
        else:
            self._growing_since = None

        level, reason, message = self._verdict(
            regime, st, b, c, r, zeta_eff, ratio, y_ex, t_crit, t_unstable
        )
        return _assessment(
            t=tk,
            level=level,
            reason=reason,
            message=message,
            regime=regime,
            b=b,
            c=c,
            c_dot=c_dot,
            damping_ratio=zeta,
            natural_frequency=wn,
            sonin_indicator=sonin,
            envelope_rate=r,
            effective_damping_ratio=zeta_eff,
            mu=mu,
            k1=k1,
            k2=k2,
            k3=k3,
            critical_altitude_m=y_ex,
            critical_altitude_paper_m=y_paper,
            critical_altitude_allen_m=y_allen,
            time_to_critical_s=t_crit,
            envelope_ratio_at_horizon=ratio,
            envelope_time=env_time,
            envelope=envelope,
            V=st.V,
            V_dot=st.V_d,
            altitude=st.y,
            climb_rate=st.y_d,
            rho=st.rho,
            rho_dot=st.rho * st.l1,
            T=st.T,
            T_dot=st.T_d,
            gamma0=gamma0,
            rho0=rho0 if math.isfinite(rho0) else _NAN,
            beta=beta,
            alpha_amplitude=amp,
            forecast_score=self._score,
            forecast_scored=self._scored,
        )

    def _verdict(self, regime, st, b, c, r, zeta_eff, ratio, y_crit, t_crit, t_unstable):
        cfg = self.config
        H = cfg.horizon_s
        if not c > 0.0:
            return (
                Level.ERROR,
                "statically_unstable",
                f"Statically unstable: c = {c:.3g} 1/s^2 <= 0, the angle of attack diverges "
                "without oscillating.",
            )
        if self._growing:
            where = ""
            if regime is Regime.COASTING_DESCENT and math.isfinite(y_crit) and st.y < y_crit:
                where = f", below the critical altitude {y_crit:.0f} m"
            return (
                Level.ERROR,
                "envelope_growing",
                f"Pitch oscillation growing{where}: envelope rate {r:.3g} 1/s, effective damping "
                f"ratio {zeta_eff:.3f}.",
            )
        if ratio > cfg.error_ratio:
            return (
                Level.ERROR,
                "envelope_forecast_high",
                f"Pitch oscillation predicted to grow {ratio:.1f} times within {H:.0f} s.",
            )
        if 0.0 <= t_crit <= cfg.warn_time_s:
            if regime is Regime.COASTING_ASCENT:
                text = (
                    f"Critical altitude {y_crit:.0f} m in {t_crit:.0f} s at the present climb "
                    "rate: above it the pitch oscillation stops and the vehicle may tumble."
                )
            else:
                text = (
                    f"Critical altitude {y_crit:.0f} m in {t_crit:.0f} s at the present sink "
                    "rate: below it the pitch oscillation grows."
                )
            return Level.WARN, "critical_altitude_ahead", text
        if not math.isnan(t_unstable):
            return (
                Level.WARN,
                "statically_unstable_ahead",
                f"Static stability lost within {t_unstable:.1f} s on the present trajectory "
                "(c turns negative).",
            )
        if zeta_eff < cfg.warn_damping_ratio:
            return (
                Level.WARN,
                "low_damping",
                f"Pitch damping low: effective damping ratio {zeta_eff:.3f} (below "
                f"{cfg.warn_damping_ratio:g}).",
            )
        if ratio > cfg.warn_ratio:
            return (
                Level.WARN,
                "envelope_forecast_rising",
                f"Pitch oscillation predicted to grow {ratio:.1f} times within {H:.0f} s.",
            )
        if zeta_eff < cfg.marginal_damping_ratio:
            return (
                Level.OK,
                "marginal_damping",
                f"Pitch oscillation damped but marginal: effective damping ratio {zeta_eff:.3f}.",
            )
        return (
            Level.OK,
            "ok",
            f"Pitch oscillation damped: effective damping ratio {zeta_eff:.3f}.",
        )
