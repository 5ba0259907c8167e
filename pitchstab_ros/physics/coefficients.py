"""The coefficients b(t), c(t) of the linear pitch equation α̈ + b α̇ + c α = 0 (Eqs 4-8)."""

from __future__ import annotations

from numpy.typing import ArrayLike

from . import _checks
from .vehicle import Vehicle

_RHO_HINT = "check the density source"
_V_HINT = "the linear theory needs a moving vehicle (V > 0)"


def _state(vehicle: Vehicle, V: ArrayLike, rho: ArrayLike, T: ArrayLike):
    if not isinstance(vehicle, Vehicle):
        raise ValueError(f"vehicle must be a Vehicle, got {type(vehicle).__name__}")
    V = _checks.positive("V", V, "m/s", _V_HINT)
    rho = _checks.positive("rho", rho, "kg/m^3", _RHO_HINT)
    T = _checks.finite("T", T, "N", "check the thrust source")
    mu = rho * vehicle.reference_area * vehicle.reference_length / (2.0 * vehicle.mass)  # Eq 7
    return V, rho, T, mu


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
    V, _rho, T, mu = _state(vehicle, V, rho, T)
    L, m = vehicle.reference_length, vehicle.mass
    return _checks.out((V / L) * mu * vehicle.CL_alpha + T / (m * V))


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
    V, _rho, T, mu = _state(vehicle, V, rho, T)
    L, m, s = vehicle.reference_length, vehicle.mass, vehicle.sigma
    b = (V / L) * mu * (vehicle.CL_alpha - s * (vehicle.Cm_alphadot + vehicle.Cm_q)) + T / (
        m * V
    )  # Eq 5
    return _checks.out(b)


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
    V, rho, T, mu = _state(vehicle, V, rho, T)
    V_dot = _checks.finite("V_dot", V_dot, "m/s^2", "check the acceleration source")
    rho_dot = _checks.finite("rho_dot", rho_dot, "kg/m^3/s", _RHO_HINT)
    T_dot = _checks.finite("T_dot", T_dot, "N/s", "check the thrust source")
    L, m, s = vehicle.reference_length, vehicle.mass, vehicle.sigma
    static = (
        (V / L) ** 2
        * mu
        * s
        * (-vehicle.Cm_alpha - vehicle.Cm_q * (mu * vehicle.CL_alpha + T * L / (m * V**2)))
    )  # Eq 6, first line
    a_dot = (
        (V / L) * mu * vehicle.CL_alpha * (V_dot / V + rho_dot / rho)
        - (T / (m * V)) * (V_dot / V)
        + T_dot / (m * V)
    )  # Eq 6, last line = da/dt
    return _checks.out(static + a_dot)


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
    V, _rho, _T, mu = _state(vehicle, V, rho, 0.0)
    V_dot = _checks.finite("V_dot", V_dot, "m/s^2")
    m, L = vehicle.mass, vehicle.reference_length
    return _checks.out(m * V * (V_dot / V + (V / L) * mu * vehicle.CD))  # Eq 8
