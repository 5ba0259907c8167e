"""The blocks of a scenario file, each read and checked by one function (see :mod:`.scenario`
for the file format). Every function takes the file's :class:`~.scenario_keys.KeyReader` and
raises :class:`~.scenario_keys.ScenarioError` naming the file and the key."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from pitchstab_ros.physics.vehicle import POSITIVE_FIELDS, VEHICLE_FIELDS, Vehicle

from .atmospheres import Atmosphere, ExponentialAtmosphere, StandardAtmosphere
from .equations import FlightModel
from .scenario_keys import KeyReader, is_number
from .sensors import SIGNALS, SensorSpec
from .state import G0, InitialState, PitchKick, SimulationError
from .thrust import ConstantAccelerationThrust, ConstantThrust, Thrust, ThrustSchedule

VEHICLE_KEYS = ("name", *VEHICLE_FIELDS, "rate_reference")
SENSOR_KEYS = ("rate_hz", "noise_std", "noise_relative")
DEFAULT_SENSORS: dict[str, SensorSpec] = {
    "velocity": SensorSpec(50.0),
    "altitude": SensorSpec(50.0),
    "density": SensorSpec(50.0),
    "thrust": SensorSpec(50.0),
    "truth_alpha": SensorSpec(100.0),
}


def vehicle_block(r: KeyReader, block: Any, ctx: str, default_name: str) -> tuple[str, Vehicle]:
    """(name, Vehicle) of a mapping of vehicle parameters (rate derivatives converted to qL/V)."""
    if not isinstance(block, Mapping):
        raise r.error(f"{ctx} must be a mapping of vehicle parameters, got {block!r}")
    r.known(block, ctx, VEHICLE_KEYS)
    name = r.text(block, "name", ctx, default=default_name)
    values: dict[str, Any] = {}
    for key in VEHICLE_FIELDS:
        lo = 0.0 if key in POSITIVE_FIELDS else None
        values[key] = r.number(block, key, ctx, lo=lo, lo_open=lo is not None)
    if values["CD"] < 0.0:
        raise r.error(f"{ctx}.CD must be >= 0, got {values['CD']!r}")
    values["rate_reference"] = r.choice(block, "rate_reference", ctx, ("L/V", "c/2V"), "L/V")
    try:
        return name, Vehicle.from_mapping(values)
    except ValueError as exc:
        raise r.error(f"{ctx}: {exc}") from None


def initial_block(r: KeyReader, data: Mapping[str, Any]) -> InitialState:
    """``initial``: V0 (m/s), altitude0 (m), gamma0_deg, alpha0 (rad), q0 or alpha_dot0 (rad/s)."""
    ini = r.mapping(data, "initial")
    r.known(ini, "initial", ("V0", "altitude0", "gamma0_deg", "alpha0", "q0", "alpha_dot0"))
    gamma0_deg = r.number(ini, "gamma0_deg", "initial", lo=-90.0, hi=90.0, unit="deg")
    q0 = r.number(ini, "q0", "initial", unit="rad/s", default=None)
    alpha_dot0 = r.number(ini, "alpha_dot0", "initial", unit="rad/s", default=None)
    if q0 is not None and alpha_dot0 is not None:
        raise r.error("initial: give q0 or alpha_dot0, not both")
    return InitialState(
        V0=r.positive(ini, "V0", "initial", unit="m/s"),
        altitude0=r.number(ini, "altitude0", "initial", unit="m"),
        gamma0=math.radians(gamma0_deg),
        alpha0=r.number(ini, "alpha0", "initial", unit="rad", default=0.0),
        q0=q0,
        alpha_dot0=alpha_dot0,
    )


def atmosphere_block(r: KeyReader, data: Mapping[str, Any]) -> tuple[str, Atmosphere]:
    """``atmosphere``: (model name, model); exponential {rho0, scale_height or beta}, standard."""
    atm = r.mapping(data, "atmosphere", default={"model": "exponential"})
    model_name = r.choice(atm, "model", "atmosphere", ("exponential", "standard"), "exponential")
    if model_name == "standard":
        r.known(atm, "atmosphere", ("model",))
        return model_name, StandardAtmosphere()
    r.known(atm, "atmosphere", ("model", "rho0", "scale_height", "beta"))
    rho0 = r.positive(atm, "rho0", "atmosphere", unit="kg/m^3", default=1.225)
    if "scale_height" in atm and "beta" in atm:
        raise r.error("atmosphere: give scale_height or beta, not both")
    if "beta" in atm:
        beta = r.number(atm, "beta", "atmosphere", lo=0.0, unit="1/m")
    else:
        beta = 1.0 / r.positive(atm, "scale_height", "atmosphere", unit="m", default=7000.0)
    return model_name, ExponentialAtmosphere(rho0=rho0, beta=beta)


def thrust_block(r: KeyReader, data: Mapping[str, Any]) -> Thrust:
    """``thrust``: law zero, constant {T}, schedule {table} or constant_acceleration {A, ...}."""
    th = r.mapping(data, "thrust", default={"law": "zero"})
    law = r.choice(
        th, "law", "thrust", ("zero", "constant", "schedule", "constant_acceleration"), "zero"
    )
    if law == "zero":
        r.known(th, "thrust", ("law",))
        return ConstantThrust(0.0)
    if law == "constant":
        r.known(th, "thrust", ("law", "T"))
        return ConstantThrust(r.number(th, "T", "thrust", unit="N"))
    if law == "schedule":
        r.known(th, "thrust", ("law", "table"))
        return _thrust_schedule(r, th)
    r.known(th, "thrust", ("law", "A", "gravity_compensation"))
    return ConstantAccelerationThrust(
        A=r.number(th, "A", "thrust", unit="m/s^2"),
        gravity_compensation=r.boolean(th, "gravity_compensation", "thrust", default=False),
    )


def _thrust_schedule(r: KeyReader, th: Mapping[str, Any]) -> ThrustSchedule:
    """``thrust.table``: [[time_s, thrust_N], ...], times strictly increasing."""
    table = r.items(th, "table", "thrust", "[time_s, thrust_N] pairs")
    for i, row in enumerate(table):
        if not isinstance(row, list | tuple) or len(row) != 2 or not all(map(is_number, row)):
            raise r.error(
                f"thrust.table[{i}] must be a [time_s, thrust_N] pair of numbers, got {row!r}"
            )
    try:
        return ThrustSchedule(
            tuple(float(row[0]) for row in table), tuple(float(row[1]) for row in table)
        )
    except SimulationError as exc:
        raise r.error(f"thrust.table: {exc}") from None


def model_block(
    r: KeyReader, data: Mapping[str, Any], vehicle: Vehicle, atmosphere: Atmosphere
) -> FlightModel:
    """The flight model: the vehicle, the atmosphere, ``thrust``, ``gravity`` and ``g`` (m/s^2)."""
    thrust = thrust_block(r, data)
    gravity = r.boolean(data, "gravity", "", default=True)
    g = r.positive(data, "g", "", unit="m/s^2", default=G0)
    return FlightModel(
        vehicle=vehicle, atmosphere=atmosphere, thrust_law=thrust, gravity=gravity, g=g
    )


def kicks_block(r: KeyReader, data: Mapping[str, Any], duration: float) -> tuple[PitchKick, ...]:
    """``disturbances.kicks``: [{time (s, inside the flight), delta_q (rad/s)}, ...]."""
    dist = r.mapping(data, "disturbances", default={})
    r.known(dist, "disturbances", ("kicks",))
    kicks = []
    for i, raw in enumerate(r.items(dist, "kicks", "disturbances", "{time, delta_q}", [])):
        ctx = f"disturbances.kicks[{i}]"
        k = r.entry(raw, ctx, ("time", "delta_q"))
        t_k = r.number(k, "time", ctx, lo=0.0, lo_open=True, hi=duration, hi_open=True, unit="s")
        kicks.append(PitchKick(t_k, r.number(k, "delta_q", ctx, unit="rad/s")))
    return tuple(kicks)


def stop_block(r: KeyReader, data: Mapping[str, Any]) -> tuple[float | None, float | None]:
    """``stop``: (altitude m, default 0; max_alpha rad, default None)."""
    stop = r.mapping(data, "stop", default={})
    r.known(stop, "stop", ("altitude", "max_alpha"))
    altitude = r.number(stop, "altitude", "stop", unit="m", default=0.0)
    return altitude, r.positive(stop, "max_alpha", "stop", unit="rad", default=None)


def sensors_block(r: KeyReader, data: Mapping[str, Any]) -> dict[str, SensorSpec]:
    """``sensors``: {signal: {rate_hz, noise_std, noise_relative}}; DEFAULT_SENSORS if absent."""
    raw = r.mapping(data, "sensors", default=None)
    if raw is None:
        return dict(DEFAULT_SENSORS)
    r.known(raw, "sensors", tuple(SIGNALS))
    sensors = {}
    for sig, entry in raw.items():
        ctx = f"sensors.{sig}"
        spec = r.entry(entry, ctx, SENSOR_KEYS)
        sensors[str(sig)] = SensorSpec(
            rate_hz=r.positive(spec, "rate_hz", ctx, unit="Hz"),
            noise_std=r.number(spec, "noise_std", ctx, lo=0.0, default=0.0),
            noise_relative=r.number(spec, "noise_relative", ctx, lo=0.0, default=0.0),
        )
    return sensors


def check_start(
    r: KeyReader,
    model: FlightModel,
    initial: InitialState,
    stop_altitude: float | None,
    model_name: str,
) -> None:
    """The initial state must resolve (Eq 2) and lie above the stop, inside the atmosphere."""
    try:
        model.initial_vector(initial)
        if stop_altitude is not None and initial.altitude0 < stop_altitude:
            raise SimulationError(
                f"initial.altitude0 {initial.altitude0!r} m is below stop.altitude "
                f"{stop_altitude!r} m"
            )
        lo, hi = model.atmosphere.altitude_range
        if not lo <= initial.altitude0 <= hi:
            raise SimulationError(
                f"initial.altitude0 {initial.altitude0!r} m is outside the {model_name} "
                f"atmosphere's range [{lo:g}, {hi:g}] m"
            )
    except (SimulationError, ValueError) as exc:
        raise r.error(str(exc)) from None
