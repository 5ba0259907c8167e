"""Scenario files: all shipped ones load and fly what their comments say; bad ones name the key."""

import copy
import math

import numpy as np
import pytest
import yaml
from vehicles import vehicle_document

from pitchstab_ros import paths
from pitchstab_ros.monitor.truth import envelope_peaks, last_zero_crossing
from pitchstab_ros.sim.analysis import summarize, y0_branch_initial_state
from pitchstab_ros.sim.dynamics import (
    ConstantAccelerationThrust,
    ExponentialAtmosphere,
    StandardAtmosphere,
)
from pitchstab_ros.sim.scenario import (
    ScenarioError,
    load_scenario,
    load_vehicle_file,
    scenario_from_mapping,
    scenario_names,
)

REQUIRED = {
    "coasting_ascent",
    "reentry_probe",
    "slender_reentry",
    "constant_acceleration",
    "constant_speed",
    "unstable_body",
}


def test_all_shipped_scenarios_load():
    names = scenario_names()
    assert set(names) >= REQUIRED
    for name in names:
        sc = load_scenario(name)
        assert sc.name == name  # the file name is the scenario name
        assert sc.description
        assert paths.vehicle_file(sc.vehicle_name).is_file()  # a shipped vehicle, by name
        text = paths.scenario_file(name).read_text()
        assert text.startswith(f"# {name}:"), "each file starts with a comment saying what it shows"
        assert set(sc.sensors) >= {"velocity", "altitude", "density", "thrust", "truth_alpha"}


def test_vehicle_files_load_with_rate_conversion(tmp_path):
    _name, v = load_vehicle_file("finned_missile")
    raw = vehicle_document("finned_missile")
    p = raw["/**"]["ros__parameters"]["vehicle"]
    assert v.Cm_q == p["Cm_q"] * (0.5 if p["rate_reference"] == "c/2V" else 1.0)
    p["rate_reference"] = "c/2V"
    f = tmp_path / "half.yaml"
    f.write_text(yaml.safe_dump(raw))
    _n, half = load_vehicle_file(str(f))
    assert half.Cm_q == pytest.approx(0.5 * v.Cm_q)  # docs/equations.md §12


@pytest.fixture(scope="module")
def flights():
    out = {}
    for name in REQUIRED:
        sc = load_scenario(name)
        traj = sc.simulate()
        out[name] = (sc, traj, summarize(sc, traj))
    return out


def test_reentry_probe_envelope_turns_near_the_critical_altitude_and_grows(flights):
    _sc, traj, f = flights["reentry_probe"]
    assert 60.0 <= traj.t_end <= 120.0  # demo length
    assert math.isfinite(f.critical_altitude_descent)
    # The true envelope turns within 1 km of the Sonin root X* for the path angle the probe
    # has when it gets there (gravity steepens the path: 1-2 km below the entry-angle value),
    # and grows before the end.
    assert abs(f.envelope_turn_altitude - f.critical_altitude_met) < 1000.0
    assert 0.0 < f.critical_altitude_descent - f.envelope_turn_altitude < 3000.0
    assert f.envelope_turn_growth > 1.1
    assert f.envelope_turn_t < traj.t_end - 15.0
    # The critical altitude is more than 30 s (warn_time_s) ahead at the start.
    assert 5.0 < f.warn_t < f.envelope_turn_t - 20.0


def test_coasting_ascent_stops_oscillating_above_the_critical_altitude(flights):
    _sc, traj, f = flights["coasting_ascent"]
    # Last zero of alpha within 3 km of Eq 17 (exact); none above +3 km.
    assert abs(f.last_zero_altitude - f.critical_altitude_ascent) < 3000.0
    assert float(traj.altitude(traj.t_end)) > f.critical_altitude_ascent + 20000.0
    t = np.linspace(f.last_zero_t + 0.1, traj.t_end, 2000)
    assert np.all(np.sign(traj.alpha(t)) == np.sign(traj.alpha(t[0])))


def test_coasting_ascent_starts_on_the_y0_branch():
    sc = load_scenario("coasting_ascent")
    atm = sc.model.atmosphere
    a0, ad0 = y0_branch_initial_state(
        sc.vehicle, atm.rho0, atm.beta, sc.initial.gamma0, sc.initial.altitude0, sc.initial.V0, 0.1
    )
    assert sc.initial.alpha0 == pytest.approx(a0, rel=2e-3)
    assert sc.initial.alpha_dot0 == pytest.approx(ad0, rel=2e-3)


def test_slender_reentry_stays_damped(flights):
    sc, traj, f = flights["slender_reentry"]
    assert isinstance(sc.model.atmosphere, StandardAtmosphere)
    assert not math.isfinite(f.sonin_negative_t)  # c' + 2bc > 0 throughout
    assert f.min_effective_damping_ratio > 0.025
    t = np.arange(0.0, traj.t_end, 1e-3)
    _tp, ap = envelope_peaks(t, traj.alpha(t))
    assert ap[-1] < ap[0] / 3.0


def test_constant_speed_and_acceleration_follow_eq8(flights):
    for name, A in (("constant_speed", 0.0), ("constant_acceleration", 20.0)):
        sc, traj, f = flights[name]
        assert isinstance(sc.model.thrust_law, ConstantAccelerationThrust)
        assert sc.model.thrust_law.A == A
        assert not sc.model.gravity
        t = np.linspace(0.0, traj.t_end, 401)
        V0 = sc.initial.V0
        assert np.max(np.abs(traj.velocity(t) - (V0 + A * t))) < 0.05  # cos α − 1 only
        assert np.ptp(traj.altitude(t)) < 50.0  # level
        assert f.min_effective_damping_ratio > 0.02  # damped, as the yaml says
        assert not math.isfinite(f.sonin_negative_t)
        assert len(sc.kicks) == 1


def test_unstable_body_diverges_without_oscillating(flights):
    sc, traj, f = flights["unstable_body"]
    assert sc.vehicle.Cm_alpha > 0.0
    assert traj.stop_reason == "alpha_limit"
    assert f.c_nonpositive_t == 0.0
    t = np.linspace(0.0, traj.t_end, 2000)
    assert last_zero_crossing(t, traj.alpha(t)) is None
    assert 5.0 < traj.t_end < 30.0


# ---- bad files --------------------------------------------------------------------------

BASE = {
    "vehicle": "reentry_probe",
    "initial": {"V0": 3000.0, "altitude0": 60000.0, "gamma0_deg": -30.0, "alpha0": 0.02},
    "atmosphere": {"model": "exponential", "rho0": 1.225, "scale_height": 7000.0},
    "thrust": {"law": "zero"},
    "duration": 10.0,
}


def _set(d, dotted, value):
    keys = dotted.split(".")
    for k in keys[:-1]:
        d = d.setdefault(k, {})
    if value is _DEL:
        del d[keys[-1]]
    else:
        d[keys[-1]] = value


_DEL = object()

BAD = [
    ("initial.V0", -3.0, "initial.V0 must be > 0"),
    ("initial.V0", "fast", "initial.V0 must be a finite number"),
    ("initial.gamma0_deg", _DEL, "missing key 'initial.gamma0_deg'"),
    ("initial.gamma0_deg", 120.0, "initial.gamma0_deg must be <= 90"),
    ("initial.V_0", 3.0, "unknown key 'initial.V_0'"),
    ("initial.q0", 0.1, None),  # fine alone ...
    ("duration", 0.0, "duration must be > 0"),
    ("duration", _DEL, "missing key 'duration'"),
    ("thrust.law", "rocket", "thrust.law must be one of"),
    ("thrust", {"law": "constant"}, "missing key 'thrust.T'"),
    ("thrust", {"law": "schedule", "table": [[0.0, 1.0], [0.0, 2.0]]}, "thrust.table"),
    ("thrust", {"law": "schedule", "table": [[0.0]]}, r"thrust.table\[0\]"),
    ("thrust", {"law": "constant_acceleration", "A": 5.0, "comp": True}, "thrust.comp"),
    ("atmosphere.beta", 1e-4, "scale_height or beta"),
    ("atmosphere.model", "martian", "atmosphere.model must be one of"),
    ("atmosphere.rho0", 0.0, "atmosphere.rho0 must be > 0"),
    ("gravity", "yes", "gravity must be true or false"),
    ("vehicle", "no_such_vehicle", "no vehicle named 'no_such_vehicle'"),
    ("vehicle", {"mass": 1.0}, "missing key 'vehicle.pitch_inertia'"),
    ("sensors", {"velocity": {"rate_hz": 0.0}}, "sensors.velocity.rate_hz must be > 0"),
    ("sensors", {"airspeed": {"rate_hz": 10.0}}, "unknown key 'sensors.airspeed'"),
    ("sensors", {"velocity": {"rate": 10.0}}, "unknown key 'sensors.velocity.rate'"),
    ("disturbances", {"kicks": [{"time": 20.0, "delta_q": 0.1}]}, r"disturbances.kicks\[0\].time"),
    ("disturbances", {"kicks": [{"time": 2.0}]}, r"disturbances.kicks\[0\].delta_q"),
    ("stop", {"max_alpha": -1.0}, "stop.max_alpha must be > 0"),
    ("seed", -2, "seed must be an integer >= 0"),
    ("colour", "red", "unknown key 'colour'"),
]


@pytest.mark.parametrize(("key", "value", "match"), BAD, ids=[b[0] for b in BAD])
def test_bad_scenario_names_the_key(tmp_path, key, value, match):
    data = copy.deepcopy(BASE)
    _set(data, key, value)
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(data))
    if match is None:
        assert load_scenario(str(f)).initial.q0 == 0.1
        return
    with pytest.raises(ScenarioError, match=match) as exc:
        load_scenario(str(f))
    assert str(f) in str(exc.value)  # the file is named too


def test_both_q0_and_alpha_dot0_is_an_error():
    data = copy.deepcopy(BASE)
    data["initial"].update(q0=0.1, alpha_dot0=0.1)
    with pytest.raises(ScenarioError, match="q0 or alpha_dot0"):
        scenario_from_mapping(data)


def test_unreadable_files(tmp_path):
    f = tmp_path / "broken.yaml"
    f.write_bytes(b"name: \xff\xfe\n")  # not UTF-8
    with pytest.raises(ScenarioError, match=r"broken\.yaml: cannot read the scenario \("):
        load_scenario(str(f))
    f.write_text("initial: [unclosed\n")
    with pytest.raises(
        ScenarioError, match=r"broken\.yaml: the scenario is not valid YAML at line 2, column 1 "
    ):
        load_scenario(str(f))
    f.write_text("- just\n- a list\n")
    with pytest.raises(ScenarioError, match="must be a YAML mapping"):
        load_scenario(str(f))
    with pytest.raises(ScenarioError, match="no scenario named 'nope'"):
        load_scenario("nope")


def test_standard_atmosphere_out_of_range_is_a_scenario_error():
    data = copy.deepcopy(BASE)
    data["atmosphere"] = {"model": "standard"}
    data["initial"]["altitude0"] = 95000.0
    with pytest.raises(ScenarioError, match="95000"):
        scenario_from_mapping(data)


def test_inline_vehicle_and_defaults():
    data = copy.deepcopy(BASE)
    _n, v = load_vehicle_file("reentry_probe")
    data["vehicle"] = {
        "name": "inline_probe",
        **{k: getattr(v, k) for k in ("mass", "pitch_inertia", "reference_area")},
        **{k: getattr(v, k) for k in ("reference_length", "CL_alpha", "CD", "Cm_alpha")},
        "Cm_alphadot": v.Cm_alphadot,
        "Cm_q": v.Cm_q,
    }
    del data["atmosphere"]
    sc = scenario_from_mapping(data, name="inline")
    assert sc.vehicle_name == "inline_probe" and sc.vehicle == v
    assert isinstance(sc.model.atmosphere, ExponentialAtmosphere)
    assert sc.model.atmosphere.beta == pytest.approx(1.0 / 7000.0)
    assert sc.model.gravity and sc.stop_altitude == 0.0
