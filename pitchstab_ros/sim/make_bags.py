"""Regenerate the sample bags: ``python -m pitchstab_ros.sim.make_bags [--out DIR] [NAME ...]``.

For every scenario of ``config/scenarios/`` (or the names given) this flies the scenario,
records exactly what ``pitchstab_sim --scenario NAME --record DIR --no-publish`` records (no
DDS), into ``DIR/NAME/`` (a rosbag2 directory: metadata.yaml + NAME_0.mcap), and writes
``DIR/README.md``: what each bag shows and what the monitor should say about it, with the
numbers measured on the flight (:mod:`pitchstab_ros.sim.analysis`). Deterministic: the same
scenario files give the same bags (the noise is seeded).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path

from pitchstab_ros import paths
from pitchstab_ros.bag import BagError

from .analysis import FlightSummary, summarize
from .scenario import Scenario, ScenarioError, load_scenario, scenario_names
from .timeline import TOPICS, build_steps, record_steps

COMMAND = "python -m pitchstab_ros.sim.make_bags"


def default_out() -> Path:
    """``bags/`` beside ``config/`` (the repository's bags directory in a source tree)."""
    return paths.share_dir() / "bags"


def make_bag(scenario: Scenario, out_dir: Path) -> tuple[Path, FlightSummary, int]:
    """Fly ``scenario`` and record it into ``out_dir/<name>``; returns (bag, summary, messages)."""
    traj, streams = scenario.run()
    steps = build_steps(streams)
    bag = record_steps(
        out_dir / scenario.name,
        steps,
        streams.keys(),
        overwrite=True,
        custom_data={
            "scenario": scenario.name,
            "vehicle": scenario.vehicle_name,
            "generator": "pitchstab_ros.sim.make_bags",
        },
    )
    n = sum(1 + len(s.samples) for s in steps)
    return bag, summarize(scenario, traj), n


def _km(x: float) -> str:
    return "n/a" if not math.isfinite(x) else f"{x / 1000.0:.1f} km"


def _s(x: float) -> str:
    return "n/a" if not math.isfinite(x) else f"{x:.1f} s"


def _verdict_reentry_probe(sc: Scenario, f: FlightSummary) -> str:
    later = ""
    if math.isfinite(f.sonin_positive_again_t):
        later = (
            f" Near {_km(f.sonin_positive_again_altitude)} "
            f"(t = {_s(f.sonin_positive_again_t)}) the probe approaches its terminal speed, "
            "the path steepens towards vertical, the coasting theory stops applying and "
            "c' + 2bc turns positive again (the true envelope shrinks again): the monitor may "
            "step back down from ERROR there."
        )
    return (
        "OK while the envelope shrinks and the critical altitude is far. WARN (critical "
        f"altitude ahead) from about t = {_s(f.warn_t)} ({_km(f.warn_altitude)}), when the "
        "forecast envelope-growth altitude is less than warn_time_s = 30 s ahead at the "
        f"sink rate. Forecast (Sonin root X*): {_km(f.critical_altitude_descent)} at the "
        f"entry angle, {_km(f.critical_altitude_met)} with the path angle the probe has when "
        "it gets there (gravity steepens the path). ERROR (envelope growing) once "
        f"c' + 2bc < 0: with perfect data from {_km(f.sonin_negative_altitude)} "
        f"(t = {_s(f.sonin_negative_t)}). Truth: the envelope turns at "
        f"{_km(f.envelope_turn_altitude)} (t = {_s(f.envelope_turn_t)}) and grows by "
        f"{100.0 * (f.envelope_turn_growth - 1.0):.0f} % below it; so the WARN leads the "
        f"true growth by about {f.envelope_turn_t - f.warn_t:.0f} s.{later}"
    )


def _verdict_coasting_ascent(sc: Scenario, f: FlightSummary) -> str:
    return (
        f"Forecast ascent critical altitude (Eq 17, exact Y0 zero) "
        f"{_km(f.critical_altitude_ascent)} at the initial 80 deg climb (the paper's factor "
        "5 puts it 13 m lower). WARN (critical altitude ahead) from about "
        f"t = {_s(f.warn_t)} ({_km(f.warn_altitude)}), when it is less than 30 s ahead at "
        "the climb rate. With perfect data c' + 2bc turns negative from "
        f"{_km(f.sonin_negative_altitude)} (t = {_s(f.sonin_negative_t)}): in a coasting "
        "climb the air thins faster than the damping acts, so the WKB envelope grows and "
        "ERROR (envelope growing) is the expected reading from there. Truth: alpha crosses "
        f"zero for the last time at {_km(f.last_zero_altitude)} (t = {_s(f.last_zero_t)}), "
        f"{(f.last_zero_altitude - f.critical_altitude_ascent) / 1000.0:+.1f} km from the "
        "forecast; above it alpha drifts without oscillating (tumbling). The last zero of a "
        "general ascent lies anywhere from about 21 km below the critical altitude to "
        "shortly above it (Sturm separation); this flight is set on the Y0 branch, whose "
        "last zero is the critical altitude."
    )


def _verdict_unstable_body(sc: Scenario, f: FlightSummary) -> str:
    return (
        "ERROR at once: c < 0 (statically unstable, C_m_alpha > 0) from the first "
        f"assessment. Truth: alpha grows from {sc.initial.alpha0:g} rad to "
        f"{f.alpha_max:.2f} rad in {f.t_end:.1f} s without crossing zero; the bag ends "
        "there."
    )


def _verdict_slender_reentry(sc: Scenario, f: FlightSummary) -> str:
    return (
        "OK throughout: no critical altitude (k1 < 0 in descent), c' + 2bc > 0 all the way "
        f"down, effective damping ratio at least {f.min_effective_damping_ratio:.3f} "
        f"(at t = {_s(f.min_effective_damping_ratio_t)}), above the 0.02 WARN threshold "
        "(the status text may call it marginal, < 0.05). No WARN, no ERROR."
    )


def _verdict_constant_speed(sc: Scenario, f: FlightSummary) -> str:
    return (
        "OK throughout, marginal damping: the effective damping ratio is "
        f"{f.min_effective_damping_ratio:.3f}, between the 0.02 WARN threshold and 0.05 "
        "(V̇ = 0: the constant-acceleration forms with A = 0, Eqs 30-31). No WARN, no ERROR."
    )


def _verdict_constant_acceleration(sc: Scenario, f: FlightSummary) -> str:
    return (
        "OK throughout (A = 20 m/s^2, level: Eqs 19-29). Effective damping ratio at least "
        f"{f.min_effective_damping_ratio:.3f}; the envelope follows "
        "Eq 29 and the kick at 20 s damps out faster than the initial disturbance. No WARN, "
        "no ERROR."
    )


def _verdict_other(sc: Scenario, f: FlightSummary) -> str:
    bits = []
    if math.isfinite(f.c_nonpositive_t):
        bits.append(f"ERROR (c <= 0) from t = {_s(f.c_nonpositive_t)}")
    if math.isfinite(f.sonin_negative_t):
        bits.append(f"ERROR (envelope growing) from {_km(f.sonin_negative_altitude)}")
    return "; ".join(bits) or "OK (c' + 2bc > 0 throughout, with perfect data)"


_VERDICTS = {
    "reentry_probe": _verdict_reentry_probe,
    "coasting_ascent": _verdict_coasting_ascent,
    "unstable_body": _verdict_unstable_body,
    "slender_reentry": _verdict_slender_reentry,
    "constant_speed": _verdict_constant_speed,
    "constant_acceleration": _verdict_constant_acceleration,
}


def _verdict(sc: Scenario, f: FlightSummary) -> str:
    """What the monitor should say, from the physics (the numbers are from this flight)."""
    return _VERDICTS.get(f.name, _verdict_other)(sc, f)


def readme_text(rows: list[tuple[Scenario, FlightSummary, Path, int]], out_dir: Path) -> str:
    """bags/README.md for the bags just written."""
    lines = [*_README_HEAD, *_topics_table(), *_README_BAGS_HEAD]
    lines += [*_bags_table(rows), ""]
    for sc, f, _bag, _n in rows:
        lines += _flight_section(sc, f)
    lines += _README_METHOD
    return "\n".join(lines)


_README_HEAD = [
    "# Sample flight bags",
    "",
    "One rosbag2 bag (metadata.yaml version 9 + MCAP, zstd chunks) per scenario of",
    "`config/scenarios/`, recorded by the simulator (`pitchstab_ros.sim`: the nonlinear",
    "Eqs 1-3 with gravity unless the scenario says `gravity: false`). Regenerate them all,",
    "and this file, with",
    "",
    "```",
    f"{COMMAND}            # or: ./run shell {COMMAND}",
    "```",
    "",
    "(one bag: `pitchstab_sim --scenario NAME --record bags/NAME --no-publish --overwrite`).",
    "The noise is seeded, so the bags are reproducible.",
    "",
    "## Topics",
    "",
    "| topic | type | QoS | content |",
    "|---|---|---|---|",
]
_TOPIC_CONTENT = {
    "clock": "sim time, published before the samples of that time",
    "velocity": "airspeed V, m/s (noisy)",
    "altitude": "altitude y, m (noisy)",
    "density": "air density, kg/m^3 (noisy)",
    "thrust": "thrust T, N",
    "alpha": "measured angle of attack, rad (only if the scenario has an alpha sensor)",
    "truth_alpha": "true angle of attack, rad (for scoring, never a monitor input)",
    "pitch_rate": "measured pitch rate q, rad/s (only if the scenario has a pitch_rate sensor)",
}
_README_BAGS_HEAD = [
    "",
    "Log time = sim time, starting at 0 (the std_msgs/Float64 samples carry no header).",
    "Sensor rates and noise are per scenario (see each YAML file).",
    "",
    "## The bags",
    "",
    "| bag | flight | duration | altitude | speed | messages | size |",
    "|---|---|---|---|---|---|---|",
]
_README_METHOD = [
    "## How the numbers were measured",
    "",
    "- *Forecast* altitudes: the physics core (Eqs 11-18) at the scenario's initial flight",
    "  path angle and exponential atmosphere (rho0, 1/beta as in the YAML).",
    "- *With perfect data*: b, c of Eqs 5-6 along the simulated state (V, rho, T and their",
    "  rates taken from the simulation), c' by differences at 200 Hz, sustained for 1 s:",
    "  what a monitor fed noise-free inputs computes. The monitor sees noisy samples and",
    "  filters them, so its times lag these by its filter delay.",
    "- *Truth*: the simulated alpha at 200 Hz. Envelope = mean of two successive half-cycle",
    "  peaks of |alpha| (so a slow offset does not bias it); the turn is the first envelope",
    "  minimum followed by three growing cycles; the last zero is the last sign change.",
    "",
]


def _topics_table() -> list[str]:
    """One row a topic: name, type, QoS, content."""
    rows = []
    for k, spec in TOPICS.items():
        name = spec.name if spec.name.startswith("/") else "/" + spec.name
        qos = (
            "best effort, volatile, keep last 10"
            if spec.qos == "sensor"
            else ("reliable, volatile, keep last 10")
        )
        rows.append(f"| `{name}` | {spec.msgtype} | {qos} | {_TOPIC_CONTENT[k]} |")
    return rows


def _bags_table(rows: list[tuple[Scenario, FlightSummary, Path, int]]) -> list[str]:
    """One row a bag: vehicle, duration, altitudes, speeds, messages, size."""
    out = []
    for sc, f, bag, n in rows:
        size = sum(p.stat().st_size for p in bag.iterdir() if p.is_file())
        out.append(
            f"| `{bag.name}/` | {sc.vehicle_name} | {f.t_end:.1f} s ({f.stop_reason}) | "
            f"{_km(f.altitude_start)} to {_km(f.altitude_end)} | {f.V_start:.0f} to "
            f"{f.V_end:.0f} m/s | {n} | {size / 1024:.0f} KiB |"
        )
    return out


def _flight_section(sc: Scenario, f: FlightSummary) -> list[str]:
    """The section of one flight: description, facts, what the monitor should say."""
    return [
        f"### {sc.name}",
        "",
        sc.description.strip(),
        "",
        f"- Vehicle `{sc.vehicle_name}`, scenario `config/scenarios/{sc.name}.yaml`.",
        f"- Pitch frequency {f.pitch_frequency_min:.3g} to {f.pitch_frequency_max:.3g} Hz; "
        f"largest |alpha| {f.alpha_max:.3f} rad."
        if math.isfinite(f.pitch_frequency_min)
        else f"- No oscillation (c <= 0); largest |alpha| {f.alpha_max:.3f} rad.",
        f"- **Monitor should say:** {_verdict(sc, f)}",
        "",
    ]


def main(argv: Sequence[str] | None = None) -> int:
    """Write the bags and bags/README.md; returns the exit status."""
    p = argparse.ArgumentParser(prog=COMMAND, description=__doc__.splitlines()[0])
    p.add_argument("names", nargs="*", help="scenarios (default: all shipped)")
    p.add_argument("--out", type=Path, default=None, help="output directory (default bags/)")
    p.add_argument("--no-readme", action="store_true", help="do not write DIR/README.md")
    args = p.parse_args(argv)
    out_dir = args.out or default_out()
    names = args.names or scenario_names()
    rows = []
    try:
        for name in names:
            sc = load_scenario(name)
            bag, summary, n = make_bag(sc, out_dir)
            rows.append((sc, summary, bag, n))
            size = sum(q.stat().st_size for q in bag.iterdir() if q.is_file())
            print(f"{sc.name:24s} {summary.t_end:7.1f} s {n:7d} msgs {size / 1024:7.0f} KiB  {bag}")
    except (BagError, ScenarioError, OSError, ValueError) as exc:
        print(f"make_bags: {exc}", file=sys.stderr)
        return 1
    if not args.no_readme and not args.names:
        (out_dir / "README.md").write_text(readme_text(rows, out_dir), encoding="utf-8")
        print(f"wrote {out_dir / 'README.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
