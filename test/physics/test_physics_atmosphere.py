"""Atmosphere: US Standard Atmosphere 1976 published values, the exponential fit, ρ from p and T."""

import math

import numpy as np
import pytest

from pitchstab_ros.physics import (
    R_AIR,
    density_from_pressure_temperature,
    exponential_density,
    fit_exponential_atmosphere,
    standard_atmosphere,
)

# U.S. Standard Atmosphere, 1976 (NOAA-S/T 76-1562, NASA-TM-X-74335), Table I, geometric
# altitude: kinetic temperature K, pressure Pa, density kg/m^3 (five significant figures).
US1976_TABLE_I = [
    (0.0, 288.150, 1.01325e5, 1.2250),
    (1000.0, 281.651, 8.9876e4, 1.1117),
    (5000.0, 255.676, 5.4048e4, 7.3643e-1),
    (11000.0, 216.774, 2.2700e4, 3.6480e-1),
    (20000.0, 216.650, 5.5293e3, 8.8910e-2),
    (32000.0, 228.490, 8.8906e2, 1.3555e-2),
    (50000.0, 270.650, 7.9779e1, 1.0269e-3),
    (80000.0, 198.639, 1.0524e0, 1.8458e-5),
    (86000.0, 186.87, 3.7338e-1, 6.958e-6),
]


@pytest.mark.parametrize(("z", "T", "p", "rho"), US1976_TABLE_I)
def test_us1976_published_values(z, T, p, rho):
    Tg, pg, rg = standard_atmosphere(z)
    assert Tg == pytest.approx(T, rel=2e-5)
    assert pg == pytest.approx(p, rel=1e-4)
    assert rg == pytest.approx(rho, rel=1e-4)


def test_standard_atmosphere_vectorised_and_consistent():
    z = np.linspace(-5000.0, 86000.0, 1001)
    T, p, rho = standard_atmosphere(z)
    assert np.all(np.diff(p) < 0) and np.all(np.diff(rho) < 0)
    # ideal gas with the molecular-scale temperature: equal to T within M/M0 >= 0.99957
    assert np.all(np.abs(p / (R_AIR * rho * T) - 1.0) < 5e-4)
    assert isinstance(standard_atmosphere(100.0)[2], float)
    with pytest.raises(ValueError, match="86000"):
        standard_atmosphere(90000.0)


def test_exponential_density():
    assert exponential_density(7000.0, 1.225, 1 / 7000) == pytest.approx(1.225 / math.e)
    out = exponential_density(np.array([0.0, 14000.0]), 1.225, 1 / 7000)
    assert out[1] == pytest.approx(1.225 * math.exp(-2))


def test_fit_recovers_parameters_with_noise_and_outliers():
    rng = np.random.default_rng(7)
    y = np.linspace(20000.0, 30000.0, 200)
    rho = 1.3 * np.exp(-y / 6800.0) * np.exp(rng.normal(0.0, 0.003, y.size))
    rho[::17] *= 3.0  # 12 gross outliers (sensor glitches)
    rho0, beta = fit_exponential_atmosphere(y, rho)
    assert beta == pytest.approx(1 / 6800.0, rel=5e-3)
    assert rho0 == pytest.approx(1.3, rel=5e-2)
    # a plain least-squares fit is visibly biased by the outliers: the rejection matters
    slope = np.polyfit(y, np.log(rho), 1)[0]
    assert abs(-slope * 6800.0 - 1.0) > abs(beta * 6800.0 - 1.0)


def test_fit_on_standard_atmosphere_gives_local_scale_height():
    y = np.linspace(9000.0, 11000.0, 50)
    _, _, rho = standard_atmosphere(y)
    rho0, beta = fit_exponential_atmosphere(y, rho)
    # density scale height of a layer with lapse rate dT/dz: 1/beta = T / (g0/R + dT/dz)
    H = 223.252 / (9.80665 / 287.05287 - 0.0065)  # about 8.07 km at 10 km
    assert 1.0 / beta == pytest.approx(H, rel=5e-3)
    assert exponential_density(10000.0, rho0, beta) == pytest.approx(
        standard_atmosphere(10000.0)[2], rel=2e-3
    )


def test_fit_degenerate_cases():
    with pytest.raises(ValueError, match="span"):
        fit_exponential_atmosphere([1000.0, 1010.0, 1020.0], [1.1, 1.099, 1.098])
    with pytest.raises(ValueError, match="at least 3"):
        fit_exponential_atmosphere([1000.0, 5000.0], [1.1, 0.7])
    with pytest.raises(ValueError, match="does not decrease"):
        fit_exponential_atmosphere([0.0, 1000.0, 2000.0], [1.0, 1.1, 1.2])
    with pytest.raises(ValueError, match="rho must be > 0"):
        fit_exponential_atmosphere([0.0, 1000.0, 2000.0], [1.0, 0.0, 0.8])


def test_density_from_pressure_temperature():
    # sea level ISA: 101325 Pa, 15 degC -> 1.2250 kg/m^3
    assert density_from_pressure_temperature(101325.0, 15.0) == pytest.approx(1.2250, rel=1e-4)
    with pytest.raises(ValueError, match="Celsius"):
        density_from_pressure_temperature(101325.0, -300.0)
