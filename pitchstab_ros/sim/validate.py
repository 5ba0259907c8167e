"""The monitor against the truth: fly a scenario, feed its noisy sensors to the monitor, score it.

``python -m pitchstab_ros.sim.validate`` prints one row per scenario (the README's figures).

Each scenario is flown by the nonlinear simulation (Eqs 1-3, with gravity unless the scenario
says ``gravity: false``), its sensors sampled with their seeded noise, and the samples fed in
time order to a :class:`~pitchstab_ros.monitor.Monitor` configured exactly as the node and the
replay are: ``config/pitchstab.yaml`` then the scenario's vehicle file. The monitor's verdicts are
then measured against the true α of the simulation (sampled at :data:`TRUTH_RATE_HZ`).

What the true α did (``truth_event``), in this order of precedence:

``diverges``
    fewer than two zero crossings and |α| ends more than twice its start (c <= 0: no
    oscillation): the growth starts with the record, ``truth_t`` = 0.
``envelope_turn``
    the envelope of |α| turns from shrinking to growing (a descent below its critical
    altitude). The envelope is the mean of two successive half-cycle peaks of |α| (so the slow
    trim offset that gravity gives α does not make it zig-zag), and the turn is the first
    envelope value that is the smallest so far and is followed by three growing cycles
    (:func:`pitchstab_ros.monitor.truth.envelope_turn`): the end of the long shrinking phase.
    A later shrink and regrowth (near terminal speed the path steepens, the coasting theory no
    longer holds and ċ + 2bc may turn positive again) does not move it. The "last turn that lasts
    to the end" (:func:`pitchstab_ros.monitor.truth.envelope_growth_onset`) is not used: on raw
    half-cycle peaks the offset makes it miss the turn altogether, and a late regrowth would
    move it to the wrong place.
``stops_oscillating``
    after its last zero crossing, |α| grows to the end of the record (no further peak), for
    longer than the last half cycle took: α drifts without oscillating (tumbling), as in a
    coasting ascent above its critical altitude (Eq 17). ``truth_t`` is the last zero crossing.
``none``
    damped throughout.

The forecast is the monitor's ``critical_altitude_m`` (descent: the Sonin root X*; ascent: the
Y0 zero of Eq 17), compared with the true altitude at ``truth_t``.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from typing import Any

import yaml

from pitchstab_ros.monitor.truth import TRUTH_EVENTS

from .scenario import scenario_names
from .validate_band import band_main
from .validate_flight import TRUTH_RATE_HZ, ValidationResult, monitor_config_for, validate_scenario
from .validate_identification import main as identification_main

__all__ = [
    "TRUTH_EVENTS",
    "TRUTH_RATE_HZ",
    "ValidationResult",
    "format_table",
    "main",
    "monitor_config_for",
    "validate_scenario",
]


# -- the table ---------------------------------------------------------------------------------
def _km(y: float) -> str:
    return "-" if not math.isfinite(y) else f"{y / 1000.0:.2f}"


def _s(t: float) -> str:
    return "-" if not math.isfinite(t) else f"{t:.1f}"


def _pct(d: float, ref: float) -> str:
    if not (math.isfinite(d) and math.isfinite(ref) and ref != 0.0):
        return "-"
    return f"{d / 1000.0:+.2f} ({100.0 * d / ref:+.1f}%)"


_COLUMNS = (
    ("scenario", "", lambda r: r.name),
    ("seed", "", lambda r: str(r.seed)),
    ("truth", "", lambda r: r.truth_event),
    ("t_truth", "s", lambda r: _s(r.truth_t)),
    ("y_truth", "km", lambda r: _km(r.truth_altitude)),
    ("fc@WARN", "km", lambda r: _km(r.forecast_at_first_warn)),
    ("err@WARN", "km", lambda r: _pct(r.forecast_error_at_first_warn, r.truth_altitude)),
    ("fc@truth", "km", lambda r: _km(r.forecast_at_truth)),
    ("err@truth", "km", lambda r: _pct(r.forecast_error_at_truth, r.truth_altitude)),
    (
        "fc approach",
        "km",
        lambda r: _range(r.forecast_approach_min, r.forecast_approach_max),
    ),
    (
        "fc flight",
        "km",
        lambda r: _range(r.forecast_flight_min, r.forecast_flight_max),
    ),
    ("1st WARN", "s (km)", lambda r: _event(r.first_warn_t, r.first_warn_altitude)),
    ("lead", "s", lambda r: _s(r.warn_lead_s) if r.truth_event != "diverges" else "-"),
    ("1st ERROR", "s (km)", lambda r: _event(r.first_error_t, r.first_error_altitude)),
    (
        "ERROR reason",
        "",
        lambda r: r.first_error_reason or "-",
    ),
    (
        "ERR+",
        "ticks",
        lambda r: str(r.error_ticks_after_warmup) if r.error_ticks_after_warmup >= 0 else "-",
    ),
    ("WARN/ERROR", "ticks", lambda r: f"{r.warn_ticks}/{r.error_ticks} of {r.ticks}"),
    ("flips", "", lambda r: str(r.level_changes)),
)


def _range(lo: float, hi: float) -> str:
    return "-" if not math.isfinite(lo) else f"{_km(lo)}-{_km(hi)}"


def _event(t: float, y: float) -> str:
    return "-" if not math.isfinite(t) else f"{t:.1f} ({_km(y)})"


def format_table(results: Sequence[ValidationResult]) -> str:
    """A plain-text table of ``results`` (one row each; see :data:`_COLUMNS`)."""
    head = [c[0] for c in _COLUMNS]
    units = [c[1] for c in _COLUMNS]
    rows = [[c[2](r) for c in _COLUMNS] for r in results]
    width = [max(len(x) for x in col) for col in zip(head, units, *rows, strict=True)]

    def line(cells: Sequence[str]) -> str:
        return "  ".join(c.ljust(w) for c, w in zip(cells, width, strict=True)).rstrip()

    return "\n".join([line(head), line(units), *(line(r) for r in rows)])


_NOTES = """\
truth: diverges (no oscillation, |alpha| grows from the start); envelope_turn (the envelope of
  |alpha| turns from shrinking to growing); stops_oscillating (last zero crossing of alpha);
  none (damped). t_truth, y_truth: when and at which true altitude.
fc@WARN: the monitor's critical-altitude forecast at its first WARN; err: minus y_truth.
fc@truth: the forecast at the last tick at or before t_truth (made with the path angle of then).
fc approach / flight: the forecast's range from the first assessed tick to t_truth / all flight.
lead: t_truth - first WARN. ERR+: ticks from the first assessed tick (after warm-up) to the
  first ERROR (0: the first verdict is ERROR). flips: level changes from the first assessed tick
  on (a level comes down only after warnings.hold_s; --param warnings.hold_s=0 to compare)."""


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m pitchstab_ros.sim.validate [SCENARIO ...] [--seeds N ...]``: the table;
    ``--band N``: the tolerance band's coverage (:mod:`.validate_band`); ``--identification N``:
    the in-flight identification's table (:mod:`.validate_identification`)."""
    p = argparse.ArgumentParser(
        prog="python -m pitchstab_ros.sim.validate",
        description="Fly each scenario, run the monitor on its noisy sensors, score it against "
        "the true alpha of the nonlinear simulation.",
    )
    p.add_argument("scenarios", nargs="*", help="scenario names or files (default: all shipped)")
    p.add_argument(
        "--seeds",
        type=int,
        nargs="+",
        default=None,
        help="sensor-noise seeds (default: each scenario's own, as in its bag)",
    )
    p.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a monitor parameter over the node's configuration (YAML value), e.g. "
        "warnings.hold_s=0.0; repeatable",
    )
    p.add_argument(
        "--band",
        type=int,
        default=None,
        metavar="N",
        help="validate the critical altitude's tolerance band instead: fly seeds 0..N-1 of each "
        "scenario (default: the descent reentry_probe and the ascent coasting_ascent) with the "
        "true vehicle drawn from the tolerances (vehicle.tolerance.* of --param, default "
        "CL_alpha, CD, Cm_alpha 0.1, Cm_alphadot, Cm_q 0.5); print the coverage and the median "
        "band width",
    )
    p.add_argument(
        "--no-gravity",
        action="store_true",
        help="with --band: fly with g = 0 (the straight path of the coasting theory)",
    )
    p.add_argument(
        "--identification",
        type=int,
        default=None,
        metavar="N",
        help="validate the in-flight identification instead: N seeds of every scenario with "
        "right and wrong vehicle files, with and without a measured pitch rate (the table of "
        "python -m pitchstab_ros.sim.validate_identification, which has more options)",
    )
    args = p.parse_args(argv)
    if args.identification is not None:
        if args.identification < 1:
            p.error(f"--identification wants a number of seeds >= 1, got {args.identification}")
        if args.param or args.seeds or args.band is not None or args.no_gravity:
            p.error(
                "--identification takes only scenario names (more options: python -m "
                "pitchstab_ros.sim.validate_identification --help)"
            )
        return identification_main([*args.scenarios, "--seeds", str(args.identification)])
    overrides: dict[str, Any] = {}
    for item in args.param:
        key, sep, text = item.partition("=")
        if not sep or not key:
            p.error(f"--param wants KEY=VALUE, got {item!r}")
        overrides[key.strip()] = yaml.safe_load(text)
    if args.band is not None:
        if args.band < 1:
            p.error(f"--band wants a number of seeds >= 1, got {args.band}")
        return band_main(args.scenarios, args.band, overrides, False if args.no_gravity else None)
    names = args.scenarios or scenario_names()
    seeds: list[int | None] = list(args.seeds) if args.seeds else [None]
    results = []
    for n in names:
        for s in seeds:
            try:
                results.append(validate_scenario(n, seed=s, overrides=overrides))
            except (ValueError, OSError) as exc:
                print(f"validate: {n}: {exc}", file=sys.stderr)
                return 2
    print(format_table(results))
    print()
    print(_NOTES)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
