"""In-flight identification against the truth: fly scenarios with a wrong vehicle file, score it.

``python -m pitchstab_ros.sim.validate_identification`` prints one row per (scenario, vehicle
file) over the seeds, in two tables: without and with a measured pitch rate (``--pitch-rate``).
Each scenario is flown once by the nonlinear simulation (Eqs 1-3, the true vehicle of its file);
each seed samples its sensors with their noise plus a measured α (:data:`ALPHA_RATE_HZ`, white
noise :data:`ALPHA_NOISE_RAD`) and, in the second table, a gyro's q (the same rate, white noise
:data:`GYRO_NOISE_RAD_S`, ``inputs.pitch_rate.enabled``), and feeds them to a monitor configured
as :func:`pitchstab_ros.sim.validate.monitor_config_for` does, with ``identification.enabled``
and the vehicle file's derivative scaled by the case's factor.

Columns (over the seeds; "-" where there is nothing to count)
    mismatch: seeds with a model_mismatch at any tick (the identification's debounced flag, also
    when a more severe reason is shown). cycles: median and worst number of true pitch cycles
    (half the zero crossings of the true α) from the first identifiable tick to the first
    mismatch. cover: seeds whose true C_mα and C_mq + C_mα̇ both lie inside the identified ±2σ
    at the last identifiable tick (per derivative in brackets). z: mean / standard deviation over
    the seeds of (identified − true)/σ there, C_mα; C_mq + C_mα̇ (a mean away from 0 is a bias,
    a spread above 1 a σ too small). y_id err: the identified vehicle's
    critical altitude at the last converged tick before the true onset (the envelope turn of the
    true α) minus the true onset altitude, median and worst relative; y_file err the same for the
    file's forecast.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pitchstab_ros.monitor import Assessment, Monitor
from pitchstab_ros.monitor.identify import IDENTIFICATION_LABELS
from pitchstab_ros.monitor.truth import classify_truth

from .scenario import Scenario, load_scenario, scenario_names
from .sensors import SensorSpec, monitor_samples, sample_sensors
from .trajectory import Trajectory
from .validate_flight import TRUTH_RATE_HZ, monitor_config_for

__all__ = [
    "ALPHA_NOISE_RAD",
    "ALPHA_RATE_HZ",
    "CASES",
    "GYRO_NOISE_RAD_S",
    "IdentificationRun",
    "fly",
    "format_rows",
    "main",
]

NAN = math.nan
ALPHA_RATE_HZ = 100.0
ALPHA_NOISE_RAD = 0.0017  # 0.1 deg: a good air-data vane or an INS/air-data blend
GYRO_NOISE_RAD_S = 0.002  # 0.11 deg/s white at 100 Hz: a tactical MEMS gyro with vibration
# (label, parameter, factor) of the vehicle file; None: the right file.
CASES: tuple[tuple[str, str | None, float], ...] = (
    ("right file", None, 1.0),
    ("Cm_q x0.3", "vehicle.Cm_q", 0.3),
    ("Cm_q x3", "vehicle.Cm_q", 3.0),
    ("Cm_alpha x1.3", "vehicle.Cm_alpha", 1.3),
    ("Cm_alpha x0.7", "vehicle.Cm_alpha", 0.7),
)
# Scenarios whose α oscillates long enough to identify (the others are flown with the right
# file only: no false mismatch).
WRONG_FILE_SCENARIOS = (
    "reentry_probe",
    "constant_speed",
    "constant_acceleration",
    "slender_reentry",
)
_I = {k: i for i, k in enumerate(IDENTIFICATION_LABELS)}


@dataclass(frozen=True)
class IdentificationRun:
    """One seed of one case (SI; NaN where not reached)."""

    scenario: str
    case: str
    seed: int
    mismatch: bool
    cycles_to_mismatch: float
    covered_Cm_alpha: bool | None  # None: never identifiable
    covered_damping: bool | None
    y_truth: float  # true onset altitude (envelope turn), m
    y_identified: float  # identified critical altitude then, m
    y_file: float  # the file's then, m
    z_Cm_alpha: float = NAN  # (identified − true)/σ at the last identifiable tick
    z_damping: float = NAN


def _file_value(sc: Scenario, key: str) -> float:
    """The true derivative ``key`` (the shipped vehicle files give their rates per L/V)."""
    v = sc.vehicle
    return float(v.Cm_q if key == "vehicle.Cm_q" else v.Cm_alpha)


def flown(
    sc: Scenario,
    traj: Trajectory,
    case: tuple[str, str | None, float],
    seed: int,
    alpha_noise: float = ALPHA_NOISE_RAD,
    gyro_noise: float | None = None,
) -> tuple[list[Assessment], tuple[float, float]]:
    """The monitor's assessments on one seed of ``case`` over ``traj`` (α noise ``alpha_noise``
    rad; with ``gyro_noise`` rad/s a measured q too, ``inputs.pitch_rate.enabled``), and the
    vehicle file's (C_m_alpha, C_m_q + C_m_alphadot) it was given."""
    _label, key, factor = case
    overrides: dict[str, object] = {"inputs.alpha.enabled": True, "identification.enabled": True}
    if key is not None:
        overrides[key] = _file_value(sc, key) * factor
    specs = dict(sc.sensors)
    specs["alpha"] = SensorSpec(ALPHA_RATE_HZ, alpha_noise)
    if gyro_noise is not None:
        specs["pitch_rate"] = SensorSpec(ALPHA_RATE_HZ, gyro_noise)
        overrides["inputs.pitch_rate.enabled"] = True
    streams = sample_sensors(traj, specs, seed)
    monitor = Monitor(monitor_config_for(sc, overrides))
    out: list[Assessment] = []
    for s in monitor_samples(streams):
        out.extend(monitor.push(s))
    v = monitor.config.vehicle
    return out, (v.Cm_alpha, v.Cm_q + v.Cm_alphadot)


def fly(
    sc: Scenario,
    traj: Trajectory,
    case: tuple[str, str | None, float],
    seed: int,
    truth: tuple[np.ndarray, np.ndarray, float, float],
    alpha_noise: float = ALPHA_NOISE_RAD,
    gyro_noise: float | None = None,
) -> IdentificationRun:
    """Fly one seed of ``case`` over the simulated ``traj``; ``truth`` = (t, true α, onset time
    s or NaN, onset altitude m or NaN); ``gyro_noise`` (rad/s): with a measured q."""
    label = case[0]
    out, _file = flown(sc, traj, case, seed, alpha_noise, gyro_noise)
    t_true, a_true, t_onset, y_onset = truth
    ids = [a for a in out if a.identification]
    ok = [a for a in ids if a.identification[_I["identifiable"]] > 0.0]
    mm = [a for a in ids if a.identification[_I["model_mismatch"]] > 0.0]
    cycles = NAN
    if mm and ok:
        t0, t1 = ok[0].t, mm[0].t
        seg = a_true[(t_true >= t0) & (t_true <= t1)]
        cycles = 0.5 * float(np.count_nonzero(np.signbit(seg[1:]) != np.signbit(seg[:-1])))
    cov_a = cov_d = None
    z_a = z_d = NAN
    if ok:
        v = ok[-1].identification
        true_a, true_d = sc.vehicle.Cm_alpha, sc.vehicle.Cm_q + sc.vehicle.Cm_alphadot
        z_a = (v[_I["Cm_alpha"]] - true_a) / v[_I["sigma_Cm_alpha"]]
        z_d = (v[_I["Cm_q_plus_Cm_alphadot"]] - true_d) / v[_I["sigma_Cm_q_plus_Cm_alphadot"]]
        cov_a, cov_d = bool(abs(z_a) <= 2.0), bool(abs(z_d) <= 2.0)
    y_id = y_file = NAN
    if math.isfinite(t_onset):
        before = [a for a in out if a.t <= t_onset + 1e-9]
        y_id = next(
            (a.critical_altitude_identified_m for a in reversed(before) if a.identified
             and math.isfinite(a.critical_altitude_identified_m)),
            NAN,
        )  # fmt: skip
        y_file = next(
            (a.critical_altitude_m for a in reversed(before)
             if math.isfinite(a.critical_altitude_m)),
            NAN,
        )  # fmt: skip
    return IdentificationRun(
        sc.name, label, seed, bool(mm), cycles, cov_a, cov_d, y_onset, y_id, y_file, z_a, z_d
    )


def _truth(traj: Trajectory) -> tuple[np.ndarray, np.ndarray, float, float]:
    t = np.arange(0.0, traj.t_end, 1.0 / TRUTH_RATE_HZ)
    a = traj.sample(t).alpha
    event, t_ev = classify_truth(t, a)
    if event != "envelope_turn" or t_ev is None:
        return t, a, NAN, NAN
    return t, a, float(t_ev), float(traj.altitude(t_ev))


def run(
    scenarios: Sequence[str],
    seeds: Sequence[int],
    cases: Sequence[tuple[str, str | None, float]],
    alpha_noise: float = ALPHA_NOISE_RAD,
    gyro_noise: float | None = None,
) -> list[IdentificationRun]:
    """Every (scenario, case, seed); the wrong-file cases only for :data:`WRONG_FILE_SCENARIOS`;
    with a measured q of noise ``gyro_noise`` (rad/s) unless None."""
    runs = []
    for name in scenarios:
        sc = load_scenario(name)
        traj = sc.simulate()
        truth = _truth(traj)
        for case in cases:
            if case[1] is not None and sc.name not in WRONG_FILE_SCENARIOS:
                continue
            runs.extend(fly(sc, traj, case, s, truth, alpha_noise, gyro_noise) for s in seeds)
    return runs


def _pct(values: list[float]) -> str:
    v = [x for x in values if math.isfinite(x)]
    if not v:
        return "-"
    worst = max(v, key=abs)
    return f"{100.0 * float(np.median(v)):+.1f}% / {100.0 * worst:+.1f}%"


def _z(rs: Sequence[IdentificationRun]) -> str:
    """Mean and spread over the seeds of (identified − true)/σ of both derivatives: a mean
    away from 0 is a bias, a spread above 1 a σ too small."""
    out = []
    for z in ([r.z_Cm_alpha for r in rs], [r.z_damping for r in rs]):
        v = np.array([x for x in z if math.isfinite(x)])
        out.append(f"{v.mean():+.2f}/{v.std(ddof=1):.2f}" if v.size > 1 else "-")
    return "; ".join(out)


def format_rows(runs: Sequence[IdentificationRun]) -> str:
    """The table: one row per (scenario, case) over its seeds (module doc)."""
    groups: dict[tuple[str, str], list[IdentificationRun]] = {}
    for r in runs:
        groups.setdefault((r.scenario, r.case), []).append(r)
    head = ("scenario", "vehicle file", "seeds", "mismatch", "cycles med/max", "cover (a, d)",
            "y_id err med/worst", "y_file err med/worst", "z mean/sd (a; d)")  # fmt: skip
    rows = [head]
    for (name, case), rs in groups.items():
        n = len(rs)
        cyc = [r.cycles_to_mismatch for r in rs if math.isfinite(r.cycles_to_mismatch)]
        ca = [r.covered_Cm_alpha for r in rs if r.covered_Cm_alpha is not None]
        cd = [r.covered_damping for r in rs if r.covered_damping is not None]
        both = [a and d for a, d in zip(ca, cd, strict=True)]
        rel_id = [(r.y_identified - r.y_truth) / r.y_truth for r in rs]
        rel_f = [(r.y_file - r.y_truth) / r.y_truth for r in rs]
        rows.append(
            (
                name,
                case,
                str(n),
                f"{sum(r.mismatch for r in rs)}/{n}",
                f"{np.median(cyc):.1f}/{max(cyc):.1f}" if cyc else "-",
                f"{sum(both)}/{len(both)} ({sum(ca)}, {sum(cd)})" if both else "-",
                _pct(rel_id),
                _pct(rel_f),
                _z(rs),
            )
        )
    width = [max(len(r[i]) for r in rows) for i in range(len(head))]
    return "\n".join(
        "  ".join(c.ljust(w) for c, w in zip(r, width, strict=True)).rstrip() for r in rows
    )


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m pitchstab_ros.sim.validate_identification [SCENARIO ...] [--seeds N]``."""
    p = argparse.ArgumentParser(
        prog="python -m pitchstab_ros.sim.validate_identification",
        description="Fly scenarios with right and wrong vehicle files and a noisy measured alpha; "
        "score the in-flight identification against the true vehicle.",
    )
    p.add_argument("scenarios", nargs="*", help="scenario names (default: all shipped)")
    p.add_argument("--seeds", type=int, default=20, help="seeds per case (default 20)")
    p.add_argument(
        "--cases",
        nargs="+",
        default=None,
        help=f"case labels (default all: {[c[0] for c in CASES]})",
    )
    p.add_argument(
        "--plot",
        metavar="PNG",
        default=None,
        help="also plot identified against file values over time (the first scenario and case, "
        "seed 1) into this PNG file",
    )
    p.add_argument(
        "--alpha-noise",
        type=float,
        default=ALPHA_NOISE_RAD,
        help=f"alpha sensor noise, rad (default {ALPHA_NOISE_RAD:g}: 0.1 deg)",
    )
    p.add_argument(
        "--pitch-rate",
        choices=("both", "with", "without"),
        default="both",
        help="fly with a measured pitch rate q (gyro noise --gyro-noise), without, or both "
        "(two tables; default)",
    )
    p.add_argument(
        "--gyro-noise",
        type=float,
        default=GYRO_NOISE_RAD_S,
        help=f"pitch-rate sensor noise, rad/s (default {GYRO_NOISE_RAD_S:g})",
    )
    args = p.parse_args(argv)
    if args.seeds < 1:
        p.error("--seeds must be >= 1")
    if not (args.alpha_noise >= 0.0 and math.isfinite(args.alpha_noise)):
        p.error("--alpha-noise must be >= 0 rad")
    cases = CASES if args.cases is None else tuple(c for c in CASES if c[0] in args.cases)
    if not cases:
        p.error(f"no such case; known: {[c[0] for c in CASES]}")
    if not (args.gyro_noise >= 0.0 and math.isfinite(args.gyro_noise)):
        p.error("--gyro-noise must be >= 0 rad/s")
    modes = {"both": (False, True), "with": (True,), "without": (False,)}[args.pitch_rate]
    tables = []
    try:
        for with_q in modes:
            gyro = args.gyro_noise if with_q else None
            runs = run(
                args.scenarios or scenario_names(),
                range(1, args.seeds + 1),
                cases,
                args.alpha_noise,
                gyro,
            )
            head = "with pitch rate q" if with_q else "without pitch rate (alpha only)"
            tables.append(f"{head}:\n{format_rows(runs)}")
    except (ValueError, OSError) as exc:
        print(f"validate_identification: {exc}", file=sys.stderr)
        return 2
    if args.plot:
        from .identification_plot import plot_identification

        sc = load_scenario((args.scenarios or scenario_names())[0])
        gyro = args.gyro_noise if modes[-1] else None
        out, file_values = flown(sc, sc.simulate(), cases[0], 1, args.alpha_noise, gyro)
        plot_identification(
            sc, out, file_values, f"{sc.name}, vehicle file {cases[0][0]}", args.plot
        )
        print(f"plot: {args.plot}")
    print("\n\n".join(tables))
    print()
    print(__doc__.split("Columns", 1)[1].strip())
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
