"""Synthetic flights whose answer the physics core knows, for the node tests and the benchmark.

Pure (numpy, scipy, the physics core; no rclpy). A :class:`Flight` is the straight-line,
gravity-free point-mass flight of the paper (§2: V̇ = −ρV²SC_D/(2m) + T/m, ẏ = V sin γ0) in the
exponential atmosphere ρ = ρ0 e^{−βy}, integrated with DOP853 (rtol 1e-12). :meth:`Flight.truth`
gives the exact state at any time, :meth:`Flight.expected` the core's b, c and μ for it
(``pitchstab_ros.physics.b_coefficient`` / ``c_coefficient``, Eqs 5-7), and
:meth:`Flight.critical_altitude` the exact critical altitude (Eq 17 / the Sonin root).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from pitchstab_ros import physics
from pitchstab_ros.monitor import VEHICLE_KEYS, load_params_files

REPO = Path(__file__).resolve().parents[2]
VEHICLES = REPO / "config" / "vehicles"
CONFIG_VEHICLES = VEHICLES
RHO0 = 1.225  # kg/m^3
BETA = 1.0 / 7000.0  # 1/m
TEMPERATURE_C = 15.0  # deg C, isothermal (so rho = p / (R T) is exponential too)


def vehicle_values(name: str) -> dict[str, Any]:
    """The flat ``vehicle.*`` parameters of ``config/vehicles/<name>.yaml``."""
    return load_params_files([VEHICLES / f"{name}.yaml"])


def make_vehicle(values: dict[str, Any]) -> physics.Vehicle:
    """physics.Vehicle of flat vehicle parameters (rate derivatives per their rate_reference)."""
    conv = values.get("vehicle.rate_reference", "L/V")
    kw = {k.split(".", 1)[1]: float(values[k]) for k in VEHICLE_KEYS}
    kw["Cm_alphadot"] = physics.rate_derivative_to_L_over_V(kw["Cm_alphadot"], conv)
    kw["Cm_q"] = physics.rate_derivative_to_L_over_V(kw["Cm_q"], conv)
    return physics.Vehicle(**kw)


@dataclass
class Truth:
    """Exact state at times ``t`` (arrays, SI)."""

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


@dataclass
class Flight:
    """A flight: ``vehicle`` (a config/vehicles name), γ0 (rad), start altitude (m) and speed
    (m/s), duration (s); level flights (γ0 = 0) hold ``acceleration`` (m/s²) with the thrust of
    Eq 8, the others coast (T = 0)."""

    name: str
    vehicle_name: str
    gamma0: float
    y0: float
    V0: float
    duration: float
    acceleration: float = 0.0
    values: dict[str, Any] = field(init=False)
    vehicle: physics.Vehicle = field(init=False)

    def __post_init__(self) -> None:
        self.values = vehicle_values(self.vehicle_name)
        self.vehicle = make_vehicle(self.values)
        v = self.vehicle
        self._k = v.reference_area * v.CD / (2.0 * v.mass)
        if self.gamma0 == 0.0:
            self._sol = None
            return
        sin_g = math.sin(self.gamma0)

        def rhs(_t, s):
            V, y = s
            rho = RHO0 * math.exp(-BETA * y)
            return [-rho * V * V * self._k, V * sin_g]

        self._sol = solve_ivp(
            rhs,
            (0.0, self.duration + 1.0),
            [self.V0, self.y0],
            method="DOP853",
            rtol=1e-12,
            atol=1e-9,
            dense_output=True,
        )
        if not self._sol.success:  # pragma: no cover
            raise RuntimeError(f"flight {self.name}: integration failed: {self._sol.message}")

    @property
    def level(self) -> bool:
        return self.gamma0 == 0.0

    def truth(self, t: np.ndarray | float) -> Truth:
        """The exact state at flight times ``t`` (s from the start)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        v = self.vehicle
        if self.level:
            A = self.acceleration
            V = self.V0 + A * t
            y = np.full_like(t, self.y0)
            rho = RHO0 * np.exp(-BETA * y)
            T = physics.level_flight_thrust(v, V, rho, np.full_like(t, A))  # Eq 8
            T = np.asarray(T, dtype=float)
            # T = m A + rho V^2 S C_D / 2  ->  dT/dt = rho V A S C_D
            T_dot = rho * V * A * v.reference_area * v.CD
            return Truth(t, V, np.full_like(t, A), y, np.zeros_like(t), rho, 0 * t, T, T_dot)
        V, y = self._sol.sol(t)
        rho = RHO0 * np.exp(-BETA * y)
        V_dot = -rho * V * V * self._k
        y_dot = V * math.sin(self.gamma0)
        zero = np.zeros_like(t)
        return Truth(t, V, V_dot, y, y_dot, rho, -BETA * rho * y_dot, zero, zero)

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
        k1, k2, k3, _ = physics.coasting_constants(self.vehicle, RHO0, BETA, self.gamma0)
        if self.gamma0 > 0.0:
            return physics.critical_altitude_ascent(k1, k2, BETA, "exact")
        return physics.critical_altitude_descent(k1, k2, k3, BETA, "exact")

    def time_at_altitude(self, y: float) -> float:
        """Flight time (s) at which the altitude is ``y`` (bisection on the dense solution)."""
        lo, hi = 0.0, self.duration
        f = lambda tt: float(self.truth(tt).y[0]) - y  # noqa: E731
        if f(lo) * f(hi) > 0:
            raise ValueError(f"flight {self.name} does not pass {y} m")
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            if f(lo) * f(mid) <= 0:
                hi = mid
            else:
                lo = mid
        return 0.5 * (lo + hi)


def flights() -> dict[str, Flight]:
    """The four flights of the node tests."""
    return {
        # Finned missile after burnout, climbing at 60 deg through its ascent critical altitude.
        "coasting_ascent": Flight("coasting_ascent", "finned_missile", math.radians(60.0),
                                  20000.0, 1600.0, 24.0),
        # Blunt probe entering at 45 deg: WARN ahead of, ERROR below its critical altitude.
        "high_drag_descent": Flight("high_drag_descent", "reentry_probe", math.radians(-45.0),
                                    105000.0, 3500.0, 40.0),
        # Slender cone at 60 deg down: damped all the way (no critical altitude).
        "slender_descent": Flight("slender_descent", "slender_reentry", math.radians(-60.0),
                                  60000.0, 3000.0, 20.0),
        # Finned missile accelerating in level flight at 5000 m (thrust of Eq 8).
        "constant_acceleration": Flight("constant_acceleration", "finned_missile", 0.0,
                                        5000.0, 250.0, 20.0, acceleration=20.0),
    }  # fmt: skip
