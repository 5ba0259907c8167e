"""The nonlinear longitudinal equations (1)-(3) with gravity: the simulator's right-hand side.

.. math::
    m\\dot V = −½ρV^2SC_D − W\\sinθ + T\\cosα                                      (1)
    mV\\dotθ = ½ρV^2SC_{Lα}α − W\\cosθ + T\\sinα                                   (2)
    I\\dot q = ½ρV^2SL[C_{mα}α + (L/V)C_{mα̇}α̇ + (L/V)C_{mq}q],  α̇ = q − \\dotθ    (3)
    \\dot y = V\\sinθ

γ̇ = θ̇ comes explicitly from (2), so α̇ = q − γ̇ is known before (3) is evaluated: no implicit
solve is needed. The equations are written once, in :func:`eqs_1_to_3`; :class:`FlightModel`
evaluates them on floats for the integrator and on arrays for the sampled trajectory.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import ModuleType

import numpy as np
from numpy.typing import ArrayLike

from pitchstab_ros.physics.vehicle import Vehicle

from .atmospheres import Atmosphere, ExponentialAtmosphere
from .state import G0, FlightState, FloatArray, InitialState
from .thrust import ConstantThrust, Thrust


def eqs_1_to_3(veh: Vehicle, g: float, V, theta, alpha, q, rho, T, xp: ModuleType = math):
    """d/dt of [V, θ, α, q, y] from Eqs (1)-(3) and ẏ = V sin θ; floats (``xp=math``) or arrays
    (``xp=np``).

    V: m/s (> 0); theta, alpha: rad; q: rad/s; rho: kg/m^3; T: thrust along the zero-lift axis,
    N; g: m/s^2. Returns (V̇ m/s^2, θ̇ rad/s, α̇ rad/s, q̇ rad/s^2, ẏ m/s).
    """
    m, S, L, I = veh.mass, veh.reference_area, veh.reference_length, veh.pitch_inertia
    qbar_S = 0.5 * rho * V * V * S
    W = m * g
    V_dot = (-qbar_S * veh.CD - W * xp.sin(theta) + T * xp.cos(alpha)) / m  # Eq 1
    theta_dot = (qbar_S * veh.CL_alpha * alpha - W * xp.cos(theta) + T * xp.sin(alpha)) / (
        m * V
    )  # Eq 2
    alpha_dot = q - theta_dot  # q = α̇ + γ̇
    q_dot = (
        qbar_S
        * L
        * (veh.Cm_alpha * alpha + (L / V) * veh.Cm_alphadot * alpha_dot + (L / V) * veh.Cm_q * q)
        / I
    )  # Eq 3
    return V_dot, theta_dot, alpha_dot, q_dot, V * xp.sin(theta)


@dataclass(frozen=True)
class FlightModel:
    """Vehicle + atmosphere + thrust + gravity: the right-hand side of Eqs (1)-(3).

    ``gravity=False`` sets g = 0 (the paper's linear theory neglects it); ``g`` is the
    (constant) gravitational acceleration in m/s^2 otherwise.
    """

    vehicle: Vehicle
    atmosphere: Atmosphere = field(default_factory=ExponentialAtmosphere)
    thrust_law: Thrust = field(default_factory=ConstantThrust)
    gravity: bool = True
    g: float = G0

    @property
    def g_eff(self) -> float:
        """The g used, m/s^2 (0 with gravity off)."""
        return self.g if self.gravity else 0.0

    def rates(self, t: ArrayLike, state: ArrayLike) -> dict[str, FloatArray]:
        """All time derivatives and forces at (t, state); vectorised over the last axis.

        Returns a dict with ``rho, T, V_dot, theta_dot, alpha_dot, q_dot, y_dot, rho_dot, T_dot``.
        """
        veh, g = self.vehicle, self.g_eff
        t = np.asarray(t, dtype=float)
        V, theta, alpha, q, y = np.asarray(state, dtype=float)
        rho = self.atmosphere.density(y)
        T = self.thrust_law.thrust(FlightState(t=t, V=V, theta=theta, rho=rho), veh, g)
        V_dot, theta_dot, alpha_dot, q_dot, y_dot = eqs_1_to_3(
            veh, g, V, theta, alpha, q, rho, T, np
        )
        rho_dot = self.atmosphere.density_gradient(y) * y_dot
        fs = FlightState(
            t=t, V=V, theta=theta, rho=rho, V_dot=V_dot, theta_dot=theta_dot, rho_dot=rho_dot
        )
        T_dot = self.thrust_law.thrust_rate(fs, veh, g)
        return {
            "rho": rho,
            "T": T,
            "V_dot": V_dot,
            "theta_dot": theta_dot,
            "alpha_dot": alpha_dot,
            "q_dot": q_dot,
            "y_dot": y_dot,
            "rho_dot": rho_dot,
            "T_dot": T_dot,
        }

    def rhs(self, t: float, s: FloatArray) -> FloatArray:
        """d/dt [V, θ, α, q, y] (the solve_ivp right-hand side; scalar t, state of shape (5,))."""
        veh, g = self.vehicle, self.g_eff
        V, theta, alpha, q, y = s
        rho = float(self.atmosphere.density(y))
        fs = FlightState(t=np.float64(t), V=V, theta=theta, rho=np.float64(rho))
        T = float(self.thrust_law.thrust(fs, veh, g))
        return np.array(eqs_1_to_3(veh, g, V, theta, alpha, q, rho, T))

    def initial_vector(self, init: InitialState) -> FloatArray:
        """The state vector at t = 0; resolves ``alpha_dot0`` into q0 through Eq 2."""
        q0 = 0.0 if init.q0 is None else init.q0
        s = np.array([init.V0, init.gamma0, init.alpha0, q0, init.altitude0])
        if init.alpha_dot0 is not None:
            theta_dot = float(self.rates(0.0, s)["theta_dot"])
            s[3] = init.alpha_dot0 + theta_dot  # q = α̇ + γ̇
        return s
