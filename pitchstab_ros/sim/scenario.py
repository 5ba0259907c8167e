"""Scenario files (``config/scenarios/*.yaml``): a flight to simulate, and its sensors.

A scenario is a YAML mapping (SI units; angles in radians unless the key says ``_deg``)::

    name: reentry_probe                 # optional, default: the file name
    description: what the flight shows
    vehicle: reentry_probe              # a file of config/vehicles/, or an inline mapping
    initial: {V0: 3000.0, altitude0: 60000.0, gamma0_deg: -30.0, alpha0: 0.02}
                                        # + q0 (rad/s) or alpha_dot0 (rad/s), default q0 = 0
    atmosphere: {model: exponential, rho0: 1.225, scale_height: 7000.0}
                                        # or beta (1/m) instead of scale_height; model: standard
    thrust: {law: zero}                 # constant {T}; schedule {table: [[t, T], ...]};
                                        # constant_acceleration {A, gravity_compensation}
    gravity: true                       # false: g = 0 (the linear theory's assumption)
    g: 9.80665                          # optional
    disturbances: {kicks: [{time: 20.0, delta_q: 0.05}]}
    duration: 90.0                      # s of flight (stops earlier at the ground)
    stop: {altitude: 0.0, max_alpha: 0.6}
    seed: 1                             # noise seed
    sensors:                            # rate_hz, noise_std (absolute), noise_relative
      velocity: {rate_hz: 50.0, noise_std: 0.5}
      altitude: {rate_hz: 50.0, noise_std: 2.0}
      density: {rate_hz: 50.0, noise_relative: 0.005}
      thrust: {rate_hz: 50.0}
      truth_alpha: {rate_hz: 200.0}

Every key is checked: a missing, misspelt or out-of-range one raises :class:`ScenarioError`
naming the file and the key.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pitchstab_ros import paths
from pitchstab_ros.physics.vehicle import Vehicle
from pitchstab_ros.yamlfile import YamlFileError, read_yaml

from .equations import FlightModel
from .integrate import simulate
from .scenario_blocks import (
    DEFAULT_SENSORS,
    VEHICLE_KEYS,
    atmosphere_block,
    check_start,
    initial_block,
    kicks_block,
    model_block,
    sensors_block,
    stop_block,
    vehicle_block,
)
from .scenario_keys import KeyReader, ScenarioError
from .sensors import SampleStream, SensorSpec, sample_sensors
from .state import InitialState, PitchKick
from .trajectory import Trajectory

__all__ = [
    "DEFAULT_SENSORS",
    "VEHICLE_KEYS",
    "Scenario",
    "ScenarioError",
    "load_scenario",
    "load_vehicle_file",
    "scenario_from_mapping",
    "scenario_names",
]

_TOP_KEYS = (
    "name",
    "description",
    "vehicle",
    "initial",
    "atmosphere",
    "thrust",
    "gravity",
    "g",
    "disturbances",
    "duration",
    "stop",
    "seed",
    "sensors",
)
_VEHICLE_FILE_PATH = ("/**", "ros__parameters", "vehicle")


@dataclass(frozen=True)
class Scenario:
    """A loaded, validated scenario: the flight model, the initial state and the sensors."""

    name: str
    description: str
    vehicle_name: str
    model: FlightModel
    initial: InitialState
    duration: float
    kicks: tuple[PitchKick, ...] = ()
    sensors: Mapping[str, SensorSpec] = field(default_factory=lambda: dict(DEFAULT_SENSORS))
    seed: int = 0
    stop_altitude: float | None = 0.0
    max_alpha: float | None = None
    source: Path | None = None

    @property
    def vehicle(self) -> Vehicle:
        return self.model.vehicle

    def simulate(self, rtol: float = 1e-9) -> Trajectory:
        """Integrate the flight (DOP853, dense) over the scenario's duration."""
        return simulate(
            self.model,
            self.initial,
            self.duration,
            kicks=self.kicks,
            rtol=rtol,
            stop_altitude=self.stop_altitude,
            max_alpha=self.max_alpha,
        )

    def run(self, rtol: float = 1e-9) -> tuple[Trajectory, dict[str, SampleStream]]:
        """Simulate, then sample every sensor of the scenario (seeded noise)."""
        traj = self.simulate(rtol)
        return traj, sample_sensors(traj, self.sensors, self.seed)


def scenario_names() -> list[str]:
    """Names of the shipped scenarios (``config/scenarios/*.yaml``), sorted."""
    return sorted(p.stem for p in paths.config_file("scenarios").glob("*.yaml"))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a shipped scenario by name (``reentry_probe``) or a scenario file by path."""
    path, data = _read_file(paths.scenario_file, name_or_path, "scenario")
    return scenario_from_mapping(data, source=path)


def load_vehicle_file(name_or_path: str | Path) -> tuple[str, Vehicle]:
    """Read a vehicle file (ROS parameter format, ``/**: ros__parameters: vehicle: {...}``).

    Returns the vehicle's name and the :class:`Vehicle` (rate derivatives converted to qL/V).
    """
    path, data = _read_file(paths.vehicle_file, name_or_path, "vehicle file")
    block: Any = data
    for key in _VEHICLE_FILE_PATH:
        if not isinstance(block, Mapping) or key not in block:
            raise ScenarioError(
                f"{path}: not a vehicle file: no '{key}' key (expected "
                "/**: ros__parameters: vehicle: {{mass: ..., ...}})"
            )
        block = block[key]
    return vehicle_block(KeyReader(str(path)), block, "vehicle", default_name=path.stem)


def _read_file(
    resolve: Callable[[str], Path], name_or_path: str | Path, what: str
) -> tuple[Path, Any]:
    """(path, parsed YAML) of a shipped file by name or a file by path; ScenarioError if not."""
    try:
        path = resolve(str(name_or_path))
    except FileNotFoundError as exc:
        raise ScenarioError(str(exc)) from None
    try:
        return path, read_yaml(path, what)
    except YamlFileError as exc:
        raise ScenarioError(str(exc)) from None


def scenario_from_mapping(
    data: Any, source: Path | None = None, name: str | None = None
) -> Scenario:
    """Validate a scenario mapping (the parsed YAML) and build the :class:`Scenario`."""
    r = KeyReader(str(source) if source is not None else "scenario")
    if not isinstance(data, Mapping):
        raise r.error(f"a scenario must be a YAML mapping, got {type(data).__name__}")
    r.known(data, "", _TOP_KEYS)
    default_name = name or (source.stem if source is not None else "scenario")
    sc_name = r.text(data, "name", default=default_name)
    description = r.text(data, "description", default="")
    vehicle_name, vehicle = _scenario_vehicle(r, data, sc_name)
    initial = initial_block(r, data)
    model_name, atmosphere = atmosphere_block(r, data)
    model = model_block(r, data, vehicle, atmosphere)
    duration = r.positive(data, "duration", "", unit="s")
    kicks = kicks_block(r, data, duration)
    stop_altitude, max_alpha = stop_block(r, data)
    seed = r.integer(data, "seed", "", default=0)
    sensors = sensors_block(r, data)
    check_start(r, model, initial, stop_altitude, model_name)
    return Scenario(
        name=sc_name,
        description=description,
        vehicle_name=vehicle_name,
        model=model,
        initial=initial,
        duration=duration,
        kicks=kicks,
        sensors=sensors,
        seed=seed,
        stop_altitude=stop_altitude,
        max_alpha=max_alpha,
        source=source,
    )


def _scenario_vehicle(r: KeyReader, data: Mapping[str, Any], sc_name: str) -> tuple[str, Vehicle]:
    """``vehicle``: a shipped vehicle file by name (config/vehicles/), or an inline mapping."""
    v = r.get(data, "vehicle")
    if isinstance(v, str):
        try:
            return load_vehicle_file(v)
        except ScenarioError as exc:
            raise r.error(f"vehicle: {exc}") from None
    if isinstance(v, Mapping):
        return vehicle_block(r, v, "vehicle", default_name=sc_name)
    raise r.error(f"vehicle must be a vehicle file name (config/vehicles/) or a mapping, got {v!r}")
