"""The nonlinear longitudinal equations (1)-(3) of EQUATIONS.md, with gravity, integrated in time.

State ``[V, theta, alpha, q, y]``: speed (m/s), total flight-path angle theta = γ0 + γ (rad,
positive up), angle of attack α (rad), pitch rate q = α̇ + γ̇ (rad/s), altitude y (m).

.. math::
    m\\dot V = −½ρV^2SC_D − W\\sinθ + T\\cosα                                      (1)
    mV\\dotθ = ½ρV^2SC_{Lα}α − W\\cosθ + T\\sinα                                   (2)
    I\\dot q = ½ρV^2SL[C_{mα}α + (L/V)C_{mα̇}α̇ + (L/V)C_{mq}q],  α̇ = q − \\dotθ    (3)
    \\dot y = V\\sinθ

γ̇ = θ̇ comes explicitly from (2), so α̇ = q − γ̇ is known before (3) is evaluated: no implicit
solve is needed. With ``gravity=False`` (g = 0) a trajectory started at α = q = 0 stays on the
straight path of the linear theory (Eqs 4-31), which is how the tests compare the two.

Pure numpy/scipy: no ROS here. Times are seconds from the start of the flight.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import OdeSolution, solve_ivp

from pitchstab_ros.physics.atmosphere import (
    Y_MAX_STANDARD,
    Y_MIN_STANDARD,
    standard_atmosphere,
)
from pitchstab_ros.physics.vehicle import Vehicle

FloatArray = NDArray[np.float64]

G0 = 9.80665  # standard gravity, m/s^2
STATE_NAMES = ("V", "theta", "alpha", "q", "y")


class SimulationError(ValueError):
    """A simulation input is out of range, or the integration failed."""


# --------------------------------------------------------------------------------------------
# Atmosphere
# --------------------------------------------------------------------------------------------


class Atmosphere(Protocol):
    """Density ρ(y) (kg/m^3) and its gradient dρ/dy (kg/m^4), vectorised over altitude y (m),
    valid over ``altitude_range`` (m; the integration stops at its ends).
    """

    altitude_range: tuple[float, float]

    def density(self, y: ArrayLike) -> FloatArray: ...

    def density_gradient(self, y: ArrayLike) -> FloatArray: ...


@dataclass(frozen=True)
class ExponentialAtmosphere:
    """ρ = ρ0 exp(−β y) (EQUATIONS §0); ``rho0`` kg/m^3 at y = 0, ``beta`` 1/m (1/scale height).

    ``beta = 0`` is a uniform atmosphere (ρ = ρ0 at every altitude), for exact comparisons with
    the constant-density forms of the theory (Eqs 19-31).
    """

    rho0: float = 1.225
    beta: float = 1.0 / 7000.0
    altitude_range: tuple[float, float] = (-math.inf, math.inf)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rho0) and self.rho0 > 0.0):
            raise SimulationError(f"rho0 must be > 0 kg/m^3, got {self.rho0!r}")
        if not (math.isfinite(self.beta) and self.beta >= 0.0):
            raise SimulationError(
                f"beta must be >= 0 1/m, got {self.beta!r}; give 1/scale height (0: uniform)"
            )

    def density(self, y: ArrayLike) -> FloatArray:
        # = physics.exponential_density (which validates every call: too slow for the
        # integrator's inner loop; test_dynamics checks the two agree), and allows beta = 0.
        return self.rho0 * np.exp(-self.beta * np.asarray(y, dtype=float))

    def density_gradient(self, y: ArrayLike) -> FloatArray:
        return -self.beta * self.density(y)


@dataclass(frozen=True)
class StandardAtmosphere:
    """The physics core's U.S. Standard Atmosphere 1976 ρ(y), valid over ``altitude_range`` (m);
    the gradient is a central difference over ±``step`` m.
    """

    step: float = 1.0
    altitude_range: tuple[float, float] = (Y_MIN_STANDARD + 1.0, Y_MAX_STANDARD - 1.0)

    def density(self, y: ArrayLike) -> FloatArray:
        # Clipped to the table's range: the integrator tries steps past the range end before
        # its terminal event stops the flight exactly there.
        y = np.clip(np.asarray(y, dtype=float), Y_MIN_STANDARD, Y_MAX_STANDARD)
        return np.asarray(standard_atmosphere(y)[2], dtype=float)

    def density_gradient(self, y: ArrayLike) -> FloatArray:
        y = np.asarray(y, dtype=float)
        h = self.step
        return (self.density(y + h) - self.density(y - h)) / (2.0 * h)


# --------------------------------------------------------------------------------------------
# Thrust laws. Each is vectorised and gives T and dT/dt along the trajectory.
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FlightState:
    """What a thrust law may look at: time and state, with the rates when known (SI, arrays)."""

    t: FloatArray
    V: FloatArray
    theta: FloatArray
    rho: FloatArray
    V_dot: FloatArray | None = None
    theta_dot: FloatArray | None = None
    rho_dot: FloatArray | None = None


class Thrust(Protocol):
    """A thrust law: T (N) along the zero-lift axis, and dT/dt (N/s)."""

    def thrust(self, s: FlightState, vehicle: Vehicle, g: float) -> FloatArray: ...

    def thrust_rate(self, s: FlightState, vehicle: Vehicle, g: float) -> FloatArray: ...

    def breakpoints(self) -> Sequence[float]: ...


@dataclass(frozen=True)
class ConstantThrust:
    """T = constant (N); ``ConstantThrust(0.0)`` is coasting flight."""

    T: float = 0.0

    def thrust(self, s: FlightState, vehicle: Vehicle, g: float) -> FloatArray:
        return np.full_like(np.asarray(s.V, dtype=float), self.T)

    def thrust_rate(self, s: FlightState, vehicle: Vehicle, g: float) -> FloatArray:
        return np.zeros_like(np.asarray(s.V, dtype=float))

    def breakpoints(self) -> Sequence[float]:
        return ()


@dataclass(frozen=True)
class ThrustSchedule:
    """Piecewise-linear T(t) through the table (``times`` s increasing, ``values`` N).

    Held at the first value before the first time and at the last value after the last time.
    The integrator restarts at every table time, so the kinks cost no accuracy.
    """

    times: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self) -> None:
        t = np.asarray(self.times, dtype=float)
        v = np.asarray(self.values, dtype=float)
        if t.ndim != 1 or t.size < 1 or t.shape != v.shape:
            raise SimulationError(
                f"thrust schedule needs equally long time and thrust lists, got {t.size} and "
                f"{v.size} entries"
            )
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
            raise SimulationError("thrust schedule entries must be finite numbers")
        if np.any(np.diff(t) <= 0.0):
            raise SimulationError(
                f"thrust schedule times must increase strictly, got {list(self.times)}"
            )

    def thrust(self, s: FlightState, vehicle: Vehicle, g: float) -> FloatArray:
        return np.interp(s.t, self.times, self.values)

    def thrust_rate(self, s: FlightState, vehicle: Vehicle, g: float) -> FloatArray:
        t = np.asarray(s.t, dtype=float)
        times = np.asarray(self.times)
        if times.size < 2:
            return np.zeros_like(t)
        slopes = np.diff(self.values) / np.diff(times)
        i = np.searchsorted(times, t, side="right") - 1
        inside = (i >= 0) & (i < slopes.size)
        return np.where(inside, slopes[np.clip(i, 0, slopes.size - 1)], 0.0)

    def breakpoints(self) -> Sequence[float]:
        return self.times


@dataclass(frozen=True)
class ConstantAccelerationThrust:
    """Eq 8 with the local density: T = m A + ½ρV²S C_D (= m(A + μC_D V²/L)).

    With ``gravity_compensation`` the weight component along the path is added,
    T += m g sin θ, so that V̇ = A (up to the cos α − 1 of Eq 1, second order in α) even when the
    path climbs or dives.
    """

    A: float
    gravity_compensation: bool = False

    def thrust(self, s: FlightState, vehicle: Vehicle, g: float) -> FloatArray:
        V, rho = np.asarray(s.V, dtype=float), np.asarray(s.rho, dtype=float)
        T = vehicle.mass * self.A + 0.5 * rho * V**2 * vehicle.reference_area * vehicle.CD  # Eq 8
        if self.gravity_compensation:
            T = T + vehicle.mass * g * np.sin(s.theta)
        return T

    def thrust_rate(self, s: FlightState, vehicle: Vehicle, g: float) -> FloatArray:
        if s.V_dot is None or s.rho_dot is None or s.theta_dot is None:
            raise SimulationError("the Eq 8 thrust rate needs V_dot, rho_dot and theta_dot")
        V, rho = np.asarray(s.V, dtype=float), np.asarray(s.rho, dtype=float)
        S, CD = vehicle.reference_area, vehicle.CD
        T_dot = 0.5 * S * CD * (s.rho_dot * V**2 + 2.0 * rho * V * s.V_dot)
        if self.gravity_compensation:
            T_dot = T_dot + vehicle.mass * g * np.cos(s.theta) * s.theta_dot
        return T_dot

    def breakpoints(self) -> Sequence[float]:
        return ()


# --------------------------------------------------------------------------------------------
# Initial state, disturbances, the equations
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PitchKick:
    """An impulsive pitching moment at ``time`` (s): q jumps by ``delta_q`` (rad/s)."""

    time: float
    delta_q: float


@dataclass(frozen=True)
class InitialState:
    """Initial speed ``V0`` (m/s), ``altitude0`` (m), flight-path angle ``gamma0`` (rad, up > 0),
    angle of attack ``alpha0`` (rad) and pitch rate ``q0`` (rad/s).

    Give ``alpha_dot0`` (rad/s) instead of ``q0`` to set α̇(0); then q0 = α̇0 + γ̇(0) with γ̇(0)
    from Eq 2 (``alpha_dot0=0`` is the initial condition of Eqs 23, 28 and 30).
    """

    V0: float
    altitude0: float
    gamma0: float
    alpha0: float = 0.0
    q0: float | None = None
    alpha_dot0: float | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.V0) and self.V0 > 0.0):
            raise SimulationError(f"V0 must be > 0 m/s, got {self.V0!r}")
        for name in ("altitude0", "gamma0", "alpha0"):
            if not math.isfinite(getattr(self, name)):
                raise SimulationError(f"{name} must be finite, got {getattr(self, name)!r}")
        if abs(self.gamma0) > math.pi / 2:
            raise SimulationError(
                f"gamma0 must be within ±pi/2 rad, got {self.gamma0!r}; give it in radians"
            )
        if self.q0 is not None and self.alpha_dot0 is not None:
            raise SimulationError("give q0 or alpha_dot0, not both")
        for name in ("q0", "alpha_dot0"):
            v = getattr(self, name)
            if v is not None and not math.isfinite(v):
                raise SimulationError(f"{name} must be finite, got {v!r}")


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
        veh = self.vehicle
        t = np.asarray(t, dtype=float)
        V, theta, alpha, q, y = np.asarray(state, dtype=float)
        m, S, L, I = veh.mass, veh.reference_area, veh.reference_length, veh.pitch_inertia
        g = self.g_eff
        rho = self.atmosphere.density(y)
        y_dot = V * np.sin(theta)
        rho_dot = self.atmosphere.density_gradient(y) * y_dot
        fs = FlightState(t=t, V=V, theta=theta, rho=rho)
        T = self.thrust_law.thrust(fs, veh, g)
        qbar_S = 0.5 * rho * V**2 * S
        W = m * g
        V_dot = (-qbar_S * veh.CD - W * np.sin(theta) + T * np.cos(alpha)) / m  # Eq 1
        theta_dot = (qbar_S * veh.CL_alpha * alpha - W * np.cos(theta) + T * np.sin(alpha)) / (
            m * V
        )  # Eq 2
        alpha_dot = q - theta_dot  # q = α̇ + γ̇
        q_dot = (
            qbar_S
            * L
            * (
                veh.Cm_alpha * alpha
                + (L / V) * veh.Cm_alphadot * alpha_dot
                + (L / V) * veh.Cm_q * q
            )
            / I
        )  # Eq 3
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
        veh = self.vehicle
        V, theta, alpha, q, y = s
        m, S, L, I = veh.mass, veh.reference_area, veh.reference_length, veh.pitch_inertia
        g = self.g_eff
        rho = float(self.atmosphere.density(y))
        T = float(
            self.thrust_law.thrust(
                FlightState(t=np.float64(t), V=V, theta=theta, rho=np.float64(rho)), veh, g
            )
        )
        qbar_S = 0.5 * rho * V * V * S
        W = m * g
        V_dot = (-qbar_S * veh.CD - W * math.sin(theta) + T * math.cos(alpha)) / m  # Eq 1
        theta_dot = (qbar_S * veh.CL_alpha * alpha - W * math.cos(theta) + T * math.sin(alpha)) / (
            m * V
        )  # Eq 2
        alpha_dot = q - theta_dot
        q_dot = (
            qbar_S
            * L
            * (
                veh.Cm_alpha * alpha
                + (L / V) * veh.Cm_alphadot * alpha_dot
                + (L / V) * veh.Cm_q * q
            )
            / I
        )  # Eq 3
        return np.array([V_dot, theta_dot, alpha_dot, q_dot, V * math.sin(theta)])

    def initial_vector(self, init: InitialState) -> FloatArray:
        """The state vector at t = 0; resolves ``alpha_dot0`` into q0 through Eq 2."""
        theta0 = init.gamma0
        q0 = 0.0 if init.q0 is None else init.q0
        s = np.array([init.V0, theta0, init.alpha0, q0, init.altitude0])
        if init.alpha_dot0 is not None:
            theta_dot = float(self.rates(0.0, s)["theta_dot"])
            s[3] = init.alpha_dot0 + theta_dot  # q = α̇ + γ̇
        return s


# --------------------------------------------------------------------------------------------
# Trajectory
# --------------------------------------------------------------------------------------------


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


def simulate(
    model: FlightModel,
    initial: InitialState,
    duration: float,
    kicks: Sequence[PitchKick] = (),
    rtol: float = 1e-9,
    atol: Sequence[float] | None = None,
    min_speed: float = 1.0,
    stop_altitude: float | None = 0.0,
    max_step: float = math.inf,
    max_alpha: float | None = None,
) -> Trajectory:
    """Integrate Eqs (1)-(3) from ``initial`` for ``duration`` seconds (DOP853, dense output).

    Parameters
    ----------
    model : FlightModel
        Vehicle, atmosphere, thrust law, gravity.
    initial : InitialState
        State at t = 0.
    duration : float
        Flight time to integrate, s (> 0).
    kicks : sequence of PitchKick
        Impulses in q at set times (s, within (0, duration)).
    rtol : float
        Relative tolerance of DOP853.
    atol : sequence of 5 floats, optional
        Absolute tolerances of [V m/s, θ rad, α rad, q rad/s, y m]; by default
        [1e-6, 1e-13, 1e-13, 1e-12, 1e-5].
    min_speed : float
        Stop when V falls below this, m/s (the equations divide by V).
    stop_altitude : float or None
        Stop when the altitude falls below this, m (None: never).
    max_step : float
        Largest step, s.
    max_alpha : float or None
        Stop when |α| exceeds this, rad (None: never): the constant derivatives of Eqs (1)-(3)
        mean nothing at large angles (a statically unstable body diverges without bound).

    Returns
    -------
    Trajectory
        Dense over [0, t_end]; ``t_end < duration`` when an event stopped it.
    """
    if not (math.isfinite(duration) and duration > 0.0):
        raise SimulationError(f"duration must be > 0 s, got {duration!r}")
    if not (0.0 < rtol < 1e-3):
        raise SimulationError(f"rtol must be in (0, 1e-3), got {rtol!r}")
    atol_arr = np.asarray([1e-6, 1e-13, 1e-13, 1e-12, 1e-5] if atol is None else atol, dtype=float)
    if atol_arr.shape != (5,):
        raise SimulationError(f"atol must have 5 entries (V, theta, alpha, q, y), got {atol!r}")
    kick_list = sorted(kicks, key=lambda k: k.time)
    for k in kick_list:
        if not (0.0 < k.time < duration) or not math.isfinite(k.delta_q):
            raise SimulationError(
                f"pitch kick at {k.time!r} s with delta_q {k.delta_q!r} rad/s: the time must be "
                f"inside (0, {duration:g}) s and delta_q finite"
            )
    cuts = sorted(
        {float(b) for b in model.thrust_law.breakpoints() if 0.0 < b < duration}
        | {k.time for k in kick_list}
    )
    edges = [0.0, *cuts, float(duration)]

    if max_alpha is not None and not (math.isfinite(max_alpha) and max_alpha > 0.0):
        raise SimulationError(f"max_alpha must be > 0 rad, got {max_alpha!r}")
    y_lo, y_hi = model.atmosphere.altitude_range
    if stop_altitude is not None:
        y_lo = max(y_lo, stop_altitude)
    # Terminal events, each crossing zero downwards: the reason is the name.
    limits = {
        "low_speed": lambda t, s: s[0] - min_speed,
        "altitude": lambda t, s: s[4] - y_lo,
        "atmosphere_top": lambda t, s: y_hi - s[4],
        "alpha_limit": lambda t, s: (math.inf if max_alpha is None else max_alpha) - abs(s[2]),
    }
    events = []
    for fn in limits.values():
        fn.terminal = True  # type: ignore[attr-defined]
        fn.direction = -1  # type: ignore[attr-defined]
        events.append(fn)
    reasons = tuple(limits)

    s = model.initial_vector(initial)
    if not (y_lo <= initial.altitude0 <= y_hi):
        raise SimulationError(
            f"altitude0 {initial.altitude0!r} m is outside [{y_lo:g}, {y_hi:g}] m (the "
            "atmosphere model's range, above the stop altitude)"
        )
    if s[0] <= min_speed:
        raise SimulationError(f"V0 {s[0]!r} m/s is below min_speed {min_speed!r} m/s")
    segments: list[OdeSolution] = []
    starts: list[float] = []
    t_end, reason, nfev = float(duration), "duration", 0
    for t0, t1 in itertools.pairwise(edges):
        for k in kick_list:
            if k.time == t0:
                s = s.copy()
                s[3] += k.delta_q  # impulse in q
        sol = solve_ivp(
            model.rhs,
            (t0, t1),
            s,
            method="DOP853",
            rtol=rtol,
            atol=atol_arr,
            dense_output=True,
            events=events,
            max_step=max_step,
        )
        nfev += sol.nfev
        if sol.status < 0:
            raise SimulationError(f"integration failed at t = {sol.t[-1]:g} s: {sol.message}")
        if not np.all(np.isfinite(sol.y[:, -1])):
            raise SimulationError(
                f"integration diverged (non-finite state) near t = {sol.t[-1]:g} s"
            )
        segments.append(sol.sol)
        starts.append(t0)
        s = sol.y[:, -1]
        if sol.status == 1:  # a terminal event
            t_end = float(sol.t[-1])
            reason = next(r for r, te in zip(reasons, sol.t_events, strict=True) if te.size)
            break
    return Trajectory(
        model=model,
        initial=initial,
        segments=segments,
        starts=np.asarray(starts),
        t_end=t_end,
        stop_reason=reason,
        n_rhs=nfev,
    )
