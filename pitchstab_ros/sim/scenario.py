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

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from pitchstab_ros import paths
from pitchstab_ros.physics.vehicle import VEHICLE_FIELDS, Vehicle

from .dynamics import (
    G0,
    ConstantAccelerationThrust,
    ConstantThrust,
    ExponentialAtmosphere,
    FlightModel,
    InitialState,
    PitchKick,
    SimulationError,
    StandardAtmosphere,
    ThrustSchedule,
    Trajectory,
    simulate,
)
from .sensors import SIGNALS, SampleStream, SensorSpec, sample_sensors

VEHICLE_KEYS = ("name", *VEHICLE_FIELDS, "rate_reference")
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
DEFAULT_SENSORS: dict[str, SensorSpec] = {
    "velocity": SensorSpec(50.0),
    "altitude": SensorSpec(50.0),
    "density": SensorSpec(50.0),
    "thrust": SensorSpec(50.0),
    "truth_alpha": SensorSpec(100.0),
}


class ScenarioError(ValueError):
    """A scenario file is missing, unreadable or has a bad key (the message names file and key)."""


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
    try:
        path = paths.scenario_file(str(name_or_path))
    except FileNotFoundError as exc:
        raise ScenarioError(str(exc)) from None
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ScenarioError(f"{path}: cannot read the scenario ({first})") from None
    return scenario_from_mapping(data, source=path)


def load_vehicle_file(name_or_path: str | Path) -> tuple[str, Vehicle]:
    """Read a vehicle file (ROS parameter format, ``/**: ros__parameters: vehicle: {...}``).

    Returns the vehicle's name and the :class:`Vehicle` (rate derivatives converted to qL/V).
    """
    try:
        path = paths.vehicle_file(str(name_or_path))
    except FileNotFoundError as exc:
        raise ScenarioError(str(exc)) from None
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ScenarioError(f"{path}: cannot read the vehicle file ({first})") from None
    block: Any = data
    for key in ("/**", "ros__parameters", "vehicle"):
        if not isinstance(block, Mapping) or key not in block:
            raise ScenarioError(
                f"{path}: not a vehicle file: no '{key}' key (expected "
                "/**: ros__parameters: vehicle: {{mass: ..., ...}})"
            )
        block = block[key]
    r = _Reader(str(path))
    return _vehicle(r, block, "vehicle", default_name=path.stem)


def scenario_from_mapping(
    data: Any, source: Path | None = None, name: str | None = None
) -> Scenario:
    """Validate a scenario mapping (the parsed YAML) and build the :class:`Scenario`."""
    where = str(source) if source is not None else "scenario"
    r = _Reader(where)
    if not isinstance(data, Mapping):
        raise ScenarioError(
            f"{where}: a scenario must be a YAML mapping, got {type(data).__name__}"
        )
    r.known(data, "", _TOP_KEYS)
    default_name = name or (source.stem if source is not None else "scenario")
    sc_name = r.text(data, "name", default=default_name)
    description = r.text(data, "description", default="")

    # Vehicle: a shipped file by name, or inline.
    v = r.get(data, "vehicle")
    if isinstance(v, str):
        try:
            vehicle_name, vehicle = load_vehicle_file(v)
        except ScenarioError as exc:
            raise ScenarioError(f"{where}: vehicle: {exc}") from None
    elif isinstance(v, Mapping):
        vehicle_name, vehicle = _vehicle(r, v, "vehicle", default_name=sc_name)
    else:
        raise ScenarioError(
            f"{where}: vehicle must be a vehicle file name (config/vehicles/) or a mapping, "
            f"got {v!r}"
        )

    # Initial state.
    ini = r.mapping(data, "initial")
    r.known(ini, "initial", ("V0", "altitude0", "gamma0_deg", "alpha0", "q0", "alpha_dot0"))
    gamma0_deg = r.number(ini, "gamma0_deg", "initial", lo=-90.0, hi=90.0, unit="deg")
    q0 = r.number(ini, "q0", "initial", unit="rad/s", default=None)
    alpha_dot0 = r.number(ini, "alpha_dot0", "initial", unit="rad/s", default=None)
    if q0 is not None and alpha_dot0 is not None:
        raise ScenarioError(f"{where}: initial: give q0 or alpha_dot0, not both")
    initial = InitialState(
        V0=r.number(ini, "V0", "initial", lo=0.0, lo_open=True, unit="m/s"),
        altitude0=r.number(ini, "altitude0", "initial", unit="m"),
        gamma0=math.radians(gamma0_deg),
        alpha0=r.number(ini, "alpha0", "initial", unit="rad", default=0.0),
        q0=q0,
        alpha_dot0=alpha_dot0,
    )

    # Atmosphere.
    atm = r.mapping(data, "atmosphere", default={"model": "exponential"})
    model_name = r.choice(atm, "model", "atmosphere", ("exponential", "standard"), "exponential")
    if model_name == "exponential":
        r.known(atm, "atmosphere", ("model", "rho0", "scale_height", "beta"))
        rho0 = r.number(
            atm, "rho0", "atmosphere", lo=0.0, lo_open=True, unit="kg/m^3", default=1.225
        )
        if "scale_height" in atm and "beta" in atm:
            raise ScenarioError(f"{where}: atmosphere: give scale_height or beta, not both")
        if "beta" in atm:
            beta = r.number(atm, "beta", "atmosphere", lo=0.0, unit="1/m")
        else:
            h = r.number(
                atm, "scale_height", "atmosphere", lo=0.0, lo_open=True, unit="m", default=7000.0
            )
            beta = 1.0 / h
        atmosphere: Any = ExponentialAtmosphere(rho0=rho0, beta=beta)
    else:
        r.known(atm, "atmosphere", ("model",))
        atmosphere = StandardAtmosphere()

    # Thrust.
    th = r.mapping(data, "thrust", default={"law": "zero"})
    law = r.choice(
        th, "law", "thrust", ("zero", "constant", "schedule", "constant_acceleration"), "zero"
    )
    if law == "zero":
        r.known(th, "thrust", ("law",))
        thrust: Any = ConstantThrust(0.0)
    elif law == "constant":
        r.known(th, "thrust", ("law", "T"))
        thrust = ConstantThrust(r.number(th, "T", "thrust", unit="N"))
    elif law == "schedule":
        r.known(th, "thrust", ("law", "table"))
        table = r.get(th, "table", "thrust")
        if not isinstance(table, list) or not table:
            raise ScenarioError(
                f"{where}: thrust.table must be a list of [time_s, thrust_N] pairs, got {table!r}"
            )
        times, values = [], []
        for i, row in enumerate(table):
            if (
                not isinstance(row, list | tuple)
                or len(row) != 2
                or not all(_is_number(x) for x in row)
            ):
                raise ScenarioError(
                    f"{where}: thrust.table[{i}] must be a [time_s, thrust_N] pair of numbers, "
                    f"got {row!r}"
                )
            times.append(float(row[0]))
            values.append(float(row[1]))
        try:
            thrust = ThrustSchedule(tuple(times), tuple(values))
        except SimulationError as exc:
            raise ScenarioError(f"{where}: thrust.table: {exc}") from None
    else:
        r.known(th, "thrust", ("law", "A", "gravity_compensation"))
        thrust = ConstantAccelerationThrust(
            A=r.number(th, "A", "thrust", unit="m/s^2"),
            gravity_compensation=r.boolean(th, "gravity_compensation", "thrust", default=False),
        )

    gravity = r.boolean(data, "gravity", "", default=True)
    g = r.number(data, "g", "", lo=0.0, lo_open=True, unit="m/s^2", default=G0)
    model = FlightModel(
        vehicle=vehicle, atmosphere=atmosphere, thrust_law=thrust, gravity=gravity, g=g
    )

    duration = r.number(data, "duration", "", lo=0.0, lo_open=True, unit="s")

    dist = r.mapping(data, "disturbances", default={})
    r.known(dist, "disturbances", ("kicks",))
    kicks_raw = r.get(dist, "kicks", "disturbances", default=[])
    if not isinstance(kicks_raw, list):
        raise ScenarioError(
            f"{where}: disturbances.kicks must be a list of {{time, delta_q}}, got {kicks_raw!r}"
        )
    kicks = []
    for i, k in enumerate(kicks_raw):
        ctx = f"disturbances.kicks[{i}]"
        if not isinstance(k, Mapping):
            raise ScenarioError(f"{where}: {ctx} must be a mapping {{time, delta_q}}, got {k!r}")
        r.known(k, ctx, ("time", "delta_q"))
        t_k = r.number(k, "time", ctx, lo=0.0, lo_open=True, hi=duration, hi_open=True, unit="s")
        kicks.append(PitchKick(t_k, r.number(k, "delta_q", ctx, unit="rad/s")))

    stop = r.mapping(data, "stop", default={})
    r.known(stop, "stop", ("altitude", "max_alpha"))
    stop_altitude = r.number(stop, "altitude", "stop", unit="m", default=0.0)
    max_alpha = r.number(stop, "max_alpha", "stop", lo=0.0, lo_open=True, unit="rad", default=None)

    seed = r.integer(data, "seed", "", default=0)

    sensors_raw = r.mapping(data, "sensors", default=None)
    if sensors_raw is None:
        sensors = dict(DEFAULT_SENSORS)
    else:
        r.known(sensors_raw, "sensors", tuple(SIGNALS))
        sensors = {}
        for sig, spec in sensors_raw.items():
            ctx = f"sensors.{sig}"
            if not isinstance(spec, Mapping):
                raise ScenarioError(
                    f"{where}: {ctx} must be a mapping {{rate_hz, noise_std, noise_relative}}, "
                    f"got {spec!r}"
                )
            r.known(spec, ctx, ("rate_hz", "noise_std", "noise_relative"))
            sensors[str(sig)] = SensorSpec(
                rate_hz=r.number(spec, "rate_hz", ctx, lo=0.0, lo_open=True, unit="Hz"),
                noise_std=r.number(spec, "noise_std", ctx, lo=0.0, default=0.0),
                noise_relative=r.number(spec, "noise_relative", ctx, lo=0.0, default=0.0),
            )

    try:
        model.initial_vector(initial)
        if initial.altitude0 < (stop_altitude if stop_altitude is not None else -math.inf):
            raise SimulationError(
                f"initial.altitude0 {initial.altitude0!r} m is below stop.altitude "
                f"{stop_altitude!r} m"
            )
        lo, hi = atmosphere.altitude_range
        if not lo <= initial.altitude0 <= hi:
            raise SimulationError(
                f"initial.altitude0 {initial.altitude0!r} m is outside the {model_name} "
                f"atmosphere's range [{lo:g}, {hi:g}] m"
            )
    except (SimulationError, ValueError) as exc:
        raise ScenarioError(f"{where}: {exc}") from None

    return Scenario(
        name=sc_name,
        description=description,
        vehicle_name=vehicle_name,
        model=model,
        initial=initial,
        duration=duration,
        kicks=tuple(kicks),
        sensors=sensors,
        seed=seed,
        stop_altitude=stop_altitude,
        max_alpha=max_alpha,
        source=source,
    )


# --------------------------------------------------------------------------------------------


def _is_number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def _vehicle(r: _Reader, block: Any, ctx: str, default_name: str) -> tuple[str, Vehicle]:
    if not isinstance(block, Mapping):
        raise ScenarioError(
            f"{r.where}: {ctx} must be a mapping of vehicle parameters, got {block!r}"
        )
    r.known(block, ctx, VEHICLE_KEYS)
    name = r.text(block, "name", ctx, default=default_name)
    values: dict[str, Any] = {}
    for key in VEHICLE_KEYS[1:-1]:
        lo = 0.0 if key in ("mass", "pitch_inertia", "reference_area", "reference_length") else None
        values[key] = r.number(block, key, ctx, lo=lo, lo_open=lo is not None)
    if values["CD"] < 0.0:
        raise ScenarioError(f"{r.where}: {ctx}.CD must be >= 0, got {values['CD']!r}")
    values["rate_reference"] = r.choice(block, "rate_reference", ctx, ("L/V", "c/2V"), "L/V")
    try:
        return name, Vehicle.from_mapping(values)
    except ValueError as exc:
        raise ScenarioError(f"{r.where}: {ctx}: {exc}") from None


class _Reader:
    """Typed look-ups that raise ScenarioError naming the file and the dotted key."""

    _MISSING = object()

    def __init__(self, where: str) -> None:
        self.where = where

    def _key(self, ctx: str, key: str) -> str:
        return f"{ctx}.{key}" if ctx else key

    def known(self, m: Mapping[str, Any], ctx: str, allowed: tuple[str, ...]) -> None:
        for k in m:
            if k not in allowed:
                raise ScenarioError(
                    f"{self.where}: unknown key {self._key(ctx, str(k))!r}; "
                    f"allowed here: {', '.join(allowed)}"
                )

    def get(self, m: Mapping[str, Any], key: str, ctx: str = "", default: Any = _MISSING) -> Any:
        if key in m:
            return m[key]
        if default is _Reader._MISSING:
            raise ScenarioError(f"{self.where}: missing key {self._key(ctx, key)!r}")
        return default

    def mapping(
        self, m: Mapping[str, Any], key: str, ctx: str = "", default: Any = _MISSING
    ) -> Any:
        v = self.get(m, key, ctx, default)
        if v is None and default is None:
            return None
        if not isinstance(v, Mapping):
            raise ScenarioError(f"{self.where}: {self._key(ctx, key)} must be a mapping, got {v!r}")
        return v

    def number(
        self,
        m: Mapping[str, Any],
        key: str,
        ctx: str = "",
        lo: float | None = None,
        hi: float | None = None,
        lo_open: bool = False,
        hi_open: bool = False,
        unit: str = "",
        default: Any = _MISSING,
    ) -> Any:
        v = self.get(m, key, ctx, default)
        if v is None and key not in m:
            return None
        name = self._key(ctx, key)
        u = f" {unit}" if unit else ""
        if not _is_number(v) or not math.isfinite(float(v)):
            raise ScenarioError(f"{self.where}: {name} must be a finite number{u}, got {v!r}")
        x = float(v)
        if lo is not None and (x < lo or (lo_open and x == lo)):
            op = ">" if lo_open else ">="
            raise ScenarioError(f"{self.where}: {name} must be {op} {lo:g}{u}, got {v!r}")
        if hi is not None and (x > hi or (hi_open and x == hi)):
            op = "<" if hi_open else "<="
            raise ScenarioError(f"{self.where}: {name} must be {op} {hi:g}{u}, got {v!r}")
        return x

    def integer(
        self, m: Mapping[str, Any], key: str, ctx: str = "", default: Any = _MISSING
    ) -> int:
        v = self.get(m, key, ctx, default)
        if not isinstance(v, int) or isinstance(v, bool) or v < 0:
            raise ScenarioError(
                f"{self.where}: {self._key(ctx, key)} must be an integer >= 0, got {v!r}"
            )
        return int(v)

    def boolean(
        self, m: Mapping[str, Any], key: str, ctx: str = "", default: Any = _MISSING
    ) -> bool:
        v = self.get(m, key, ctx, default)
        if not isinstance(v, bool):
            raise ScenarioError(
                f"{self.where}: {self._key(ctx, key)} must be true or false, got {v!r}"
            )
        return v

    def text(self, m: Mapping[str, Any], key: str, ctx: str = "", default: Any = _MISSING) -> str:
        v = self.get(m, key, ctx, default)
        if not isinstance(v, str):
            raise ScenarioError(f"{self.where}: {self._key(ctx, key)} must be a string, got {v!r}")
        return v

    def choice(
        self, m: Mapping[str, Any], key: str, ctx: str, options: tuple[str, ...], default: str
    ) -> str:
        v = self.get(m, key, ctx, default)
        if v not in options:
            raise ScenarioError(
                f"{self.where}: {self._key(ctx, key)} must be one of {', '.join(options)}, "
                f"got {v!r}"
            )
        return str(v)
