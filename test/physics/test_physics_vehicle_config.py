"""Vehicle validation, unit conventions, and the shipped vehicle files meeting their roles."""

import math
import subprocess
import sys

import pytest
from vehicles import VEHICLES_DIR, vehicle_block

from pitchstab_ros.physics import (
    Vehicle,
    coasting_constants,
    critical_altitude_ascent,
    critical_altitude_descent,
    rate_derivative_to_L_over_V,
)

BETA, RHO0 = 1.0 / 7000.0, 1.225
GOOD = dict(
    mass=300.0,
    pitch_inertia=25.0,
    reference_area=0.8,
    reference_length=1.0,
    CL_alpha=1.5,
    CD=1.6,
    Cm_alpha=-0.3,
    Cm_alphadot=0.0,
    Cm_q=-0.5,
)


def test_mu_sigma():
    v = Vehicle(**GOOD)
    assert v.sigma == pytest.approx(300.0 * 1.0 / 25.0)
    assert v.mu(1.225) == pytest.approx(1.225 * 0.8 * 1.0 / 600.0)
    with pytest.raises(AttributeError):
        v.mass = 1.0  # frozen


@pytest.mark.parametrize("field", ["mass", "pitch_inertia", "reference_area", "reference_length"])
@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_vehicle_rejects_bad_geometry(field, bad):
    with pytest.raises(ValueError, match=field):
        Vehicle(**{**GOOD, field: bad})


@pytest.mark.parametrize("field", ["CL_alpha", "CD", "Cm_alpha", "Cm_alphadot", "Cm_q"])
def test_vehicle_rejects_nonfinite_coefficients(field):
    with pytest.raises(ValueError, match=field):
        Vehicle(**{**GOOD, field: math.nan})


def test_negative_drag_rejected():
    with pytest.raises(ValueError, match="CD must be >= 0"):
        Vehicle(**{**GOOD, "CD": -0.1})


def test_rate_convention():
    assert rate_derivative_to_L_over_V(-20.0, "L/V") == -20.0
    assert rate_derivative_to_L_over_V(-20.0, "c/2V") == -10.0
    with pytest.raises(ValueError, match="rate convention"):
        rate_derivative_to_L_over_V(-20.0, "qc/V")
    v = Vehicle.from_mapping({**GOOD, "rate_reference": "c/2V", "name": "x"})
    assert v.Cm_q == -0.25 and v.Cm_alphadot == 0.0
    with pytest.raises(ValueError, match="missing"):
        Vehicle.from_mapping({"mass": 1.0})


def _constants(name, gamma_deg):
    p = vehicle_block(name)
    v = Vehicle.from_mapping(p)
    return v, coasting_constants(v, RHO0, BETA, math.radians(gamma_deg))


def test_vehicle_files_are_ros_params_with_decimal_doubles():
    for path in sorted(VEHICLES_DIR.glob("*.yaml")):
        p = vehicle_block(path.stem)
        assert p["name"] == path.stem
        assert p["rate_reference"] in ("L/V", "c/2V")
        for k, val in p.items():
            if k not in ("name", "rate_reference"):
                assert isinstance(val, float), (path.name, k)


@pytest.mark.parametrize("gamma_deg", [-30.0, -45.0, -60.0])
def test_probe_descent_has_critical_altitude_5_to_40_km(gamma_deg):
    _v, (k1, k2, k3, _d0) = _constants("reentry_probe", gamma_deg)
    assert k1 > 0
    y = critical_altitude_descent(k1, k2, k3, BETA)
    assert 5000.0 < y < 40000.0


@pytest.mark.parametrize("gamma_deg", [-30.0, -60.0])
def test_slender_reentry_stays_damped(gamma_deg):
    _v, (k1, k2, k3, _d0) = _constants("slender_reentry", gamma_deg)
    assert k1 < 0
    assert critical_altitude_descent(k1, k2, k3, BETA) is None


@pytest.mark.parametrize("gamma_deg", [45.0, 60.0])
def test_finned_missile_ascent_critical_altitude_10_to_50_km(gamma_deg):
    _v, (k1, k2, _k3, _d0) = _constants("finned_missile", gamma_deg)
    assert k1 + k2 > 0
    assert 10000.0 < critical_altitude_ascent(k1, k2, BETA) < 50000.0


def test_unstable_body():
    v, (k1, k2, _k3, _d0) = _constants("unstable_body", 45.0)
    assert v.Cm_alpha > 0 and k1 + k2 < 0
    assert critical_altitude_ascent(k1, k2, BETA) is None


def test_physics_imports_no_ros_or_bag_libraries():
    code = (
        "import sys, pitchstab_ros.physics\n"
        "bad = [m for m in ('rclpy', 'mcap', 'rosbags', 'mcap_ros2') if m in sys.modules]\n"
        "print(bad); sys.exit(1 if bad else 0)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stdout + r.stderr
