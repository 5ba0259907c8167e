"""The simulator's state vector, its initial value and the impulses that disturb it.

State ``[V, theta, alpha, q, y]``: speed (m/s), total flight-path angle θ = γ0 + γ (rad,
positive up), angle of attack α (rad), pitch rate q = α̇ + γ̇ (rad/s), altitude y (m).
Times are seconds from the start of the flight. Pure numpy: no ROS here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

G0 = 9.80665  # standard gravity, m/s^2
STATE_NAMES = ("V", "theta", "alpha", "q", "y")


class SimulationError(ValueError):
    """A simulation input is out of range, or the integration failed."""


def require_positive(name: str, value: float, unit: str, hint: str = "") -> None:
    """Raise SimulationError unless ``value`` is finite and > 0 (``unit`` names its unit)."""
    if not (math.isfinite(value) and value > 0.0):
        raise SimulationError(f"{name} must be > 0 {unit}, got {value!r}{hint}")


@dataclass(frozen=True)
class FlightState:
    """What a thrust law may look at: time and state, with the rates when known (SI, arrays)."""

    t: FloatArray
    V: FloatArray
    theta: FloatArray
    rho: FloatArray
    V_dot: FloatArray | None = None
    theta_dot: FloatArray | None = None
    rho_dot: FloatArray | None = None


@dataclass(frozen=True)
class PitchKick:
    """An impulsive pitching moment at ``time`` (s): q jumps by ``delta_q`` (rad/s)."""

    time: float
    delta_q: float


@dataclass(frozen=True)
class InitialState:
    """Initial speed ``V0`` (m/s), ``altitude0`` (m), flight-path angle ``gamma0`` (rad, up > 0),
    angle of attack ``alpha0`` (rad) and pitch rate ``q0`` (rad/s).

    Give ``alpha_dot0`` (rad/s) instead of ``q0`` to set α̇(0); then q0 = α̇0 + γ̇(0) with γ̇(0)
    from Eq 2 (``alpha_dot0=0`` is the initial condition of Eqs 23, 28 and 30).
    """

    V0: float
    altitude0: float
    gamma0: float
    alpha0: float = 0.0
    q0: float | None = None
    alpha_dot0: float | None = None

    def __post_init__(self) -> None:
        require_positive("V0", self.V0, "m/s")
        for name in ("altitude0", "gamma0", "alpha0"):
            if not math.isfinite(getattr(self, name)):
                raise SimulationError(f"{name} must be finite, got {getattr(self, name)!r}")
        if abs(self.gamma0) > math.pi / 2:
            raise SimulationError(
                f"gamma0 must be within ±pi/2 rad, got {self.gamma0!r}; give it in radians"
            )
        if self.q0 is not None and self.alpha_dot0 is not None:
            raise SimulationError("give q0 or alpha_dot0, not both")
        for name in ("q0", "alpha_dot0"):
            v = getattr(self, name)
            if v is not None and not math.isfinite(v):
                raise SimulationError(f"{name} must be finite, got {v!r}")
