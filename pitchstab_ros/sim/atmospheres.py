"""Atmosphere models of the simulator: density ρ(y) and its gradient dρ/dy, vectorised."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from pitchstab_ros.physics.atmosphere import (
    Y_MAX_STANDARD,
    Y_MIN_STANDARD,
    standard_atmosphere,
)

from .state import FloatArray, SimulationError, require_positive


class Atmosphere(Protocol):
    """Density ρ(y) (kg/m^3) and its gradient dρ/dy (kg/m^4), vectorised over altitude y (m),
    valid over ``altitude_range`` (m; the integration stops at its ends).
    """

    altitude_range: tuple[float, float]

    def density(self, y: ArrayLike) -> FloatArray: ...

    def density_gradient(self, y: ArrayLike) -> FloatArray: ...


@dataclass(frozen=True)
class ExponentialAtmosphere:
    """ρ = ρ0 exp(−β y) (docs/equations.md §0); ``rho0`` kg/m^3 at y = 0, ``beta`` 1/m
    (1/scale height).

    ``beta = 0`` is a uniform atmosphere (ρ = ρ0 at every altitude), for exact comparisons with
    the constant-density forms of the theory (Eqs 19-31).
    """

    rho0: float = 1.225
    beta: float = 1.0 / 7000.0
    altitude_range: tuple[float, float] = (-math.inf, math.inf)

    def __post_init__(self) -> None:
        require_positive("rho0", self.rho0, "kg/m^3")
        if not (math.isfinite(self.beta) and self.beta >= 0.0):
            raise SimulationError(
                f"beta must be >= 0 1/m, got {self.beta!r}; give 1/scale height (0: uniform)"
            )

    def density(self, y: ArrayLike) -> FloatArray:
        # = physics.exponential_density (which validates every call: too slow for the
        # integrator's inner loop; test_dynamics checks the two agree), and allows beta = 0.
        return self.rho0 * np.exp(-self.beta * np.asarray(y, dtype=float))

    def density_gradient(self, y: ArrayLike) -> FloatArray:
        return -self.beta * self.density(y)


@dataclass(frozen=True)
class StandardAtmosphere:
    """The physics core's U.S. Standard Atmosphere 1976 ρ(y), valid over ``altitude_range`` (m);
    the gradient is a central difference over ±``step`` m.
    """

    step: float = 1.0
    altitude_range: tuple[float, float] = (Y_MIN_STANDARD + 1.0, Y_MAX_STANDARD - 1.0)

    def density(self, y: ArrayLike) -> FloatArray:
        # Clipped to the table's range: the integrator tries steps past the range end before
        # its terminal event stops the flight exactly there.
        y = np.clip(np.asarray(y, dtype=float), Y_MIN_STANDARD, Y_MAX_STANDARD)
        return np.asarray(standard_atmosphere(y)[2], dtype=float)

    def density_gradient(self, y: ArrayLike) -> FloatArray:
        y = np.asarray(y, dtype=float)
        h = self.step
        return (self.density(y + h) - self.density(y - h)) / (2.0 * h)
