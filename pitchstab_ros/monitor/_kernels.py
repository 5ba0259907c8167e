"""TEMPORARY, for the lead to move: unchecked kernels of ``pitchstab_ros.physics`` (tick path).

The public physics functions validate every argument (finite, positive, shapes), which costs
15-45 µs a call: a forecast tick calls about fifteen of them, so the validation alone would
exceed the 100 µs tick budget. These are the *same formulas* without validation, on Python
floats (or numpy arrays where the docstring says so); the monitor validates its filtered state
once per tick before calling them. test/monitor/test_kernels.py holds each one equal to the
physics function named in its docstring (relative 1e-12) on random valid inputs, so the two
cannot drift apart.

Where to move: physics/_kernels.py (the poliastro two-tier pattern of STYLE.md): the public
physics functions would validate, then call these; the monitor would import them from physics.

Two helpers have no physics counterpart yet (the lead may want them in physics):
:func:`coasting_log_envelope` (the §7 WKB envelope of Eq 10 in closed form) and
:func:`coulomb_amplitude_wkb` (A(p) ≈ (1 − 2η0/p)^{−1/4} of §6).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pitchstab_ros.physics import ASCENT_FACTOR_EXACT, R_AIR, Vehicle

ASCENT_FACTOR_PAPER = 5.0


@dataclass(frozen=True, slots=True)
class VehicleConstants:
    """Constants of a :class:`Vehicle` used by the kernels (computed once per configuration).

    Eqs 5 and 6 regrouped by powers of ρ, V and T so that an array evaluation costs few numpy
    operations (same values as physics to rounding, see test_kernels.py):

        b = B1 ρV + T/(mV)
        c = ρV²(A1 − A2 ρ) − A3 ρT + A4 (ρV̇ + Vρ̇) − TV̇/(mV²) + Ṫ/(mV)

    with B1 = S K_b/(2m), K_b = C_Lα − σ(C_mα̇ + C_mq); A1 = Sσ(−C_mα)/(2mL);
    A2 = (S/2m)² σ C_mq C_Lα; A3 = S σ C_mq/(2m²); A4 = S C_Lα/(2m).
    """

    m: float
    L: float
    S: float
    sigma: float
    CL_alpha: float
    CD: float
    Cm_alpha: float
    Cm_alphadot: float
    Cm_q: float
    mu_per_rho: float  # S L / (2 m), m^3/kg
    B1: float
    A1: float
    A2: float
    A3: float
    A4: float

    @classmethod
    def of(cls, v: Vehicle) -> VehicleConstants:
        """Constants of vehicle ``v``."""
        m, L, S, s = v.mass, v.reference_length, v.reference_area, v.sigma
        K_b = v.CL_alpha - s * (v.Cm_alphadot + v.Cm_q)
        h = S / (2.0 * m)
        return cls(
            m=m,
            L=L,
            S=S,
            sigma=s,
            CL_alpha=v.CL_alpha,
            CD=v.CD,
            Cm_alpha=v.Cm_alpha,
            Cm_alphadot=v.Cm_alphadot,
            Cm_q=v.Cm_q,
            mu_per_rho=h * L,
            B1=h * K_b,
            A1=h * s * (-v.Cm_alpha) / L,
            A2=h * h * s * v.Cm_q * v.CL_alpha,
            A3=h * s * v.Cm_q / m,
            A4=h * v.CL_alpha,
        )


def b_coefficient(k: VehicleConstants, V, rho, T):
    """physics.b_coefficient (Eq 5), 1/s; floats or arrays (V > 0, rho > 0 not checked)."""
    b = k.B1 * (rho * V)  # Eq 5, (V/L)μ[C_Lα − σ(C_mα̇ + C_mq)]
    if isinstance(T, np.ndarray) or T != 0.0:
        b = b + T / (k.m * V)  # Eq 5, T/(mV)
    return b


def c_coefficient(k: VehicleConstants, V, rho, T, V_dot, rho_dot, T_dot):
    """physics.c_coefficient (Eq 6), 1/s^2; floats or arrays (V > 0, rho > 0 not checked)."""
    c = (rho * V * V) * (k.A1 - k.A2 * rho) + k.A4 * (rho * V_dot + V * rho_dot)  # Eq 6
    if isinstance(T, np.ndarray) or T != 0.0:
        c = c - (k.A3 * T) * rho - (T * V_dot / k.m) / (V * V)  # Eq 6, thrust terms
    if isinstance(T_dot, np.ndarray) or T_dot != 0.0:
        c = c + (T_dot / k.m) / V  # Eq 6, Ṫ/(mV)
    return c


def log_density_from_pressure_temperature(lnp: float, T_degC: float) -> float:
    """ln of physics.density_from_pressure_temperature: ln p − ln(R (T + 273.15)), for ln p (Pa)
    and T (deg C, > −273.15 not checked)."""
    return lnp - math.log(R_AIR * (T_degC + 273.15))  # ρ = p/(R T)


def sonin_indicator(b: float, c: float, c_dot: float) -> float:
    """physics.sonin_indicator (§5) on floats: ċ + 2bc, 1/s^3 (< 0: the envelope grows)."""
    return c_dot + 2.0 * b * c  # §5


def envelope_rate(b: float, c: float, c_dot: float) -> float:
    """physics.envelope_rate (§8) on floats: (ċ + 2bc)/(4c), 1/s (c > 0 not checked)."""
    return (c_dot + 2.0 * b * c) / (4.0 * c)  # §8


def coasting_constants(k: VehicleConstants, rho0: float, beta: float, gamma0: float):
    """physics.coasting_constants (Eqs 11-14) on floats: (k1, k2, k3, delta0)."""
    sin_g = math.sin(gamma0)
    L, s = k.L, k.sigma
    mu0 = rho0 * k.mu_per_rho  # Eq 14
    bls = beta * L * sin_g
    delta0 = mu0 / bls  # Eq 14
    k1 = 0.5 * delta0 * (k.CL_alpha - k.CD - s * (k.Cm_alphadot + k.Cm_q))  # Eq 11
    k2 = delta0 * (-s * k.Cm_alpha / bls - k.CL_alpha)  # Eq 12
    k3 = delta0 * delta0 * k.CL_alpha * (-k.CD - s * k.Cm_q)  # Eq 13
    return k1, k2, k3, delta0


def critical_altitude_ascent(k1: float, k2: float, beta: float, method: str = "exact"):
    """physics.critical_altitude_ascent (Eq 17) on floats: m, or None when k1 + k2 <= 0."""
    s = k1 + k2
    if not s > 0.0:
        return None
    factor = ASCENT_FACTOR_EXACT if method == "exact" else ASCENT_FACTOR_PAPER
    return math.log(factor * s) / beta  # Eq 17


def critical_altitude_descent(k1: float, k2: float, k3: float, beta: float, method: str = "exact"):
    """physics.critical_altitude_descent (§5 X*, Eq 18, Allen) on floats: m, or None."""
    if not (k1 > 0.0 and k2 > 0.0):
        return None
    eps = k3 / k2
    if method == "exact":
        X = 2.0 * k1 - eps + math.sqrt(4.0 * k1 * k1 + eps * eps)  # §5 X*
    elif method == "eq18":
        X = 4.0 * k1 - eps  # Eq 18
    else:
        X = 4.0 * k1  # Allen
    if not X > 0.0:
        return None
    return math.log(X) / beta


def constant_acceleration_parameters(k: VehicleConstants, V0: float, rho0: float, A: float):
    """physics.constant_acceleration_parameters (Eqs 24-27) on floats (A != 0)."""
    s, L = k.sigma, k.L
    K_b = k.CL_alpha + k.CD - s * (k.Cm_alphadot + k.Cm_q)
    K_e = k.CL_alpha + k.CD - s * k.Cm_q
    mu0 = rho0 * k.mu_per_rho
    g = mu0 * V0**2 / (A * L)
    b0 = g * K_b  # Eq 25
    c0 = (
        mu0 * V0**4 / (A * L) ** 2 * (-s * k.Cm_alpha - mu0 * s * k.Cm_q * (k.CL_alpha + k.CD))
    )  # Eq 26
    e0 = g * K_e
    disc = c0 - 0.25 * b0 * b0
    if disc <= 0.0:
        return b0, c0, e0, None, None
    lambda0 = 0.5 * math.sqrt(disc)  # Eq 24
    eta0 = (b0 - e0) / (8.0 * lambda0)  # Eq 27
    return b0, c0, e0, lambda0, eta0


def constant_velocity_coefficients(k: VehicleConstants, V0: float, rho0: float):
    """physics.constant_velocity_coefficients (Eq 31) on floats: (b1, c1)."""
    s, L = k.sigma, k.L
    K_b = k.CL_alpha + k.CD - s * (k.Cm_alphadot + k.Cm_q)
    mu0 = rho0 * k.mu_per_rho
    b1 = (mu0 * V0 / L) * K_b  # Eq 31
    c1 = (V0 / L) ** 2 * mu0 * (-s * k.Cm_alpha - mu0 * s * k.Cm_q * (k.CL_alpha + k.CD))  # Eq 31
    return b1, c1


def log_envelope_constant_acceleration(u: np.ndarray, b0: float) -> np.ndarray:
    """ln of physics.envelope_constant_acceleration (Eq 29): −ln u − (u² − 1) b0/4 (u > 0)."""
    return -np.log(u) - (u * u - 1.0) * (0.25 * b0)  # Eq 29


def coulomb_amplitude_wkb(eta0: float, p: np.ndarray) -> np.ndarray:
    """Coulomb amplitude A(p) = √(F0² + G0²) ≈ (1 − 2η0/p)^{−1/4} (§6, Liouville/WKB); NaN
    where 1 − 2η0/p <= 0 (the classically forbidden region, p < 2η0). No physics counterpart:
    physics.coulomb_fg gives the exact value at 0.1-0.3 ms for 200 points (too slow per tick).
    """
    q = 1.0 - 2.0 * eta0 / p
    out = np.full(p.shape, np.nan)
    ok = q > 0.0
    out[ok] = q[ok] ** -0.25
    return out


def coasting_log_envelope(x: np.ndarray, k1: float, k2: float, k3: float):
    """ln of the WKB envelope of Eq 10 and its Liouville Ω²: (ln E, Q) at x = e^{−Y} (§7).

    E = exp(k1 x) Q^{−1/4}, Q = (k1 + k2) x + (k3 − k1²) x²; ln E is NaN where Q <= 0. Valid
    where z = 2√(k1+k2)·√x ≫ 1 (fails near the ascent critical altitude). No physics
    counterpart in closed form (physics.wkb_envelope integrates sampled b, c numerically).
    """
    Q = ((k3 - k1 * k1) * x + (k1 + k2)) * x  # §3 normal form, §7
    if float(Q.min()) > 0.0:
        return k1 * x - 0.25 * np.log(Q), Q  # §7
    lnE = np.full(x.shape, np.nan)
    ok = Q > 0.0
    lnE[ok] = k1 * x[ok] - 0.25 * np.log(Q[ok])  # §7
    return lnE, Q


def wkb_log_envelope(
    t: np.ndarray, b: np.ndarray, omega2: np.ndarray, dt: float | None = None
) -> np.ndarray:
    """ln of physics.wkb_envelope (§7) given Ω² (c, or c − b²/4 − ḃ/2): ¼ ln(Ω²(t0)/Ω²) − ½∫b dt.

    Cumulative trapezoid over ``t`` (increasing; ``dt``: its uniform step, if it is uniform);
    Ω² must be > 0 (not checked).
    """
    out = np.log(omega2)
    out *= -0.25
    out += 0.25 * math.log(float(omega2[0]))  # ¼ ln(Ω²(t0)/Ω²)
    trap = b[1:] + b[:-1]
    if dt is None:
        trap *= np.diff(t)
        np.cumsum(trap, out=trap)
        trap *= -0.25
    else:
        np.cumsum(trap, out=trap)
        trap *= -0.25 * dt
    out[1:] += trap  # − ½∫b dt (trapezoid)  §7
    return out
