"""Helpers for the sim tests: Eq 4 integrated along a simulated flight (the test vehicles are in
``test/vehicles.py``)."""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from pitchstab_ros.physics.coefficients import b_coefficient, c_coefficient
from pitchstab_ros.sim.dynamics import FlightModel, InitialState, Trajectory, simulate


def linear_alpha_along(
    model: FlightModel, path: Trajectory, alpha0: float, alpha_dot0: float, t: np.ndarray
) -> np.ndarray:
    """α(t) from Eq 4, α'' + b α' + c α = 0, with b, c from the physics core (Eqs 5-6) along
    ``path`` (V, ρ, T and their rates from the simulation), integrated with DOP853.

    ``path`` is integrated together with α (the state of Eqs 1-3 plus [α_lin, α̇_lin]), so no
    interpolation enters the coefficients.
    """
    veh = model.vehicle
    s0 = path.state(0.0)

    def rhs(tt: float, z: np.ndarray) -> np.ndarray:
        st = z[:5]
        r = model.rates(tt, st)
        V, _th, _al, _q, _y = st
        T = float(r["T"])
        b = b_coefficient(veh, V, float(r["rho"]), T)
        c = c_coefficient(
            veh, V, float(r["rho"]), T, float(r["V_dot"]), float(r["rho_dot"]), float(r["T_dot"])
        )
        return np.r_[model.rhs(tt, st), z[6], -b * z[6] - c * z[5]]

    sol = solve_ivp(
        rhs,
        (float(t[0]), float(t[-1])),
        np.r_[s0, alpha0, alpha_dot0],
        method="DOP853",
        rtol=1e-11,
        atol=np.r_[1e-7, 1e-13, 1e-14, 1e-13, 1e-6, 1e-15, 1e-14],
        t_eval=t,
    )
    assert sol.success, sol.message
    return sol.y[5]


def nominal_and_perturbed(
    model: FlightModel, V0: float, y0: float, gamma0: float, alpha0: float, duration: float
) -> tuple[Trajectory, Trajectory]:
    """The straight nominal path (α = q = 0) and the disturbed flight (α(0) = alpha0, q0 = 0)."""
    nominal = simulate(model, InitialState(V0, y0, gamma0, 0.0, q0=0.0), duration, rtol=1e-11)
    flight = simulate(model, InitialState(V0, y0, gamma0, alpha0, q0=0.0), duration, rtol=1e-11)
    return nominal, flight
