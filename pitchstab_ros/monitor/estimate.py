"""Derived quantities at a tick: density, b, c, ċ, the flight-path angle γ0, the atmosphere β.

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

Memory is bounded: the atmosphere history keeps 256 points.
"""

from __future__ import annotations

import math

import numpy as np

from pitchstab_ros import physics
from pitchstab_ros.physics import Y_MAX_STANDARD, Y_MIN_STANDARD
from pitchstab_ros.physics import kernels as K  # noqa: N812

from .channel import BOUNDS
from .config import MonitorConfig
from .filter import Fit

__all__ = [
    "REFIT_TICKS",
    "AtmosphereFit",
    "GammaFilter",
    "State",
    "coefficients",
    "density",
    "fit_beta",
    "median",
    "out_of_bounds",
    "standard_table",
]

_INF = math.inf
_NAN = math.nan
REFIT_TICKS = 10  # refit the atmosphere at most every this many ticks
_HIST_SIZE = 256  # points of the (altitude, ln density) history
_HIST_POINTS_PER_WINDOW = 128
_STD_GRID_M = 5.0  # spacing of the standard-atmosphere table, m
_SCALE_HEIGHT_BOUNDS = (1000.0, 1.0e5)  # m, a plausible fitted 1/beta
_V_FLOOR = 0.01  # m/s: the linear theory needs a moving vehicle
_LN_MAX = math.log(np.finfo(float).max)  # exp() of more overflows
# ndarray.max, .min, .sum of a 1-D array without their Python wrappers (the same reductions)
_max, _min, _sum = np.maximum.reduce, np.minimum.reduce, np.add.reduce


class State:
    """Filtered state at a tick (SI): what the assessment is computed from.

    V, V_d, V_dd (m/s and its derivatives); y, y_d (m, m/s); rho (kg/m^3) with l1 = d ln ρ/dt
    (1/s) and l2 = ½ d² ln ρ/dt² (1/s²); T, T_d, T_dd (N and its derivatives).
    """

    __slots__ = ("T", "T_d", "T_dd", "V", "V_d", "V_dd", "l1", "l2", "rho", "y", "y_d")


def out_of_bounds(st: State) -> str | None:
    """What is wrong with a filtered state that left the physical bounds (50 % margin), or None.

    A local polynomial extrapolated from sparse or erratic stamps can leave the range its
    samples were in; such a state is not assessed.
    """
    vlo, vhi, rlo, rhi, ylo, yhi, tlo, thi = _STATE_LIMITS
    if vlo <= st.V <= vhi and rlo <= st.rho <= rhi and ylo <= st.y <= yhi and tlo <= st.T <= thi:
        return None  # the common case, in one test
    for (what, lo, hi, unit), v in zip(_STATE_BOUNDS, (st.V, st.rho, st.y, st.T), strict=True):
        if not lo <= v <= hi:
            return f"{what} {v:.4g} {unit} is outside [{lo:.3g}, {hi:.3g}] {unit}"
    return None


# (what, low, high, unit) of the filtered state that is assessed: BOUNDS with a 50 % margin
_STATE_BOUNDS = (
    ("speed", _V_FLOOR, 1.5 * BOUNDS["velocity"][1], "m/s"),
    ("density", 1e-15, 1.5 * BOUNDS["density"][1], "kg/m^3"),
    ("altitude", 1.5 * BOUNDS["altitude"][0], 1.5 * BOUNDS["altitude"][1], "m"),
    ("thrust", 1.5 * BOUNDS["thrust"][0], 1.5 * BOUNDS["thrust"][1], "N"),
)
_STATE_LIMITS = tuple(x for _what, lo, hi, _unit in _STATE_BOUNDS for x in (lo, hi))


def standard_table() -> tuple[np.ndarray, np.ndarray]:
    """ln ρ of the physics core's standard atmosphere every 5 m (linear interpolation error of
    ln ρ below 1e-8 between the layer kinks): (altitude m, ln ρ)."""
    grid = np.arange(Y_MIN_STANDARD, Y_MAX_STANDARD + 0.5 * _STD_GRID_M, _STD_GRID_M)
    return grid, np.log(physics.standard_atmosphere(grid)[2])


def density(
    source: str,
    f: dict[str, Fit],
    hd: float,
    table: tuple[np.ndarray, np.ndarray] | None,
) -> tuple[float, float, float] | str:
    """(ln ρ, d ln ρ/dt, ½ d² ln ρ/dt²) at the tick, or a reason string if unusable.

    ``source`` is ``atmosphere.source``; ``hd`` the stencil half-width (s) of a derived density;
    ``table`` the standard atmosphere (:func:`standard_table`) for ``"standard"``.
    """
    if source == "density":
        x, xd, xdd, _n, _s = f["density"]
        return x, xd, 0.5 * xdd
    lr = []
    if source == "pressure_temperature":
        (p0, p1, p2, _n, _s), (T0, T1, T2, _n2, _s2) = f["pressure"], f["temperature"]
        for tau in (-hd, 0.0, hd):
            Tc = T0 + T1 * tau + 0.5 * T2 * tau * tau
            if not Tc > -273.15:
                return f"no density (temperature {Tc:.4g} degC)"
            lr.append(K.log_density_from_pressure_temperature(p0 + (p1 + 0.5 * p2 * tau) * tau, Tc))
    else:
        y0, y1, y2, _n, _s = f["altitude"]
        grid, ln_rho = table  # type: ignore[misc]
        ys = [y0 + (y1 + 0.5 * y2 * tau) * tau for tau in (-hd, 0.0, hd)]
        if not (grid[0] <= min(ys) and max(ys) <= grid[-1]):
            return (
                f"no density (altitude {y0:.0f} m outside the standard atmosphere "
                f"[{grid[0]:.0f}, {grid[-1]:.0f}] m)"
            )
        lr = np.interp(ys, grid, ln_rho).tolist()
    if not all(math.isfinite(v) for v in lr):
        return "no density (non-finite)"
    return lr[1], (lr[2] - lr[0]) / (2.0 * hd), (lr[2] - 2.0 * lr[1] + lr[0]) / (2.0 * hd * hd)


def coefficients(vk: K.VehicleConstants, st: State, h: float) -> tuple[float, float, float]:
    """b, c and ċ at the tick: Eq 5, Eq 6 and its central difference (half-width ``h`` s)
    along the fits."""
    V, Vd, Vdd = st.V, st.V_d, st.V_dd
    T, Td, Tdd = st.T, st.T_d, st.T_dd
    l1, l2 = st.l1, st.l2
    b = K.b_coefficient(vk, V, st.rho, T)  # Eq 5
    c = K.c_coefficient(vk, V, st.rho, T, Vd, st.rho * l1, Td)  # Eq 6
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


class GammaFilter:
    """Low-pass (time constant ``tau_s``, s; 0 = none) of sin γ0 = ẏ/V over the ticks."""

    __slots__ = ("_s", "_t")

    def __init__(self) -> None:
        self._s: float | None = None
        self._t = -_INF

    def update(self, tk: float, sin_now: float, tau_s: float) -> float:
        prev = self._s
        if prev is None or tau_s <= 0.0 or tk <= self._t:
            s = sin_now
        else:
            w = 1.0 - math.exp(-(tk - self._t) / tau_s)
            s = prev + w * (sin_now - prev)
        self._s, self._t = s, tk
        return s


class AtmosphereFit:
    """(ρ0, β) of the exponential atmosphere: the decimated (altitude, ln ρ) history of the
    ticks and its robust fit over ``atmosphere.fit_window_m``, at most every REFIT_TICKS ticks."""

    def __init__(self) -> None:
        self.hist_y = np.zeros(_HIST_SIZE)
        self.hist_l = np.zeros(_HIST_SIZE)
        self.hist_n = 0  # points written (the ring holds the last _HIST_SIZE)
        self._last_y = _NAN
        self._new = False
        self._ticks_since_fit = REFIT_TICKS
        self._beta: float | None = None

    def update(self, y: float, rho: float, cfg: MonitorConfig) -> tuple[float, float]:
        """Record the tick's altitude ``y`` (m) and density ``rho`` (kg/m^3); return (ρ0, β):
        β fitted (or fixed, ``atmosphere.scale_height``; 1/default_scale_height when
        degenerate), ρ0 = ρ e^{βy}."""
        fit_window_m = cfg.fit_window_m
        scale_height = cfg.scale_height
        if not abs(y - self._last_y) < fit_window_m / _HIST_POINTS_PER_WINDOW:  # also when NaN
            i = self.hist_n % _HIST_SIZE
            self.hist_y[i] = y
            self.hist_l[i] = math.log(rho)
            self.hist_n += 1
            self._last_y = y
            self._new = True
        self._ticks_since_fit += 1
        if scale_height is not None:
            beta = 1.0 / scale_height
        else:
            if self._new and self._ticks_since_fit >= REFIT_TICKS:
                self._ticks_since_fit = 0
                self._new = False
                self._beta = self._fit(y, fit_window_m)
            beta = self._beta if self._beta is not None else 1.0 / cfg.default_scale_height
        ex = beta * y
        rho0 = rho * math.exp(ex) if ex < 700.0 else _INF
        return rho0, beta

    def _fit(self, y_now: float, win: float) -> float | None:
        """Robust fit (:func:`fit_beta`, the algorithm of physics.fit_exponential_atmosphere)
        over the history points within ``win`` (m) of the present altitude; None if degenerate
        or implausible."""
        n = min(self.hist_n, _HIST_SIZE)
        ys = self.hist_y[:n]
        sel = np.abs(ys - y_now) <= win
        m = np.count_nonzero(sel)
        if m < 3:
            return None
        ls = self.hist_l[:n]
        if m < n:
            ys, ls = ys[sel], ls[sel]
        beta = fit_beta(ys, ls, max(0.25 * win, 50.0))
        if beta is None:
            return None
        lo, hi = _SCALE_HEIGHT_BOUNDS
        if not (lo <= 1.0 / beta <= hi):
            return None
        return beta


def median(a: np.ndarray) -> float:
    """np.median of a finite 1-D float array, the same value bit for bit (the mean of the two
    middle values when the size is even) without its dispatch: a fifth of its cost at 256."""
    v = np.sort(a)
    m = v.size // 2
    if v.size % 2:
        return float(v[m])
    return (float(v[m - 1]) + float(v[m])) / 2.0


def fit_beta(
    y: np.ndarray,
    ln_rho: np.ndarray,
    min_span: float,
    reject: float = 3.5,
    max_iter: int = 10,
    floor: float = 0.01,
) -> float | None:
    """β (1/m) of ln ρ = ln ρ0 − βy fitted robustly to finite altitudes ``y`` (m) and ``ln_rho``
    (ln kg/m^3), or None where physics.fit_exponential_atmosphere raises ValueError.

    The same algorithm as physics.fit_exponential_atmosphere with unit weights (least squares,
    then reject residuals beyond ``reject`` × 1.4826 MAD, never below ``floor``, until the
    inliers stop changing), without its input checks and with the log given: a third of its
    cost, the same β to round-off (tested against it).
    """
    inl = None
    yi, li = y, ln_rho
    slope = lm = ym = math.nan
    for _ in range(max_iter):
        n = yi.size
        if n < 3 or float(_max(yi)) - float(_min(yi)) < min_span:
            return None
        ym = float(_sum(yi)) / n
        lm = float(_sum(li)) / n
        dy = yi - ym
        slope = float(np.dot(dy, li - lm)) / float(np.dot(dy, dy))
        resid = ln_rho - (lm + slope * (y - ym))
        if inl is None and float(_max(resid)) - float(_min(resid)) <= floor:
            break  # every residual is within floor of the median: all are inliers
        ri = resid if inl is None else resid[inl]
        med = median(ri)
        ri = np.abs(ri - med)
        scale = 1.4826 * median(ri)
        new = np.abs(resid - med) <= max(reject * scale, floor)
        if inl is None:
            if new.all():
                break
        elif np.array_equal(new, inl):
            break
        inl = new
        yi, li = y[inl], ln_rho[inl]
    beta = -slope
    if not beta > 0.0 or not lm + beta * ym < _LN_MAX:  # β <= 0, or ρ0 overflows
        return None
    return beta
