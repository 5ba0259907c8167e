"""The monitor's parameters: one table from which every use of a parameter comes.

Every parameter has a flat dotted ROS name (``vehicle.mass``), a default, a one-line description
with the unit, a range or a list of choices, and the :class:`~.config.MonitorConfig` attribute
it becomes. From :data:`PARAMETERS` come the defaults, the node's parameter descriptors
(:func:`pitchstab_ros.ros.params.descriptor`), the value checks (:meth:`ParameterSpec.check`),
the fields of ``MonitorConfig`` and the default params file: adding a parameter is one entry here.

Doubles accept ints (ROS 2 params files often write ``7`` for ``7.0``); bools are never numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from .band import TOLERANCE_COEFFICIENTS
from .messages import INPUT_NAMES, INPUT_TYPES

__all__ = ["PARAMETERS", "PARAMETERS_BY_NAME", "ConfigError", "ParameterSpec"]


class ConfigError(ValueError):
    """A bad parameter: ``key`` names it, ``reason`` says why (str(e) = "key reason")."""

    def __init__(self, key: str, reason: str) -> None:
        self.key = key
        self.reason = reason
        super().__init__(f"{key} {reason}" if key else reason)


@dataclass(frozen=True)
class ParameterSpec:
    """One parameter of the monitor (a ROS 2 parameter of the node, a key of a params file).

    ``min``/``max`` are inclusive unless ``min_exclusive``/``max_exclusive`` say otherwise (the
    description says so too). ``auto_or_number``: the value is the string ``"auto"`` or a double
    (the MonitorConfig attribute is then None for ``"auto"``). ``read_only``: fixed at start-up
    (e.g. the subscription type of an input). ``attr``: the MonitorConfig attribute ("" = the
    last part of the name; None = none of its own, the value goes into a derived attribute such
    as ``vehicle`` or ``input_types``).
    """

    name: str
    default: float | int | str | bool
    description: str
    unit: str = ""
    min: float | None = None
    max: float | None = None
    choices: tuple[str, ...] | None = None
    auto_or_number: bool = False
    read_only: bool = False
    min_exclusive: bool = False
    max_exclusive: bool = False
    attr: str | None = ""

    @property
    def kind(self) -> str:
        """``"double"``, ``"integer"``, ``"string"`` or ``"bool"`` (``"auto"`` counts as string)."""
        d = self.default
        if isinstance(d, bool):
            return "bool"
        if isinstance(d, int):
            return "integer"
        if isinstance(d, float):
            return "double"
        return "string"

    @property
    def field(self) -> str | None:
        """The MonitorConfig attribute this parameter becomes, or None."""
        if self.attr is None:
            return None
        return self.attr or self.name.rsplit(".", 1)[-1]

    def check(self, value: Any) -> float | int | str | bool:
        """The validated value (normalised type), or ConfigError naming the key."""
        spec = self

        key = spec.name
        kind = spec.kind
        unit = f" {spec.unit}" if spec.unit else ""
        if kind == "bool":
            if not isinstance(value, bool):
                raise ConfigError(key, f"must be a bool (true/false), got {value!r}")
            return value
        if kind == "string" and not spec.auto_or_number:
            if not isinstance(value, str):
                raise ConfigError(key, f"must be a string, got {value!r}")
            if spec.choices is not None and value not in spec.choices:
                raise ConfigError(key, f"must be one of {list(spec.choices)}, got {value!r}")
            return value
        if spec.auto_or_number and isinstance(value, str):
            if value.strip().lower() == "auto":
                return "auto"
            raise ConfigError(key, f"must be 'auto' or a number{unit}, got {value!r}")
        if isinstance(value, bool) or not isinstance(value, int | float):
            if spec.auto_or_number:
                what = "'auto' or a number"
            elif kind == "integer":
                what = "an integer"
            else:
                what = "a number"
            raise ConfigError(key, f"must be {what}{unit}, got {value!r}")
        if kind == "integer":
            if not isinstance(value, int):
                raise ConfigError(key, f"must be an integer, got {value!r}")
            num: float | int = value
        else:
            num = float(value)
            if not math.isfinite(num):
                raise ConfigError(key, f"must be finite{unit}, got {value!r}")
        if spec.min is not None and (num <= spec.min if spec.min_exclusive else num < spec.min):
            op = ">" if spec.min_exclusive else ">="
            raise ConfigError(key, f"must be {op} {spec.min:g}{unit}, got {value!r}")
        if spec.max is not None and (num >= spec.max if spec.max_exclusive else num > spec.max):
            op = "<" if spec.max_exclusive else "<="
            raise ConfigError(key, f"must be {op} {spec.max:g}{unit}, got {value!r}")
        return num


def _p(name, default, description, unit="", **kw) -> ParameterSpec:
    return ParameterSpec(name, default, description, unit, **kw)


_HALF_PI = 0.5 * math.pi

_VEHICLE = (
    _p(
        "vehicle.name",
        "finned_missile",
        "vehicle name (for reports and the status text)",
        attr="vehicle_name",
    ),
    _p(
        "vehicle.mass",
        4000.0,
        "mass m, kg (> 0)",
        "kg",
        min=0.0,
        min_exclusive=True,
        max=1e8,
        attr=None,
    ),
    _p(
        "vehicle.pitch_inertia",
        65000.0,
        "pitch moment of inertia I about the c.g., kg m^2 (> 0)",
        "kg m^2",
        min=0.0,
        min_exclusive=True,
        max=1e10,
        attr=None,
    ),
    _p(
        "vehicle.reference_area",
        2.14,
        "aerodynamic reference area S, m^2 (> 0)",
        "m^2",
        min=0.0,
        min_exclusive=True,
        max=1e4,
        attr=None,
    ),
    _p(
        "vehicle.reference_length",
        1.65,
        "reference length L of the rate groups qL/V, m (> 0)",
        "m",
        min=0.0,
        min_exclusive=True,
        max=1e3,
        attr=None,
    ),
    _p(
        "vehicle.CL_alpha",
        3.0,
        "lift-curve slope C_L_alpha, 1/rad",
        "1/rad",
        min=-1e3,
        max=1e3,
        attr=None,
    ),
    _p("vehicle.CD", 0.3, "drag coefficient C_D (>= 0)", "", min=0.0, max=100.0, attr=None),
    _p(
        "vehicle.Cm_alpha",
        -0.05,
        "static pitch-moment derivative C_m_alpha, 1/rad (< 0 statically stable)",
        "1/rad",
        min=-1e4,
        max=1e4,
        attr=None,
    ),
    _p(
        "vehicle.Cm_alphadot",
        -5.0,
        "C_m_alphadot per rate group (see vehicle.rate_reference), 1/rad",
        "1/rad",
        min=-1e5,
        max=1e5,
        attr=None,
    ),
    _p(
        "vehicle.Cm_q",
        -50.0,
        "pitch damping C_m_q per rate group (see vehicle.rate_reference), 1/rad",
        "1/rad",
        min=-1e5,
        max=1e5,
        attr=None,
    ),
    _p(
        "vehicle.rate_reference",
        "L/V",
        "rate group of Cm_q and Cm_alphadot: 'L/V' (this package) or 'c/2V' (JSBSim, DATCOM; "
        "halved on load, L = c)",
        choices=("L/V", "c/2V"),
        attr=None,
    ),
)

# The confidence band of the critical altitude (monitor/band.py, docs/equations.md §5.1).
_TOLERANCE = (
    *(
        _p(
            f"vehicle.tolerance.{name}",
            0.0,
            f"relative 1-sigma uncertainty of vehicle.{name} (0.1 = 10 %; >= 0): the 5-95 % "
            "band of the critical altitude flies the vehicle with each coefficient times "
            "(1 + tolerance z), z standard normal; 0 for every coefficient: no band",
            "",
            min=0.0,
            max=10.0,
            attr=f"tolerance_{name}",
        )
        for name in TOLERANCE_COEFFICIENTS
    ),
    _p(
        "vehicle.tolerance.correlated_damping",
        False,
        "the deviations of Cm_q and Cm_alphadot share one draw (each with its own tolerance): "
        "true when the damping is known as the sum Cm_q + Cm_alphadot (ballistic range, free "
        "flight), false: independent",
        attr="tolerance_correlated_damping",
    ),
)

_FLIGHT = (
    _p(
        "flight.flight_path_angle",
        "auto",
        "steady flight-path angle gamma0, rad, positive up: 'auto' (from climb rate = V sin "
        "gamma0) or a fixed value in [-pi/2, pi/2]",
        "rad",
        min=-_HALF_PI,
        max=_HALF_PI,
        auto_or_number=True,
    ),
    _p(
        "flight.gamma_filter_s",
        1.0,
        "time constant of the low-pass on the estimated sin(gamma0) (auto only; 0 = none), s: "
        "a straight path has a constant gamma0, and the climb-rate noise would enter every k",
        "s",
        min=0.0,
        max=600.0,
    ),
)

_ATMOSPHERE = (
    _p(
        "atmosphere.source",
        "density",
        "where rho comes from: 'density' (input), 'pressure_temperature' (rho = p/(R T)), "
        "'standard' (standard atmosphere at the measured altitude)",
        choices=("density", "pressure_temperature", "standard"),
        attr="atmosphere_source",
    ),
    _p(
        "atmosphere.scale_height",
        "auto",
        "density scale height 1/beta, m: 'auto' (fitted to the density seen; 7000 m when the fit "
        "is degenerate) or a fixed value",
        "m",
        min=100.0,
        max=1e6,
        auto_or_number=True,
    ),
    _p(
        "atmosphere.fit_window_m",
        5000.0,
        "altitude window of the (rho0, beta) fit of the exponential atmosphere, m",
        "m",
        min=10.0,
        max=1e6,
    ),
)

_FORECAST = (
    _p(
        "forecast.horizon_s",
        10.0,
        "forecast horizon of the |alpha| envelope, s (> 0)",
        "s",
        min=0.0,
        min_exclusive=True,
        max=3600.0,
    ),
    _p(
        "forecast.points",
        200,
        "points of the predicted envelope over the horizon",
        "",
        min=2,
        max=10000,
    ),
    _p(
        "forecast.rate_hz",
        10.0,
        "forecast ticks per second of sim time (tick k at t = k / rate_hz), Hz (> 0)",
        "Hz",
        min=0.0,
        min_exclusive=True,
        max=1000.0,
    ),
)

_WARNINGS = (
    _p(
        "warnings.warn_time_s",
        30.0,
        "WARN when a critical altitude is reached within this time at the present climb or sink "
        "rate, s",
        "s",
        min=0.0,
        max=1e5,
    ),
    _p(
        "warnings.warn_damping_ratio",
        0.02,
        "WARN when the effective damping ratio r/sqrt(c) is below this",
        "",
        min=0.0,
        max=1.0,
    ),
    _p(
        "warnings.marginal_damping_ratio",
        0.05,
        "the status text says 'marginal' below this effective damping ratio (>= "
        "warn_damping_ratio)",
        "",
        min=0.0,
        max=1.0,
    ),
    _p(
        "warnings.warn_ratio",
        2.0,
        "WARN when the predicted envelope at the horizon exceeds this ratio to now (>= 1)",
        "",
        min=1.0,
        max=1e12,
    ),
    _p(
        "warnings.error_ratio",
        5.0,
        "ERROR when the predicted envelope at the horizon exceeds this ratio to now (>= "
        "warn_ratio)",
        "",
        min=1.0,
        max=1e12,
    ),
    _p(
        "warnings.debounce_s",
        0.5,
        "the envelope-growth condition (c_dot + 2bc < 0) must hold this long before ERROR, and "
        "be clear this long before it is released, s",
        "s",
        min=0.0,
        max=600.0,
    ),
    _p(
        "warnings.hold_s",
        2.0,
        "a level comes down only after its cause has been clear, by a margin (ratios / "
        "regime.hysteresis, damping + (hysteresis - 1) * warn_damping_ratio), for this long; a "
        "raise is immediate; 0: no hysteresis, s",
        "s",
        min=0.0,
        max=600.0,
    ),
)

_INPUTS_GENERAL = (
    _p(
        "inputs.stale_timeout_s",
        1.0,
        "a required input older than this makes the level STALE, s (> 0)",
        "s",
        min=0.0,
        min_exclusive=True,
        max=3600.0,
    ),
    _p(
        "inputs.filter_window_s",
        1.0,
        "window of the local polynomial fit that gives filtered values and rates, s (> 0)",
        "s",
        min=0.0,
        min_exclusive=True,
        max=600.0,
    ),
    _p(
        "inputs.filter_degree",
        2,
        "degree of the local polynomial fit (1: rates lag by half the window; 2: no lag up to "
        "quadratic signals, and second derivatives for c_dot)",
        "",
        min=1,
        max=2,
    ),
    _p(
        "inputs.reset_jump_s",
        1.0,
        "a stamp this far before its input's last stamp is a sim reset (state cleared); a "
        "smaller step back is rejected as out of order, s (> 0)",
        "s",
        min=0.0,
        min_exclusive=True,
        max=1e9,
    ),
    _p(
        "inputs.thrust.required",
        True,
        "thrust is an input (ticks wait for it, STALE without it); false: unpowered vehicle, "
        "T = 0 and thrust samples are not used",
        attr="thrust_required",
    ),
    _p(
        "inputs.alpha.enabled",
        False,
        "use measured alpha to scale the envelope (rad) and score the forecast; ticks wait for "
        "it, but a silent alpha never makes the level STALE",
        attr="alpha_enabled",
    ),
)


def _input_type_param(name: str) -> ParameterSpec:
    return _p(
        f"inputs.{name}.type",
        INPUT_TYPES[name][0],
        f"message type of the {name} input (fixed at start-up)",
        choices=INPUT_TYPES[name],
        read_only=True,
        attr=None,
    )


# Inputs added after round 2 have their parameters at the end of the table (_PITCH_RATE).
_INPUT_TYPE_PARAMS = tuple(_input_type_param(name) for name in INPUT_NAMES if name != "pitch_rate")

_REGIME = (
    _p(
        "regime.coasting_thrust_ratio",
        0.05,
        "coasting when thrust/drag is below this (left above it times regime.hysteresis)",
        "",
        min=0.0,
        max=10.0,
    ),
    _p(
        "regime.min_climb_angle",
        0.05,
        "the coasting forms (Eq 10) need |gamma0| above this (left below it divided by "
        "regime.hysteresis): near level flight delta0 blows up, rad",
        "rad",
        min=0.0,
        min_exclusive=True,
        max=_HALF_PI,
    ),
    _p(
        "regime.level_angle",
        0.02,
        "constant-acceleration forms (Eqs 19-31) when |gamma0| is below this (left above it "
        "times regime.hysteresis), rad",
        "rad",
        min=0.0,
        max=_HALF_PI,
    ),
    _p(
        "regime.hysteresis",
        1.5,
        "factor between the thresholds that enter and leave a regime (>= 1)",
        "",
        min=1.0,
        max=10.0,
    ),
)

# In-flight identification (monitor/identify.py, identified.py; docs/equations.md at the end).
_IDENTIFICATION = (
    _p(
        "identification.enabled",
        False,
        "identify C_m_alpha and C_m_q + C_m_alphadot from the measured alpha (needs "
        "inputs.alpha.enabled), check the vehicle file against them (WARN model_mismatch) and "
        "forecast with the identified vehicle too once converged",
        attr="ident_enabled",
    ),
    _p(
        "identification.forgetting_factor",
        0.8,
        "weight the data keep per pitch cycle of age (exponential forgetting; memory "
        "1/(-ln f) cycles), in (0, 1)",
        "",
        min=0.0,
        min_exclusive=True,
        max=1.0,
        max_exclusive=True,
        attr="ident_forgetting_factor",
    ),
    _p(
        "identification.k_sigma",
        3.0,
        "model_mismatch when the identified frequency or damping is more than this many of its "
        "bounds (1 sigma with the linear theory's error floor) from the vehicle file's (> 0)",
        "",
        min=0.0,
        min_exclusive=True,
        max=100.0,
        attr="ident_k_sigma",
    ),
    _p(
        "identification.debounce_s",
        0.5,
        "the mismatch must hold (and clear) for this long before it is set (reset), s (>= 0)",
        "s",
        min=0.0,
        max=1e6,
        attr="ident_debounce_s",
    ),
    _p(
        "identification.min_excitation",
        4.0,
        "identify nothing below this excitation: RMS of alpha's oscillation in the band of the "
        "pitch frequency over the memory (trim and noise share removed) / the noise of the "
        "alpha used (estimated from its third differences; the fused alpha's with pitch_rate) "
        "(> 0)",
        "",
        min=0.0,
        min_exclusive=True,
        max=1e6,
        attr="ident_min_excitation",
    ),
)

# The measured pitch rate (optional input, like alpha; used by the identification).
_PITCH_RATE = (
    _p(
        "inputs.pitch_rate.enabled",
        False,
        "use the measured pitch rate q (rad/s, positive nose up) in the in-flight identification "
        "(its moment equation, Eq 3); ticks wait for it, but a silent pitch_rate never makes the "
        "level STALE",
        attr="pitch_rate_enabled",
    ),
    _input_type_param("pitch_rate"),
)

PARAMETERS: tuple[ParameterSpec, ...] = (
    _VEHICLE + _TOLERANCE + _FLIGHT + _ATMOSPHERE + _FORECAST + _WARNINGS + _INPUTS_GENERAL
    + _INPUT_TYPE_PARAMS + _REGIME + _IDENTIFICATION + _PITCH_RATE
)  # fmt: skip
PARAMETERS_BY_NAME: dict[str, ParameterSpec] = {p.name: p for p in PARAMETERS}
