"""Atmosphere: exponential model and its robust fit, density from p and T, US Standard 1976.

The standard atmosphere is written here in numpy (U.S. Standard Atmosphere, 1976, NOAA-S/T
76-1562, Part 1: the seven layers of linear molecular-scale temperature in geopotential
altitude up to 84.852 km, with the kinetic temperature below 86 km geometric corrected by the
molecular-weight ratio of its Table 8). Why not a library: ``ambiance`` (ICAO 1993) stops at
81 km and ``fluids.ATMOSPHERE_1976`` is scalar-only (about 30x slower on 1000 altitudes); this
agrees with both to 2e-6 in density below 80 km at the speed of ``ambiance`` on arrays.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from . import _checks, kernels
from .kernels import R_AIR  # J/(kg K) = R*/M0 of US 1976 (8.31432 / 0.0289644)

__all__ = [
    "G0",
    "R_AIR",
    "R_EARTH",
    "Y_MAX_STANDARD",
    "Y_MIN_STANDARD",
    "density_from_pressure_temperature",
    "exponential_density",
    "fit_exponential_atmosphere",
    "standard_atmosphere",
]

G0 = 9.80665  # m/s^2
R_EARTH = 6356766.0  # m, US 1976 effective radius for geopotential altitude
_GMR = G0 / R_AIR  # K/m (US 1976: g0 M0 / R*)

# US 1976 Table 4: base geopotential altitude H_b (m), molecular-scale temperature T_M,b (K),
# lapse rate L_M,b (K/m)
_H_B = np.array([0.0, 11000.0, 20000.0, 32000.0, 47000.0, 51000.0, 71000.0, 84852.0])
_L_B = np.array([-0.0065, 0.0, 0.001, 0.0028, 0.0, -0.0028, -0.002])
_T_B = np.empty(_H_B.size)
_P_B = np.empty(_H_B.size)
_T_B[0], _P_B[0] = 288.15, 101325.0
for _i in range(_L_B.size):
    _dh = _H_B[_i + 1] - _H_B[_i]
    _T_B[_i + 1] = _T_B[_i] + _L_B[_i] * _dh
    if _L_B[_i] == 0.0:
        _P_B[_i + 1] = _P_B[_i] * math.exp(-_GMR * _dh / _T_B[_i])
    else:
        _P_B[_i + 1] = _P_B[_i] * (_T_B[_i] / _T_B[_i + 1]) ** (_GMR / _L_B[_i])

# US 1976 Table 8: molecular weight ratio M/M0 from 80 to 86 km geometric (kinetic T = T_M M/M0)
_Z_M = np.arange(80000.0, 86001.0, 500.0)
_M_RATIO = np.array(
    [
        1.000000,
        0.999996,
        0.999989,
        0.999971,
        0.999941,
        0.999909,
        0.999870,
        0.999829,
        0.999786,
        0.999741,
        0.999694,
        0.999641,
        0.999579,
    ]
)

Y_MIN_STANDARD = -5000.0
Y_MAX_STANDARD = 86000.0


def standard_atmosphere(y: ArrayLike):
    """U.S. Standard Atmosphere 1976 (= ISA below 32 km) at geometric altitude y.

    Parameters
    ----------
    y : array_like
        Geometric altitude above mean sea level, m, within [-5000, 86000].

    Returns
    -------
    T : float or ndarray
        Kinetic temperature, K.
    p : float or ndarray
        Pressure, Pa.
    rho : float or ndarray
        Density, kg/m^3.
    """
    z = _checks.finite("y", y, "m")
    if np.any((z < Y_MIN_STANDARD) | (z > Y_MAX_STANDARD)):
        bad = z[(z < Y_MIN_STANDARD) | (z > Y_MAX_STANDARD)].reshape(-1)[0]
        raise ValueError(
            f"y must be within [{Y_MIN_STANDARD}, {Y_MAX_STANDARD}] m for the standard "
            f"atmosphere, got {bad!r}; fit an exponential atmosphere to measured density instead"
        )
    H = R_EARTH * z / (R_EARTH + z)  # geopotential altitude
    i = np.clip(np.searchsorted(_H_B, H, side="right") - 1, 0, _L_B.size - 1)
    Lb, Tb, Pb, Hb = _L_B[i], _T_B[i], _P_B[i], _H_B[i]
    TM = Tb + Lb * (H - Hb)
    iso = Lb == 0.0
    safe_L = np.where(iso, 1.0, Lb)
    p = np.where(
        iso,
        Pb * np.exp(-_GMR * (H - Hb) / Tb),
        Pb * (Tb / TM) ** (_GMR / safe_L),
    )
    rho = p / (R_AIR * TM)
    T = TM * np.interp(z, _Z_M, _M_RATIO, left=1.0, right=_M_RATIO[-1])
    return _checks.out(T), _checks.out(p), _checks.out(rho)


def exponential_density(y: ArrayLike, rho0: ArrayLike, beta: ArrayLike):
    """ρ = ρ0 e^{−βy} (§0), kg/m^3.

    Parameters
    ----------
    y : array_like
        Altitude, m.
    rho0 : array_like
        Density at y = 0, kg/m^3 (> 0).
    beta : array_like
        Inverse scale height, 1/m (> 0).
    """
    y = _checks.finite("y", y, "m")
    rho0 = _checks.density("rho0", rho0)
    beta = _checks.positive("beta", beta, "1/m", "fit beta to the measured density")
    return _checks.out(rho0 * np.exp(-beta * y))


def density_from_pressure_temperature(p_Pa: ArrayLike, T_degC: ArrayLike):
    """ρ = p/(R T) for dry air, R = 287.05287 J/(kg K), kg/m^3.

    Parameters
    ----------
    p_Pa : array_like
        Static pressure, Pa (> 0).
    T_degC : array_like
        Static temperature, degrees Celsius (> −273.15), as sensor_msgs/Temperature carries it.
    """
    p = _checks.positive("p_Pa", p_Pa, "Pa", "check the static pressure source")
    T_degC = _checks.finite("T_degC", T_degC, "degC")
    if np.any(T_degC + 273.15 <= 0.0):
        bad = T_degC[T_degC + 273.15 <= 0.0].reshape(-1)[0]
        raise ValueError(
            f"T_degC must be > -273.15 degC, got {bad!r}; the temperature is in Celsius, not K"
        )
    ln_rho = kernels.log_density_from_pressure_temperature(np.log(p), T_degC)
    return _checks.out(np.exp(ln_rho))


def fit_exponential_atmosphere(
    y: ArrayLike,
    rho: ArrayLike,
    weights: ArrayLike | None = None,
    min_span: float = 200.0,
    reject: float = 3.5,
    max_iter: int = 10,
    floor: float = 0.01,
):
    """Robust fit of (ρ0, β) in ρ = ρ0 e^{−βy} to (altitude, density) samples.

    Weighted linear least squares of ln ρ = ln ρ0 − βy; samples whose log residual exceeds
    ``reject`` robust standard deviations (1.4826 × median absolute deviation) are rejected and
    the fit repeated until the inlier set stops changing. Residuals below ``floor`` (in ln ρ,
    i.e. 1 % by default) are never rejected, so the curvature of a real atmosphere over a long
    span does not thin the data.

    Parameters
    ----------
    y : array_like
        Altitudes, m (1-D, at least 3 samples).
    rho : array_like
        Densities at ``y``, kg/m^3 (> 0).
    weights : array_like, optional
        Non-negative weight of each sample in the log fit (1/variance of ln ρ); default 1.
    min_span : float
        Least altitude span of the inliers, m (default 200).
    reject : float
        Outlier threshold in robust standard deviations (default 3.5).
    max_iter : int
        Most reweighting rounds (default 10).
    floor : float
        Log residual that is never an outlier (default 0.01).

    Returns
    -------
    rho0 : float
        Density at y = 0, kg/m^3.
    beta : float
        Inverse scale height, 1/m.

    Raises
    ------
    ValueError
        Too few samples, altitude span below ``min_span``, non-positive density, or a fit in
        which density does not decrease with altitude (β <= 0).
    """
    y = _checks.finite("y", y, "m")
    rho = _checks.density("rho", rho)
    if y.ndim != 1 or y.shape != rho.shape:
        raise ValueError(f"y and rho must be 1-D of equal length, got {y.shape} and {rho.shape}")
    if y.size < 3:
        raise ValueError(f"need at least 3 (altitude, density) samples to fit, got {y.size}")
    w = np.ones_like(y) if weights is None else _checks.nonnegative("weights", weights)
    w = np.broadcast_to(w, y.shape)
    min_span = _checks.scalar("min_span", min_span, "m")
    _checks.positive("reject", reject)
    floor = _checks.scalar("floor", floor)
    logr = np.log(rho)
    inl = w > 0.0
    for _ in range(max(1, int(max_iter))):
        if np.count_nonzero(inl) < 3:
            raise ValueError("fewer than 3 samples left after outlier rejection; data too noisy")
        span = float(np.ptp(y[inl]))
        if span < min_span:
            raise ValueError(
                f"altitude span {span:.1f} m is too small to fit beta (need >= {min_span} m); "
                "climb or descend further, or keep the previous fit"
            )
        ww = w[inl]
        ym = float(np.sum(ww * y[inl]) / np.sum(ww))
        dy = y[inl] - ym
        lm = float(np.sum(ww * logr[inl]) / np.sum(ww))
        slope = float(np.sum(ww * dy * (logr[inl] - lm)) / np.sum(ww * dy * dy))
        resid = logr - (lm + slope * (y - ym))
        med = float(np.median(resid[inl]))
        scale = 1.4826 * float(np.median(np.abs(resid[inl] - med)))
        new = (w > 0.0) & (np.abs(resid - med) <= max(reject * scale, floor))
        if np.array_equal(new, inl):
            break
        inl = new
    beta = -slope
    if not beta > 0.0:
        raise ValueError(
            f"fitted beta = {beta!r} 1/m: density does not decrease with altitude in these "
            "samples; check the density source"
        )
    rho0 = math.exp(lm + beta * ym)
    if not math.isfinite(rho0):
        raise ValueError("fitted rho0 overflows; the samples are too far above y = 0")
    return float(rho0), float(beta)
