"""The in-flight identification in the monitor on simulated flights (a reduced
``python -m pitchstab_ros.sim.validate_identification``): wrong vehicle files are caught within
3 cycles with the truth inside the bounds, the right file raises no model_mismatch."""

from __future__ import annotations

import math

import pytest

from pitchstab_ros.monitor import Level, Monitor
from pitchstab_ros.monitor.identify import IDENTIFICATION_LABELS
from pitchstab_ros.sim import validate_identification as vi
from pitchstab_ros.sim.scenario import load_scenario
from pitchstab_ros.sim.sensors import SensorSpec, monitor_samples, sample_sensors
from pitchstab_ros.sim.validate import monitor_config_for

CASES = {c[0]: c for c in vi.CASES}


@pytest.fixture(scope="module")
def constant_speed():
    sc = load_scenario("constant_speed")
    traj = sc.simulate()
    return sc, traj, vi._truth(traj)


def _assessments(sc, traj, overrides, seed=1):
    specs = dict(sc.sensors)
    specs["alpha"] = SensorSpec(vi.ALPHA_RATE_HZ, vi.ALPHA_NOISE_RAD)
    mon = Monitor(monitor_config_for(sc, overrides))
    out = []
    for s in monitor_samples(sample_sensors(traj, specs, seed)):
        out.extend(mon.push(s))
    return out


@pytest.mark.parametrize("case", ["right file", "Cm_q x3", "Cm_alpha x0.7", "Cm_alpha x1.3"])
def test_reduced_validation(constant_speed, case):
    """Ten seeds: a wrong file raises model_mismatch within 3 true pitch cycles of the first
    identifiable tick, the right one never; the truth inside ±2σ at the last identifiable tick
    at >= 8 of the 10 seeds (with a right ±2σ bound that passes 99 % of the time, with a bound
    half the true spread 34 %: both better than the two seeds both inside it replaces, 91 % and
    47 %; the 90 % target is measured over 20 seeds by the command)."""
    sc, traj, truth = constant_speed
    covered = 0
    for seed in range(1, 11):
        r = vi.fly(sc, traj, CASES[case], seed, truth)
        covered += bool(r.covered_Cm_alpha and r.covered_damping)
        if case == "right file":
            assert not r.mismatch
        else:
            assert r.mismatch and r.cycles_to_mismatch <= 3.0
    assert covered >= 8


def test_constant_acceleration_alpha_only_is_not_restarted_by_its_first_misfit():
    """Without q, constant_acceleration with C_m_alpha x0.7, seed 7: caught within 1 true pitch
    cycle of the first identifiable tick. Its first fit (1.01 cycles, 2.65 independent real
    equations for 3 parameters) left a misfit of 2.5e-5, the next one's 3.2e-4 was taken for
    a jump (10 times the mean), the sums started again, the oscillation left in the band (3.0
    to 3.6 noise stds) stayed under min_excitation and the mismatch came 18 cycles later."""
    sc = load_scenario("constant_acceleration")
    traj = sc.simulate()
    r = vi.fly(sc, traj, CASES["Cm_alpha x0.7"], 7, vi._truth(traj))
    assert r.mismatch and r.cycles_to_mismatch <= 1.0


def test_mismatch_warning_names_the_derivative_and_both_values(constant_speed):
    """C_m_alpha 30 % low in the file: WARN model_mismatch naming C_m_alpha, the identified value
    (near the true -0.6) and the file's (-0.42); the identification fields are filled in, in
    label order; with identification disabled they are empty and no mismatch is raised."""
    sc, traj, _truth = constant_speed
    base = {"inputs.alpha.enabled": True, "vehicle.Cm_alpha": -0.42}
    out = _assessments(sc, traj, {**base, "identification.enabled": True})
    mm = [a for a in out if a.reason == "model_mismatch"]
    assert mm and all(a.level is Level.WARN for a in mm)
    msg = mm[0].message
    assert "C_m_alpha" in msg and "vehicle file -0.42" in msg
    ident = mm[0].identification
    assert len(ident) == len(IDENTIFICATION_LABELS)
    i = dict(zip(IDENTIFICATION_LABELS, ident, strict=True))
    assert i["model_mismatch"] == 1.0 and i["identifiable"] == 1.0
    assert abs(i["Cm_alpha"] + 0.6) <= 3.0 * i["sigma_Cm_alpha"] + 0.01
    assert f"{i['Cm_alpha']:.4g}" in msg
    off = _assessments(sc, traj, base)
    assert all(a.identification == () and not a.identified for a in off)
    assert all(math.isnan(a.critical_altitude_identified_m) for a in off)
    assert not any(a.reason == "model_mismatch" for a in off)


@pytest.mark.parametrize("gyro", [None, vi.GYRO_NOISE_RAD_S])
def test_damping_resolution_from_the_published_sigma_and_state(constant_speed, gyro):
    """``damping_resolution``, the smallest |Δ(C_mq + C_mα̇)| the model check could flag, from
    the published σ_D, ρ and the vehicle file alone: k_sigma √(σ_D² + floor²) with the floor
    of b over its factor hσρV, i.e. 0.01 √(|C_mα|/(L hσρ)) without q (2·0.005√c/(hσρV), V
    cancels) and 0.01 |C_mq + C_mα̇| with q; NaN on every tick that is not identifiable."""
    sc, traj, _truth = constant_speed
    out, _file = vi.flown(sc, traj, CASES["right file"], 1, gyro_noise=gyro)
    k_sigma = monitor_config_for(sc, {}).ident_k_sigma
    v = sc.vehicle
    hs = v.reference_area / (2.0 * v.mass) * v.sigma
    i = {k: n for n, k in enumerate(IDENTIFICATION_LABELS)}
    assert IDENTIFICATION_LABELS[-1] == "damping_resolution"
    seen = 0
    for a in out:
        x = a.identification
        if not x:
            continue
        res = x[i["damping_resolution"]]
        if x[i["identifiable"]] == 0.0:
            assert math.isnan(res)
            continue
        assert x[i["pitch_rate_used"]] == float(gyro is not None)
        if gyro is None:
            floor = 0.01 * math.sqrt(abs(v.Cm_alpha) / (v.reference_length * hs * a.rho))
        else:
            floor = 0.01 * abs(v.Cm_q + v.Cm_alphadot)
        sd = x[i["sigma_Cm_q_plus_Cm_alphadot"]]
        assert res == pytest.approx(k_sigma * math.sqrt(sd * sd + floor * floor), rel=1e-9)
        assert res > k_sigma * sd
        seen += 1
    assert seen > 10


def test_table_prints(capsys, tmp_path):
    """The command prints its table and notes (one seed, one short case), and the plot of
    identified against file values is a PNG."""
    png = tmp_path / "ident.png"
    argv = ["constant_speed", "--seeds", "1", "--cases", "Cm_alpha x0.7", "--plot", str(png)]
    assert vi.main(argv) == 0
    text = capsys.readouterr().out
    assert "constant_speed" in text and "Cm_alpha x0.7" in text and "1/1" in text
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(SystemExit) as exc:
        vi.main(["constant_speed", "--cases", "nonsense"])
    assert exc.value.code == 2


def test_probe_alpha_only_right_file_seed_19_first_estimate_is_bounded():
    """reentry_probe, alpha only, right file, seed 19: the one false model_mismatch of 20
    seeds (C_m_alpha -0.1233 +- 0.0027 against -0.1 at the first identifiable update, t = 20.0
    s, 73.6 km, 1.01 cycles in the memory: 8.7 bounds from the truth, held 0.9 s). The phase
    between updates had kinks (and the window's rise steps) where √c grows x10 in the first
    cycle: the α noise leaked through the second difference into the band (the residual power
    1000 times the noise's). Now no mismatch, and the first estimate within 3 bounds of the
    truth."""
    sc = load_scenario("reentry_probe")
    traj = sc.simulate()
    r = vi.fly(sc, traj, CASES["right file"], 19, vi._truth(traj))
    assert not r.mismatch
    out, _file = vi.flown(sc, traj, CASES["right file"], 19)
    I = {k: n for n, k in enumerate(IDENTIFICATION_LABELS)}
    first = next(
        a.identification
        for a in out
        if a.identification and a.identification[I["identifiable"]] > 0.0
    )
    z = (first[I["Cm_alpha"]] - sc.vehicle.Cm_alpha) / first[I["sigma_Cm_alpha"]]
    assert abs(z) < 3.0 and first[I["sigma_Cm_alpha"]] < 0.01 * abs(sc.vehicle.Cm_alpha)
