"""Synthetic telemetry of flights whose answer the physics core knows (for the monitor tests/bench).

The flights are the tests' shared straight-path generator (``test/flights.py``); here: sampling
them as the monitor's inputs, and Eq 4 integrated along them.
"""

from __future__ import annotations

import math

import numpy as np
from flights import BETA, RHO0, constant_acceleration_flight, straight_flight
from flights import SampledFlight as Flight
from scipy.integrate import solve_ivp
from vehicles import vehicle_params

from pitchstab_ros import physics
from pitchstab_ros.monitor import Sample, Signal, config_from_parameters

__all__ = [
    "BETA",
    "RATES",
    "RHO0",
    "Flight",
    "Sample",
    "Signal",
    "config_for",
    "constant_acceleration_flight",
    "integrate_alpha",
    "peaks",
    "pressure_temperature_samples",
    "samples",
    "straight_flight",
    "vehicle_params",
]

RATES = {"velocity": 50.0, "altitude": 50.0, "density": 50.0, "thrust": 50.0}


def samples(
    flight: Flight,
    rates: dict[str, float] | None = None,
    noise: dict[str, float] | None = None,
    seed: int = 0,
    offsets: dict[str, float] | None = None,
    signals: tuple[str, ...] = ("velocity", "altitude", "density", "thrust"),
    rel_noise: dict[str, float] | None = None,
) -> list[Sample]:
    """Samples of each signal at its rate (Hz), with white noise (std, SI; ``rel_noise``: std
    relative to the value), merged by stamp.

    Stamps are on the truth grid (dt) so every sample is exact at its stamp. ``offsets`` (s)
    shift a signal's sampling phase to make the inputs out of step.
    """
    rates = {**RATES, **(rates or {})}
    noise = noise or {}
    offsets = offsets or {}
    rng = np.random.default_rng(seed)
    dt = flight.t[1] - flight.t[0]
    values = {"velocity": flight.V, "altitude": flight.y, "density": flight.rho, "thrust": flight.T}
    out: list[tuple[float, int, Sample]] = []
    for j, name in enumerate(signals):
        step = max(1, round(1.0 / (rates[name] * dt)))
        first = round(offsets.get(name, 0.0) / dt)
        idx = np.arange(first, flight.t.size, step)
        x = values[name][idx] + noise.get(name, 0.0) * rng.standard_normal(idx.size)
        if rel_noise and name in rel_noise:
            x = x * (1.0 + rel_noise[name] * rng.standard_normal(idx.size))
        for i, v in zip(idx.tolist(), x.tolist(), strict=True):
            out.append((float(flight.t[i]), j, Sample(float(flight.t[i]), Signal(name), float(v))))
    out.sort(key=lambda e: (e[0], e[1]))
    return [e[2] for e in out]


def config_for(vehicle_name: str, **overrides):
    """MonitorConfig for a shipped vehicle with flat overrides ('forecast.rate_hz': 10.0, ...)."""
    params = vehicle_params(vehicle_name)
    params.update(overrides)
    return config_from_parameters(params)


def integrate_alpha(
    vehicle: physics.Vehicle,
    t0: float,
    V0: float,
    y0: float,
    gamma0: float,
    duration: float,
    thrust: float = 0.0,
    g: float = 0.0,
    rho0: float = RHO0,
    beta: float = BETA,
    A: float | None = None,
    alpha0: float = 1.0,
    n: int = 20001,
):
    """Eq 4 along the true straight-path trajectory, from alpha(t0) = alpha0, alpha' = 0.

    The state [V, y, alpha, alpha'] is integrated together (DOP853, rtol 1e-11), with b and c
    from the physics core (Eqs 5-6) on the instantaneous V, rho, T and their rates. ``A``: level
    flight at constant acceleration with the Eq 8 thrust (then rho is constant). Returns (t, alpha)
    on ``n`` points.
    """
    m, S, CD = vehicle.mass, vehicle.reference_area, vehicle.CD
    sg = math.sin(gamma0)

    def rhs(_t, s):
        V, y, a, ad = s
        rho = rho0 * math.exp(-beta * y)
        if A is None:
            T, Td = thrust, 0.0
            Vd = (-0.5 * rho * V * V * S * CD + T) / m - g * sg
            yd = V * sg
        else:
            Vd, yd = A, 0.0
            T = float(physics.level_flight_thrust(vehicle, V, rho, A))
            mu = rho * S * vehicle.reference_length / (2 * m)
            Td = 2.0 * m * mu * CD * V * A / vehicle.reference_length
        rd = -beta * yd * rho
        b = physics.b_coefficient(vehicle, V, rho, T)
        c = physics.c_coefficient(vehicle, V, rho, T, Vd, rd, Td)
        return [Vd, yd, ad, -b * ad - c * a]

    t = np.linspace(t0, t0 + duration, n)
    sol = solve_ivp(
        rhs, (t0, t0 + duration), [V0, y0, alpha0, 0.0], method="DOP853", rtol=1e-11,
        atol=1e-12, t_eval=t,
    )  # fmt: skip
    return sol.t, sol.y[2]


def peaks(t: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Relative maxima of |a| (one per half cycle), refined by a parabola through 3 points."""
    x = np.abs(a)
    i = np.flatnonzero((x[1:-1] > x[:-2]) & (x[1:-1] >= x[2:])) + 1
    y0, y1, y2 = x[i - 1], x[i], x[i + 1]
    den = y0 - 2 * y1 + y2
    d = np.where(den != 0, 0.5 * (y0 - y2) / np.where(den == 0, 1, den), 0.0)
    dt = t[1] - t[0]
    return t[i] + d * dt, y1 - 0.25 * (y0 - y2) * d


# A light, well damped vehicle (parameters of config_from_parameters).
LIGHT_DAMPED = {
    "vehicle.mass": 100.0,
    "vehicle.pitch_inertia": 40.0,
    "vehicle.reference_area": 0.0314,
    "vehicle.reference_length": 2.0,
    "vehicle.CL_alpha": 10.0,
    "vehicle.CD": 0.3,
    "vehicle.Cm_alpha": -4.0,
    "vehicle.Cm_alphadot": -0.2,
    "vehicle.Cm_q": -0.5,
}


def pressure_temperature_samples(flight: Flight, every: int = 10) -> list[Sample]:
    """Static pressure (Pa) and temperature (deg C) of the standard atmosphere along the flight,
    at every ``every``-th point of its truth grid (for atmosphere.source pressure_temperature)."""
    Tk, p, _rho = physics.standard_atmosphere(flight.y)
    out: list[Sample] = []
    for i in range(0, flight.t.size, every):
        out += [
            Sample(float(flight.t[i]), Signal.PRESSURE, float(p[i])),
            Sample(float(flight.t[i]), Signal.TEMPERATURE, float(Tk[i] - 273.15)),
        ]
    return out
