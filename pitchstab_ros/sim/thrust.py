"""Thrust laws of the simulator. Each is vectorised and gives T (N) and dT/dt (N/s)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from pitchstab_ros.physics.vehicle import Vehicle

from .state import FlightState, FloatArray, SimulationError


class Thrust(Protocol):
    """A thrust law: T (N) along the zero-lift axis, and dT/dt (N/s)."""

    def thrust(self, s: FlightState, vehicle: Vehicle, g: float) -> FloatArray: ...

    def thrust_rate(self, s: FlightState, vehicle: Vehicle, g: float) -> FloatArray: ...

    def breakpoints(self) -> Sequence[float]: ...


@dataclass(frozen=True)
class ConstantThrust:
    """T = constant (N); ``ConstantThrust(0.0)`` is coasting flight."""

    T: float = 0.0

    def thrust(self, s: FlightState, vehicle: Vehicle, g: float) -> FloatArray:
        return np.full_like(np.asarray(s.V, dtype=float), self.T)

    def thrust_rate(self, s: FlightState, vehicle: Vehicle, g: float) -> FloatArray:
        return np.zeros_like(np.asarray(s.V, dtype=float))

    def breakpoints(self) -> Sequence[float]:
        return ()


@dataclass(frozen=True)
class ThrustSchedule:
    """Piecewise-linear T(t) through the table (``times`` s increasing, ``values`` N).

    Held at the first value before the first time and at the last value after the last time.
    The integrator restarts at every table time, so the kinks cost no accuracy.
    """

    times: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self) -> None:
        t = np.asarray(self.times, dtype=float)
        v = np.asarray(self.values, dtype=float)
        if t.ndim != 1 or t.size < 1 or t.shape != v.shape:
            raise SimulationError(
                f"thrust schedule needs equally long time and thrust lists, got {t.size} and "
                f"{v.size} entries"
            )
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
            raise SimulationError("thrust schedule entries must be finite numbers")
        if np.any(np.diff(t) <= 0.0):
            raise SimulationError(
                f"thrust schedule times must increase strictly, got {list(self.times)}"
            )

    def thrust(self, s: FlightState, vehicle: Vehicle, g: float) -> FloatArray:
        return np.interp(s.t, self.times, self.values)

    def thrust_rate(self, s: FlightState, vehicle: Vehicle, g: float) -> FloatArray:
        t = np.asarray(s.t, dtype=float)
        times = np.asarray(self.times)
        if times.size < 2:
            return np.zeros_like(t)
        slopes = np.diff(self.values) / np.diff(times)
        i = np.searchsorted(times, t, side="right") - 1
        inside = (i >= 0) & (i < slopes.size)
        return np.where(inside, slopes[np.clip(i, 0, slopes.size - 1)], 0.0)

    def breakpoints(self) -> Sequence[float]:
        return self.times


@dataclass(frozen=True)
class ConstantAccelerationThrust:
    """Eq 8 with the local density: T = m A + ½ρV²S C_D (= m(A + μC_D V²/L)).

    With ``gravity_compensation`` the weight component along the path is added,
    T += m g sin θ, so that V̇ = A (up to the cos α − 1 of Eq 1, second order in α) even when the
    path climbs or dives.
    """

    A: float
    gravity_compensation: bool = False

    def thrust(self, s: FlightState, vehicle: Vehicle, g: float) -> FloatArray:
        V, rho = np.asarray(s.V, dtype=float), np.asarray(s.rho, dtype=float)
        T = vehicle.mass * self.A + 0.5 * rho * V**2 * vehicle.reference_area * vehicle.CD  # Eq 8
        if self.gravity_compensation:
            T = T + vehicle.mass * g * np.sin(s.theta)
        return T

    def thrust_rate(self, s: FlightState, vehicle: Vehicle, g: float) -> FloatArray:
        if s.V_dot is None or s.rho_dot is None or s.theta_dot is None:
            raise SimulationError("the Eq 8 thrust rate needs V_dot, rho_dot and theta_dot")
        V, rho = np.asarray(s.V, dtype=float), np.asarray(s.rho, dtype=float)
        S, CD = vehicle.reference_area, vehicle.CD
        T_dot = 0.5 * S * CD * (s.rho_dot * V**2 + 2.0 * rho * V * s.V_dot)
        if self.gravity_compensation:
            T_dot = T_dot + vehicle.mass * g * np.cos(s.theta) * s.theta_dot
        return T_dot

    def breakpoints(self) -> Sequence[float]:
        return ()
