"""The coefficients b(t), c(t) of the linear pitch equation α̈ + b α̇ + c α = 0 (Eqs 4-8).

Every function takes the vehicle and the flight state, array_like and broadcast:

- ``V``: speed, m/s (> 0);
- ``rho``: density, kg/m^3 (> 0);
- ``T``: thrust, N (along the zero-lift axis, through the c.g.);
- ``V_dot``, ``rho_dot``, ``T_dot``: their rates dV/dt (m/s^2), dρ/dt (kg/m^3/s), dT/dt (N/s);

and returns a Python float for scalar inputs, else an ndarray.
"""

from __future__ import annotations

from numpy.typing import ArrayLike

from . import _checks, kernels
from .vehicle import Vehicle, constants_of

_UNITS_HINTS = {
    "T": ("N", "check the thrust source"),
    "V_dot": ("m/s^2", "check the acceleration source"),
    "rho_dot": ("kg/m^3/s", "check the density source"),
    "T_dot": ("N/s", "check the thrust source"),
}


def _state(vehicle: Vehicle, V: ArrayLike, rho: ArrayLike, **finite: ArrayLike):
    """Validated (kernel constants of the vehicle, V, rho, then each ``finite`` input in order)."""
    k = constants_of(vehicle)
    V = _checks.speed("V", V)
    rho = _checks.density("rho", rho)
    rest = (_checks.finite(n, x, *_UNITS_HINTS[n]) for n, x in finite.items())
    return (k, V, rho, *rest)


def a_coefficient(vehicle: Vehicle, V: ArrayLike, rho: ArrayLike, T: ArrayLike):
    """a = (V/L) μ C_Lα + T/(mV), 1/s, so that γ̇ = a α on the straight path (§2)."""
    return _checks.out(kernels.a_coefficient(*_state(vehicle, V, rho, T=T)))


def b_coefficient(vehicle: Vehicle, V: ArrayLike, rho: ArrayLike, T: ArrayLike):
    """Damping coefficient b of Eq 4 (Eq 5), 1/s.

    .. math:: b = (V/L)\\,μ\\,[C_{Lα} − σ(C_{mα̇} + C_{mq})] + T/(mV)
    """
    return _checks.out(kernels.b_coefficient(*_state(vehicle, V, rho, T=T)))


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
    """
    args = _state(vehicle, V, rho, T=T, V_dot=V_dot, rho_dot=rho_dot, T_dot=T_dot)
    return _checks.out(kernels.c_coefficient(*args))


def level_flight_thrust(vehicle: Vehicle, V: ArrayLike, rho: ArrayLike, V_dot: ArrayLike):
    """Thrust that holds V̇ (``V_dot``, the wanted dV/dt) in level flight with g neglected
    (Eq 8), N.

    .. math:: T/(mV) = \\dot V/V + (V/L)μC_D
    """
    return _checks.out(kernels.level_flight_thrust(*_state(vehicle, V, rho, V_dot=V_dot)))
