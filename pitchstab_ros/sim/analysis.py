"""What a simulated flight did, and what the paper's theory says about it (for bags/README.md).

Two kinds of numbers, kept apart:

- **truth**, from the nonlinear α(t): where the envelope of |α| turned from shrinking to
  growing, where α crossed zero for the last time, the largest |α|;
- **theory**, from the physics core: the critical altitudes of Eqs 17/18 for the scenario's
  initial flight-path angle and exponential atmosphere, and, along the true state (V, ρ, T
  and their rates from the simulation, i.e. perfect measurements), the coefficients b, c of
  Eq 4, the Sonin-Pólya indicator ċ + 2bc (< 0: the envelope grows now) and the effective
  damping ratio r/√c. These are what a monitor fed perfect data would see.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from pitchstab_ros.monitor.truth import cycle_envelope, envelope_turn_index, last_zero_crossing
from pitchstab_ros.physics import kernels
from pitchstab_ros.physics.coasting import allen_basis, coasting_constants
from pitchstab_ros.physics.coefficients import b_coefficient, c_coefficient
from pitchstab_ros.physics.critical import critical_altitude_ascent, critical_altitude_descent
from pitchstab_ros.physics.vehicle import Vehicle

from .atmospheres import ExponentialAtmosphere
from .scenario import Scenario
from .trajectory import Trajectory, TrajectorySamples

NAN = math.nan


@dataclass(frozen=True)
class FlightSummary:
    """Key facts of one simulated flight (SI; NaN where a fact does not apply)."""

    name: str
    t_end: float
    stop_reason: str
    altitude_start: float
    altitude_end: float
    V_start: float
    V_end: float
    # theory, Eqs 17/18 at the scenario's gamma0 (exponential atmosphere only)
    critical_altitude_descent: float
    critical_altitude_ascent: float
    # where the flight meets the forecast made with its present path angle θ(t) (what a
    # monitor estimating γ0 from ẏ/V predicts as it gets there), m
    critical_altitude_met: float
    # first time the flight is within ``warn_time_s`` of that altitude at its present climb or
    # sink rate (the monitor's "critical altitude ahead" WARN with perfect data)
    warn_t: float
    warn_altitude: float
    k1: float
    k2: float
    k3: float
    # truth
    envelope_turn_t: float
    envelope_turn_altitude: float
    envelope_turn_growth: float  # largest |α| peak after the turn / the peak at the turn
    last_zero_t: float
    last_zero_altitude: float
    alpha_max: float
    # theory along the true state
    sonin_negative_t: float
    sonin_negative_altitude: float
    sonin_positive_again_t: float  # first sustained return to ċ + 2bc > 0 after going negative
    sonin_positive_again_altitude: float
    c_nonpositive_t: float
    pitch_frequency_min: float  # √c / 2π over the flight where c > 0, Hz
    pitch_frequency_max: float
    min_effective_damping_ratio: float
    min_effective_damping_ratio_t: float


def _num(x: object) -> float:
    return NAN if x is None else float(x)  # type: ignore[arg-type]


def _first_sustained(t: np.ndarray, mask: np.ndarray, hold: float) -> float:
    """First time from which ``mask`` holds for at least ``hold`` seconds (NaN if never)."""
    if not np.any(mask):
        return NAN
    edges = np.flatnonzero(np.diff(np.r_[False, mask, False].astype(int)))
    for lo, hi in zip(edges[::2], edges[1::2], strict=True):
        if t[hi - 1] - t[lo] >= hold:
            return float(t[lo])
    return NAN


def summarize(
    scenario: Scenario, traj: Trajectory, rate_hz: float = 200.0, warn_time_s: float = 30.0
) -> FlightSummary:
    """Truth and theory facts of ``traj`` (flown from ``scenario``), sampled at ``rate_hz``;
    ``warn_time_s`` (s) is the monitor's ``warnings.warn_time_s`` (default 30 s).
    """
    t = np.arange(0.0, traj.t_end, 1.0 / rate_hz)
    s = traj.sample(t)
    critical = _critical_altitudes(scenario)
    return FlightSummary(
        name=scenario.name,
        t_end=traj.t_end,
        stop_reason=traj.stop_reason,
        altitude_start=float(s.altitude[0]),
        altitude_end=float(traj.altitude(traj.t_end)),
        V_start=float(s.V[0]),
        V_end=float(traj.velocity(traj.t_end)),
        **critical,
        **_critical_met(scenario, t, s, critical, rate_hz, warn_time_s),
        **_truth_facts(traj, t, s),
        **_theory_facts(scenario.vehicle, traj, t, s),
    )


_CRITICAL_KEYS = ("critical_altitude_descent", "critical_altitude_ascent")


def _critical_altitudes(scenario: Scenario) -> dict[str, float]:
    """Theory: the critical altitudes (m) for the initial path angle and k1, k2, k3 (exponential
    atmosphere only; NaN otherwise)."""
    yd = ya = k1 = k2 = k3 = NAN
    atm = scenario.model.atmosphere
    g0 = scenario.initial.gamma0
    if isinstance(atm, ExponentialAtmosphere) and atm.beta > 0.0 and abs(math.sin(g0)) > 1e-6:
        consts = coasting_constants(scenario.vehicle, atm.rho0, atm.beta, g0)
        k1, k2, k3, _d0 = (float(x) for x in consts)
        if g0 < 0.0:
            yd = _num(critical_altitude_descent(k1, k2, k3, atm.beta))
        else:
            ya = _num(critical_altitude_ascent(k1, k2, atm.beta))
    return {
        "critical_altitude_descent": yd,
        "critical_altitude_ascent": ya,
        "k1": k1,
        "k2": k2,
        "k3": k3,
    }


def _critical_met(
    scenario: Scenario,
    t: np.ndarray,
    s: TrajectorySamples,
    critical: dict[str, float],
    rate_hz: float,
    warn_time_s: float,
) -> dict[str, float]:
    """Where y(t) first reaches y*(θ(t)), the critical altitude for the present path angle, and
    where it first comes within ``warn_time_s`` of it (NaN where never)."""
    y_met = warn_t = warn_y = NAN
    if not any(math.isfinite(critical[k]) for k in _CRITICAL_KEYS):
        return {"critical_altitude_met": y_met, "warn_t": warn_t, "warn_altitude": warn_y}
    atm = scenario.model.atmosphere
    th = np.clip(s.theta, -0.5 * math.pi, 0.5 * math.pi)
    ok = np.abs(np.sin(th)) > 1e-6
    y_star = np.full_like(th, NAN)
    for j in np.flatnonzero(ok)[:: max(1, int(rate_hz / 20))]:  # 20 Hz is plenty
        kk = coasting_constants(scenario.vehicle, atm.rho0, atm.beta, float(th[j]))
        f = critical_altitude_descent if th[j] < 0 else critical_altitude_ascent
        args = kk[:3] if th[j] < 0 else kk[:2]
        y_star[j] = _num(f(*args, atm.beta))
    have = np.isfinite(y_star)
    gap = s.altitude[have] - y_star[have]
    cross = np.flatnonzero(np.sign(gap[1:]) != np.sign(gap[:-1]))
    if cross.size:
        y_met = float(s.altitude[have][cross[0] + 1])
    y_dot = s.V * np.sin(s.theta)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_to = (y_star - s.altitude) / y_dot  # > 0 while it is still ahead
    near = have & (t_to >= 0.0) & (t_to < warn_time_s)
    if np.any(near):
        j = int(np.argmax(near))
        warn_t, warn_y = float(t[j]), float(s.altitude[j])
    return {"critical_altitude_met": y_met, "warn_t": warn_t, "warn_altitude": warn_y}


def _truth_facts(traj: Trajectory, t: np.ndarray, s: TrajectorySamples) -> dict[str, float]:
    """Truth: envelope turn, last zero crossing, largest |α|. The amplitude of each cycle is the
    mean of two successive half-cycle peaks, so a slow offset of α (the path bending under
    gravity) does not make the peak sequence zig-zag."""
    tp, ap = cycle_envelope(t, s.alpha)
    i = envelope_turn_index(ap)
    turn_t = turn_y = growth = NAN
    if i is not None:
        turn_t = float(tp[i])
        turn_y = float(traj.altitude(turn_t))
        growth = float(np.max(ap[i:]) / ap[i])
    lz = last_zero_crossing(t, s.alpha)
    return {
        "envelope_turn_t": turn_t,
        "envelope_turn_altitude": turn_y,
        "envelope_turn_growth": growth,
        "last_zero_t": _num(lz),
        "last_zero_altitude": float(traj.altitude(lz)) if lz is not None else NAN,
        "alpha_max": float(np.max(np.abs(s.alpha))),
    }


def _theory_facts(
    veh: Vehicle, traj: Trajectory, t: np.ndarray, s: TrajectorySamples
) -> dict[str, float]:
    """Theory along the true state (what perfect measurements would give): the Sonin indicator's
    sign changes (§5), where c <= 0, the pitch frequency range and the least effective damping."""
    b = np.asarray(b_coefficient(veh, s.V, s.rho, s.T))
    c = np.asarray(c_coefficient(veh, s.V, s.rho, s.T, s.V_dot, s.rho_dot, s.T_dot))
    c_dot = np.gradient(c, t)
    sonin = kernels.sonin_indicator(b, c, c_dot)  # c' + 2bc (§5)
    skip = t > 1.0  # the gradient's first points
    neg_t = _first_sustained(t, (sonin < 0.0) & (c > 0.0) & skip, hold=1.0)
    again_t = NAN
    if math.isfinite(neg_t):
        later = t > neg_t + 1.0
        again_t = _first_sustained(t, (sonin > 0.0) & later, hold=2.0)
    cpos = c > 0.0
    f_hz = np.sqrt(c[cpos]) / (2.0 * math.pi)
    zeta = np.full_like(c, np.inf)
    zeta[cpos] = kernels.envelope_rate(b[cpos], c[cpos], c_dot[cpos]) / np.sqrt(c[cpos])
    zeta[~skip] = np.inf
    k = int(np.argmin(zeta))
    zmin = float(zeta[k]) if math.isfinite(zeta[k]) else NAN
    altitude = lambda tt: float(traj.altitude(tt)) if math.isfinite(tt) else NAN  # noqa: E731
    return {
        "sonin_negative_t": neg_t,
        "sonin_negative_altitude": altitude(neg_t),
        "sonin_positive_again_t": again_t,
        "sonin_positive_again_altitude": altitude(again_t),
        "c_nonpositive_t": float(t[np.argmax(~cpos)]) if np.any(~cpos) else NAN,
        "pitch_frequency_min": float(np.min(f_hz)) if f_hz.size else NAN,
        "pitch_frequency_max": float(np.max(f_hz)) if f_hz.size else NAN,
        "min_effective_damping_ratio": zmin,
        "min_effective_damping_ratio_t": float(t[k]) if math.isfinite(zmin) else NAN,
    }


def y0_branch_initial_state(
    vehicle: Vehicle,
    rho0: float,
    beta: float,
    gamma0: float,
    altitude0: float,
    V0: float,
    amplitude: float,
    basis: str = "exact",
) -> tuple[float, float]:
    """α0 (rad) and α̇0 (rad/s) that put a coasting ascent on the Y0 branch of Eq 15 (C1 = 0).

    That solution's last zero is the ascent critical altitude of Eq 17, so a flight started
    there shows α stopping to oscillate at the forecast (``config/scenarios/coasting_ascent``).
    ``amplitude`` (rad) is the local oscillation amplitude at the start,
    E·√(Y0(z)² + Y1(z)²) with E = exp(k1 e^{−Y}); α̇ = α_Y β V0 sin γ0 (Eq 9).

    ``basis``:

    - ``"allen"``: Allen's E·Y0(z) evaluated at ``altitude0``. It solves Eq 10 only when
      k3 = k1² (docs/equations.md §4): for the shipped finned missile (k3 − k1² = −61) it starts the
      flight with a J0 admixture that puts the last zero of α 1.55 km *above* Eq 17 even in the
      linear, gravity-free limit;
    - ``"exact"`` (default, the shipped scenario's values come from it): the solution of Eq 10
      itself that tends to E·Y0(z) high up (where the
      k3 − k1² term is negligible, z = 0.05), integrated down to ``altitude0`` (DOP853,
      rtol 1e-12). Its last zero is Eq 17's altitude to a few metres (linear, g = 0).

    Raises ValueError when k1 + k2 <= 0 (no oscillation, no Y0 branch) or ``basis`` is unknown.
    """
    if basis not in ("allen", "exact"):
        raise ValueError(f"basis must be 'allen' or 'exact', got {basis!r}")
    k1, k2, k3, _d0 = (float(x) for x in coasting_constants(vehicle, rho0, beta, gamma0))
    s = k1 + k2
    if not s > 0.0:
        raise ValueError(
            f"k1 + k2 must be > 0 for a Y0 branch (an oscillating ascent), got {s!r}; check "
            "the vehicle (Cm_alpha < 0) and gamma0 > 0"
        )
    Y = beta * altitude0
    _f1, _f1d, f2, f2d = (float(x) for x in allen_basis(Y, k1, k2))
    if basis == "exact":
        Y_hi = max(Y, math.log(4.0 * s / _Z_BRANCH**2))  # where z = 2√s e^{−Y/2} = _Z_BRANCH
        _g1, _g1d, h2, h2d = (float(x) for x in allen_basis(Y_hi, k1, k2))

        def eq10(YY: float, u: np.ndarray) -> list[float]:
            x = math.exp(-YY)
            return [u[1], -2.0 * k1 * x * u[1] - (k2 * x + k3 * x * x) * u[0]]  # Eq 10

        if Y_hi > Y:
            sol = solve_ivp(eq10, (Y_hi, Y), [h2, h2d], method="DOP853", rtol=1e-12, atol=1e-14)
            if not sol.success:
                raise ValueError(f"Eq 10 integration failed: {sol.message}")
            f2, f2d = float(sol.y[0, -1]), float(sol.y[1, -1])
    z = 2.0 * math.sqrt(s) * math.exp(-0.5 * Y)  # Eq 16
    C2 = amplitude / math.hypot(f2, f2d / (0.5 * z))
    return float(C2 * f2), float(C2 * f2d * beta * V0 * math.sin(gamma0))


# z where the exact Y0 branch is matched to Allen's E·Y0(z): the k3 − k1² term of Eq 10's normal
# form is (k3 − k1²) z²/(4(k1+k2)²) of the k1 + k2 term there (negligible).
_Z_BRANCH = 0.05
