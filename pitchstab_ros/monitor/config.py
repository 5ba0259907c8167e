"""The monitor's validated configuration: :class:`MonitorConfig` and how it is built.

:func:`config_from_parameters` merges flat values over a base configuration and validates every
key (unknown key, wrong type, out of range, cross-field), raising :class:`ConfigError` that names
the key. The fields of :class:`MonitorConfig` come from the parameter table
(:data:`~.parameters.PARAMETERS`, each spec's ``field``), plus the derived ``vehicle`` and
``input_types``. ROS 2 params YAML files are read by :mod:`.params_file`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from pitchstab_ros.physics import Vehicle, rate_derivative_to_L_over_V

from .messages import INPUT_NAMES
from .parameters import PARAMETERS, PARAMETERS_BY_NAME, ConfigError, ParameterSpec

__all__ = [
    "PARAMETERS",
    "PARAMETERS_BY_NAME",
    "ConfigError",
    "MonitorConfig",
    "ParameterSpec",
    "config_from_parameters",
]

_DEFAULT_SCALE_HEIGHT = 7000.0  # m, the lower atmosphere (docs/equations.md §0)
_TYPES = {"double": float, "integer": int, "string": str, "bool": bool}


class _ConfigMethods:
    """What :class:`MonitorConfig` computes from its fields."""

    __slots__ = ()
    _items: tuple[tuple[str, Any], ...]
    scale_height: float | None
    atmosphere_source: str
    thrust_required: bool
    alpha_enabled: bool
    pitch_rate_enabled: bool
    input_types: tuple[tuple[str, str], ...]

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
        """Inputs the monitor reads: the required ones, and alpha, pitch_rate when enabled.
        Ticks wait for all of these (so the result does not depend on how topics interleave)."""
        used = set(self.required_inputs)
        if self.alpha_enabled:
            used.add("alpha")
        if self.pitch_rate_enabled:
            used.add("pitch_rate")
        return tuple(n for n in INPUT_NAMES if n in used)


def _field_type(spec: ParameterSpec) -> Any:
    t = float if spec.auto_or_number else _TYPES[spec.kind]
    return t | None if spec.auto_or_number else t


_FIELD_SPECS: tuple[ParameterSpec, ...] = tuple(p for p in PARAMETERS if p.field is not None)
if len({p.field for p in _FIELD_SPECS}) != len(_FIELD_SPECS):  # pragma: no cover - table bug
    raise RuntimeError("two parameters have the same MonitorConfig attribute")

MonitorConfig = dataclasses.make_dataclass(
    "MonitorConfig",
    [("_items", tuple), ("vehicle", Vehicle), ("input_types", tuple)]
    + [(p.field, _field_type(p)) for p in _FIELD_SPECS],
    bases=(_ConfigMethods,),
    frozen=True,
    module=__name__,
)
MonitorConfig.__doc__ = """Typed, validated monitor configuration. Build with :meth:`defaults` or
:func:`config_from_parameters`; never construct directly.

One attribute per parameter of :data:`PARAMETERS` that has a ``field`` (e.g. ``horizon_s`` for
``forecast.horizon_s``; an ``"auto"`` value is None), ``vehicle`` (a
:class:`~pitchstab_ros.physics.Vehicle` with its rate derivatives already in the L/V convention
of the paper) and ``input_types`` ((input, message type) pairs).
"""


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
        merged[key] = spec.check(value)
    # Validate the defaults too (a base built elsewhere is trusted, but cheap to re-check).
    for spec in PARAMETERS:
        merged[spec.name] = spec.check(merged[spec.name])
    _check_cross_fields(merged)
    return _build(merged)


def _check_cross_fields(v: dict[str, Any]) -> None:
    """The rules between parameters; ConfigError names the key to change."""
    for key, other in (
        ("warnings.marginal_damping_ratio", "warnings.warn_damping_ratio"),
        ("warnings.error_ratio", "warnings.warn_ratio"),
    ):
        if v[key] < v[other]:
            raise ConfigError(key, f"must be >= {other} ({v[other]!r}), got {v[key]!r}")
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


def _build(v: dict[str, Any]) -> MonitorConfig:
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
    fields: dict[str, Any] = {}
    for spec in _FIELD_SPECS:
        x = v[spec.name]
        if spec.auto_or_number:
            x = None if x == "auto" else float(x)
        fields[spec.field] = x  # type: ignore[index]
    return MonitorConfig(
        _items=tuple(v.items()),
        vehicle=vehicle,
        input_types=tuple((n, v[f"inputs.{n}.type"]) for n in INPUT_NAMES),
        **fields,
    )
