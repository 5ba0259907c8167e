"""The formulas of the paper without input validation: the one place each equation is written.

Two tiers (a validating public layer over unchecked kernels): every public function of
:mod:`pitchstab_ros.physics` validates its arguments (``_checks``: finite, in range, shapes) and
then calls the kernel here; the monitor's forecast tick calls these kernels directly, because
validation costs 15-45 µs a call and a tick must stay within 100 µs (bench/bench_monitor.py).
The monitor validates its filtered state once per tick instead.

No validation in this module: callers guarantee finite, physical inputs (V > 0, ρ > 0, c > 0
where a kernel says so). Python floats in give Python floats out (``math``, no numpy scalars on
the tick path); numpy arrays are accepted where a docstring says "floats or arrays" (the
kernels pick ``xp = np if isinstance(x, np.ndarray) else math`` for their log, sqrt and sin).

The vehicle enters through :class:`VehicleConstants` (its constants regrouped once per vehicle):
this module knows numbers only; :attr:`pitchstab_ros.physics.Vehicle.constants` builds them once
per vehicle from its derivatives (:meth:`VehicleConstants.derive`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

R_AIR = 287.05287  # J/(kg K) = R*/M0 of US 1976 (8.31432 / 0.0289644)
J0_FIRST_ZERO_Y0 = 0.8935769662791675  # first zero of Y0 (A&S Table 9.5: 0.89357 69663)
ASCENT_FACTOR_EXACT = (2.0 / J0_FIRST_ZERO_Y0) ** 2  # (2/j)^2 = 5.009519..., Eq 17
ASCENT_FACTOR_PAPER = 5.0  # the paper's rounding of (2/j)^2 in Eq 17


@dataclass(frozen=True, slots=True)
class VehicleConstants:
    """Constants of a vehicle used by the kernels (``Vehicle.constants``).

    Eqs 5 and 6 regrouped by powers of ρ, V and T, so that an array evaluation costs few numpy
    operations (algebraically identical to the paper's form, see :func:`c_coefficient`):

        b = B1 ρV + T/(mV)
        c = ρV²(A1 − A2 ρ) − A3 ρT + A4 (ρV̇ + Vρ̇) − TV̇/(mV²) + Ṫ/(mV)

    with h = S/(2m), B1 = h K_b, K_b = C_Lα − σ(C_mα̇ + C_mq); A1 = h σ(−C_mα)/L;
    A2 = h² σ C_mq C_Lα; A3 = h σ C_mq/m; A4 = h C_Lα; μ/ρ = h L (Eq 7).

    Attributes
    ----------
    m, L, S : float
        Mass (kg), reference length (m), reference area (m^2).
    sigma : float
        σ = mL²/I (Eq 14), dimensionless.
    CL_alpha, CD, Cm_alpha, Cm_alphadot, Cm_q : float
        The aerodynamic derivatives, per radian (rate derivatives per qL/V, α̇L/V).
    mu_per_rho : float
        μ/ρ = SL/(2m), m^3/kg (Eq 7).
    B1 : float
        m^2/kg. A1 : float, m^2/kg/m. A2 : float, m^4/kg^2. A3 : float, m^2/kg^2. A4 : float,
        m^2/kg (the groups of the formula above).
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
    mu_per_rho: float
    B1: float
    A1: float
    A2: float
    A3: float
    A4: float

    @classmethod
    def derive(
        cls,
        m: float,
        L: float,
        S: float,
        sigma: float,
        CL_alpha: float,
        CD: float,
        Cm_alpha: float,
        Cm_alphadot: float,
        Cm_q: float,
    ) -> VehicleConstants:
        """The constants of a vehicle of mass ``m`` (kg), reference length ``L`` (m), area ``S``
        (m^2), σ = mL²/I and the derivatives (per radian; rate derivatives per qL/V, α̇L/V)."""
        K_b = CL_alpha - sigma * (Cm_alphadot + Cm_q)  # bracket of Eq 5
        h = S / (2.0 * m)
        return cls(
            m=m,
            L=L,
            S=S,
            sigma=sigma,
            CL_alpha=CL_alpha,
            CD=CD,
            Cm_alpha=Cm_alpha,
            Cm_alphadot=Cm_alphadot,
            Cm_q=Cm_q,
            mu_per_rho=h * L,  # Eq 7, μ/ρ
            B1=h * K_b,
            A1=h * sigma * (-Cm_alpha) / L,
            A2=h * h * sigma * Cm_q * CL_alpha,
            A3=h * sigma * Cm_q / m,
            A4=h * CL_alpha,
        )

    @staticmethod
    def of(vehicle: Any) -> VehicleConstants:
        """``vehicle.constants`` (the name callers used before the vehicle held them)."""
        return vehicle.constants


# ---------------------------------------------------------------------- Eqs 4-8 (§2)
def mu(k: VehicleConstants, rho):
    """μ = ρSL/(2m) (Eq 7), dimensionless; floats or arrays.

    ``rho``: density, kg/m^3 (> 0). No validation: callers guarantee finite, physical inputs.
    """
    return rho * k.mu_per_rho  # Eq 7


def a_coefficient(k: VehicleConstants, V, rho, T):
    """a = (V/L)μC_Lα + T/(mV), 1/s, with γ̇ = aα (§2); floats or arrays.

    V: speed, m/s (> 0); rho: density, kg/m^3 (> 0); T: thrust, N.
    No validation: callers guarantee finite, physical inputs.
    """
    return k.A4 * (rho * V) + T / (k.m * V)  # §2, (V/L)μC_Lα = (S C_Lα/2m) ρV


def b_coefficient(k: VehicleConstants, V, rho, T):
    """Damping b = (V/L)μ[C_Lα − σ(C_mα̇ + C_mq)] + T/(mV) of Eq 4 (Eq 5), 1/s.

    Floats or arrays (broadcast). V: speed, m/s (> 0); rho: density, kg/m^3 (> 0); T: thrust,
    N (a float 0.0 skips the thrust term). No validation: callers guarantee finite, physical
    inputs.
    """
    b = k.B1 * (rho * V)  # Eq 5, (V/L)μ[C_Lα − σ(C_mα̇ + C_mq)]
    if isinstance(T, np.ndarray) or T != 0.0:
        b = b + T / (k.m * V)  # Eq 5, T/(mV)
    return b


def c_coefficient(k: VehicleConstants, V, rho, T, V_dot, rho_dot, T_dot):
    """Stiffness c of Eq 4 (Eq 6), 1/s^2; floats or arrays (broadcast).

    .. math::
        c = (V/L)^2 μσ[−C_{mα} − C_{mq}(μC_{Lα} + TL/(mV^2))]
            + (V/L)μC_{Lα}(\\dot V/V + \\dotρ/ρ) − (T/mV)(\\dot V/V) + \\dot T/(mV)

    evaluated regrouped as ρV²(A1 − A2ρ) − A3ρT + A4(ρV̇ + Vρ̇) − TV̇/(mV²) + Ṫ/(mV)
    (:class:`VehicleConstants`); the last line is ȧ.

    V: m/s (> 0); rho: kg/m^3 (> 0); T: N; V_dot: m/s^2; rho_dot: kg/m^3/s; T_dot: N/s
    (a float 0.0 for T or T_dot skips its terms). No validation: callers guarantee finite,
    physical inputs.
    """
    c = (rho * V * V) * (k.A1 - k.A2 * rho) + k.A4 * (rho * V_dot + V * rho_dot)  # Eq 6
    if isinstance(T, np.ndarray) or T != 0.0:
        c = c - (k.A3 * T) * rho - (T * V_dot / k.m) / (V * V)  # Eq 6, thrust terms
    if isinstance(T_dot, np.ndarray) or T_dot != 0.0:
        c = c + (T_dot / k.m) / V  # Eq 6, Ṫ/(mV)
    return c


def level_flight_thrust(k: VehicleConstants, V, rho, V_dot):
    """Thrust T = mV[V̇/V + (V/L)μC_D] holding V̇ in level flight, g neglected (Eq 8), N.

    Floats or arrays. V: m/s (> 0); rho: kg/m^3 (> 0); V_dot: m/s^2.
    No validation: callers guarantee finite, physical inputs.
    """
    return k.m * V * (V_dot / V + (V / k.L) * mu(k, rho) * k.CD)  # Eq 8


# ---------------------------------------------------------------------- Eqs 9-18 (§3-§5)
def coasting_constants(k: VehicleConstants, rho0, beta, gamma0):
    """(k1, k2, k3, δ0) of Eq 10 (Eqs 11-14), dimensionless; floats or arrays.

    rho0: density at y = 0, kg/m^3 (> 0); beta: inverse scale height, 1/m (> 0); gamma0:
    flight-path angle, rad, with sin γ0 != 0. No validation: callers guarantee finite, physical
    inputs.
    """
    sin_g = (np if isinstance(gamma0, np.ndarray) else math).sin(gamma0)
    L, s = k.L, k.sigma
    mu0 = mu(k, rho0)  # Eq 14
    bls = beta * L * sin_g
    delta0 = mu0 / bls  # Eq 14
    k1 = 0.5 * delta0 * (k.CL_alpha - k.CD - s * (k.Cm_alphadot + k.Cm_q))  # Eq 11
    k2 = delta0 * (-s * k.Cm_alpha / bls - k.CL_alpha)  # Eq 12
    k3 = delta0 * delta0 * k.CL_alpha * (-k.CD - s * k.Cm_q)  # Eq 13
    return k1, k2, k3, delta0


def critical_altitude_ascent(k1, k2, beta, method: str = "exact"):
    """Critical altitude of a coasting ascent y = β^{−1} ln[(2/j)²(k1 + k2)] (Eq 17), m.

    method "exact" uses (2/j)², anything else the paper's factor 5. Floats: a float, or None
    when k1 + k2 <= 0 (no oscillation); arrays (broadcast): NaN there. beta: 1/m (> 0).
    No validation: callers guarantee finite, physical inputs.
    """
    s = k1 + k2
    if isinstance(s, np.ndarray):
        xp, s = np, np.where(s > 0.0, s, np.nan)  # none: NaN
    elif not s > 0.0:
        return None
    else:
        xp = math
    factor = ASCENT_FACTOR_EXACT if method == "exact" else ASCENT_FACTOR_PAPER
    return xp.log(factor * s) / beta  # Eq 17


def critical_altitude_descent(k1, k2, k3, beta, method: str = "exact"):
    """Critical altitude of a coasting descent y = β^{−1} ln X (§5), m.

    method "exact": X* = 2k1 − ε + √(4k1² + ε²), ε = k3/k2 (the Sonin root); "eq18":
    X = 4k1 − ε (Eq 18); anything else: X = 4k1 (Allen). Floats: a float, or None when
    k1 <= 0, k2 <= 0 or X <= 0; arrays (broadcast): NaN there. beta: 1/m (> 0).
    No validation: callers guarantee finite, physical inputs.
    """
    if isinstance(k1, np.ndarray):
        ok = (k1 > 0.0) & (k2 > 0.0)
        xp, k1, k2 = np, np.where(ok, k1, np.nan), np.where(ok, k2, 1.0)  # none: NaN
    elif not (k1 > 0.0 and k2 > 0.0):
        return None
    else:
        xp = math
    eps = k3 / k2
    if method == "exact":
        X = 2.0 * k1 - eps + xp.sqrt(4.0 * k1 * k1 + eps * eps)  # §5 X*
    elif method == "eq18":
        X = 4.0 * k1 - eps  # Eq 18
    else:
        X = 4.0 * k1  # Allen
    if xp is np:
        X = np.where(X > 0.0, X, np.nan)
    elif not X > 0.0:
        return None
    return xp.log(X) / beta  # §5, Eq 18


def coasting_log_envelope(x: np.ndarray, k1: float, k2: float, k3: float):
    """ln of the WKB envelope of Eq 10 and its Liouville Ω²: (ln E, Q) at x = e^{−Y} (§7).

    E = exp(k1 x) Q^{−1/4}, Q = (k1 + k2) x + (k3 − k1²) x² (the normal form of §3), up to a
    constant factor; ln E is NaN where Q <= 0 (no oscillation there). Valid where
    z = 2√(k1+k2)·√x ≫ 1 (it fails near the ascent critical altitude). x: array, > 0;
    k1, k2, k3: floats. No validation: callers guarantee finite, physical inputs.
    """
    Q = ((k3 - k1 * k1) * x + (k1 + k2)) * x  # §3 normal form, §7
    if float(Q.min()) > 0.0:
        return k1 * x - 0.25 * np.log(Q), Q  # §7
    lnE = np.full(x.shape, np.nan)
    ok = Q > 0.0
    lnE[ok] = k1 * x[ok] - 0.25 * np.log(Q[ok])  # §7
    return lnE, Q


# ---------------------------------------------------------------------- Eqs 19-31 (§6)
def constant_acceleration_parameters(k: VehicleConstants, V0: float, rho0: float, A: float):
    """(b0, c0, e0, λ0, η0) of the u-form of Eq 19 (Eqs 24-27) on floats.

    V0: m/s (> 0); rho0: kg/m^3 (> 0); A: m/s^2 (!= 0). b0, c0, e0 dimensionless; λ0 and η0
    None when c0 <= b0²/4 (no Coulomb solution). No validation: callers guarantee finite,
    physical inputs.
    """
    s, L = k.sigma, k.L
    K_b = k.CL_alpha + k.CD - s * (k.Cm_alphadot + k.Cm_q)  # bracket of Eqs 25, 31
    K_e = k.CL_alpha + k.CD - s * k.Cm_q  # bracket of e0
    mu0 = mu(k, rho0)
    g = mu0 * V0**2 / (A * L)
    b0 = g * K_b  # Eq 25
    c0 = (
        mu0 * V0**4 / (A * L) ** 2 * (-s * k.Cm_alpha - mu0 * s * k.Cm_q * (k.CL_alpha + k.CD))
    )  # Eq 26
    e0 = g * K_e  # e0 of §6
    lam2 = lambda0_squared(b0, c0)  # Eq 24
    if lam2 <= 0.0:
        return b0, c0, e0, None, None
    lambda0 = math.sqrt(lam2)  # Eq 24
    eta0 = (b0 - e0) / (8.0 * lambda0)  # Eq 27
    return b0, c0, e0, lambda0, eta0


def lambda0_squared(b0: float, c0: float) -> float:
    """λ0² = ¼(c0 − b0²/4) (Eq 24), dimensionless, on floats.

    <= 0 when the motion is overdamped or statically unstable (no λ0, no Coulomb solution).
    No validation: callers guarantee finite, physical inputs.
    """
    return 0.25 * (c0 - 0.25 * b0 * b0)  # Eq 24


def constant_velocity_coefficients(k: VehicleConstants, V0, rho0):
    """(b1, c1) of Eq 4 at constant speed and density, thrust = drag (Eq 31): 1/s, 1/s^2.

    Floats or arrays. V0: m/s (> 0); rho0: kg/m^3 (> 0).
    No validation: callers guarantee finite, physical inputs.
    """
    s, L = k.sigma, k.L
    K_b = k.CL_alpha + k.CD - s * (k.Cm_alphadot + k.Cm_q)
    mu0 = mu(k, rho0)
    b1 = (mu0 * V0 / L) * K_b  # Eq 31
    c1 = (V0 / L) ** 2 * mu0 * (-s * k.Cm_alpha - mu0 * s * k.Cm_q * (k.CL_alpha + k.CD))  # Eq 31
    return b1, c1


def log_envelope_constant_velocity(t, b1: float):
    """ln |α|/α0 = −b1 t/2 at constant speed (Eq 30); floats or arrays.

    t: time since the disturbance, s; b1: 1/s (Eq 31). No validation: callers guarantee
    finite, physical inputs.
    """
    return -0.5 * b1 * t  # Eq 30


def log_envelope_constant_acceleration(u, b0: float):
    """ln of the damping factor |α|/α0 = u^{−1} exp{−(u² − 1) b0/4} (Eq 29); floats or arrays.

    u: V/V0 (> 0); b0: Eq 25. Also the common factor of Eqs 23 and 28. No validation: callers
    guarantee finite, physical inputs.
    """
    ln_u = np.log(u) if isinstance(u, np.ndarray) else math.log(u)
    return -ln_u - (u * u - 1.0) * (0.25 * b0)  # Eq 29


def coulomb_amplitude_wkb(eta0: float, p: np.ndarray) -> np.ndarray:
    """Coulomb amplitude A(p) = √(F0² + G0²) ≈ (1 − 2η0/p)^{−1/4} (§6, Liouville/WKB).

    NaN where 1 − 2η0/p <= 0 (the classically forbidden region p < 2η0). eta0: Sommerfeld
    parameter (Eq 27); p: array, > 0 (p = λ0u², Eq 24). Dimensionless. No validation: callers
    guarantee finite, physical inputs.
    """
    q = 1.0 - 2.0 * eta0 / p  # §6
    out = np.full(p.shape, np.nan)
    ok = q > 0.0
    out[ok] = q[ok] ** -0.25  # §6, A ≈ (1 − 2η0/p)^{−1/4}
    return out


# ---------------------------------------------------------------------- §5, §7, §8
def sonin_indicator(b, c, c_dot):
    """Sonin-Pólya indicator ċ + 2bc of α̈ + bα̇ + cα = 0 (§5), 1/s^3; floats or arrays.

    < 0 (with c > 0): the relative maxima of |α| grow. b: 1/s; c: 1/s^2; c_dot: 1/s^3.
    No validation: callers guarantee finite, physical inputs.
    """
    return c_dot + 2.0 * b * c  # §5


def envelope_rate(b, c, c_dot):
    """WKB decay rate r = b/2 + ċ/(4c) = (ċ + 2bc)/(4c) of the envelope (§8), 1/s.

    Floats or arrays; c > 0 (not checked). b: 1/s; c: 1/s^2; c_dot: 1/s^3.
    No validation: callers guarantee finite, physical inputs.
    """
    return sonin_indicator(b, c, c_dot) / (4.0 * c)  # §8


def liouville_omega2(b, c, b_dot):
    """Liouville Ω² = c − b²/4 − ḃ/2 of α̈ + bα̇ + cα = 0 (§7), 1/s^2; floats or arrays.

    b: 1/s, a float or an array of the result's shape (in-place arithmetic on b²); c: 1/s^2;
    b_dot: db/dt, 1/s^2. No validation: callers guarantee finite, physical inputs.
    """
    om2 = b * b
    om2 *= -0.25
    om2 += c
    om2 -= 0.5 * b_dot  # §7 Liouville
    return om2


def wkb_log_envelope(
    t: np.ndarray, b: np.ndarray, omega2: np.ndarray, dt: float | None = None
) -> np.ndarray:
    """ln of the WKB envelope |α|/α0 = (Ω²(t0)/Ω²)^{1/4} exp(−½∫b dt) (§7), 0 at t[0].

    Ω² is c (simple form) or :func:`liouville_omega2` (Liouville form), > 0 everywhere.
    Cumulative trapezoid over ``t`` (1-D, strictly monotonic; s or any other variable);
    ``dt``: its uniform step, if it is uniform. b: 1/s, same length as t. Arrays.
    No validation: callers guarantee finite, physical inputs.
    """
    # (ufuncs with their out array, np.add.accumulate for np.cumsum: the same sums, cheaper)
    out = np.log(omega2)
    np.multiply(out, -0.25, out)
    np.add(out, 0.25 * math.log(omega2.item(0)), out)  # ¼ ln(Ω²(t0)/Ω²)  §7
    trap = np.add(b[1:], b[:-1])
    if dt is None:
        np.multiply(trap, np.diff(t), trap)
        np.add.accumulate(trap, out=trap)
        np.multiply(trap, -0.25, trap)
    else:
        np.add.accumulate(trap, out=trap)
        np.multiply(trap, -0.25 * dt, trap)
    tail = out[1:]
    np.add(tail, trap, tail)  # − ½∫b dt (trapezoid)  §7
    return out


# ---------------------------------------------------------------------- atmosphere (§0)
def log_density_from_pressure_temperature(ln_p, T_degC):
    """ln ρ = ln p − ln(R T) of dry air (ideal gas, R = R_AIR), ln of kg/m^3; floats or arrays.

    ln_p: ln of the static pressure in Pa; T_degC: static temperature, degrees Celsius
    (> −273.15). No validation: callers guarantee finite, physical inputs.
    """
    xp = np if isinstance(T_degC, np.ndarray) else math
    return ln_p - xp.log(R_AIR * (T_degC + 273.15))  # ρ = p/(R T)
