"""Plain data types that cross the monitor's boundary: samples in, assessments out.

Nothing here knows about ROS: the node, the replay and the simulator convert their messages to
:class:`Sample` and turn :class:`Assessment` into messages (see
:mod:`pitchstab_ros.monitor.outputs`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum, IntEnum

import numpy as np


class Signal(str, Enum):  # noqa: UP042 - str(), repr() as shells and reports print them
    """A measured quantity fed to the monitor (SI units)."""

    VELOCITY = "velocity"  # airspeed V, m/s
    ALTITUDE = "altitude"  # altitude y, m
    DENSITY = "density"  # air density rho, kg/m^3
    PRESSURE = "pressure"  # static pressure, Pa
    TEMPERATURE = "temperature"  # static air temperature, deg C
    THRUST = "thrust"  # thrust T along the zero-lift axis, N
    ALPHA = "alpha"  # measured angle of attack, rad (optional)
    PITCH_RATE = "pitch_rate"  # measured pitch rate q, rad/s, positive nose up (optional)


class Level(IntEnum):
    """Warning level; the values equal diagnostic_msgs/DiagnosticStatus OK, WARN, ERROR, STALE."""

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3


class Regime(str, Enum):  # noqa: UP042 - as Signal
    """Flight regime the monitor recognises (with hysteresis)."""

    UNKNOWN = "unknown"  # not enough data yet
    COASTING_ASCENT = "coasting_ascent"  # T = 0, climbing: Eqs 9-17
    COASTING_DESCENT = "coasting_descent"  # T = 0, descending: Eqs 9-18
    CONSTANT_ACCELERATION = "constant_acceleration"  # V = V0 + A t, level: Eqs 19-29
    GENERAL = "general"  # powered or otherwise: Eqs 4-6 and the WKB envelope


@dataclass(frozen=True, slots=True)
class Sample:
    """One measurement: time ``t`` (s, the message stamp), the signal, its value (SI)."""

    t: float
    signal: Signal
    value: float


# Contract for ground tools: add at the end, never rename or reorder (docs/interface.md).
COEFFICIENT_LABELS: tuple[str, ...] = (
    "b",
    "c",
    "c_dot",
    "damping_ratio",
    "natural_frequency",
    "sonin_indicator",
    "envelope_rate",
    "effective_damping_ratio",
    "mu",
    "k1",
    "k2",
    "k3",
)
FORECAST_LABELS: tuple[str, ...] = (
    "critical_altitude_m",
    "critical_altitude_paper_m",
    "critical_altitude_allen_m",
    "time_to_critical_s",
    "envelope_ratio_at_horizon",
    "critical_altitude_low_m",
    "critical_altitude_high_m",
    "time_to_critical_low_s",
)

_NAN = math.nan


@dataclass(frozen=True)
class Assessment:
    """The monitor's verdict at one forecast tick (time ``t``, s). NaN where undefined.

    Coefficients: ``b`` (1/s, Eq 5), ``c`` (1/s^2, Eq 6), ``c_dot`` (1/s^3), ``damping_ratio``
    b/(2 sqrt c), ``natural_frequency`` sqrt c (rad/s), ``sonin_indicator`` c_dot + 2 b c (1/s^3),
    ``envelope_rate`` r = (c_dot + 2bc)/(4c) (1/s, > 0 decays), ``effective_damping_ratio``
    r/sqrt c, ``mu`` = rho S L/(2m) (Eq 7), ``k1``, ``k2``, ``k3`` (Eqs 11-13, coasting only).
    Forecast: critical altitudes (m) exact / paper's form / Allen's, time to reach the exact one
    (s) at the present climb or sink rate, and the predicted envelope ratio at the horizon.
    ``envelope_time`` (s from ``t``) and ``envelope`` (|alpha| relative to now = 1, or rad when
    alpha is measured) sample the predicted envelope over the horizon. The band of the
    ``vehicle.tolerance.*`` parameters (monitor/band.py): the 5 % and 95 % critical altitudes
    (m) and the earliest time to reach that band (s, 0 inside it); NaN without tolerances,
    outside the coasting regimes, where that quantile has no critical altitude or the band is
    behind.
    """

    t: float
    level: Level
    reason: str  # machine key, e.g. "envelope_growing", "critical_altitude_ahead", "stale_input"
    message: str  # one sentence a pilot can read
    regime: Regime = Regime.UNKNOWN
    b: float = _NAN
    c: float = _NAN
    c_dot: float = _NAN
    damping_ratio: float = _NAN
    natural_frequency: float = _NAN
    sonin_indicator: float = _NAN
    envelope_rate: float = _NAN
    effective_damping_ratio: float = _NAN
    mu: float = _NAN
    k1: float = _NAN
    k2: float = _NAN
    k3: float = _NAN
    critical_altitude_m: float = _NAN
    critical_altitude_paper_m: float = _NAN
    critical_altitude_allen_m: float = _NAN
    time_to_critical_s: float = _NAN
    envelope_ratio_at_horizon: float = _NAN
    envelope_time: np.ndarray = field(default_factory=lambda: np.empty(0))
    envelope: np.ndarray = field(default_factory=lambda: np.empty(0))
    # Filtered state the assessment was made from (SI; NaN where not known).
    V: float = _NAN
    V_dot: float = _NAN
    altitude: float = _NAN
    climb_rate: float = _NAN
    rho: float = _NAN
    rho_dot: float = _NAN
    T: float = _NAN
    T_dot: float = _NAN
    gamma0: float = _NAN
    rho0: float = _NAN
    beta: float = _NAN
    alpha_amplitude: float = _NAN  # measured |alpha| amplitude, rad, when alpha is an input
    # Forecast score (alpha measured): EWMA (weight 0.1) of |ln(measured / predicted)| amplitude
    # at a lead of min(horizon, 1 s); NaN until a forecast has matured. Count of scored forecasts.
    forecast_score: float = _NAN
    forecast_scored: int = 0
    # True when the level is kept above what this tick's conditions set by the hysteresis of
    # warnings.hold_s (its cause cleared less than hold_s ago, or not by its margin); the reason
    # and message are then those of the last tick that set the level.
    level_held: bool = False
    # The confidence band of the critical altitude (vehicle.tolerance.*; NaN without one).
    critical_altitude_low_m: float = _NAN
    critical_altitude_high_m: float = _NAN
    time_to_critical_low_s: float = _NAN
    # In-flight identification (identification.enabled; docs/interface.md): the identified
    # vehicle's forecast is in use (converged), its critical altitude (m), and the values of
    # IDENTIFICATION_LABELS (pitchstab_ros.monitor.identify; empty when not enabled).
    identified: bool = False
    critical_altitude_identified_m: float = _NAN
    identification: tuple[float, ...] = ()

    def coefficient_vector(self) -> list[float]:
        """Values in :data:`COEFFICIENT_LABELS` order."""
        return [float(getattr(self, k)) for k in COEFFICIENT_LABELS]

    def forecast_vector(self) -> list[float]:
        """Values in :data:`FORECAST_LABELS` order."""
        return [float(getattr(self, k)) for k in FORECAST_LABELS]
