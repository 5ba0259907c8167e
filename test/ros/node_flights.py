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
from typing import Any

from flights import BETA, RHO0, TEMPERATURE_C, StraightFlight, Truth
from vehicles import VEHICLES_DIR, vehicle_of_params, vehicle_params

VEHICLES = CONFIG_VEHICLES = VEHICLES_DIR
vehicle_values = vehicle_params
make_vehicle = vehicle_of_params

__all__ = ["BETA", "CONFIG_VEHICLES", "RHO0", "TEMPERATURE_C", "Flight", "Truth", "flights"]


class Flight(StraightFlight):
    """A flight: ``vehicle_name`` (a config/vehicles name), γ0 (rad), start altitude (m) and
    speed (m/s), duration (s); level flights (γ0 = 0) hold ``acceleration`` (m/s²) with the
    thrust of Eq 8, the others coast (T = 0)."""

    def __init__(
        self,
        name: str,
        vehicle_name: str,
        gamma0: float,
        y0: float,
        V0: float,
        duration: float,
        acceleration: float = 0.0,
    ) -> None:
        self.name, self.vehicle_name, self.acceleration = name, vehicle_name, acceleration
        self.values: dict[str, Any] = vehicle_values(vehicle_name)
        A = acceleration if gamma0 == 0.0 else None
        super().__init__(make_vehicle(self.values), V0, y0, gamma0, duration, A=A)

    @property
    def level(self) -> bool:
        return self.gamma0 == 0.0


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
