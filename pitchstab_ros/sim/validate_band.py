"""The confidence band against the truth: flights of vehicles drawn from the stated tolerances.

``python -m pitchstab_ros.sim.validate --band`` (:func:`main` of :mod:`.validate`) prints one
row per scenario: how often the true onset falls inside the monitor's 5-95 % band, and how wide
the band is.

For each seed the *true* vehicle is the scenario's nominal one with every coefficient of
:data:`~pitchstab_ros.monitor.band.TOLERANCE_COEFFICIENTS` times (1 + σ z), z standard normal
from ``numpy.random.default_rng(seed)`` (C_mα̇ sharing the z of C_mq with
``vehicle.tolerance.correlated_damping``): the same model of the uncertainty as the monitor's
band, drawn independently of its fixed ensemble. The flight is simulated with the true vehicle
(nonlinear Eqs 1-3, gravity as the scenario says), its sensors sampled with the seed's noise,
and fed to a monitor configured as the node is, with the scenario's *nominal* vehicle file
plus the tolerances (:func:`~.validate.monitor_config_for`). A scenario whose initial state is
on the nominal vehicle's Y0 branch (the coasting ascent, whose last zero of α is Eq 17's
altitude, :func:`~.analysis.y0_branch_initial_state`) is started on the true vehicle's Y0
branch with the same amplitude: a vehicle off that branch stops oscillating anywhere within a
pitch cycle of it (docs/equations.md §5), a phase the coefficients do not decide.

The true onset is the descent's ``envelope_turn`` or the ascent's ``stops_oscillating``
altitude (:mod:`.validate`); the band is the monitor's at its last tick at or before it. The
coverage is over the flights that have that onset (a drawn vehicle whose envelope growth is too
weak for the truth's three growing cycles has none; the table counts them).

Gravity bends the path, which the coasting theory (Eqs 9-17) leaves out: in the ascent it
forces a trim α_t (Eq 4 with the right side of docs/equations.md §5.1), and the last zero of
α = α_h + α_t lies above the oscillation's own last zero by about α_t/(β |α_h,Y|), the trim over
the oscillation's slope (its amplitude) there: up to 3 km for the well-damped draws, beyond
what the coefficients explain. :func:`trim_split` separates the two (α_t: the same flight from
α0 = α̇0 = 0, :func:`trim_twin`) and the table prints where the oscillation itself stops.
``--no-gravity`` flies the same draws with g = 0, the theory's straight path.
"""

from __future__ import annotations

import dataclasses
import math
import statistics
import sys
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from pitchstab_ros.monitor import Assessment, Regime
from pitchstab_ros.monitor.band import TOLERANCE_COEFFICIENTS
from pitchstab_ros.monitor.truth import classify_truth
from pitchstab_ros.physics import (
    coasting_constants,
    critical_altitude_ascent,
    critical_altitude_descent,
)
from pitchstab_ros.physics.vehicle import Vehicle

from .analysis import y0_branch_initial_state
from .atmospheres import ExponentialAtmosphere
from .scenario import Scenario, load_scenario
from .validate_flight import TRUTH_RATE_HZ, validate_scenario

__all__ = [
    "BAND_SCENARIOS",
    "DEFAULT_TOLERANCES",
    "BandFlight",
    "BandSummary",
    "TrimSplit",
    "band_flight",
    "band_main",
    "band_summary",
    "flown_scenario",
    "format_band_table",
    "trim_split",
    "trim_twin",
    "true_vehicle",
]

NAN = math.nan
# The flights of the band's validation: a descent and an ascent through a critical altitude.
BAND_SCENARIOS: tuple[str, ...] = ("reentry_probe", "coasting_ascent")
# Relative 1σ of the coefficients (issue 12: C_Lα, C_D, C_mα to ±10-20 %, the damping
# derivatives to ±30-100 %).
DEFAULT_TOLERANCES: dict[str, float] = {
    "CL_alpha": 0.1,
    "CD": 0.1,
    "Cm_alpha": 0.1,
    "Cm_alphadot": 0.5,
    "Cm_q": 0.5,
}
_ONSETS = ("envelope_turn", "stops_oscillating")


def true_vehicle(
    nominal: Vehicle, tolerances: Mapping[str, float], seed: int, correlated: bool = False
) -> Vehicle:
    """The vehicle of seed ``seed``: each coefficient times (1 + σ z), z standard normal."""
    z = np.random.default_rng(seed).standard_normal(len(TOLERANCE_COEFFICIENTS))
    if correlated:
        z[TOLERANCE_COEFFICIENTS.index("Cm_alphadot")] = z[TOLERANCE_COEFFICIENTS.index("Cm_q")]
    drawn = {
        c: getattr(nominal, c) * (1.0 + float(tolerances.get(c, 0.0)) * float(zj))
        for c, zj in zip(TOLERANCE_COEFFICIENTS, z, strict=True)
    }
    return dataclasses.replace(nominal, **drawn)


def flown_scenario(sc: Scenario, vehicle: Vehicle, gravity: bool | None = None) -> Scenario:
    """Scenario ``sc`` flown by ``vehicle`` (and with ``gravity`` on or off, None: as the
    scenario says); an initial state on the nominal vehicle's Y0 branch is moved to
    ``vehicle``'s, with the same amplitude (module doc)."""
    init = sc.initial
    atm = sc.model.atmosphere
    if init.gamma0 > 0.0 and init.alpha_dot0 is not None and isinstance(atm, ExponentialAtmosphere):
        where = (atm.rho0, atm.beta, init.gamma0, init.altitude0, init.V0)
        try:
            a1, ad1 = y0_branch_initial_state(sc.vehicle, *where, amplitude=1.0)
        except ValueError:
            a1 = ad1 = NAN
        amp = init.alpha0 / a1 if a1 != 0.0 else NAN
        if math.isfinite(amp) and math.isclose(init.alpha_dot0, amp * ad1, rel_tol=1e-6):
            a0, ad0 = y0_branch_initial_state(vehicle, *where, amplitude=abs(amp))
            sign = 1.0 if amp > 0.0 else -1.0
            init = dataclasses.replace(init, alpha0=sign * a0, alpha_dot0=sign * ad0)
    model = dataclasses.replace(sc.model, vehicle=vehicle)
    if gravity is not None:
        model = dataclasses.replace(model, gravity=gravity)
    return dataclasses.replace(sc, model=model, initial=init)


def trim_twin(flown: Scenario) -> Scenario:
    """Flight ``flown`` started from α0 = α̇0 = 0: its α is the response to gravity alone (the
    trim the bending path forces; identically 0 with g = 0)."""
    init = dataclasses.replace(flown.initial, alpha0=0.0, q0=None, alpha_dot0=0.0)
    return dataclasses.replace(flown, initial=init)


@dataclasses.dataclass(frozen=True)
class TrimSplit:
    """The ascent's α split into the oscillation α − α_t and the gravity trim α_t (the
    :func:`trim_twin`'s α; exact in the linear limit), at the oscillation's own last zero."""

    oscillation_altitude: float  # m: the last zero of α − α_t (where the oscillation stops)
    trim: float  # α_t there, rad
    slope_oscillation: float  # d(α − α_t)/dY there (Y = βy)
    slope_trim: float  # dα_t/dY there
    predicted_altitude: float  # m: the last zero of α to first order (docs/equations.md §5.1)


_NO_SPLIT = TrimSplit(NAN, NAN, NAN, NAN, NAN)
_SLOPE_S = 0.5  # s each side of the zero for the slopes dα/dY (a fraction of the Y0 zero's width)


def trim_split(flown: Scenario) -> TrimSplit:
    """The :class:`TrimSplit` of flight ``flown`` (an exponential atmosphere; all NaN when the
    oscillation α − α_t does not stop oscillating within the record).

    The last zero of α = α_h + α_t, α_h = α − α_t, near the zero Y_h of α_h is, to first order
    in Y − Y_h, Y_h − α_t(Y_h)/(α_h,Y + α_t,Y): the trim moves the last zero of α by
    −α_t/(β(α_h,Y + α_t,Y)), the trim over the oscillation's slope at its own last zero.
    """
    atm = flown.model.atmosphere
    if not isinstance(atm, ExponentialAtmosphere):
        return _NO_SPLIT
    traj = flown.simulate()
    if flown.model.g_eff != 0.0:
        twin = trim_twin(flown).simulate()
        t = np.arange(0.0, min(traj.t_end, twin.t_end), 1.0 / TRUTH_RATE_HZ)
        alpha_t = twin.sample(t).alpha
    else:  # the twin rests at α = 0: no trim
        t = np.arange(0.0, traj.t_end, 1.0 / TRUTH_RATE_HZ)
        alpha_t = np.zeros(t.shape)
    alpha_h = traj.sample(t).alpha - alpha_t
    ev = classify_truth(t, alpha_h)
    if ev.kind != "stops_oscillating" or ev.t is None:
        return _NO_SPLIT
    t_h = float(ev.t)
    lo, hi = max(t_h - _SLOPE_S, 0.0), min(t_h + _SLOPE_S, float(t[-1]))
    dY = atm.beta * float(traj.altitude(hi) - traj.altitude(lo))
    if not (hi > lo and dY != 0.0):
        return _NO_SPLIT
    ends = np.array([lo, hi])
    s_h = float(np.diff(np.interp(ends, t, alpha_h))[0]) / dY
    s_t = float(np.diff(np.interp(ends, t, alpha_t))[0]) / dY
    trim = float(np.interp(t_h, t, alpha_t))
    y_h = float(traj.altitude(t_h))
    s = s_h + s_t
    y_pred = y_h - trim / (atm.beta * s) if s != 0.0 else NAN  # docs/equations.md §5.1
    return TrimSplit(y_h, trim, s_h, s_t, y_pred)


@dataclasses.dataclass(frozen=True)
class BandFlight:
    """One flight of a drawn vehicle: its true onset and the monitor's band then (m)."""

    name: str
    seed: int
    truth_event: str
    truth_altitude: float
    nominal: float  # the monitor's critical_altitude_m then
    low: float  # critical_altitude_low_m (NaN: below every altitude)
    high: float  # critical_altitude_high_m
    theory: float = NAN  # the true vehicle's own critical altitude at that tick's γ0, ρ0, β
    # The ascent's split (:func:`trim_split`): where the oscillation α − α_t itself stops, and
    # the last zero of α that the trim α_t predicts from it to first order (m).
    oscillation: float = NAN
    trim_model: float = NAN

    def _inside(self, y: float) -> bool:
        low = -math.inf if math.isnan(self.low) else self.low
        return math.isfinite(y) and low <= y <= self.high

    @property
    def oscillation_covered(self) -> bool:
        """The oscillation's own last zero (without the gravity trim) is inside the band."""
        return self._inside(self.oscillation)

    @property
    def theory_covered(self) -> bool:
        """The true vehicle's critical altitude (the theory, at the tick's state) is inside
        the band: the band's calibration without the theory's own error."""
        return self._inside(self.theory)

    @property
    def covered(self) -> bool:
        """The true onset is inside the band."""
        return self.truth_event in _ONSETS and self._inside(self.truth_altitude)

    @property
    def width(self) -> float:
        """high − low, m (NaN when an edge is missing)."""
        return self.high - self.low


def _band_then(out: Sequence[Assessment], t: float) -> Assessment | None:
    """The last assessment at or before ``t`` (s) that has a band."""
    best = None
    for a in out:
        if a.t > t + 1e-9:
            break
        if not math.isnan(a.critical_altitude_high_m):
            best = a
    return best


def band_flight(
    name: str,
    seed: int,
    tolerances: Mapping[str, float],
    correlated: bool = False,
    overrides: Mapping[str, Any] | None = None,
    gravity: bool | None = None,
) -> BandFlight:
    """Fly scenario ``name`` with the true vehicle of ``seed`` (sensor noise of that seed too;
    ``gravity`` as :func:`flown_scenario`) and the monitor's band from the nominal vehicle
    plus ``tolerances``."""
    sc = load_scenario(name)
    vehicle = true_vehicle(sc.vehicle, tolerances, seed, correlated)
    flown = flown_scenario(sc, vehicle, gravity)
    params = {f"vehicle.tolerance.{c}": float(t) for c, t in tolerances.items()}
    params["vehicle.tolerance.correlated_damping"] = bool(correlated)
    params.update(overrides or {})
    r = validate_scenario(name, seed, keep_assessments=True, overrides=params, flown=flown)
    a = _band_then(r.assessments, r.truth_t) if math.isfinite(r.truth_t) else None
    split = trim_split(flown) if r.truth_event == "stops_oscillating" else _NO_SPLIT
    return BandFlight(
        name=r.name,
        seed=seed,
        truth_event=r.truth_event,
        truth_altitude=r.truth_altitude,
        nominal=a.critical_altitude_m if a is not None else NAN,
        low=a.critical_altitude_low_m if a is not None else NAN,
        high=a.critical_altitude_high_m if a is not None else NAN,
        theory=_theory(vehicle, a) if a is not None else NAN,
        oscillation=split.oscillation_altitude,
        trim_model=split.predicted_altitude,
    )


def _theory(vehicle: Vehicle, a: Assessment) -> float:
    """The critical altitude of ``vehicle`` at the state of assessment ``a`` (m, NaN: none)."""
    if not (math.isfinite(a.rho0) and math.isfinite(a.beta) and math.sin(a.gamma0) != 0.0):
        return NAN
    k1, k2, k3, _d0 = coasting_constants(vehicle, a.rho0, a.beta, a.gamma0)
    if a.regime is Regime.COASTING_ASCENT:
        y = critical_altitude_ascent(k1, k2, a.beta)
    else:
        y = critical_altitude_descent(k1, k2, k3, a.beta)
    return NAN if y is None else float(y)


@dataclasses.dataclass(frozen=True)
class BandSummary:
    """The band's coverage on the flights of one scenario."""

    name: str
    flights: int
    onsets: int  # flights with the true onset
    covered: int
    theory_covered: int  # flights whose true vehicle's own critical altitude is in the band
    median_width: float  # m
    median_abs_error: float  # |nominal forecast − true onset|, m
    median_theory_error: float = NAN  # |the true vehicle's own forecast − true onset|, m
    oscillations: int = 0  # ascent flights split into oscillation and trim (:func:`trim_split`)
    oscillation_covered: int = 0  # ... whose oscillation's own last zero is in the band
    median_trim_shift: float = NAN  # true onset − the oscillation's last zero, m
    median_trim_model_error: float = NAN  # |true onset − its first-order trim model|, m

    @property
    def coverage(self) -> float:
        """The fraction of the flights with a true onset whose onset is inside the band."""
        return self.covered / self.onsets if self.onsets else NAN


def band_summary(flights: Sequence[BandFlight]) -> BandSummary:
    """The coverage and the median band width of ``flights`` (one scenario)."""
    split = [f for f in flights if math.isfinite(f.oscillation)]
    return BandSummary(
        name=flights[0].name if flights else "",
        flights=len(flights),
        onsets=sum(1 for f in flights if f.truth_event in _ONSETS),
        covered=sum(1 for f in flights if f.covered),
        theory_covered=sum(1 for f in flights if f.theory_covered),
        median_width=_median([f.width for f in flights]),
        median_abs_error=_median([abs(f.nominal - f.truth_altitude) for f in flights]),
        median_theory_error=_median([abs(f.theory - f.truth_altitude) for f in flights]),
        oscillations=len(split),
        oscillation_covered=sum(1 for f in split if f.oscillation_covered),
        median_trim_shift=_median([f.truth_altitude - f.oscillation for f in split]),
        median_trim_model_error=_median([abs(f.truth_altitude - f.trim_model) for f in split]),
    )


def _median(x: Sequence[float]) -> float:
    """The median of the finite values of ``x`` (NaN when none)."""
    v = [e for e in x if math.isfinite(e)]
    return statistics.median(v) if v else NAN


def format_band_table(
    summaries: Sequence[BandSummary],
    tolerances: Mapping[str, float],
    seeds: Sequence[int],
    gravity: bool | None = None,
) -> str:
    """The printed table of :func:`band_summary` rows, with the tolerances and seeds."""
    tol = ", ".join(f"{c} {tolerances.get(c, 0.0):g}" for c in TOLERANCE_COEFFICIENTS)
    rows = [
        (
            "scenario",
            "flights",
            "onsets",
            "covered",
            "coverage",
            "theory in band",
            "median width",
            "median |err|",
            "median |theory err|",
            "oscillation in band",
            "trim shift",
            "trim model |err|",
        ),
        (
            "",
            "",
            "",
            "",
            "(5-95 %)",
            "(of flights)",
            "km",
            "km (nominal)",
            "km (true vehicle)",
            "(of split)",
            "km (median)",
            "m (median)",
        ),
    ]
    for s in summaries:
        rows.append(
            (
                s.name,
                str(s.flights),
                str(s.onsets),
                str(s.covered),
                f"{100.0 * s.coverage:.0f} %",
                f"{100.0 * s.theory_covered / s.flights:.0f} %" if s.flights else "-",
                f"{s.median_width / 1000.0:.2f}",
                f"{s.median_abs_error / 1000.0:.2f}",
                f"{s.median_theory_error / 1000.0:.2f}",
                f"{100.0 * s.oscillation_covered / s.oscillations:.0f} %"
                if s.oscillations
                else "-",
                "-" if math.isnan(s.median_trim_shift) else f"{s.median_trim_shift / 1000.0:+.2f}",
                "-"
                if math.isnan(s.median_trim_model_error)
                else f"{s.median_trim_model_error:.0f}",
            )
        )
    width = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, width, strict=True)).rstrip() for r in rows]
    seed_text = f"{seeds[0]}..{seeds[-1]}" if len(seeds) > 1 else str(seeds[0])
    lines += [
        "",
        f"true vehicle: nominal x (1 + tolerance z), z ~ N(0, 1) per seed; tolerances: {tol}; "
        f"seeds {seed_text}; gravity {'as the scenario says' if gravity is None else gravity}",
        "covered: the true onset (descent: envelope turn; ascent: last zero of alpha) inside the "
        "monitor's 5-95 % band at the last tick before it; coverage = covered / onsets",
        "theory in band: the true vehicle's own critical altitude at that tick (Eq 17 / X*) "
        "inside the band (the band's calibration, without the theory's error); theory err: "
        "that altitude minus the true onset (the theory's own error: gravity, nonlinearity)",
        "ascent split (docs/equations.md §5.1): alpha = oscillation + trim, the trim the same "
        "flight from alpha0 = alpha_dot0 = 0 (gravity's forced response); oscillation in band: "
        "its own last zero inside the band; trim shift: the true onset minus it; trim model: "
        "the last zero of alpha predicted from the split to first order, minus the true onset",
    ]
    return "\n".join(lines)


def band_main(
    names: Sequence[str], n_seeds: int, overrides: Mapping[str, Any], gravity: bool | None = None
) -> int:
    """``python -m pitchstab_ros.sim.validate --band N [SCENARIO ...] [--param ...]
    [--no-gravity]``: fly seeds 0..N-1 of each scenario and print :func:`format_band_table`;
    2 on a bad scenario."""
    tol = dict(DEFAULT_TOLERANCES)
    rest: dict[str, Any] = {}
    for key, value in overrides.items():
        c = key.removeprefix("vehicle.tolerance.")
        if c in TOLERANCE_COEFFICIENTS:
            tol[c] = value
        elif key != "vehicle.tolerance.correlated_damping":
            rest[key] = value
    correlated = overrides.get("vehicle.tolerance.correlated_damping", False)
    seeds = list(range(n_seeds))
    summaries = []
    for name in names or BAND_SCENARIOS:
        try:
            flights = [band_flight(name, s, tol, correlated, rest, gravity) for s in seeds]
        except (ValueError, OSError) as exc:
            print(f"validate: {name}: {exc}", file=sys.stderr)
            return 2
        summaries.append(band_summary(flights))
    print(format_band_table(summaries, tol, seeds, gravity))
    return 0
