"""The parameter table, validation, params files, and message -> sample mapping."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from pitchstab_ros import physics
from pitchstab_ros.monitor import (
    INPUT_NAMES,
    INPUT_TYPES,
    PARAMETERS,
    PARAMETERS_BY_NAME,
    ConfigError,
    InputError,
    MonitorConfig,
    Signal,
    check_input_type,
    config_from_parameters,
    load_params_files,
    sample_from_message,
    stamp_to_seconds,
)

REPO = Path(__file__).resolve().parents[2]
VEHICLE_FILES = sorted((REPO / "config" / "vehicles").glob("*.yaml"))


# ---------------------------------------------------------------- the table
def test_table_has_the_contract_names_with_descriptions_and_units():
    names = {p.name for p in PARAMETERS}
    contract = [
        *(f"vehicle.{k}" for k in ("name", "mass", "pitch_inertia", "reference_area",
                                   "reference_length", "CL_alpha", "CD", "Cm_alpha",
                                   "Cm_alphadot", "Cm_q", "rate_reference")),
        "flight.flight_path_angle",
        "atmosphere.source", "atmosphere.scale_height", "atmosphere.fit_window_m",
        "forecast.horizon_s", "forecast.points", "forecast.rate_hz",
        *(f"warnings.{k}" for k in ("warn_time_s", "warn_damping_ratio",
                                    "marginal_damping_ratio", "warn_ratio", "error_ratio",
                                    "debounce_s")),
        "inputs.stale_timeout_s", "inputs.filter_window_s", "inputs.thrust.required",
        "inputs.alpha.enabled", *(f"inputs.{n}.type" for n in INPUT_NAMES),
    ]  # fmt: skip
    assert not set(contract) - names
    assert len(names) == len(PARAMETERS)
    for p in PARAMETERS:
        assert p.description, p.name
        if p.unit:
            assert p.unit in p.description or p.auto_or_number, p.name
        if p.name.endswith(".type"):
            assert p.read_only and p.choices == INPUT_TYPES[p.name.split(".")[1]]
        # Every default validates.
        config_from_parameters({p.name: p.default})
    assert PARAMETERS_BY_NAME["flight.flight_path_angle"].auto_or_number
    assert PARAMETERS_BY_NAME["warnings.warn_damping_ratio"].default == 0.02
    assert PARAMETERS_BY_NAME["warnings.marginal_damping_ratio"].default == 0.05


def test_every_parameter_with_a_field_becomes_a_monitor_config_attribute():
    """One edit adds a parameter: its MonitorConfig attribute comes from the table."""
    cfg = MonitorConfig.defaults()
    fields = [p for p in PARAMETERS if p.field is not None]
    assert len({p.field for p in fields}) == len(fields)
    for p in fields:
        want = None if p.auto_or_number and p.default == "auto" else p.default
        assert getattr(cfg, p.field) == want, p.name
    # A changed value reaches its attribute, with the type of its kind.
    for p in fields:
        if p.kind == "double" and not p.auto_or_number:
            lo = p.min if p.min is not None else 0.0
            hi = p.max if p.max is not None else lo + 2.0
            v = 0.5 * (lo + hi) if hi - lo < 1e6 else lo + 1.0
            try:
                got = config_from_parameters({p.name: v})
            except ConfigError:  # a cross-field rule (e.g. error_ratio >= warn_ratio)
                continue
            assert getattr(got, p.field) == v and isinstance(getattr(got, p.field), float)
    # The parameters without an attribute of their own go into vehicle and input_types.
    others = {p.name for p in PARAMETERS if p.field is None}
    assert others == {
        *(
            k
            for k in PARAMETERS_BY_NAME
            if k.startswith("vehicle.")
            and k != "vehicle.name"
            and not k.startswith("vehicle.tolerance.")  # the band's, MonitorConfig.tolerance_*
        ),
        *(f"inputs.{n}.type" for n in INPUT_NAMES),
    }


def test_defaults_and_values_roundtrip():
    cfg = MonitorConfig.defaults()
    vals = cfg.values
    assert vals["vehicle.mass"] == PARAMETERS_BY_NAME["vehicle.mass"].default
    assert config_from_parameters(vals) == cfg
    assert cfg.flight_path_angle is None and cfg.scale_height is None
    assert cfg.required_inputs == ("velocity", "altitude", "density", "thrust")
    vals["vehicle.mass"] = 1.0
    assert cfg.values["vehicle.mass"] != 1.0  # a copy


@pytest.mark.parametrize(
    ("values", "key", "words"),
    [
        ({"vehicle.mass": -1.0}, "vehicle.mass", "must be > 0 kg, got -1.0"),
        ({"vehicle.mass": 0}, "vehicle.mass", "must be > 0 kg"),
        ({"vehicle.mass": "heavy"}, "vehicle.mass", "must be a number"),
        ({"vehicle.mass": True}, "vehicle.mass", "must be a number"),
        ({"vehicle.mass": math.nan}, "vehicle.mass", "finite"),
        ({"vehicle.CD": -0.1}, "vehicle.CD", ">= 0"),
        ({"forecast.points": 200.0}, "forecast.points", "integer"),
        ({"forecast.points": 1}, "forecast.points", ">= 2"),
        ({"forecast.rate_hz": 0.0}, "forecast.rate_hz", "> 0"),
        ({"atmosphere.source": "sky"}, "atmosphere.source", "one of"),
        ({"atmosphere.scale_height": "soon"}, "atmosphere.scale_height", "'auto' or a number"),
        ({"flight.flight_path_angle": 3.0}, "flight.flight_path_angle", "<= 1.5708"),
        ({"vehicle.rate_reference": "q"}, "vehicle.rate_reference", "one of"),
        ({"inputs.thrust.required": "yes"}, "inputs.thrust.required", "bool"),
        ({"inputs.velocity.type": "std_msgs/msg/String"}, "inputs.velocity.type", "one of"),
        ({"vehicle.masss": 1.0}, "vehicle.masss", "not a parameter"),
        ({"mass": 1.0}, "mass", "did you mean 'vehicle.mass'"),
        ({"warnings.error_ratio": 1.5}, "warnings.error_ratio", ">= warnings.warn_ratio"),
        (
            {"warnings.marginal_damping_ratio": 0.01},
            "warnings.marginal_damping_ratio",
            ">= warnings.warn_damping_ratio",
        ),
        ({"regime.level_angle": 0.04}, "regime.level_angle", "must not overlap"),
    ],
)
def test_bad_values_name_the_key(values, key, words):
    with pytest.raises(ConfigError) as ei:
        config_from_parameters(values)
    assert ei.value.key == key
    assert words in str(ei.value)
    assert str(ei.value).startswith(key)


def test_contract_message_example():
    with pytest.raises(ConfigError, match=r"^vehicle\.mass must be > 0 kg, got -1\.0$"):
        config_from_parameters({"vehicle.mass": -1.0})


def test_ints_for_doubles_auto_and_base_merge():
    cfg = config_from_parameters({"vehicle.mass": 7, "atmosphere.scale_height": 7200})
    assert cfg.vehicle.mass == 7.0 and isinstance(cfg.values["vehicle.mass"], float)
    assert cfg.scale_height == 7200.0 and cfg.default_scale_height == 7200.0
    cfg2 = config_from_parameters({"forecast.horizon_s": 5.0}, base=cfg)
    assert cfg2.vehicle.mass == 7.0 and cfg2.horizon_s == 5.0
    cfg3 = config_from_parameters({"atmosphere.scale_height": "AUTO"}, base=cfg2)
    assert cfg3.scale_height is None and cfg3.default_scale_height == 7000.0


def test_rate_reference_converts_to_L_over_V():
    cfg = config_from_parameters(
        {"vehicle.Cm_q": -40.0, "vehicle.Cm_alphadot": -8.0, "vehicle.rate_reference": "c/2V"}
    )
    assert cfg.vehicle.Cm_q == -20.0 and cfg.vehicle.Cm_alphadot == -4.0  # docs/equations.md §12
    assert cfg.values["vehicle.Cm_q"] == -40.0  # the parameter keeps what was given


def test_required_inputs_follow_the_configuration():
    c = config_from_parameters(
        {"atmosphere.source": "pressure_temperature", "inputs.thrust.required": False}
    )
    assert c.required_inputs == ("velocity", "altitude", "pressure", "temperature")
    c = config_from_parameters({"atmosphere.source": "standard", "inputs.alpha.enabled": True})
    assert c.required_inputs == ("velocity", "altitude", "thrust")
    assert c.used_inputs == ("velocity", "altitude", "thrust", "alpha")


# ---------------------------------------------------------------- params files
@pytest.mark.parametrize("path", VEHICLE_FILES, ids=lambda p: p.stem)
def test_shipped_vehicle_files_load(path):
    values = load_params_files([path])
    cfg = config_from_parameters(values)
    want = physics.Vehicle.from_mapping({k.split(".", 1)[1]: v for k, v in values.items()})
    assert cfg.vehicle == want
    assert cfg.vehicle_name == path.stem


def test_at_least_the_issue_vehicles_are_shipped():
    stems = {p.stem for p in VEHICLE_FILES}
    assert {"finned_missile", "slender_reentry", "reentry_probe"} <= stems


def _write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_later_files_win_and_node_sections(tmp_path):
    a = _write(
        tmp_path, "a.yaml", "/**:\n  ros__parameters:\n    forecast:\n      horizon_s: 4.0\n"
    )
    b = _write(
        tmp_path,
        "b.yaml",
        "pitchstab_monitor:\n  ros__parameters:\n    forecast: {horizon_s: 6.0, points: 50}\n"
        "other_node:\n  ros__parameters:\n    forecast: {horizon_s: 99.0}\n",
    )
    c = _write(tmp_path, "c.yaml", "/ns/pitchstab_monitor:\n  ros__parameters:\n"
               "    inputs: {velocity: {type: nav_msgs/msg/Odometry}}\n")  # fmt: skip
    v = load_params_files([a, b, c])
    assert v == {
        "forecast.horizon_s": 6.0,
        "forecast.points": 50,
        "inputs.velocity.type": "nav_msgs/msg/Odometry",
    }
    assert load_params_files([b, a])["forecast.horizon_s"] == 4.0
    cfg = config_from_parameters(v)
    assert cfg.input_type("velocity") == "nav_msgs/msg/Odometry"


def test_bad_files_name_the_file_and_key(tmp_path):
    with pytest.raises(ConfigError, match=r"nope\.yaml"):
        load_params_files([tmp_path / "nope.yaml"])
    bad = _write(tmp_path, "bad.yaml", "/**:\n  ros__parameters: [\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml.*not valid YAML.*line"):
        load_params_files([bad])
    nopar = _write(tmp_path, "nopar.yaml", "/**:\n  parameters:\n    vehicle: {mass: 1.0}\n")
    with pytest.raises(ConfigError, match="ros__parameters") as ei:
        load_params_files([nopar])
    assert "nopar.yaml" in str(ei.value)
    other = _write(tmp_path, "other.yaml", "some_node:\n  ros__parameters: {a: 1}\n")
    with pytest.raises(ConfigError, match="no section for node 'pitchstab_monitor'"):
        load_params_files([other])


def test_vehicle_file_with_a_missing_key_is_rejected_naming_it(tmp_path):
    text = VEHICLE_FILES[0].read_text()
    lines = [ln for ln in text.splitlines() if not ln.strip().startswith("CD:")]
    p = _write(tmp_path, "partial.yaml", "\n".join(lines) + "\n")
    with pytest.raises(ConfigError) as ei:
        load_params_files([p])
    assert ei.value.key == "vehicle.CD"
    assert "partial.yaml" in str(ei.value)
    # Nor may a later file complete it: the first file that describes a vehicle gives all of it.
    q = _write(tmp_path, "cd.yaml", "/**:\n  ros__parameters:\n    vehicle: {CD: 0.4}\n")
    with pytest.raises(ConfigError) as ei:
        load_params_files([p, q])
    assert ei.value.key == "vehicle.CD"
    # A complete vehicle, then a file that tunes one coefficient: fine.
    assert load_params_files([VEHICLE_FILES[0], q])["vehicle.CD"] == 0.4


def test_vehicle_file_with_a_bad_value_names_the_key(tmp_path):
    text = VEHICLE_FILES[0].read_text()
    import re

    p = _write(tmp_path, "neg.yaml", re.sub(r"mass: [0-9.]+", "mass: -5.0", text))
    with pytest.raises(ConfigError) as ei:
        config_from_parameters(load_params_files([p]))
    assert ei.value.key == "vehicle.mass"
    assert "got -5.0" in str(ei.value)


# ---------------------------------------------------------------- messages
def _ros_messages():
    from geometry_msgs.msg import PointStamped, TwistStamped, Vector3Stamped, WrenchStamped
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import FluidPressure, Imu, NavSatFix, Temperature
    from std_msgs.msg import Float64

    return {
        "std_msgs/msg/Float64": Float64,
        "geometry_msgs/msg/TwistStamped": TwistStamped,
        "geometry_msgs/msg/Vector3Stamped": Vector3Stamped,
        "geometry_msgs/msg/PointStamped": PointStamped,
        "geometry_msgs/msg/WrenchStamped": WrenchStamped,
        "nav_msgs/msg/Odometry": Odometry,
        "sensor_msgs/msg/FluidPressure": FluidPressure,
        "sensor_msgs/msg/NavSatFix": NavSatFix,
        "sensor_msgs/msg/Temperature": Temperature,
        "sensor_msgs/msg/Imu": Imu,
    }


def _fill(msgtype: str, m, sec=12, nsec=500_000_000):
    if msgtype != "std_msgs/msg/Float64":
        m.header.stamp.sec = sec
        m.header.stamp.nanosec = nsec
    if msgtype == "std_msgs/msg/Float64":
        m.data = 4.5
    elif msgtype == "geometry_msgs/msg/TwistStamped":
        m.twist.linear.x, m.twist.linear.y, m.twist.linear.z = 3.0, 4.0, 12.0
    elif msgtype == "geometry_msgs/msg/Vector3Stamped":
        m.vector.x, m.vector.y, m.vector.z = 3.0, 4.0, 12.0
    elif msgtype == "geometry_msgs/msg/PointStamped":
        m.point.z = 1234.5
    elif msgtype == "geometry_msgs/msg/WrenchStamped":
        m.wrench.force.x = 900.0
        m.wrench.force.y = 5.0
    elif msgtype == "nav_msgs/msg/Odometry":
        m.twist.twist.linear.x, m.twist.twist.linear.z = 3.0, 4.0
        m.pose.pose.position.z = 777.0
    elif msgtype == "sensor_msgs/msg/FluidPressure":
        m.fluid_pressure = 54000.0
    elif msgtype == "sensor_msgs/msg/NavSatFix":
        m.altitude = 321.0
    elif msgtype == "sensor_msgs/msg/Temperature":
        m.temperature = -12.5
    elif msgtype == "sensor_msgs/msg/Imu":  # REP 103 body frame: nose up is about -y
        m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = 1.0, 0.75, -2.0
    return m


EXPECTED = {
    ("velocity", "std_msgs/msg/Float64"): (99.0, 4.5),
    ("velocity", "geometry_msgs/msg/TwistStamped"): (12.5, 13.0),
    ("velocity", "geometry_msgs/msg/Vector3Stamped"): (12.5, 13.0),
    ("velocity", "nav_msgs/msg/Odometry"): (12.5, 5.0),
    ("altitude", "std_msgs/msg/Float64"): (99.0, 4.5),
    ("altitude", "geometry_msgs/msg/PointStamped"): (12.5, 1234.5),
    ("altitude", "sensor_msgs/msg/NavSatFix"): (12.5, 321.0),
    ("altitude", "nav_msgs/msg/Odometry"): (12.5, 777.0),
    ("density", "std_msgs/msg/Float64"): (99.0, 4.5),
    ("pressure", "sensor_msgs/msg/FluidPressure"): (12.5, 54000.0),
    ("pressure", "std_msgs/msg/Float64"): (99.0, 4.5),
    ("temperature", "sensor_msgs/msg/Temperature"): (12.5, -12.5),
    ("temperature", "std_msgs/msg/Float64"): (99.0, 4.5),
    ("thrust", "std_msgs/msg/Float64"): (99.0, 4.5),
    ("thrust", "geometry_msgs/msg/WrenchStamped"): (12.5, 900.0),
    ("alpha", "std_msgs/msg/Float64"): (99.0, 4.5),
    ("pitch_rate", "std_msgs/msg/Float64"): (99.0, 4.5),
    ("pitch_rate", "sensor_msgs/msg/Imu"): (12.5, -0.75),
}


def test_every_accepted_type_is_mapped():
    assert set(EXPECTED) == {(n, t) for n, ts in INPUT_TYPES.items() for t in ts}


@pytest.mark.parametrize(("name", "msgtype"), sorted(EXPECTED))
def test_rclpy_messages_to_samples(name, msgtype):
    m = _fill(msgtype, _ros_messages()[msgtype]())
    s = sample_from_message(name, msgtype, m, receive_time=99.0)
    t, v = EXPECTED[(name, msgtype)]
    assert s.signal is Signal(name)
    assert s.t == pytest.approx(t, abs=1e-12)
    assert s.value == pytest.approx(v)


@pytest.mark.parametrize(("name", "msgtype"), sorted(EXPECTED))
def test_rosbags_messages_to_samples(name, msgtype):
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    cls = store.types[msgtype]
    # rosbags messages are frozen-free dataclasses: build them from defaults, then fill.
    m = _fill(msgtype, _default(store, msgtype))
    assert type(m) is cls
    s = sample_from_message(name, msgtype, m, receive_time=99.0)
    t, v = EXPECTED[(name, msgtype)]
    assert (s.t, s.value) == pytest.approx((t, v))


def _default(store, msgtype):
    """A rosbags message of ``msgtype`` with every field at its zero value."""
    import numpy as np

    cls = store.types[msgtype]
    fields = store.fielddefs[msgtype][1]
    args = []
    for _fname, (kind, spec) in fields:
        if kind == 1:  # base type
            args.append("" if spec[0] == "string" else 0)
        elif kind == 2:  # nested message
            args.append(_default(store, spec))
        else:  # arrays/sequences
            args.append(np.zeros(spec[1] if kind == 3 else 0, dtype=np.float64))
    return cls(*args)


def test_bad_types_and_messages_raise_input_error():
    with pytest.raises(InputError, match="accepted"):
        check_input_type("velocity", "std_msgs/msg/String")
    with pytest.raises(InputError, match="unknown input"):
        check_input_type("airspeed", "std_msgs/msg/Float64")
    check_input_type("velocity", "geometry_msgs/TwistStamped")  # short form accepted
    from std_msgs.msg import Float64

    with pytest.raises(InputError, match="lacks a field"):
        sample_from_message("velocity", "geometry_msgs/msg/TwistStamped", Float64(), 1.0)


def test_stamp_to_seconds():
    from builtin_interfaces.msg import Time

    assert stamp_to_seconds(Time(sec=5, nanosec=250_000_000)) == 5.25


def test_default_vehicle_is_the_shipped_finned_missile():
    """The table's vehicle defaults describe config/vehicles/finned_missile.yaml."""
    shipped = load_params_files([REPO / "config" / "vehicles" / "finned_missile.yaml"])
    defaults = MonitorConfig.defaults().values
    assert {k: defaults[k] for k in shipped} == shipped
