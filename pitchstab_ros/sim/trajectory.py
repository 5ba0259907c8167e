"""A simulated flight: the dense solution of Eqs (1)-(3), and its samples with forces and rates."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.integrate import OdeSolution

from .equations import FlightModel
from .state import FloatArray, InitialState, SimulationError


@dataclass(frozen=True)
class TrajectorySamples:
    """The trajectory at the times ``t`` (s): state, forces and rates as arrays (SI).

    ``gamma`` is the perturbation θ − γ0 of the flight-path angle; ``theta`` the total angle.
    """

    t: FloatArray
    V: FloatArray
    theta: FloatArray
    gamma: FloatArray
    alpha: FloatArray
    q: FloatArray
    altitude: FloatArray
    rho: FloatArray
    T: FloatArray
    V_dot: FloatArray
    theta_dot: FloatArray
    alpha_dot: FloatArray
    q_dot: FloatArray
    rho_dot: FloatArray
    T_dot: FloatArray


@dataclass
class Trajectory:
    """A dense solution of Eqs (1)-(3), piecewise over integration segments (split at kicks and
    thrust-table times). Right-continuous at a kick. ``t_end`` (s) is where it stopped;
    ``stop_reason`` says why: ``duration``, ``altitude`` (the stop altitude, by default the
    ground), ``low_speed``, ``alpha_limit`` or ``atmosphere_top``.
    """

    model: FlightModel
    initial: InitialState
    segments: list[OdeSolution]
    starts: FloatArray
    t_end: float
    stop_reason: str
    n_rhs: int = 0

    def state(self, t: ArrayLike) -> FloatArray:
        """State [V, θ, α, q, y] at the times ``t`` (s, within [0, t_end]); shape (5, n) or (5,)."""
        tt = np.asarray(t, dtype=float)
        flat = np.atleast_1d(tt)
        lo, hi = 0.0, self.t_end
        tol = 1e-9 * max(1.0, hi)
        if flat.size and (np.min(flat) < lo - tol or np.max(flat) > hi + tol):
            raise SimulationError(
                f"time outside the trajectory [0, {hi:g}] s: {flat.min():g}..{flat.max():g}"
            )
        flat = np.clip(flat, lo, hi)
        idx = np.clip(
            np.searchsorted(self.starts, flat, side="right") - 1, 0, len(self.segments) - 1
        )
        out = np.empty((5, flat.size))
        for k in np.unique(idx):
            sel = idx == k
            out[:, sel] = self.segments[k](flat[sel]).reshape(5, -1)
        return out[:, 0] if tt.ndim == 0 else out

    def sample(self, t: ArrayLike) -> TrajectorySamples:
        """State, forces and rates at the times ``t`` (s)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        s = self.state(t)
        r = self.model.rates(t, s)
        return TrajectorySamples(
            t=t,
            V=s[0],
            theta=s[1],
            gamma=s[1] - self.initial.gamma0,
            alpha=s[2],
            q=s[3],
            altitude=s[4],
            rho=r["rho"],
            T=np.broadcast_to(r["T"], t.shape).copy(),
            V_dot=r["V_dot"],
            theta_dot=r["theta_dot"],
            alpha_dot=r["alpha_dot"],
            q_dot=r["q_dot"],
            rho_dot=r["rho_dot"],
            T_dot=np.broadcast_to(r["T_dot"], t.shape).copy(),
        )

    def alpha(self, t: ArrayLike) -> FloatArray:
        """Angle of attack α (rad) at ``t`` (s)."""
        return self.state(t)[2]

    def altitude(self, t: ArrayLike) -> FloatArray:
        """Altitude y (m) at ``t`` (s)."""
        return self.state(t)[4]

    def velocity(self, t: ArrayLike) -> FloatArray:
        """Speed V (m/s) at ``t`` (s)."""
        return self.state(t)[0]
