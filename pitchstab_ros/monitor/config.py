"""The monitor's parameter table: one source for node descriptors, replay --params, validation.

Every parameter has a flat dotted ROS name (``vehicle.mass``), a default, a one-line description
with the unit, a range or a list of choices. :func:`config_from_parameters` merges flat values over
a base configuration and validates every key (unknown key, wrong type, out of range, cross-field),
raising :class:`ConfigError` that names the key. :func:`load_params_files` reads ROS 2 params YAML.

Doubles accept ints (ROS 2 params files often write ``7`` for ``7.0``); bools are never numbers.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from pitchstab_ros.physics import VEHICLE_FIELDS, Vehicle, rate_derivative_to_L_over_V

from .messages import INPUT_NAMES, INPUT_TYPES

__all__ = [
    "PARAMETERS",
    "PARAMETERS_BY_NAME",
    "VEHICLE_KEYS",
    "ConfigError",
    "MonitorConfig",
    "ParameterSpec",
    "check_vehicle_complete",
    "config_from_parameters",
    "load_params_files",
]


@dataclass(frozen=True)
class ParameterSpec:
    """One parameter of the monitor (a ROS 2 parameter of the node, a key of a params file).

    ``min``/``max`` are inclusive unless ``min_exclusive``/``max_exclusive`` say otherwise (the
    description says so too). ``auto_or_number``: the value is the string ``"auto"`` or a double.
    ``read_only``: fixed at start-up (e.g. the subscription type of an input).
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


class ConfigError(ValueError):
    """A bad parameter: ``key`` names it, ``reason`` says why (str(e) = "key reason")."""

    def __init__(self, key: str, reason: str) -> None:
        self.key = key
        self.reason = reason
        super().__init__(f"{key} {reason}" if key else reason)


def _p(name, default, description, unit="", **kw) -> ParameterSpec:
    return ParameterSpec(name, default, description, unit, **kw)


_HALF_PI = 0.5 * math.pi

_VEHICLE = (
    _p("vehicle.name", "finned_missile", "vehicle name (for reports and the status text)"),
    _p("vehicle.mass", 4000.0, "mass m, kg (> 0)", "kg", min=0.0, min_exclusive=True, max=1e8),
    _p(
        "vehicle.pitch_inertia",
        65000.0,
        "pitch moment of inertia I about the c.g., kg m^2 (> 0)",
        "kg m^2",
        min=0.0,
        min_exclusive=True,
        max=1e10,
    ),
    _p(
        "vehicle.reference_area",
        2.14,
        "aerodynamic reference area S, m^2 (> 0)",
        "m^2",
        min=0.0,
        min_exclusive=True,
        max=1e4,
    ),
    _p(
        "vehicle.reference_length",
        1.65,
        "reference length L of the rate groups qL/V, m (> 0)",
        "m",
        min=0.0,
        min_exclusive=True,
        max=1e3,
    ),
    _p("vehicle.CL_alpha", 3.0, "lift-curve slope C_L_alpha, 1/rad", "1/rad", min=-1e3, max=1e3),
    _p("vehicle.CD", 0.3, "drag coefficient C_D (>= 0)", "", min=0.0, max=100.0),
    _p(
        "vehicle.Cm_alpha",
        -0.05,
        "static pitch-moment derivative C_m_alpha, 1/rad (< 0 statically stable)",
        "1/rad",
        min=-1e4,
        max=1e4,
    ),
    _p(
        "vehicle.Cm_alphadot",
        -5.0,
        "C_m_alphadot per rate group (see vehicle.rate_reference), 1/rad",
        "1/rad",
        min=-1e5,
        max=1e5,
    ),
    _p(
        "vehicle.Cm_q",
        -50.0,
        "pitch damping C_m_q per rate group (see vehicle.rate_reference), 1/rad",
        "1/rad",
        min=-1e5,
        max=1e5,
    ),
    _p(
        "vehicle.rate_reference",
        "L/V",
        "rate group of Cm_q and Cm_alphadot: 'L/V' (this package) or 'c/2V' (JSBSim, DATCOM; "
        "halved on load, L = c)",
        choices=("L/V", "c/2V"),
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
    ),
    _p(
        "inputs.alpha.enabled",
        False,
        "use measured alpha to scale the envelope (rad) and score the forecast; ticks wait for "
        "it, but a silent alpha never makes the level STALE",
    ),
)

_INPUT_TYPE_PARAMS = tuple(
    _p(
        f"inputs.{name}.type",
        INPUT_TYPES[name][0],
        f"message type of the {name} input (fixed at start-up)",
        choices=INPUT_TYPES[name],
        read_only=True,
    )
    for name in INPUT_NAMES
)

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

PARAMETERS: tuple[ParameterSpec, ...] = (
    _VEHICLE + _FLIGHT + _ATMOSPHERE + _FORECAST + _WARNINGS + _INPUTS_GENERAL
    + _INPUT_TYPE_PARAMS + _REGIME
)  # fmt: skip
PARAMETERS_BY_NAME: dict[str, ParameterSpec] = {p.name: p for p in PARAMETERS}


def _check_value(spec: ParameterSpec, value: Any) -> float | int | str | bool:
    """The validated value of one parameter (normalised type), or ConfigError naming the key."""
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


_DEFAULT_SCALE_HEIGHT = 7000.0  # m, the lower atmosphere (EQUATIONS §0)


@dataclass(frozen=True)
class MonitorConfig:
    """Typed, validated monitor configuration. Build with :meth:`defaults` or
    :func:`config_from_parameters`; never construct directly.

    ``vehicle`` has its rate derivatives already in the L/V convention of the paper.
    ``flight_path_angle`` and ``scale_height`` are None for ``"auto"``.
    """

    _items: tuple[tuple[str, Any], ...]
    vehicle: Vehicle
    vehicle_name: str
    flight_path_angle: float | None
    gamma_filter_s: float
    atmosphere_source: str
    scale_height: float | None
    fit_window_m: float
    horizon_s: float
    points: int
    rate_hz: float
    warn_time_s: float
    warn_damping_ratio: float
    marginal_damping_ratio: float
    warn_ratio: float
    error_ratio: float
    debounce_s: float
    stale_timeout_s: float
    filter_window_s: float
    filter_degree: int
    reset_jump_s: float
    thrust_required: bool
    alpha_enabled: bool
    input_types: tuple[tuple[str, str], ...]
    coasting_thrust_ratio: float
    min_climb_angle: float
    level_angle: float
    hysteresis: float

    @classmethod
    def defaults(cls) -> MonitorConfig:
        """The configuration with every parameter at its default."""
        return config_from_parameters({})

    @property
    def values(self) -> dict[str, Any]:
        """Every parameter, flat dotted name -> value (a copy)."""
        return dict(self._items)

    @property
    def default_scale_height(self) -> float:
        """Scale height used when the fit is degenerate, m (the fixed value, or 7000 m)."""
        return self.scale_height if self.scale_height is not None else _DEFAULT_SCALE_HEIGHT

    def input_type(self, name: str) -> str:
        """The configured message type of input ``name``."""
        return dict(self.input_types)[name]

    @property
    def required_inputs(self) -> tuple[str, ...]:
        """Inputs without which the level is STALE (in :data:`INPUT_NAMES` order)."""
        need = {"velocity", "altitude"}
        if self.atmosphere_source == "density":
            need.add("density")
        elif self.atmosphere_source == "pressure_temperature":
            need |= {"pressure", "temperature"}
        if self.thrust_required:
            need.add("thrust")
        return tuple(n for n in INPUT_NAMES if n in need)

    @property
    def used_inputs(self) -> tuple[str, ...]:
        """Inputs the monitor reads: the required ones, and alpha when enabled. Ticks wait for
        all of these (so the result does not depend on how topics interleave)."""
        used = set(self.required_inputs)
        if self.alpha_enabled:
            used.add("alpha")
        return tuple(n for n in INPUT_NAMES if n in used)


def config_from_parameters(
    values: Mapping[str, Any], base: MonitorConfig | None = None
) -> MonitorConfig:
    """Merge flat dotted ``values`` over ``base`` (or the defaults) and validate every key.

    Parameters
    ----------
    values : Mapping[str, Any]
        Flat parameter names (``"vehicle.mass"``) to values. Ints are accepted for doubles.
    base : MonitorConfig, optional
        The configuration to start from (default: :meth:`MonitorConfig.defaults`).

    Returns
    -------
    MonitorConfig

    Raises
    ------
    ConfigError
        Unknown key, wrong type, out of range, or a cross-field rule broken; ``.key`` names it.
    """
    merged: dict[str, Any] = (
        {p.name: p.default for p in PARAMETERS} if base is None else base.values
    )
    for key, value in values.items():
        spec = PARAMETERS_BY_NAME.get(key)
        if spec is None:
            close = [
                p.name for p in PARAMETERS if p.name.rsplit(".", 1)[-1] == key.rsplit(".", 1)[-1]
            ]
            hint = f"; did you mean {close[0]!r}?" if close else "; see PARAMETERS for the names"
            raise ConfigError(key, f"is not a parameter of the monitor{hint}")
        merged[key] = _check_value(spec, value)
    # Validate the defaults too (a base built elsewhere is trusted, but cheap to re-check).
    for spec in PARAMETERS:
        merged[spec.name] = _check_value(spec, merged[spec.name])
    return _build(merged)


def _build(v: dict[str, Any]) -> MonitorConfig:
    if v["warnings.marginal_damping_ratio"] < v["warnings.warn_damping_ratio"]:
        raise ConfigError(
            "warnings.marginal_damping_ratio",
            f"must be >= warnings.warn_damping_ratio ({v['warnings.warn_damping_ratio']!r}), "
            f"got {v['warnings.marginal_damping_ratio']!r}",
        )
    if v["warnings.error_ratio"] < v["warnings.warn_ratio"]:
        raise ConfigError(
            "warnings.error_ratio",
            f"must be >= warnings.warn_ratio ({v['warnings.warn_ratio']!r}), "
            f"got {v['warnings.error_ratio']!r}",
        )
    if (
        v["regime.level_angle"] * v["regime.hysteresis"]
        >= v["regime.min_climb_angle"] / v["regime.hysteresis"]
    ):
        raise ConfigError(
            "regime.level_angle",
            f"times regime.hysteresis must stay below regime.min_climb_angle / regime.hysteresis "
            f"(level and climbing must not overlap), got level_angle {v['regime.level_angle']!r}, "
            f"min_climb_angle {v['regime.min_climb_angle']!r}, "
            f"hysteresis {v['regime.hysteresis']!r}",
        )
    fpa = v["flight.flight_path_angle"]
    conv = v["vehicle.rate_reference"]
    try:
        vehicle = Vehicle(
            mass=v["vehicle.mass"],
            pitch_inertia=v["vehicle.pitch_inertia"],
            reference_area=v["vehicle.reference_area"],
            reference_length=v["vehicle.reference_length"],
            CL_alpha=v["vehicle.CL_alpha"],
            CD=v["vehicle.CD"],
            Cm_alpha=v["vehicle.Cm_alpha"],
            Cm_alphadot=rate_derivative_to_L_over_V(v["vehicle.Cm_alphadot"], conv),
            Cm_q=rate_derivative_to_L_over_V(v["vehicle.Cm_q"], conv),
        )
    except ValueError as exc:  # pragma: no cover - ranges above already exclude these
        raise ConfigError("vehicle", str(exc)) from exc
    sh = v["atmosphere.scale_height"]
    return MonitorConfig(
        _items=tuple(v.items()),
        vehicle=vehicle,
        vehicle_name=v["vehicle.name"],
        flight_path_angle=None if fpa == "auto" else float(fpa),
        gamma_filter_s=v["flight.gamma_filter_s"],
        atmosphere_source=v["atmosphere.source"],
        scale_height=None if sh == "auto" else float(sh),
        fit_window_m=v["atmosphere.fit_window_m"],
        horizon_s=v["forecast.horizon_s"],
        points=v["forecast.points"],
        rate_hz=v["forecast.rate_hz"],
        warn_time_s=v["warnings.warn_time_s"],
        warn_damping_ratio=v["warnings.warn_damping_ratio"],
        marginal_damping_ratio=v["warnings.marginal_damping_ratio"],
        warn_ratio=v["warnings.warn_ratio"],
        error_ratio=v["warnings.error_ratio"],
        debounce_s=v["warnings.debounce_s"],
        stale_timeout_s=v["inputs.stale_timeout_s"],
        filter_window_s=v["inputs.filter_window_s"],
        filter_degree=v["inputs.filter_degree"],
        reset_jump_s=v["inputs.reset_jump_s"],
        thrust_required=v["inputs.thrust.required"],
        alpha_enabled=v["inputs.alpha.enabled"],
        input_types=tuple((n, v[f"inputs.{n}.type"]) for n in INPUT_NAMES),
        coasting_thrust_ratio=v["regime.coasting_thrust_ratio"],
        min_climb_angle=v["regime.min_climb_angle"],
        level_angle=v["regime.level_angle"],
        hysteresis=v["regime.hysteresis"],
    )


_NODE_KEYS = ("/**",)

VEHICLE_KEYS: tuple[str, ...] = tuple(f"vehicle.{k}" for k in VEHICLE_FIELDS)


def check_vehicle_complete(values: Mapping[str, Any], where: str = "the parameters") -> None:
    """Raise ConfigError naming the first missing key when ``values`` gives a vehicle in part.

    A params file that sets any physical ``vehicle.*`` key must set all of :data:`VEHICLE_KEYS`:
    a vehicle half from a file and half from the defaults would be a vehicle nobody described.
    Single-parameter updates (the node's set-parameters callback) are not checked.
    """
    given = [k for k in VEHICLE_KEYS if k in values]
    if given and len(given) < len(VEHICLE_KEYS):
        missing = [k for k in VEHICLE_KEYS if k not in values]
        raise ConfigError(
            missing[0],
            f"is missing in {where}, which describes a vehicle in part (has {given[0]!r}); "
            f"a vehicle needs all of {list(VEHICLE_KEYS)} (missing {missing})",
        )


def _flatten(prefix: str, d: Mapping[str, Any], out: dict[str, Any], where: str) -> None:
    for k, val in d.items():
        if not isinstance(k, str):
            raise ConfigError(f"{prefix}{k}", f"in {where}: parameter names must be strings")
        name = f"{prefix}{k}"
        if isinstance(val, Mapping):
            _flatten(name + ".", val, out, where)
        else:
            out[name] = val


def load_params_files(
    paths: Sequence[str | Path], node_name: str = "pitchstab_monitor"
) -> dict[str, Any]:
    """Read ROS 2 params YAML files into flat dotted parameter names (later files win).

    The top-level keys read are ``"/**"``, ``node_name``, ``"/" + node_name`` and any
    ``"/<ns>/" + node_name``, each with a ``ros__parameters`` mapping; nested mappings are
    flattened (``vehicle: {mass: 1.0}`` -> ``"vehicle.mass"``). Other top-level keys (other
    nodes) are ignored. Values are not validated here: pass the result to
    :func:`config_from_parameters`.

    Raises
    ------
    ConfigError
        A missing file, bad YAML, or a node section without ``ros__parameters`` (names the file
        and the key).
    """
    out: dict[str, Any] = {}
    for p in paths:
        path = Path(p)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise ConfigError(
                "", f"params file {str(path)!r} cannot be read: {exc.strerror or exc}"
            ) from exc
        try:
            doc = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
            raise ConfigError(
                "", f"params file {str(path)!r} is not valid YAML{where}: {exc}"
            ) from exc
        if doc is None:
            continue
        if not isinstance(doc, Mapping):
            raise ConfigError(
                "",
                f"params file {str(path)!r} must map node names to ros__parameters, "
                f"got {type(doc).__name__}",
            )
        matched = False
        file_values: dict[str, Any] = {}
        for top, section in doc.items():
            top_s = str(top)
            if not (
                top_s in _NODE_KEYS
                or top_s == node_name
                or top_s.lstrip("/") == node_name
                or (top_s.startswith("/") and top_s.rsplit("/", 1)[-1] == node_name)
            ):
                continue
            matched = True
            if not isinstance(section, Mapping) or "ros__parameters" not in section:
                raise ConfigError(
                    f"{top_s}.ros__parameters",
                    f"is missing in params file {str(path)!r}; "
                    f"write '{top_s}: {{ros__parameters: ...}}'",
                )
            params = section["ros__parameters"]
            if params is None:
                continue
            if not isinstance(params, Mapping):
                raise ConfigError(
                    f"{top_s}.ros__parameters",
                    f"in params file {str(path)!r} must be a mapping, got {type(params).__name__}",
                )
            flat: dict[str, Any] = {}
            _flatten("", params, flat, repr(str(path)))
            file_values.update(flat)
        # The first file that describes a vehicle must describe all of it; later files may
        # change single keys (a tuned coefficient).
        if not any(k in out for k in VEHICLE_KEYS):
            check_vehicle_complete(file_values, f"params file {str(path)!r}")
        out.update(file_values)
        if not matched:
            raise ConfigError(
                "ros__parameters",
                f"params file {str(path)!r} has no section for node {node_name!r} "
                f"(top-level keys: {[str(k) for k in doc]}); use '/**' or '{node_name}'",
            )
    check_vehicle_complete(out, "params files " + ", ".join(repr(str(p)) for p in paths))
    return out
