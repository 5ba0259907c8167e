"""The node's mapping of the parameter table onto ROS 2, and its message helpers (no DDS)."""

from __future__ import annotations

import math

import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from node_harness import CONFIG
from rcl_interfaces.msg import ParameterType

from pitchstab_ros.monitor import (
    PARAMETERS,
    Assessment,
    ConfigError,
    InputError,
    Level,
    StatusFields,
    load_params_files,
)
from pitchstab_ros.ros.convert import (
    EnvelopeMessages,
    duration_msg,
    envelope_message,
    import_message,
    multiarray_message,
    status_message,
    time_msg,
)
from pitchstab_ros.ros.params import (
    check_ros_types,
    default_params_yaml,
    descriptor,
    is_rclpy_parameter,
    node_name_from_args,
    params_files_from_args,
    validate_values,
)

_KIND = {
    "double": ParameterType.PARAMETER_DOUBLE,
    "integer": ParameterType.PARAMETER_INTEGER,
    "string": ParameterType.PARAMETER_STRING,
    "bool": ParameterType.PARAMETER_BOOL,
}


@pytest.mark.parametrize("spec", PARAMETERS, ids=lambda s: s.name)
def test_descriptor_of_every_parameter(spec):
    d = descriptor(spec)
    assert d.name == spec.name and d.description.startswith(spec.description)
    assert d.read_only == spec.read_only
    if spec.auto_or_number:
        assert d.dynamic_typing
    else:
        assert d.type == _KIND[spec.kind]
    if spec.choices:
        assert all(c in d.additional_constraints for c in spec.choices)
    if spec.kind == "double" and spec.min is not None:
        r = d.floating_point_range[0]
        assert r.from_value == spec.min
        assert r.to_value == (math.inf if spec.max is None else spec.max)
    if spec.kind == "integer" and spec.min is not None:
        assert d.integer_range[0].from_value == spec.min


def test_shipped_config_is_the_generated_one():
    text = (CONFIG / "pitchstab.yaml").read_text()
    assert text == default_params_yaml(), (
        "config/pitchstab.yaml is out of date with PARAMETERS: regenerate it with "
        "`python -m pitchstab_ros.ros.params > config/pitchstab.yaml`"
    )


def test_shipped_config_sets_every_parameter_to_its_default():
    values = load_params_files([CONFIG / "pitchstab.yaml"])
    # Every parameter but the vehicle's, which comes from a vehicle file (commented out here).
    assert set(values) == {p.name for p in PARAMETERS if not p.name.startswith("vehicle.")}
    for p in PARAMETERS:
        if p.name.startswith("vehicle."):
            continue
        assert values[p.name] == p.default and type(values[p.name]) is type(p.default), p.name
    check_ros_types(values)  # doubles written with a decimal point
    for vehicle in sorted((CONFIG / "vehicles").glob("*.yaml")):
        cfg = validate_values(load_params_files([CONFIG / "pitchstab.yaml", vehicle]))
        assert cfg.vehicle_name == vehicle.stem


def test_start_up_checks_name_the_key():
    with pytest.raises(ConfigError, match=r"forecast\.horizon_s .*write 10\.0"):
        check_ros_types({"forecast.horizon_s": 10})
    check_ros_types({"forecast.points": 10, "atmosphere.scale_height": 7000})  # int, auto|number
    with pytest.raises(InputError, match=r"'thrust'.*geometry_msgs/msg/Twist.*accepted"):
        validate_values({"inputs.thrust.type": "geometry_msgs/msg/Twist"})
    with pytest.raises(ConfigError, match=r"vehicle\.mass must be > 0"):
        validate_values({"vehicle.mass": 0.0})
    assert validate_values({"use_sim_time": True, "qos_overrides./v.subscription.depth": 5})
    assert is_rclpy_parameter("qos_overrides./velocity.subscription.reliability")
    assert not is_rclpy_parameter("vehicle.mass")


def test_ros_arguments_parsing():
    argv = [
        "pitchstab_monitor",
        "--ros-args",
        "--params-file",
        "a.yaml",
        "-r",
        "__node:=m1",
        "--",
        "--params-file",
        "not_ros.yaml",
        "--ros-args",
        "--params-file",
        "b.yaml",
    ]
    assert params_files_from_args(argv) == ["a.yaml", "b.yaml"]
    assert node_name_from_args(argv) == "m1"
    assert node_name_from_args(["x"]) == "pitchstab_monitor"


def test_message_helpers():
    assert import_message("geometry_msgs/TwistStamped").__name__ == "TwistStamped"
    with pytest.raises(ValueError, match="not available"):
        import_message("no_such_pkg/msg/Nope")
    with pytest.raises(ValueError, match="pkg/msg/Type"):
        import_message("Float64")
    t = time_msg(1000.9999999996)
    assert (t.sec, t.nanosec) == (1001, 0)  # the nanosecond rounding carries
    d = duration_msg(2.5)
    assert (d.sec, d.nanosec) == (2, 500_000_000)
    m = multiarray_message("a,b", [1.0, math.nan])
    assert m.layout.dim[0].label == "a,b" and m.layout.dim[0].size == 2
    s = status_message(StatusFields(Level.ERROR, "n: stability", "msg", "", (("k", "v"),)), "hw")
    assert s.level == DiagnosticStatus.ERROR and s.hardware_id == "hw" and s.values[0].key == "k"


def test_envelope_messages_reuse_equals_fresh():
    import numpy as np

    b = EnvelopeMessages()
    tau = np.linspace(0.0, 10.0, 200)
    for scale in (1.0, 0.5):
        env = np.exp(-scale * tau)
        env[-3:] = np.nan  # undefined points are left out
        a = Assessment(12.5, Level.OK, "ok", "m", envelope_time=tau, envelope=env)
        fresh = envelope_message(a)
        reused = b.build(a)
        assert reused.header.stamp == fresh.header.stamp
        assert reused.joint_names == fresh.joint_names == ["alpha_envelope"]
        assert len(reused.points) == len(fresh.points) == 197
        for p, q in zip(reused.points, fresh.points, strict=True):
            assert list(p.positions) == list(q.positions)
            assert p.time_from_start == q.time_from_start
