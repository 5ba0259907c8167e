"""The flight regime, with hysteresis: which closed-form envelope applies.

Regime (hysteresis factor ``regime.hysteresis`` h on every threshold)
    coasting when thrust/drag < ``regime.coasting_thrust_ratio`` (powered again above h times it);
    climbing/descending when |γ0| > ``regime.min_climb_angle`` (until below it / h); level when
    |γ0| < ``regime.level_angle`` (until above it · h). Coasting and climbing: COASTING_ASCENT /
    COASTING_DESCENT (Eq 10 forms). Level: CONSTANT_ACCELERATION (Eqs 19-31, A = V̇). Otherwise,
    or where those forms do not exist (overdamped, c <= 0), GENERAL.
"""

from __future__ import annotations

import math

from pitchstab_ros.physics import kernels as K  # noqa: N812

from .config import MonitorConfig
from .estimate import State
from .types import Regime

__all__ = ["RegimeTracker"]

_INF = math.inf


class RegimeTracker:
    """The regime's state between ticks: powered or not, and the path (level, mid, steep)."""

    __slots__ = ("path", "powered")

    def __init__(self) -> None:
        self.powered: bool | None = None
        self.path: str | None = None  # "level", "mid", "steep"

    def update(
        self, cfg: MonitorConfig, vk: K.VehicleConstants, st: State, gamma0: float
    ) -> Regime:
        """The regime at this tick from thrust/drag and |γ0| (rad), each with hysteresis."""
        hyst = cfg.hysteresis
        drag = 0.5 * st.rho * st.V * st.V * vk.S * vk.CD
        q = st.T / drag if drag > 0.0 else (_INF if st.T > 0.0 else 0.0)
        r = cfg.coasting_thrust_ratio
        if self.powered is None:
            self.powered = q > r
        elif self.powered:
            self.powered = q >= r
        else:
            self.powered = q > r * hyst
        g = abs(gamma0)
        lvl, climb = cfg.level_angle, cfg.min_climb_angle
        p = self.path
        if p == "level":
            if g > lvl * hyst:
                p = "steep" if g > climb else "mid"
        elif p == "steep":
            if g < climb / hyst:
                p = "level" if g < lvl else "mid"
        else:
            p = "level" if g < lvl else "steep" if g > climb else "mid"
        self.path = p
        if p == "steep" and not self.powered:
            return Regime.COASTING_ASCENT if gamma0 > 0.0 else Regime.COASTING_DESCENT
        if p == "level":
            return Regime.CONSTANT_ACCELERATION
        return Regime.GENERAL
