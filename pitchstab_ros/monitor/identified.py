"""The identification track of a tick: the model check and the forecast of the identified vehicle.

With ``identification.enabled`` (and the alpha input), each assessed tick
    1. updates the estimator of :mod:`.identify` with the α samples and the filtered state;
    2. checks the vehicle file: ``model_mismatch`` (WARN) when the identified frequency (c of
       Eq 6, from C_mα) or damping (b of Eq 5, from C_mq + C_mα̇) at the present state differs
       from the file's by more than ``identification.k_sigma`` bounds for
       ``identification.debounce_s``; a bound is √(σ² + floor²), σ from the identified
       derivative's, the floor the linear theory's own error (gravity, the nonlinear terms and
       the filtered state enter the equation error too): :data:`FREQUENCY_FLOOR` of c and
       :data:`DAMPING_FLOOR` of the damping ratio; with the measured q the moment equation
       holds as it is and only the filtered state's error remains, :data:`FREQUENCY_FLOOR_Q`
       (1 %) of c and of the damping derivative's term of b. Each derivative is tested once it
       is known to its convergence tolerance (:func:`.identify.known`). The message names the
       derivative and gives both values. The label ``damping_resolution`` is the smallest
       damping error the check could flag now (:func:`damping_resolution`);
    3. once converged, forecasts again with the identified vehicle (the forecast functions of
       :mod:`.forecast`, the rules of :mod:`.verdict` with their own hysteresis), and the level is
       the more severe of the two (the identified one's message then starts "Identified
       vehicle: "); a mismatch raises an OK level to WARN.
"""

from __future__ import annotations

import math

import numpy as np

from pitchstab_ros.physics import kernels as K  # noqa: N812

from .estimate import State, coefficients
from .forecast import LN_ENV_MAX, ForecastGrid, regime_forecast
from .identify import Identification, Identifier, identified_constants, known
from .types import Level, Regime
from .verdict import Conditions, GrowthDebounce, LevelHold

__all__ = [
    "DAMPING_FLOOR",
    "FREQUENCY_FLOOR",
    "FREQUENCY_FLOOR_Q",
    "NO_IDENTIFICATION",
    "IdentificationTrack",
    "damping_resolution",
    "mismatch_of",
]

_NAN = math.nan
NO_IDENTIFICATION: dict[str, object] = {}

FREQUENCY_FLOOR = 0.05  # ε_c: relative error of c the linear theory allows itself ...
DAMPING_FLOOR = 0.005  # ... and ε_ζ, of the damping ratio (b is compared to 2ε_ζ√c)
# With the measured q the moment equation (Eq 3) is fitted as it stands: the floors are the
# filtered state's errors only (ρ, V to about 1 %), which scale both derivatives' terms: 1 % of
# c and of the damping derivative's term g_b|D_file| of b.
FREQUENCY_FLOOR_Q = 0.01


def _factors(
    ident: Identification, vk: K.VehicleConstants, st: State
) -> tuple[float, float, float, float, float]:
    """(g_c 1/s², g_b 1/s, c_file 1/s², relative floor ε_c of c, floor_b 1/s of b) of the model
    check at the state ``st`` (:func:`mismatch_of`)."""
    hs = vk.S / (2.0 * vk.m) * vk.sigma
    g_c = hs / vk.L * st.rho * st.V * st.V  # dc/d(−C_mα), 1/s²
    g_b = hs * st.rho * st.V  # db/d(−D), 1/s
    c_f = abs(g_c * vk.Cm_alpha)
    if ident.pitch_rate:
        return (
            g_c,
            g_b,
            c_f,
            FREQUENCY_FLOOR_Q,
            FREQUENCY_FLOOR_Q * g_b * abs(vk.Cm_q + vk.Cm_alphadot),
        )
    return g_c, g_b, c_f, FREQUENCY_FLOOR, 2.0 * DAMPING_FLOOR * math.sqrt(c_f)


def damping_resolution(
    ident: Identification, vk: K.VehicleConstants, st: State, k_sigma: float
) -> float:
    """The smallest |Δ(C_mq + C_mα̇)| (1/rad, L/V convention) the model check could flag now:
    ``k_sigma`` √(σ_D² + (floor_b/g_b)²) (:func:`mismatch_of`: z_b = g_b|ΔD|/√((g_bσ_D)² +
    floor_b²) > k_sigma); NaN when not identifiable (the data cannot resolve an error)."""
    if not ident.identifiable:
        return _NAN
    _g_c, g_b, _c_f, _e_c, floor_b = _factors(ident, vk, st)
    return k_sigma * math.hypot(ident.sigma_Cm_damping, floor_b / g_b)


def mismatch_of(
    ident: Identification, vk: K.VehicleConstants, st: State, k_sigma: float
) -> tuple[str, float, float, float, float] | None:
    """(derivative, identified value, its σ, file value, z) where the identified frequency or
    damping differs from the file's by more than ``k_sigma`` bounds at the state ``st``, or
    None (module doc). A derivative is tested once it is known to its tolerance
    (:func:`.identify.known`): z_c = |Δc|/√(σ_c² + (ε_c c)²) from C_mα,
    z_b = |Δb|/√(σ_b² + floor_b²) from C_mq + C_mα̇ (floor_b = 2ε_ζ√c, with q 1 % of
    (V/L)μσ|D_file|) (Eqs 5, 6: Δc = (V/L)²μσ ΔC_mα,
    Δb = (V/L)μσ ΔD)."""
    if not ident.identifiable:
        return None
    g_c, g_b, c_f, e_c, floor_b = _factors(ident, vk, st)
    d_f = vk.Cm_q + vk.Cm_alphadot
    tests = (
        ("C_m_alpha", ident.Cm_alpha, ident.sigma_Cm_alpha, vk.Cm_alpha, g_c, e_c * c_f),
        ("C_m_q + C_m_alphadot", ident.Cm_damping, ident.sigma_Cm_damping, d_f, g_b, floor_b),
    )
    worst = None
    for ok, (label, x, sx, f, g, floor) in zip(
        known(vk, ident.Cm_alpha, ident.sigma_Cm_alpha, ident.sigma_Cm_damping), tests, strict=True
    ):
        if not ok:
            continue
        z = g * abs(x - f) / math.sqrt((g * sx) ** 2 + floor * floor)
        if z > k_sigma and (worst is None or z > worst[4]):
            worst = (label, x, sx, f, z)
    return worst


class IdentificationTrack:
    """The estimator, the mismatch debounce and the identified vehicle's own level hold."""

    __slots__ = ("_growth", "_hold", "_id_vk", "_since", "identifier", "mismatch")

    def __init__(self) -> None:
        self.identifier = Identifier()
        self._growth = GrowthDebounce()
        self._hold = LevelHold()
        self._since: float | None = None
        self.mismatch = False
        self._id_vk: tuple[Identification, K.VehicleConstants, K.VehicleConstants] | None = None

    def assess(
        self,
        tk: float,
        cfg: object,
        alpha: tuple[np.ndarray, np.ndarray],
        vk: K.VehicleConstants,
        st: State,
        grid: ForecastGrid,
        h: float,
        frame: tuple[Regime, float, float, float, float],
        shown: tuple[Level, str, str, bool],
        q: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> tuple[tuple[Level, str, str, bool], dict[str, object]]:
        """This tick's verdict and the Assessment fields of the identification.

        ``alpha`` = (stamps s, values rad) of the alpha input; ``frame`` = (regime, γ0 rad,
        ρ0 kg/m³, β 1/m, √c of the file rad/s); ``shown`` the file's (level, reason, message,
        held); ``h`` the ċ stencil (s); ``q`` = (stamps s, values rad/s) of the pitch_rate
        input when it is used."""
        idf = self.identifier
        idf.forgetting_factor = cfg.ident_forgetting_factor  # type: ignore[attr-defined]
        idf.min_excitation = cfg.ident_min_excitation  # type: ignore[attr-defined]
        regime, gamma0, rho0, beta, wn = frame
        state = (st.V, st.V_d, st.V_dd, st.rho, st.l1, st.l2, st.T, st.T_d, st.T_dd)
        ident = idf.update(alpha[0], alpha[1], tk, state, vk, wn, q)
        k_sigma = cfg.ident_k_sigma  # type: ignore[attr-defined]
        worst = mismatch_of(ident, vk, st, k_sigma)
        raw = worst is not None
        if raw != self.mismatch:
            if self._since is None:
                self._since = tk
            if tk - self._since >= cfg.ident_debounce_s - 1e-12:  # type: ignore[attr-defined]
                self.mismatch, self._since = raw, None
        else:
            self._since = None
        y_id = _NAN
        level, reason, message, held = shown
        if ident.converged:
            memo = self._id_vk  # the estimate is held between the estimator's updates
            if memo is not None and memo[0] is ident and memo[1] is vk:
                vk_id = memo[2]
            else:
                vk_id = identified_constants(vk, ident)
                self._id_vk = (ident, vk, vk_id)
            x = self._conditions(vk_id, st, grid, h, tk, cfg, regime, gamma0, rho0, beta)
            y_id = x.y_crit
            lv, rs, msg, hd = self._hold.update(tk, cfg, x)  # type: ignore[arg-type]
            if lv > level:
                level, reason, message, held = lv, rs, f"Identified vehicle: {msg}", hd
        else:
            self._hold.clear()
            self._growth.clear()
        if self.mismatch and worst is not None and level < Level.WARN:
            label, xv, sx, f, z = worst
            level, reason, held = Level.WARN, "model_mismatch", False
            message = (
                f"Model mismatch: identified {label} = {xv:.4g} +- {sx:.2g} 1/rad, vehicle file "
                f"{f:.4g} ({z:.1f} bounds apart)."
            )
        extra = {
            "identified": bool(ident.converged),
            "critical_altitude_identified_m": y_id,
            "identification": tuple(
                ident.vector(self.mismatch, damping_resolution(ident, vk, st, k_sigma))
            ),
        }
        return (level, reason, message, held), extra

    def _conditions(
        self,
        vk: K.VehicleConstants,
        st: State,
        grid: ForecastGrid,
        h: float,
        tk: float,
        cfg: object,
        regime: Regime,
        gamma0: float,
        rho0: float,
        beta: float,
    ) -> Conditions:
        """The verdict's conditions with vehicle ``vk`` (as the monitor's tick makes them)."""
        b, c, c_dot = coefficients(vk, st, h)
        sonin = K.sonin_indicator(b, c, c_dot)
        r = zeta_eff = _NAN
        if c > 0.0:
            r = K.envelope_rate(b, c, c_dot)
            zeta_eff = r / math.sqrt(c)
        crit, lnenv, t_unstable = regime_forecast(regime, vk, grid, st, c, gamma0, rho0, beta)
        ratio = _NAN if lnenv is None else math.exp(min(float(lnenv[-1]), LN_ENV_MAX))
        growing = self._growth.update(tk, c > 0.0 and sonin < 0.0, cfg.debounce_s)  # type: ignore[attr-defined]
        return Conditions(
            regime, st.y, growing, c, r, zeta_eff, ratio, crit[3], crit[6], t_unstable
        )
