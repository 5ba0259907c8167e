"""Synthetic flights whose answer the physics core knows: the one generator of the tests.

Pure (numpy, scipy, the physics core; no rclpy). :class:`StraightFlight` is the point-mass
flight of the paper along a straight path at γ0 (§2), in the exponential atmosphere
ρ = ρ0 e^{−βy}, with gravity off by default (then it is exactly the coasting model of §3)::

    m V̇ = −½ρV²SC_D − m g sin γ0 + T,   ẏ = V sin γ0

integrated once with DOP853 (rtol 1e-12, dense output); or, given ``A``, level flight at
constant acceleration with the thrust of Eq 8 (V = V0 + A t exactly, constant density).
:meth:`StraightFlight.truth` gives the exact state and rates (V̇, ρ̇, Ṫ) at any time, so the
core's b, c can be evaluated on exact inputs; :meth:`StraightFlight.grid` the same on a uniform
grid (:class:`SampledFlight`, what the monitor tests sample); :meth:`StraightFlight.expected`
the core's b, c and μ (Eqs 5-7); :meth:`StraightFlight.critical_altitude` the exact critical
altitude (Eq 17 / the Sonin root).

Imported as a module (``from flights import ...``): pytest puts ``test/`` on sys.path (the
rootdir conftest); a script outside pytest inserts ``test/`` itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from pitchstab_ros import physics

RHO0 = 1.225  # kg/m^3
BETA = 1.0 / 7000.0  # 1/m
TEMPERATURE_C = 15.0  # deg C, isothermal (so rho = p / (R T) is exponential too)
_TRUTH_KEYS = ("V", "y", "rho", "T", "V_dot", "rho_dot", "T_dot")


@dataclass
class Truth:
    """Exact state and rates at times ``t`` (arrays, SI)."""

    t: np.ndarray
    V: np.ndarray
    V_dot: np.ndarray
    y: np.ndarray
    y_dot: np.ndarray
    rho: np.ndarray
    rho_dot: np.ndarray
    T: np.ndarray
    T_dot: np.ndarray

    @property
    def pressure(self) -> np.ndarray:
        """Static pressure, Pa, of the isothermal atmosphere at TEMPERATURE_C."""
        return self.rho * physics.R_AIR * (TEMPERATURE_C + 273.15)

    def at(self, t: float) -> dict[str, float]:
        """Truth at time t (must be one of the sample times)."""
        i = int(np.argmin(np.abs(self.t - t)))
        if abs(self.t[i] - t) > 1e-9:
            raise ValueError(f"no truth sample at t={t}")
        return {k: float(getattr(self, k)[i]) for k in _TRUTH_KEYS}


@dataclass
class SampledFlight(Truth):
    """The truth on a uniform grid, with the flight's γ0 (rad) and atmosphere (ρ0, β)."""

    gamma0: float = 0.0
    rho0: float = RHO0
    beta: float = BETA


class StraightFlight:
    """A straight-path flight of ``vehicle`` from speed ``V0`` (m/s) and altitude ``y0`` (m) at
    flight-path angle ``gamma0`` (rad) for ``duration`` s: coasting (``thrust`` = 0) or at
    constant thrust (N), with gravity ``g`` (m/s^2, default 0); or, with ``A`` (m/s^2), level
    flight (γ0 = 0) holding V̇ = A with the Eq 8 thrust."""

    def __init__(
        self,
        vehicle: physics.Vehicle,
        V0: float,
        y0: float,
        gamma0: float,
        duration: float,
        *,
        thrust: float = 0.0,
        g: float = 0.0,
        A: float | None = None,
        rho0: float = RHO0,
        beta: float = BETA,
    ) -> None:
        if A is not None and gamma0 != 0.0:
            raise ValueError("constant acceleration (A) is a level flight: gamma0 must be 0")
        self.vehicle, self.V0, self.y0, self.gamma0 = vehicle, V0, y0, gamma0
        self.duration, self.thrust, self.g, self.A = duration, thrust, g, A
        self.rho0, self.beta = rho0, beta
        self._sol = None if A is not None else self._integrate()

    def _V_dot(self, V, rho):
        v = self.vehicle
        drag = 0.5 * rho * V * V * v.reference_area * v.CD
        return (-drag + self.thrust) / v.mass - self.g * math.sin(self.gamma0)

    def _integrate(self):
        sin_g = math.sin(self.gamma0)

        def rhs(_t, s):
            V, y = s
            return [self._V_dot(V, self.rho0 * math.exp(-self.beta * y)), V * sin_g]

        sol = solve_ivp(
            rhs,
            (0.0, self.duration + 1.0),
            [self.V0, self.y0],
            method="DOP853",
            rtol=1e-12,
            atol=1e-9,
            dense_output=True,
        )
        if not sol.success:  # pragma: no cover
            raise RuntimeError(f"straight flight: integration failed: {sol.message}")
        return sol.sol

    def truth(self, t: np.ndarray | float) -> Truth:
        """The exact state and rates at flight times ``t`` (s from the start)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if self.A is not None:
            return self._level_truth(t)
        V, y = self._sol(t)
        rho = self.rho0 * np.exp(-self.beta * y)
        y_dot = V * math.sin(self.gamma0)
        T = np.full_like(t, self.thrust)
        zero = np.zeros_like(t)
        return Truth(t, V, self._V_dot(V, rho), y, y_dot, rho, -self.beta * rho * y_dot, T, zero)

    def _level_truth(self, t: np.ndarray) -> Truth:
        v, A = self.vehicle, self.A
        V = self.V0 + A * t
        y = np.full_like(t, self.y0)
        rho = self.rho0 * np.exp(-self.beta * y)
        T = np.asarray(physics.level_flight_thrust(v, V, rho, np.full_like(t, A)))  # Eq 8
        # T = m A + rho V^2 S C_D / 2  ->  dT/dt = rho V A S C_D
        T_dot = rho * V * A * v.reference_area * v.CD
        zero = np.zeros_like(t)
        return Truth(t, V, np.full_like(t, A), y, zero, rho, zero, T, T_dot)

    def grid(self, dt: float = 0.002) -> SampledFlight:
        """The truth at 0, dt, 2 dt, ... up to the duration (times rounded to 1 ns)."""
        s = self.truth(np.round(np.arange(0.0, self.duration + 0.5 * dt, dt), 9))
        return SampledFlight(**vars(s), gamma0=self.gamma0, rho0=self.rho0, beta=self.beta)

    def expected(self, t: np.ndarray | float) -> dict[str, np.ndarray]:
        """The physics core's b (1/s, Eq 5), c (1/s², Eq 6) and μ (Eq 7) at flight times ``t``."""
        s = self.truth(t)
        v = self.vehicle
        b = physics.b_coefficient(v, s.V, s.rho, s.T)
        c = physics.c_coefficient(v, s.V, s.rho, s.T, s.V_dot, s.rho_dot, s.T_dot)
        mu = s.rho * v.reference_area * v.reference_length / (2.0 * v.mass)  # Eq 7
        return {"b": np.atleast_1d(b), "c": np.atleast_1d(c), "mu": mu}

    def critical_altitude(self) -> float | None:
        """The exact critical altitude of this coasting flight, m (None where there is none)."""
        k1, k2, k3, _ = physics.coasting_constants(self.vehicle, self.rho0, self.beta, self.gamma0)
        if self.gamma0 > 0.0:
            return physics.critical_altitude_ascent(k1, k2, self.beta, "exact")
        return physics.critical_altitude_descent(k1, k2, k3, self.beta, "exact")

    def time_at_altitude(self, y: float) -> float:
        """Flight time (s) at which the altitude is ``y`` (bisection on the dense solution)."""
        lo, hi = 0.0, self.duration
        f = lambda tt: float(self.truth(tt).y[0]) - y  # noqa: E731
        if f(lo) * f(hi) > 0:
            raise ValueError(f"the flight does not pass {y} m")
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            if f(lo) * f(mid) <= 0:
                hi = mid
            else:
                lo = mid
        return 0.5 * (lo + hi)


def straight_flight(
    vehicle: physics.Vehicle,
    V0: float,
    y0: float,
    gamma0: float,
    t_end: float,
    dt: float = 0.002,
    thrust: float = 0.0,
    g: float = 0.0,
    rho0: float = RHO0,
    beta: float = BETA,
) -> SampledFlight:
    """Coasting (thrust = 0) or constant-thrust flight along a straight path at gamma0 (rad),
    sampled every ``dt`` s up to ``t_end``."""
    flight = StraightFlight(
        vehicle, V0, y0, gamma0, t_end, thrust=thrust, g=g, rho0=rho0, beta=beta
    )
    return flight.grid(dt)


def constant_acceleration_flight(
    vehicle: physics.Vehicle,
    V0: float,
    A: float,
    y0: float,
    t_end: float,
    dt: float = 0.002,
    rho0: float = RHO0,
    beta: float = BETA,
) -> SampledFlight:
    """Level flight, V = V0 + A t exactly, constant density, thrust from Eq 8, sampled every
    ``dt`` s up to ``t_end``."""
    return StraightFlight(vehicle, V0, y0, 0.0, t_end, A=A, rho0=rho0, beta=beta).grid(dt)
