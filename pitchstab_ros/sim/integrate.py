"""Integrate Eqs (1)-(3) in time: DOP853 segments split at kicks and thrust-table times, and the
terminal events that stop a flight (ground, low speed, large α, the atmosphere's top)."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence

import numpy as np
from scipy.integrate import OdeSolution, solve_ivp

from .equations import FlightModel
from .state import FloatArray, InitialState, PitchKick, SimulationError, require_positive
from .trajectory import Trajectory

DEFAULT_ATOL = (1e-6, 1e-13, 1e-13, 1e-12, 1e-5)  # V m/s, θ rad, α rad, q rad/s, y m

Event = Callable[[float, FloatArray], float]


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
    require_positive("duration", duration, "s")
    if not (0.0 < rtol < 1e-3):
        raise SimulationError(f"rtol must be in (0, 1e-3), got {rtol!r}")
    atol_arr = np.asarray(DEFAULT_ATOL if atol is None else atol, dtype=float)
    if atol_arr.shape != (5,):
        raise SimulationError(f"atol must have 5 entries (V, theta, alpha, q, y), got {atol!r}")
    kick_list = _checked_kicks(kicks, duration)
    edges = _segment_edges(model, kick_list, duration)
    if max_alpha is not None:
        require_positive("max_alpha", max_alpha, "rad")
    y_lo, y_hi = _altitude_limits(model, stop_altitude)
    events = _stop_events(min_speed, y_lo, y_hi, max_alpha)
    s = model.initial_vector(initial)
    if not (y_lo <= initial.altitude0 <= y_hi):
        raise SimulationError(
            f"altitude0 {initial.altitude0!r} m is outside [{y_lo:g}, {y_hi:g}] m (the "
            "atmosphere model's range, above the stop altitude)"
        )
    if s[0] <= min_speed:
        raise SimulationError(f"V0 {s[0]!r} m/s is below min_speed {min_speed!r} m/s")
    solver = {"rtol": rtol, "atol": atol_arr, "max_step": max_step}
    return _integrate(model, initial, s, edges, kick_list, events, float(duration), solver)


def _integrate(
    model: FlightModel,
    initial: InitialState,
    s: FloatArray,
    edges: list[float],
    kicks: list[PitchKick],
    events: dict[str, Event],
    duration: float,
    solver: dict,
) -> Trajectory:
    """DOP853 from edge to edge (kicks applied at each start) until the end or an event."""
    segments: list[OdeSolution] = []
    starts: list[float] = []
    t_end, reason, nfev = duration, "duration", 0
    for t0, t1 in itertools.pairwise(edges):
        s = _kicked(s, kicks, t0)
        sol = solve_ivp(
            model.rhs,
            (t0, t1),
            s,
            method="DOP853",
            dense_output=True,
            events=list(events.values()),
            **solver,
        )
        nfev += sol.nfev
        _check_segment(sol)
        segments.append(sol.sol)
        starts.append(t0)
        s = sol.y[:, -1]
        if sol.status == 1:  # a terminal event
            t_end = float(sol.t[-1])
            reason = next(r for r, te in zip(events, sol.t_events, strict=True) if te.size)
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


def _checked_kicks(kicks: Sequence[PitchKick], duration: float) -> list[PitchKick]:
    """The kicks sorted by time; each must fall inside (0, duration) with a finite delta_q."""
    kick_list = sorted(kicks, key=lambda k: k.time)
    for k in kick_list:
        if not (0.0 < k.time < duration) or not math.isfinite(k.delta_q):
            raise SimulationError(
                f"pitch kick at {k.time!r} s with delta_q {k.delta_q!r} rad/s: the time must be "
                f"inside (0, {duration:g}) s and delta_q finite"
            )
    return kick_list


def _segment_edges(model: FlightModel, kicks: list[PitchKick], duration: float) -> list[float]:
    """0, every kick time and thrust-table time inside (0, duration), and duration (s)."""
    cuts = sorted(
        {float(b) for b in model.thrust_law.breakpoints() if 0.0 < b < duration}
        | {k.time for k in kicks}
    )
    return [0.0, *cuts, float(duration)]


def _altitude_limits(model: FlightModel, stop_altitude: float | None) -> tuple[float, float]:
    """The altitudes (m) where the flight stops: the atmosphere's range, raised to the stop."""
    y_lo, y_hi = model.atmosphere.altitude_range
    if stop_altitude is not None:
        y_lo = max(y_lo, stop_altitude)
    return y_lo, y_hi


def _stop_events(
    min_speed: float, y_lo: float, y_hi: float, max_alpha: float | None
) -> dict[str, Event]:
    """Terminal events, each crossing zero downwards, keyed by the stop reason they give."""
    alpha_max = math.inf if max_alpha is None else max_alpha
    events: dict[str, Event] = {
        "low_speed": lambda t, s: s[0] - min_speed,
        "altitude": lambda t, s: s[4] - y_lo,
        "atmosphere_top": lambda t, s: y_hi - s[4],
        "alpha_limit": lambda t, s: alpha_max - abs(s[2]),
    }
    for fn in events.values():
        fn.terminal = True  # type: ignore[attr-defined]
        fn.direction = -1  # type: ignore[attr-defined]
    return events


def _kicked(s: FloatArray, kicks: list[PitchKick], t0: float) -> FloatArray:
    """The state at the start ``t0`` (s) of a segment after the kicks at that time."""
    for k in kicks:
        if k.time == t0:
            s = s.copy()
            s[3] += k.delta_q  # impulse in q
    return s


def _check_segment(sol) -> None:
    """Raise SimulationError when solve_ivp failed or ended on a non-finite state."""
    if sol.status < 0:
        raise SimulationError(f"integration failed at t = {sol.t[-1]:g} s: {sol.message}")
    if not np.all(np.isfinite(sol.y[:, -1])):
        raise SimulationError(f"integration diverged (non-finite state) near t = {sol.t[-1]:g} s")
