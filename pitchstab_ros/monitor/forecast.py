"""The envelope forecast over the horizon: three closed forms and the general WKB envelope.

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

Every function here is pure: the vehicle constants, the filtered state and the time grid in, the
natural log of the relative envelope out.
"""

from __future__ import annotations

import math

import numpy as np

from pitchstab_ros.physics import kernels as K  # noqa: N812
from pitchstab_ros.physics import native

from .band import Band, earliest_time_to_band
from .estimate import State
from .types import Regime

__all__ = [
    "LN_ENV_MAX",
    "ForecastGrid",
    "coasting_band",
    "coasting_critical",
    "coasting_path_numpy",
    "envelope_coasting",
    "envelope_constant_acceleration",
    "envelope_general",
    "regime_forecast",
]

_INF = math.inf
_NAN = math.nan
_Z_MIN = 1.5  # WKB of Eq 10 held below this z
_U_MIN = 0.05  # constant-acceleration forecast: V never below 5 % of now
_V_MIN_FRACTION = 0.1  # general forecast: V never below 10 % of now
LN_ENV_MAX = 690.0  # the envelope ratio is capped at e^690 (~1e300): finite

try:  # np.interp's compiled core, without its argument conversions (float64 1-D given here)
    from numpy._core.multiarray import interp as _interp
except ImportError:  # pragma: no cover - numpy < 2
    _interp = np.interp
_mul = np.multiply
_QUARTER = np.array(0.25)  # a 0-d array: no conversion of the constant at each call
_kernel = native.KERNEL  # the compiled kernel (pitchstab_ros.physics.native), or None: numpy


class ForecastGrid:
    """The forecast's time grid: ``tau`` (s from now, read-only), ``unit`` (0..1), and the
    point ``i_lead`` at the scoring lead ``lead`` = min(horizon, 1 s)."""

    __slots__ = (
        "_coef",
        "b_e",
        "b_f",
        "b_f_hi",
        "b_f_lo",
        "b_q",
        "b_t",
        "b_t_hi",
        "coef_flat",
        "dt",
        "horizon_s",
        "i_lead",
        "lead",
        "powers",
        "scalars",
        "tau",
        "unit",
    )

    def __init__(self, horizon_s: float, points: int) -> None:
        tau = np.linspace(0.0, horizon_s, points)
        tau.flags.writeable = False
        self.horizon_s = horizon_s
        self.tau = tau
        self.unit = np.linspace(0.0, 1.0, points)
        lead = min(horizon_s, 1.0)
        self.i_lead = round(lead / horizon_s * (points - 1))
        self.lead = float(tau[self.i_lead])
        # (1, τ, τ²) rows: a quadratic in τ of each row of a 5x3 matrix in one np.dot
        self.powers = np.vstack((np.ones(points), tau, tau * tau))
        self._coef = np.zeros((5, 3))
        self.coef_flat = self._coef.reshape(-1)  # a view
        self.dt = float(tau[1] - tau[0]) if points > 1 else 0.0  # the grid's step, s
        # Work buffers of envelope_coasting (never returned), with their views made once.
        self.b_e, self.b_f, self.b_q = np.empty(points), np.empty(points), np.empty(points)
        self.b_t = np.zeros(points)
        self.b_f_hi, self.b_f_lo, self.b_t_hi = self.b_f[1:], self.b_f[:-1], self.b_t[1:]
        # 0-d arrays for the scalar operands of those ufunc calls, filled per call: a ufunc
        # takes one for half the cost of converting a Python float (the same double).
        self.scalars = tuple(np.zeros(()) for _ in range(8))


def coasting_critical(
    regime: Regime, vk: K.VehicleConstants, st: State, rho0: float, beta: float, gamma0: float
) -> tuple[float, float, float, float, float, float, float]:
    """(k1, k2, k3, y_exact, y_paper, y_allen, t_crit) of a coasting regime (Eqs 11-18): the
    critical altitudes (m, NaN where none) and the time to reach the exact one at the present
    climb or sink rate (s, NaN when it is behind)."""
    k1, k2, k3, _delta0 = K.coasting_constants(vk, rho0, beta, gamma0)
    t_crit = _NAN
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
    return k1, k2, k3, y_ex, y_paper, y_allen, t_crit


def coasting_band(
    band: Band | None, regime: Regime, st: State, rho0: float, beta: float, gamma0: float
) -> tuple[float, float, float]:
    """(y_low, y_high, t_low) of a coasting regime: the 5 % and 95 % critical altitudes of the
    tolerance band (m, NaN where none) and the earliest time to reach the band at the present
    climb or sink rate (s, 0 inside it, NaN when it is behind); all NaN without a band, in
    the other regimes and without ρ0."""
    ascent = regime is Regime.COASTING_ASCENT
    if band is None or not (ascent or regime is Regime.COASTING_DESCENT) or math.isnan(rho0):
        return _NAN, _NAN, _NAN
    y_low, y_high = band.critical(ascent, rho0, beta, gamma0)
    return y_low, y_high, earliest_time_to_band(ascent, y_low, y_high, st.y, st.y_d)


def envelope_coasting(
    vk: K.VehicleConstants,
    grid: ForecastGrid,
    st: State,
    gamma0: float,
    beta: float,
    rho0: float,
    k: tuple[float, float, float],
) -> np.ndarray:
    """ln of the relative envelope along the coasting path (Eq 10 WKB), k = (k1, k2, k3).

    The scalars here; the arrays in one compiled call (pitchstab_ros.physics.native) or in
    :func:`coasting_path_numpy`, its specification. The intermediate arrays are the grid's
    buffers (only the result is a new array); the validity of the WKB form is tested on the
    path's end points where that decides it (x is monotonic along the path, Q/x linear in x), on
    every point otherwise: the same result, bit for bit, as
    physics.kernels.coasting_log_envelope on the interpolated path.
    """
    k1, k2, k3 = k
    sin_g = math.sin(gamma0)
    dY_total = beta * st.V * sin_g * grid.horizon_s  # Eq 9, dY/dt = βV sin γ0
    if not (abs(dY_total) > 1e-12):
        return np.zeros(grid.tau.shape)
    # Gravity-free coasting (§3): d ln V/dY = −μ C_D/(βL sin γ0), μ = μ_now e^{−ΔY}, so
    # ln V = ln V_now + κ(e − 1), κ = C_D μ_now/(βL sin γ0); dt/dY = 1/(βV sin γ0) > 0.
    kappa = vk.CD * st.rho * vk.mu_per_rho / (beta * vk.L * sin_g)
    # e^κ/(βV sin γ0) × the trapezoid's step
    scale = (math.exp(kappa) / (beta * sin_g * st.V)) * (0.5 * dY_total / (grid.tau.size - 1))
    x_now = st.rho / rho0
    s = k1 + k2
    x_min = _Z_MIN * _Z_MIN / (4.0 * s) if s > 0.0 else _INF  # z >= _Z_MIN
    # (−ΔY, −κ, scale, x_now, descending, the ground's cap on x, a, s); then x_min, k1
    p = (-dY_total, -kappa, scale, x_now, dY_total < 0.0, max(1.0, x_now), k3 - k1 * k1, s)
    kernel = _kernel
    if kernel is not None:  # the same in C, _held_where_invalid included
        x = np.empty(grid.tau.shape)
        kernel.coasting_path(
            grid.unit, grid.tau, grid.b_e, grid.b_f, grid.b_t, x, grid.b_q, *p, x_min, k1
        )
        return x
    x, Q, valid = coasting_path_numpy(grid, *p, x_min, k1)
    return x if valid else _held_where_invalid(x, Q, k1, x_min)


def coasting_path_numpy(
    grid: ForecastGrid,
    m_dY: float,
    m_kappa: float,
    scale: float,
    x_now: float,
    descent: bool,
    cap: float,
    a: float,
    s: float,
    x_min: float,
    k1: float,
) -> tuple[np.ndarray, np.ndarray, bool]:
    """The arrays of :func:`envelope_coasting` (the specification of the compiled
    ``coasting_path``): (ln E, a work buffer, True) where the WKB form holds on the whole path, else
    (x = e^{−Y} along the path, Q, False). ``m_dY`` = −ΔY over the horizon, ``m_kappa`` = −κ,
    ``scale`` the cumulative trapezoid's factor (s), ``x_now`` = ρ/ρ0, ``cap`` the bound of x on
    a ``descent`` (the ground), ``a`` = k3 − k1², ``s`` = k1 + k2."""
    z_dY, z_kappa, z_scale, z_x_now, z_a, z_s, z_k1, z_x0 = grid.scalars
    # Y grid over the horizon (|ΔY| <= β|ẏ|H: V only falls when coasting), e = e^{−ΔY}.
    # (ufuncs called with their out array: a third cheaper than the in-place operators)
    z_dY[()] = m_dY
    e = _mul(grid.unit, z_dY, grid.b_e)
    np.exp(e, e)
    z_kappa[()] = m_kappa
    dtdY = _mul(e, z_kappa, grid.b_f)
    np.exp(dtdY, dtdY)  # × e^κ/(βV sin γ0) below, with the trapezoid's step
    t_of = grid.b_t
    t_of[0] = 0.0  # (every call: a non-finite scale left NaN there)
    np.add(grid.b_f_hi, grid.b_f_lo, grid.b_t_hi)
    np.add.accumulate(t_of, out=t_of)  # the cumulative trapezoid (np.cumsum costs 3x more)
    z_scale[()] = scale
    _mul(t_of, z_scale, t_of)
    x = _interp(grid.tau, t_of, e)  # a new array: the result is computed in it
    z_x_now[()] = x_now
    _mul(x, z_x_now, x)  # e^{−Y} along the path in time
    # x is monotonic along the path when t(Y) is finite (non-decreasing): its end points
    # bound it (with a margin for the interpolation's round-off)
    monotonic = math.isfinite(t_of.item(-1))
    if descent and not (monotonic and x.item(-1) < cap * (1.0 - 1e-9)):  # else nothing to hold
        np.minimum(x, cap, out=x)  # the path ends at y = 0 (ground): held there
    z_a[()], z_s[()] = a, s
    Q = _mul(x, z_a, grid.b_q)
    np.add(Q, z_s, Q)
    _mul(Q, x, Q)  # §3 normal form, §7: Q = ((k3 − k1²) x + (k1 + k2)) x
    if not (monotonic and _wkb_valid_on_path(x, a, s, x_min)) and not (
        float(Q.min()) > 0.0 and float(x.min()) >= x_min
    ):
        return x, Q, False
    lnE = np.log(Q, Q)
    _mul(lnE, _QUARTER, lnE)
    z_k1[()] = k1
    _mul(x, z_k1, x)
    np.subtract(x, lnE, x)  # §7: ln E = k1 x − ¼ ln Q
    z_x0[()] = x.item(0)
    np.subtract(x, z_x0, x)
    return x, Q, True


def _wkb_valid_on_path(x: np.ndarray, a: float, s: float, x_min: float) -> bool:
    """Whether Q = x (s + a x) > 0 and x >= x_min at every point of the monotonic path ``x``
    (> 0), decided on its end points with a margin far above round-off; False when unsure."""
    x0, x1 = x.item(0), x.item(-1)
    lo, hi = (x0, x1) if x0 <= x1 else (x1, x0)
    tol = 1e-9
    return (
        lo > 0.0
        and lo >= x_min * (1.0 + tol)
        and s + a * lo > tol * (abs(s) + abs(a) * lo)
        and s + a * hi > tol * (abs(s) + abs(a) * hi)
    )


def _held_where_invalid(x: np.ndarray, Q: np.ndarray, k1: float, x_min: float) -> np.ndarray:
    """ln of the relative envelope where WKB fails somewhere on the path: held at the last valid
    value (near/above the ascent critical altitude); 0 before the first valid point (entering
    from above) and everywhere when no point is valid."""
    valid = (Q > 0.0) & (x >= x_min)
    if not valid.any():
        return np.zeros(x.shape)
    lnE = np.full(x.shape, np.nan)
    lnE[valid] = k1 * x[valid] - 0.25 * np.log(Q[valid])  # §7
    idx = np.where(valid, np.arange(valid.size), -1)
    np.maximum.accumulate(idx, out=idx)
    ref = lnE[int(np.argmax(valid))]
    return np.where(idx >= 0, lnE[np.maximum(idx, 0)] - ref, 0.0)


def envelope_constant_acceleration(
    vk: K.VehicleConstants, grid: ForecastGrid, st: State
) -> np.ndarray | None:
    """ln of the relative envelope at constant acceleration (Eq 29 × A(p)) or speed (Eq 30);
    None where those forms do not exist. The arrays of Eq 29 × A(p) in the compiled kernel's
    ``constant_acceleration`` when it is active: the same operations as here."""
    V, A, H = st.V, st.V_d, grid.horizon_s
    tau = grid.tau
    if abs(A) * H < 1e-3 * V:
        b1, c1 = K.constant_velocity_coefficients(vk, V, st.rho)
        if not c1 > 0.25 * b1 * b1:
            return None  # overdamped or statically unstable: general WKB
        return K.log_envelope_constant_velocity(tau, b1)
    b0, _c0, _e0, lambda0, eta0 = K.constant_acceleration_parameters(vk, V, st.rho, A)
    if lambda0 is None or eta0 is None:
        return None
    kernel = _kernel
    if kernel is not None:  # the same in C (below and kernels.coulomb_amplitude_wkb, Eq 29)
        out = np.empty(tau.shape)
        return out if kernel.constant_acceleration(tau, out, A / V, lambda0, eta0, b0) else None
    u = np.maximum(1.0 + (A / V) * tau, _U_MIN)
    amp = K.coulomb_amplitude_wkb(eta0, lambda0 * u * u)
    if not np.all(np.isfinite(amp)):
        return None
    return K.log_envelope_constant_acceleration(u, b0) + np.log(amp / amp[0])  # Eq 29 × A(p)


def envelope_general(
    vk: K.VehicleConstants, grid: ForecastGrid, st: State, rho0: float
) -> tuple[np.ndarray, float]:
    """ln of the relative WKB envelope along the extrapolated trajectory; NaN from where
    c <= 0, whose time (s, or NaN) is returned too. With the compiled kernel
    (pitchstab_ros.physics.native) all after b(τ), c(τ) is its ``wkb_general``: the same
    operations as here (the specification)."""
    tau = grid.tau
    full = tau.shape
    bc = _bc_unclamped(vk, grid, st, rho0)
    b_t, c_t = bc if bc is not None else _bc_clamped(vk, tau, st, rho0)
    kernel = _kernel
    if kernel is not None:  # the same in C: the rest of this function and wkb_log_envelope
        dt = grid.dt
        out = np.empty(full)
        n = kernel.wkb_general(b_t, c_t, out, grid.b_e, grid.b_f, dt, 0.5 / dt, -0.25 * dt)
        return out, (_NAN if n == tau.size else float(tau[n]))
    n = tau.size
    t_unstable = _NAN
    if not float(c_t.min()) > 0.0:
        n = int(np.argmax(~(c_t > 0.0)))
        t_unstable = float(tau[n])
        tau, b_t, c_t = tau[:n], b_t[:n], c_t[:n]
        if n < 2:
            out = np.full(full, np.nan)
            out[:n] = 0.0
            return out, t_unstable
    # Liouville Ω² = c − b²/4 − ḃ/2 (§7), ḃ by differences on the uniform grid.
    dt = grid.dt
    b_dot = np.empty(n)
    inner = b_dot[1:-1]
    np.subtract(b_t[2:], b_t[:-2], inner)
    _mul(inner, 0.5 / dt, inner)
    b_dot[0] = (b_t.item(1) - b_t.item(0)) / dt
    b_dot[-1] = (b_t.item(-1) - b_t.item(-2)) / dt
    om2 = K.liouville_omega2(b_t, c_t, b_dot)
    if not float(om2.min()) > 0.0:
        om2 = c_t  # overdamped somewhere: the simple form
    ln_env = K.wkb_log_envelope(tau, b_t, om2, dt)
    if n < full[0]:
        out = np.full(full, np.nan)
        out[:n] = ln_env
        return out, t_unstable
    return ln_env, t_unstable


def _bc_unclamped(
    vk: K.VehicleConstants, grid: ForecastGrid, st: State, rho0: float
) -> tuple[np.ndarray, np.ndarray] | None:
    """b(τ), c(τ) (Eqs 5, 6) along the extrapolated trajectory when nothing is clamped within
    the horizon (V above its floor, ρ below the ground's, T above 0), else None.

    With V = V0 + V̇τ, T = T0 + Ṫτ and ρ = ρ0 E, E = e^{l1 τ}, ρ̇ = l1 ρ, Eq 6 regroups exactly
    as c = E P(τ) − E² Q(τ) + (Ṫ V0 − T0 V̇)/(m V²) with quadratics P, Q, and Eq 5 as
    b = E B1 ρ0 V + T/(mV): the polynomials in one matrix product with (1, τ, τ²), one exp
    (the ufuncs after the product in the compiled kernel's ``bc_rows`` when it is active).
    """
    H = grid.horizon_s
    V, Vd, rho, l1 = st.V, st.V_d, st.rho, st.l1
    if V + Vd * H < _V_MIN_FRACTION * V:
        return None
    if l1 > 0.0 and l1 * H > math.log(max(rho0, rho) / rho):  # ρ(H) above the ground's
        return None
    T = st.T
    Td = st.T_d if T > 0.0 else 0.0
    Tl = Td  # the slope of T(τ)
    if T > 0.0 and Td != 0.0 and T + Td * H < 0.0:
        return None
    A1, A2, A3, A4, m = vk.A1, vk.A2, vk.A3, vk.A4, vk.m
    q = A2 * rho * rho  # Eq 6, Q = A2 ρ0² V²
    B1 = vk.B1
    # the rows of the 5x3 coefficient matrix, written through its flat view in one assignment
    grid.coef_flat[:] = (
        V, Vd, 0.0,  # V(τ)
        rho * (A1 * V * V + A4 * (Vd + l1 * V) - A3 * T),  # Eq 6, P
        rho * (2.0 * A1 * V * Vd + A4 * l1 * Vd - A3 * Tl),
        rho * A1 * Vd * Vd,
        q * V * V, 2.0 * q * V * Vd, q * Vd * Vd,  # Eq 6, Q
        B1 * rho * V, B1 * rho * Vd, 0.0,  # Eq 5, B1 ρ0 V
        T / m, Tl / m, 0.0,  # T(τ)/m
    )  # fmt: skip
    rows = np.dot(grid._coef, grid.powers)
    kernel = _kernel
    if kernel is not None:  # the ufuncs below in C, the same operations
        kernel.bc_rows(grid.tau, rows, l1, (Td * V - T * Vd) / m)
        return rows[3], rows[1]
    V_t, P, Q, b_t, T_m = rows[0], rows[1], rows[2], rows[3], rows[4]  # (no iteration)
    E = _mul(grid.tau, l1)
    np.exp(E, E)
    _mul(b_t, E, b_t)
    _mul(P, E, P)
    _mul(E, E, E)
    _mul(Q, E, Q)
    c_t = np.subtract(P, Q, P)
    np.divide(T_m, V_t, T_m)
    np.add(b_t, T_m, b_t)  # Eq 5, + T/(mV)
    _mul(V_t, V_t, Q)
    np.divide((Td * V - T * Vd) / m, Q, Q)
    np.add(c_t, Q, c_t)  # Eq 6, + (Ṫ V − T V̇)/(m V²)
    return b_t, c_t


def _bc_clamped(
    vk: K.VehicleConstants, tau: np.ndarray, st: State, rho0: float
) -> tuple[np.ndarray, np.ndarray]:
    """b(τ), c(τ) (Eqs 5, 6) along the extrapolated trajectory with its clamps: V >= 0.1 V0, ρ
    held at the ground's, T >= 0."""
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
    b_t = K.b_coefficient(vk, V_t, r_t, T_t)  # Eq 5
    c_t = K.c_coefficient(vk, V_t, r_t, T_t, Vd_t, rd_t, Td_t)  # Eq 6
    return b_t, c_t


def regime_forecast(
    regime: Regime,
    vk: K.VehicleConstants,
    grid: ForecastGrid,
    st: State,
    c: float,
    gamma0: float,
    rho0: float,
    beta: float,
) -> tuple[tuple[float, ...], np.ndarray | None, float]:
    """The forecast of this tick's regime with vehicle ``vk``: (k1, k2, k3, y_exact, y_paper,
    y_allen, t_crit) (NaN outside coasting), the ln relative envelope over ``grid`` (None when
    c <= 0) and the time c turns <= 0 (s; NaN unless the general envelope finds it). Coasting
    uses its closed form, constant acceleration Eq 29, anything else (or a closed form that
    does not apply) the general WKB envelope."""
    crit: tuple[float, ...] = (_NAN,) * 7
    lnenv: np.ndarray | None = None
    t_unstable = _NAN
    if regime in (Regime.COASTING_ASCENT, Regime.COASTING_DESCENT) and math.isfinite(rho0):
        crit = coasting_critical(regime, vk, st, rho0, beta, gamma0)
        if c > 0.0:
            lnenv = envelope_coasting(vk, grid, st, gamma0, beta, rho0, crit[:3])
    elif regime is Regime.CONSTANT_ACCELERATION and c > 0.0:
        lnenv = envelope_constant_acceleration(vk, grid, st)
    if lnenv is None and c > 0.0:
        lnenv, t_unstable = envelope_general(vk, grid, st, rho0)
    return crit, lnenv, t_unstable
