"""Level flight at constant acceleration and constant density (Eqs 19-29), constant speed (30-31).

With V = V0 + At, u = V/V0 and ' = d/du, Eq 4 becomes (Eq 19 in u-form)

    α'' + (b0 u + 1/u) α' + (c0 u² + e0 − u^{−2}) α = 0

The u-form functions take ``u`` = V/V0 (array_like, > 0) and the dimensionless floats ``b0``
(Eq 25), ``c0`` (Eq 26) and ``eta0`` (Eq 27); they return a float for scalar ``u``, else an
ndarray (dimensionless).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from . import _checks, kernels
from .coulomb import coulomb_fg
from .vehicle import Vehicle, constants_of


def constant_acceleration_parameters(vehicle: Vehicle, V0: float, rho0: float, A: float):
    """The constants of the u-form of Eq 19 and of its Coulomb solution (Eqs 24-27).

    Parameters
    ----------
    vehicle : Vehicle
    V0 : float
        Speed at the start, m/s (> 0).
    rho0 : float
        The (constant) density, kg/m^3 (> 0).
    A : float
        Constant acceleration dV/dt, m/s^2 (nonzero; < 0 for a deceleration, then u < 1).

    Returns
    -------
    b0, c0, e0 : float
        Dimensionless (Eqs 25, 26 and e0).
    lambda0 : float or None
        λ0 = ½(c0 − b0²/4)^{1/2} (Eq 24); None when c0 <= b0²/4 (overdamped or statically
        unstable: the Coulomb solution does not exist).
    eta0 : float or None
        η0 = (b0 − e0)/(8λ0) (Eq 27); None when lambda0 is None.
    """
    k = constants_of(vehicle)
    V0 = _checks.scalar("V0", V0, "m/s")
    _checks.speed("V0", V0)
    rho0 = _checks.scalar("rho0", rho0, "kg/m^3")
    _checks.density("rho0", rho0)
    A = _checks.scalar("A", A, "m/s^2")
    _checks.nonzero("A", A, "m/s^2", "at constant speed use constant_velocity_coefficients (Eq 31)")
    return kernels.constant_acceleration_parameters(k, V0, rho0, A)


def _u_form(u: ArrayLike, **constants: float):
    """Validated u (> 0, array) and each of the named constants (a finite float), in order."""
    u = _checks.positive("u", u, "(u = V/V0)", "the speed ratio must stay positive")
    return (u, *(_checks.scalar(name, x) for name, x in constants.items()))


def _cos_sinc(lam2: float, x: np.ndarray):
    """cos(λx) and sin(λx)/λ for λ² >= 0, and their continuation cosh, sinh/ℓ for λ² < 0."""
    if lam2 > 0.0:
        lam = math.sqrt(lam2)
        return np.cos(lam * x), np.sin(lam * x) / lam
    if lam2 < 0.0:
        ell = math.sqrt(-lam2)
        return np.cosh(ell * x), np.sinh(ell * x) / ell
    return np.ones_like(x), x


def envelope_constant_acceleration(u: ArrayLike, b0: float):
    """The damping factor |α|/α0 = u^{−1} exp{−(u² − 1) b0/4} (Eq 29)."""
    u, b0 = _u_form(u, b0=b0)
    return _checks.out(np.exp(kernels.log_envelope_constant_acceleration(u, b0)))


def eq28_solution(u: ArrayLike, b0: float, c0: float):
    """α/α0 for α(u=1) = α0, α̇ = 0 when η0 = 0 (C_mα̇ = 0, e0 = b0), Eq 28.

    .. math:: α/α_0 = u^{−1} e^{−(u^2−1)b_0/4}[\\cos(λ_0(u^2−1)) + h \\sin(λ_0(u^2−1))],
              \\quad h = (1 + b_0/2)/(2λ_0)

    When c0 <= b0²/4 (no λ0) the same expression continued to imaginary λ0 (cosh, sinh) is
    returned: it is the exact solution of the u-form with e0 = b0 there too.
    """
    u, b0, c0 = _u_form(u, b0=b0, c0=c0)
    lam2 = kernels.lambda0_squared(b0, c0)  # Eq 24
    x = u * u - 1.0
    C, Sx = _cos_sinc(lam2, x)
    damping = np.exp(kernels.log_envelope_constant_acceleration(u, b0))  # Eq 29
    return _checks.out(damping * (C + 0.5 * (1.0 + 0.5 * b0) * Sx))  # Eq 28


def coulomb_solution(u: ArrayLike, b0: float, c0: float, eta0: float, method: str = "fast"):
    """α/α0 for α(u=1) = α0, α̇ = 0: the exact solution of Eq 19 (Eq 23).

    .. math::
        α/α_0 = u^{−1} e^{−(u^2−1) b_0/4} \\{[h G_0(η_0,λ_0) − G_0'(η_0,λ_0)] F_0(η_0,p)
                + [F_0'(η_0,λ_0) − h F_0(η_0,λ_0)] G_0(η_0,p)\\}

    with p = λ0 u², h = (1 + b0/2)/(2λ0), the Coulomb functions of order 0 and e0 = b0 − 8λ0η0;
    c0 > b0²/4 is required (λ0 exists). ``method``: the Coulomb functions from
    :func:`coulomb_fg` (``"fast"``, ~1e-12) or mpmath (``"mpmath"``, reference, ms a point).
    """
    u, b0, c0, eta0 = _u_form(u, b0=b0, c0=c0, eta0=eta0)
    lam2 = kernels.lambda0_squared(b0, c0)  # Eq 24
    if lam2 <= 0.0:
        raise ValueError(
            f"c0 must exceed b0^2/4 for the Coulomb solution, got c0={c0!r}, b0={b0!r}: the motion "
            "is overdamped or statically unstable and lambda0 does not exist; "
            "use eq28_solution (eta0 = 0) or integrate Eq 19"
        )
    lam0 = math.sqrt(lam2)  # Eq 24
    h = (1.0 + 0.5 * b0) / (2.0 * lam0)
    p = lam0 * u * u  # Eq 24
    flat = np.concatenate([[lam0], p.reshape(-1)])
    F, G, dF, dG = coulomb_fg(eta0, flat, method=method)
    F_l, G_l, dF_l, dG_l = F[0], G[0], dF[0], dG[0]
    v = (h * G_l - dG_l) * F[1:] + (dF_l - h * F_l) * G[1:]
    damping = np.exp(kernels.log_envelope_constant_acceleration(u, b0))  # Eq 29
    alpha = damping * v.reshape(u.shape)  # Eq 23
    return _checks.out(alpha)


def constant_velocity_coefficients(vehicle: Vehicle, V0: ArrayLike, rho0: ArrayLike):
    """b1 and c1 of Eq 4 at constant speed and density, thrust = drag (Eq 31).

    Parameters
    ----------
    vehicle : Vehicle
    V0 : array_like
        Speed, m/s (> 0).
    rho0 : array_like
        Density, kg/m^3 (> 0).

    Returns
    -------
    b1 : float or ndarray
        1/s.
    c1 : float or ndarray
        1/s^2.
    """
    k = constants_of(vehicle)
    b1, c1 = kernels.constant_velocity_coefficients(
        k, _checks.speed("V0", V0), _checks.density("rho0", rho0)
    )
    return _checks.out(b1), _checks.out(c1)


def constant_velocity_solution(t: ArrayLike, b1: float, c1: float):
    """α/α0 at constant speed for α(0) = α0, α̇(0) = 0 (§6, exact form beside Eq 30).

    α/α0 = e^{−b1t/2}[cos ωt + (b1/2ω) sin ωt], ω = √(c1 − b1²/4); continued to cosh/sinh when
    c1 < b1²/4 (overdamped or statically unstable).

    Parameters
    ----------
    t : array_like
        Time since the disturbance, s.
    b1 : float
        1/s (Eq 31).
    c1 : float
        1/s^2 (Eq 31).
    """
    t = _checks.finite("t", t, "s")
    b1 = _checks.scalar("b1", b1, "1/s")
    c1 = _checks.scalar("c1", c1, "1/s^2")
    C, Sx = _cos_sinc(c1 - 0.25 * b1 * b1, t)
    damping = np.exp(kernels.log_envelope_constant_velocity(t, b1))  # Eq 30
    return _checks.out(damping * (C + 0.5 * b1 * Sx))
