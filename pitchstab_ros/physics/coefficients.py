"""The coefficients b(t), c(t) of the linear pitch equation α̈ + b α̇ + c α = 0 (Eqs 4-8)."""

from __future__ import annotations

from numpy.typing import ArrayLike

from . import _checks, kernels
from .vehicle import Vehicle

_RHO_HINT = "check the density source"
_V_HINT = "the linear theory needs a moving vehicle (V > 0)"


def _state(vehicle: Vehicle, V: ArrayLike, rho: ArrayLike, T: ArrayLike):
    """Validated (kernel constants of the vehicle, V, rho, T)."""
    if not isinstance(vehicle, Vehicle):
        raise ValueError(f"vehicle must be a Vehicle, got {type(vehicle).__name__}")
    V = _checks.positive("V", V, "m/s", _V_HINT)
    rho = _checks.positive("rho", rho, "kg/m^3", _RHO_HINT)
    T = _checks.finite("T", T, "N", "check the thrust source")
    return kernels.vehicle_constants(vehicle), V, rho, T


def a_coefficient(vehicle: Vehicle, V: ArrayLike, rho: ArrayLike, T: ArrayLike):
    """a = (V/L) μ C_Lα + T/(mV), 1/s, so that γ̇ = a α on the straight path (§2).

    Parameters
    ----------
    vehicle : Vehicle
    V : array_like
        Speed, m/s (> 0).
    rho : array_like
        Density, kg/m^3 (> 0).
    T : array_like
        Thrust, N (along the zero-lift axis, through the c.g.).
    """
    return _checks.out(kernels.a_coefficient(*_state(vehicle, V, rho, T)))


def b_coefficient(vehicle: Vehicle, V: ArrayLike, rho: ArrayLike, T: ArrayLike):
    """Damping coefficient b of Eq 4 (Eq 5), 1/s.

    .. math:: b = (V/L)\\,μ\\,[C_{Lα} − σ(C_{mα̇} + C_{mq})] + T/(mV)

    Parameters
    ----------
    vehicle : Vehicle
    V : array_like
        Speed, m/s (> 0).
    rho : array_like
        Density, kg/m^3 (> 0).
    T : array_like
        Thrust, N.

    Returns
    -------
    float or ndarray
        b, 1/s (broadcast over the inputs; a Python float for scalar inputs).
    """
    return _checks.out(kernels.b_coefficient(*_state(vehicle, V, rho, T)))


def c_coefficient(
    vehicle: Vehicle,
    V: ArrayLike,
    rho: ArrayLike,
    T: ArrayLike,
    V_dot: ArrayLike,
    rho_dot: ArrayLike,
    T_dot: ArrayLike,
):
    """Stiffness coefficient c of Eq 4 (Eq 6), 1/s^2.

    .. math::
        c = (V/L)^2 μσ[−C_{mα} − C_{mq}(μC_{Lα} + TL/(mV^2))]
            + (V/L)μC_{Lα}(\\dot V/V + \\dotρ/ρ) − (T/mV)(\\dot V/V) + \\dot T/(mV)

    The last line is ȧ, the rate of change of a = (V/L)μC_Lα + T/(mV).

    Parameters
    ----------
    vehicle : Vehicle
    V : array_like
        Speed, m/s (> 0).
    rho : array_like
        Density, kg/m^3 (> 0).
    T : array_like
        Thrust, N.
    V_dot : array_like
        dV/dt, m/s^2.
    rho_dot : array_like
        dρ/dt, kg/m^3/s.
    T_dot : array_like
        dT/dt, N/s.

    Returns
    -------
    float or ndarray
        c, 1/s^2.
    """
    k, V, rho, T = _state(vehicle, V, rho, T)
    V_dot = _checks.finite("V_dot", V_dot, "m/s^2", "check the acceleration source")
    rho_dot = _checks.finite("rho_dot", rho_dot, "kg/m^3/s", _RHO_HINT)
    T_dot = _checks.finite("T_dot", T_dot, "N/s", "check the thrust source")
    return _checks.out(kernels.c_coefficient(k, V, rho, T, V_dot, rho_dot, T_dot))


def level_flight_thrust(vehicle: Vehicle, V: ArrayLike, rho: ArrayLike, V_dot: ArrayLike):
    """Thrust that holds V̇ in level flight with g neglected (Eq 8), N.

    .. math:: T/(mV) = \\dot V/V + (V/L)μC_D

    Parameters
    ----------
    vehicle : Vehicle
    V : array_like
        Speed, m/s (> 0).
    rho : array_like
        Density, kg/m^3 (> 0).
    V_dot : array_like
        Wanted dV/dt, m/s^2.
    """
    k, V, rho, _T = _state(vehicle, V, rho, 0.0)
    V_dot = _checks.finite("V_dot", V_dot, "m/s^2")
    return _checks.out(kernels.level_flight_thrust(k, V, rho, V_dot))
