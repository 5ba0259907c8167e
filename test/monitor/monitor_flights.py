"""Synthetic telemetry of flights whose answer the physics core knows (for the monitor tests/bench).

Straight-path point-mass flights in an exponential atmosphere, integrated with solve_ivp DOP853
(rtol 1e-11): m V' = -D - m g sin(gamma0) + T, y' = V sin(gamma0), rho = rho0 exp(-beta y). With
g = 0 (the default) this is exactly the paper's coasting model (§3). Each flight also carries the
true rates (V', rho', T') so the core's b, c can be evaluated on the exact inputs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from pitchstab_ros import physics
from pitchstab_ros.monitor import Sample, Signal, config_from_parameters, load_params_files

REPO = Path(__file__).resolve().parents[2]
VEHICLES = REPO / "config" / "vehicles"
RHO0 = 1.225
BETA = 1.0 / 7000.0


def vehicle_params(name: str) -> dict:
    """The flat parameters of config/vehicles/<name>.yaml."""
    return load_params_files([VEHICLES / f"{name}.yaml"])


@dataclass
class Flight:
    """Sampled truth: times (s) and the exact state and rates."""

    t: np.ndarray
    V: np.ndarray
    y: np.ndarray
    rho: np.ndarray
    T: np.ndarray
    V_dot: np.ndarray
    rho_dot: np.ndarray
    T_dot: np.ndarray
    gamma0: float
    rho0: float
    beta: float

    def at(self, t: float) -> dict[str, float]:
        """Truth at time t (must be a sample time of the truth grid)."""
        i = int(np.argmin(np.abs(self.t - t)))
        if abs(self.t[i] - t) > 1e-9:
            raise ValueError(f"no truth sample at t={t}")
        return {
            k: float(getattr(self, k)[i])
            for k in ("V", "y", "rho", "T", "V_dot", "rho_dot", "T_dot")
        }


def straight_flight(
    vehicle: physics.Vehicle,
    V0: float,
    y0: float,
    gamma0: float,
    t_end: float,
    dt: float = 0.002,
    thrust: float = 0.0,
    g: float = 0.0,
    rho0: float = RHO0,
    beta: float = BETA,
) -> Flight:
    """Coasting (thrust = 0) or constant-thrust flight along a straight path at gamma0 (rad)."""
    m, S, CD = vehicle.mass, vehicle.reference_area, vehicle.CD
    sg = math.sin(gamma0)

    def rhs(_t, s):
        V, y = s
        rho = rho0 * math.exp(-beta * y)
        return [(-0.5 * rho * V * V * S * CD + thrust) / m - g * sg, V * sg]

    t = np.round(np.arange(0.0, t_end + 0.5 * dt, dt), 9)
    sol = solve_ivp(rhs, (0.0, t[-1]), [V0, y0], method="DOP853", rtol=1e-11, atol=1e-9, t_eval=t)
    V, y = sol.y
    rho = rho0 * np.exp(-beta * y)
    V_dot = (-0.5 * rho * V * V * S * CD + thrust) / m - g * sg
    rho_dot = -beta * V * sg * rho
    T = np.full_like(V, thrust)
    return Flight(t, V, y, rho, T, V_dot, rho_dot, np.zeros_like(V), gamma0, rho0, beta)


def constant_acceleration_flight(
    vehicle: physics.Vehicle,
    V0: float,
    A: float,
    y0: float,
    t_end: float,
    dt: float = 0.002,
    rho0: float = RHO0,
    beta: float = BETA,
) -> Flight:
    """Level flight, V = V0 + A t exactly, constant density, thrust from Eq 8."""
    t = np.round(np.arange(0.0, t_end + 0.5 * dt, dt), 9)
    V = V0 + A * t
    rho_c = rho0 * math.exp(-beta * y0)
    rho = np.full_like(t, rho_c)
    T = physics.level_flight_thrust(vehicle, V, rho, A)
    mu0 = rho_c * vehicle.reference_area * vehicle.reference_length / (2 * vehicle.mass)
    T_dot = 2.0 * vehicle.mass * mu0 * vehicle.CD * V * A / vehicle.reference_length
    return Flight(
        t,
        V,
        np.full_like(t, y0),
        rho,
        T,
        np.full_like(t, A),
        np.zeros_like(t),
        T_dot,
        0.0,
        rho0,
        beta,
    )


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
