"""The confidence band of the critical altitude, from the vehicle's coefficient tolerances.

``vehicle.tolerance.<coefficient>`` gives the relative 1σ uncertainty of C_Lα, C_D, C_mα, C_mα̇
and C_mq: member i of the band's ensemble flies the vehicle with C = C_nominal (1 + σ_C z_i).
The z_i are a fixed low-discrepancy set: :data:`ENSEMBLE_SIZE` scrambled Sobol points in the
5-dimensional unit cube (seed :data:`ENSEMBLE_SEED`, ``scipy.stats.qmc``) mapped through the
standard normal quantile function, drawn once when the monitor is configured, so a tick's band
is a deterministic function of its state (docs/equations.md §5.1).

With ``vehicle.tolerance.correlated_damping`` the C_mq and C_mα̇ deviations share one draw
(z of C_mq): they are measured together (a ballistic range or free flight identifies the sum
C_mq + C_mα̇; b, k1 and the constant-acceleration b0 hold only the sum) but are not
interchangeable (C_mq alone enters c, Eq 6, and k3, Eq 13), so each keeps its own tolerance.

At each coasting tick the ensemble's k1, k2, k3 (Eqs 11-13) are the per-member brackets times
the tick's δ0 and 1/(βL sin γ0), and its critical altitudes are those of the nominal forecast
(descent: the Sonin root X* of §5, as
:func:`~pitchstab_ros.physics.kernels.critical_altitude_descent`; ascent: Eq 17, through
:func:`~pitchstab_ros.physics.kernels.critical_altitude_ascent`), in a vectorised form of a
dozen array operations (:class:`Band`). The band is their 5 % and 95 % quantiles (the order
statistics of nearest rank, ``numpy.quantile(..., method="nearest")``), counting a member
without a critical altitude as below every altitude (k1 -> 0+ in descent and k1 + k2 -> 0+ in
ascent send y -> −∞). The per-member brackets are derived once, at
configuration, from :func:`~pitchstab_ros.physics.kernels.coasting_constants` itself, so Eqs
11-13 stay written once.

The band is the coasting theory's (no gravity). In a climb the trim that gravity forces moves
the last zero of α above where the oscillation itself stops, by the trim over the oscillation's
amplitude there (docs/equations.md §5.1): not a function of the vehicle's coefficients or of the
path, so not in the band.
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np

from pitchstab_ros.physics import kernels as K  # noqa: N812

__all__ = [
    "BAND_QUANTILES",
    "ENSEMBLE_SEED",
    "ENSEMBLE_SIZE",
    "TOLERANCE_COEFFICIENTS",
    "Band",
    "band_ensemble",
    "band_for_config",
    "earliest_time_to_band",
    "ensemble_normals",
]

TOLERANCE_COEFFICIENTS: tuple[str, ...] = ("CL_alpha", "CD", "Cm_alpha", "Cm_alphadot", "Cm_q")
ENSEMBLE_SIZE = 256  # members (a power of 2: the Sobol points' balance)
ENSEMBLE_SEED = 20260412  # the scrambling of the Sobol points (fixed: deterministic bands)
BAND_QUANTILES = (0.05, 0.95)
_NAN = math.nan


@functools.cache
def ensemble_normals() -> np.ndarray:
    """The fixed (ENSEMBLE_SIZE, 5) standard normal deviates of the ensemble, columns in
    :data:`TOLERANCE_COEFFICIENTS` order (read-only; computed once per process)."""
    from scipy.stats import norm, qmc  # only when a tolerance is set

    u = qmc.Sobol(len(TOLERANCE_COEFFICIENTS), scramble=True, seed=ENSEMBLE_SEED).random(
        ENSEMBLE_SIZE
    )
    z = norm.ppf(np.clip(u, 1e-12, 1.0 - 1e-12))
    z.flags.writeable = False
    return z


class Band:
    """The ensemble of one vehicle and tolerance set: per-member brackets of Eqs 11-13.

    ``p1`` = k1/δ0, ``p2``, ``p3`` with k2/δ0 = p2/(βL sin γ0) + p3, ``p4`` = k3/δ0²
    (dimensionless arrays of :data:`ENSEMBLE_SIZE`). Build with :func:`band_ensemble`.

    A tick then costs a dozen array operations (the budget of the forecast tick): with
    w = k2/δ0 and e = ε/δ0 = p4/w (ε = k3/k2), the Sonin root of §5 is
    X* = |δ0| F, F = s(2p1 − e) + √(4p1² + e²), s = sign δ0, and Eq 17's k1 + k2 = δ0 (p1 + w);
    the quantiles are taken of F (or of k1 + k2), the log of two order statistics (y is
    increasing in both). Checked against the kernels on the members in test/monitor.
    """

    __slots__ = (
        "_2p1",
        "_any_none",
        "_i",
        "_none_neg",
        "_none_pos",
        "_q",
        "members",
        "nominal",
        "p1",
        "p2",
        "p3",
        "p4",
    )

    def __init__(self, nominal: K.VehicleConstants, members: K.VehicleConstants) -> None:
        self.nominal = nominal
        self.members = members  # a VehicleConstants whose derivatives are arrays
        # The kernel at unit geometry: μ0 = 1 and βL sin γ0 = 1, then βL sin γ0 = 2 (δ0 = ½).
        rho_unit = 1.0 / members.mu_per_rho
        half_pi = 0.5 * math.pi
        k1, k2, k3, d0 = K.coasting_constants(members, rho_unit, 1.0 / members.L, half_pi)
        _k1, k2b, _k3, d0b = K.coasting_constants(members, rho_unit, 2.0 / members.L, half_pi)
        self.p1 = k1 / d0  # ½[C_Lα − C_D − σ(C_mα̇ + C_mq)], Eq 11
        self.p4 = k3 / (d0 * d0)  # C_Lα(−C_D − σC_mq), Eq 13
        # Eq 12: k2/δ0 = p2/(βL sin γ0) + p3, at βL sin γ0 = 1/d0 (= 1) and 1/d0b (= 2)
        u, ub = k2 / d0, k2b / d0b
        self.p2 = (u - ub) / (d0 - d0b)
        self.p3 = u - self.p2 * d0
        self._q = self.p1 + self.p3  # (k1 + k2)/δ0 = q + p2/(βL sin γ0)
        self._2p1 = 2.0 * self.p1
        self._none_pos = ~(self.p1 > 0.0)  # k1 <= 0 with δ0 > 0
        self._none_neg = ~(self.p1 < 0.0)  # ... with δ0 < 0
        self._any_none = (bool(self._none_neg.any()), bool(self._none_pos.any()))  # [δ0 > 0]
        n = self.p1.size
        self._i = tuple(round(q * (n - 1)) for q in BAND_QUANTILES)  # nearest rank

    def constants(self, delta0: float, bls: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The members' (k1, k2, k3) at δ0 and βL sin γ0 = ``bls`` (Eqs 11-13)."""
        k1 = self.p1 * delta0  # Eq 11
        k2 = (self.p2 / bls + self.p3) * delta0  # Eq 12
        k3 = self.p4 * (delta0 * delta0)  # Eq 13
        return k1, k2, k3

    def critical(
        self, ascent: bool, rho0: float, beta: float, gamma0: float
    ) -> tuple[float, float]:
        """The 5 % and 95 % critical altitudes (m; NaN where that quantile has none) of a
        coasting ascent (Eq 17) or descent (§5, X*) at ρ0 (kg/m^3), β (1/m) and γ0 (rad,
        sin γ0 != 0)."""
        nominal = self.nominal
        delta0 = K.coasting_constants(nominal, rho0, beta, gamma0)[3]  # Eq 14
        inv_bls = delta0 / K.mu(nominal, rho0)  # 1/(βL sin γ0)
        if ascent:
            G = self.p2 * inv_bls
            G += self._q  # (k1 + k2)/δ0
            if not float(G.min()) > 0.0:
                np.fmax(G, 0.0, out=G)  # none (k1 + k2 <= 0): ln 0 = −∞ below every altitude
            lo, hi = self._order(G)
            return tuple(  # type: ignore[return-value]
                _NAN if not g > 0.0 else K.critical_altitude_ascent(delta0 * g, 0.0, beta)
                for g in (lo, hi)
            )  # Eq 17
        w = self.p2 * inv_bls
        w += self.p3  # k2/δ0
        pos = delta0 > 0.0
        # Members without a root (k1 <= 0 or k2 <= 0) get F = 0: ln 0 = −∞, below every altitude.
        none = self._none_pos if pos else self._none_neg  # k1 <= 0
        if not (float(w.min()) > 0.0 if pos else float(w.max()) < 0.0):
            none = none | ((w <= 0.0) if pos else (w >= 0.0))  # k2 <= 0 (rare: Cm_alpha >= 0)
        elif not self._any_none[pos]:
            none = None
        e = np.divide(self.p4, w, out=w)  # ε/δ0, ε = k3/k2
        F = np.hypot(e, self._2p1)  # √(4p1² + e²)
        if pos:
            F += self._2p1
            F -= e
        else:
            F -= self._2p1
            F += e  # X*/|δ0| = s(2p1 − e) + √(4p1² + e²), §5
        if none is not None:
            F[none] = 0.0
        lo, hi = self._order(F)
        a = abs(delta0)
        return tuple(  # type: ignore[return-value]
            math.log(a * f) / beta if f > 0.0 else _NAN for f in (lo, hi)
        )  # §5, y* = ln X*/β

    def _order(self, x: np.ndarray) -> tuple[float, float]:
        """The order statistics of ``x`` at the ranks of :data:`BAND_QUANTILES`."""
        i, j = self._i
        x.partition(self._i)
        return float(x[i]), float(x[j])


def band_ensemble(
    vk: K.VehicleConstants, tolerances: dict[str, float], correlated_damping: bool = False
) -> Band | None:
    """The band's ensemble of vehicle ``vk`` with relative 1σ ``tolerances`` (keys of
    :data:`TOLERANCE_COEFFICIENTS`, >= 0); None when every tolerance is 0 (no band)."""
    tol = [float(tolerances.get(c, 0.0)) for c in TOLERANCE_COEFFICIENTS]
    if not any(t > 0.0 for t in tol):
        return None
    z = ensemble_normals()
    cols = list(range(len(TOLERANCE_COEFFICIENTS)))
    if correlated_damping:
        cols[TOLERANCE_COEFFICIENTS.index("Cm_alphadot")] = TOLERANCE_COEFFICIENTS.index("Cm_q")
    coef = {
        c: getattr(vk, c) * (1.0 + t * z[:, j])
        for c, t, j in zip(TOLERANCE_COEFFICIENTS, tol, cols, strict=True)
    }
    members = K.VehicleConstants.derive(vk.m, vk.L, vk.S, vk.sigma, **coef)
    return Band(vk, members)


def earliest_time_to_band(
    ascent: bool, y_low: float, y_high: float, y: float, y_dot: float
) -> float:
    """The earliest time (s) the vehicle reaches the band [y_low, y_high] (m) at its present
    climb or sink rate ``y_dot`` (m/s) from altitude ``y`` (m): to the edge it meets first (the
    low one climbing, the high one sinking), 0 inside the band, NaN when the band is behind or
    has no upper edge. A NaN ``y_low`` is a band reaching below every altitude."""
    if math.isnan(y_high):
        return _NAN
    low = -math.inf if math.isnan(y_low) else y_low
    if low <= y <= y_high:
        return 0.0
    if ascent and y < low and y_dot > 0.0:
        t = (low - y) / y_dot
    elif not ascent and y > y_high and y_dot < 0.0:
        t = (y - y_high) / -y_dot
    else:
        return _NAN
    return t if math.isfinite(t) else _NAN


def band_for_config(config: Any, vk: K.VehicleConstants) -> Band | None:
    """The band of a :class:`~.config.MonitorConfig` (its ``tolerance_*`` attributes) for the
    vehicle constants ``vk``; None when every tolerance is 0."""
    return band_ensemble(
        vk,
        {c: getattr(config, f"tolerance_{c}") for c in TOLERANCE_COEFFICIENTS},
        bool(config.tolerance_correlated_damping),
    )
