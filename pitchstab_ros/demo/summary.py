"""The end-of-run summary: what the truth did (the onset), when each warning came, lead times."""

from __future__ import annotations

import math
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from pitchstab_ros.monitor.truth import classify_truth
from pitchstab_ros.monitor.types import Level

from .recorder import FlightRecord
from .scenario import DemoScenario

# What the truth did, and how the summary and the plot name it.
ONSET_KINDS: dict[str, tuple[str, str, str]] = {
    # kind: (the moment in lead-time lines, "at" phrase, plot label)
    "envelope_turn": ("the onset", "at the onset", "true envelope growth onset"),
    "stops_oscillating": (
        "α stops oscillating",
        "when α stops oscillating",
        "true α stops oscillating",
    ),
    "diverges": ("the divergence", "at its start", "true divergence (no oscillation)"),
    "none": ("", "", ""),
}


@dataclass(frozen=True)
class Onset:
    """What the true α did: ``kind`` (see :data:`ONSET_KINDS`) at sim time ``t`` (s, None if
    nothing happened) and altitude (m), from ``samples`` samples of truth/alpha."""

    t: float | None
    altitude: float
    samples: int
    kind: str = "none"

    @property
    def name(self) -> str:
        """The moment's name in the summary (``the onset`` ...)."""
        return ONSET_KINDS[self.kind][0]

    @property
    def at(self) -> str:
        """``at the onset``, ``when α stops oscillating`` ..."""
        return ONSET_KINDS[self.kind][1]

    @property
    def label(self) -> str:
        """The moment's label in the plot."""
        return ONSET_KINDS[self.kind][2]


def true_onset(record: FlightRecord) -> Onset:
    """What ``truth/alpha`` did, with the altitude there.

    :func:`pitchstab_ros.monitor.truth.classify_truth`: diverges, envelope_turn (the true
    envelope growth onset), stops_oscillating, or none.
    """
    t = np.asarray(record.alpha_t, dtype=float)
    a = np.asarray(record.alpha, dtype=float)
    n = int(np.count_nonzero(np.isfinite(t) & np.isfinite(a)))
    kind, t_event = classify_truth(t, a)
    if t_event is None:
        return Onset(None, math.nan, n)
    return Onset(t_event, record.altitude_at(t_event), n, kind)


def summary_lines(
    sc: DemoScenario,
    timeline: Sequence[Any],
    record: FlightRecord,
    onset: Onset,
    rate_factor: float,
    wall_s: float,
    sim_end: float | None,
    truth_source: str = "received live over DDS",
    measured_rate: float = math.nan,
) -> list[str]:
    """The end-of-run summary: warnings (sim time, altitude), the true onset, lead times."""
    out = [f"Summary: {sc.name}"]
    if sc.description:
        out += textwrap.wrap(sc.description, 96, initial_indent="  ", subsequent_indent="  ")
    out.append(_flight_line(sc, rate_factor, wall_s, sim_end, measured_rate))
    out += _timeline_lines(timeline, record)
    out.append(_onset_line(record, onset))
    if onset.samples:
        out.append(f"    (truth/alpha: {onset.samples} samples {truth_source})")
    out += _forecast_lines(timeline, record, onset)
    out += [_first_at_level(timeline, record, onset, lvl) for lvl in (Level.WARN, Level.ERROR)]
    return out


def _fmt_altitude(y: float) -> str:
    """An altitude (m) as the watcher shows it (its console is imported when first needed)."""
    from pitchstab_ros.ros.watch import fmt_altitude

    return fmt_altitude(y)


def _flight_line(
    sc: DemoScenario, rate_factor: float, wall_s: float, sim_end: float | None, measured_rate: float
) -> str:
    """How long the flight was simulated (s), at what rate, and the wall time (s) in all."""
    if sim_end is not None and sim_end < sc.duration - 0.05:
        flown = f"{sim_end:.1f} s of {sc.duration:g} s (the flight stopped early)"
    else:
        flown = f"{sc.duration:g} s"
    measured = f" ({measured_rate:.1f}x measured)" if math.isfinite(measured_rate) else ""
    return (
        f"  flight: {flown} simulated at {rate_factor:g}x real time{measured}, "
        f"{wall_s:.1f} s wall in all"
    )


def _timeline_lines(timeline: Sequence[Any], record: FlightRecord) -> list[str]:
    """The monitor's timeline: one line per change of level or reason (sim time, altitude)."""
    if not timeline:
        return ["  warnings: none received"]
    n = len(raises(timeline))
    out = [f"  monitor timeline ({n} WARN/ERROR raised; each change of level or reason, sim time):"]
    for e in timeline:
        alt = record.altitude_at(e.t)
        alt = alt if math.isfinite(alt) else e.altitude
        out.append(
            f"    t={e.t:7.2f} s  alt {_fmt_altitude(alt):>10}  {e.level_name:<5}  "
            f"{e.reason or '-'}: {e.message}"
        )
    return out


def _onset_line(record: FlightRecord, onset: Onset) -> str:
    """What the true α did, and when and where (sim time, altitude)."""
    if onset.samples == 0:
        return "  true α: no truth/alpha received"
    if onset.kind == "envelope_turn":
        return (
            f"  true α envelope starts to grow at t={onset.t:.2f} s, alt "
            f"{_fmt_altitude(onset.altitude)}"
        )
    if onset.kind == "stops_oscillating":
        return (
            f"  true α stops oscillating at t={onset.t:.2f} s, alt {_fmt_altitude(onset.altitude)}"
            " (its last zero crossing); its envelope never grows"
        )
    if onset.kind == "diverges":
        a = np.abs(np.asarray(record.alpha, dtype=float))
        return (
            f"  true α diverges without oscillating from the start: |α| "
            f"{math.degrees(a[0]):.2f} deg -> {math.degrees(a[-1]):.2f} deg"
        )
    return "  true α envelope: never started to grow (damped throughout)"


def _forecast_lines(timeline: Sequence[Any], record: FlightRecord, onset: Onset) -> list[str]:
    """The forecast critical altitude (m) at the first WARN and at the true onset (if known)."""
    first_warn = next((e for e in timeline if e.level == Level.WARN), None)
    parts = []
    if first_warn is not None and math.isfinite(record.forecast_at(first_warn.t)):
        parts.append(f"{_fmt_altitude(record.forecast_at(first_warn.t))} at the first WARN")
    if onset.t is not None and math.isfinite(record.forecast_at(onset.t)):
        parts.append(f"{_fmt_altitude(record.forecast_at(onset.t))} {onset.at}")
    return [f"  forecast critical altitude: {', '.join(parts)}"] if parts else []


def _first_at_level(timeline: Sequence[Any], record: FlightRecord, onset: Onset, lvl: Level) -> str:
    """The first warning at ``lvl``: sim time (s), altitude (m), and its lead time (s) on the
    true onset."""
    first = next((e for e in timeline if e.level == lvl), None)
    if first is None:
        return f"  first {lvl.name}: none"
    alt = record.altitude_at(first.t)
    where = f"t={first.t:.2f} s, alt {_fmt_altitude(alt if math.isfinite(alt) else first.altitude)}"
    if onset.t is None:
        return f"  first {lvl.name}: {where}"
    lead = onset.t - first.t
    when = (
        f"lead time {lead:.2f} s before {onset.name}"
        if lead >= 0
        else f"{-lead:.2f} s AFTER {onset.name} (no lead)"
    )
    return f"  first {lvl.name}: {where}, {when}"


def raises(timeline: Sequence[Any]) -> list[Any]:
    """Warnings raised: WARN or ERROR at a level at least the previous one's (a new reason at the
    same level counts; a drop from ERROR to WARN does not)."""
    out = []
    prev = Level.OK
    for e in timeline:
        if e.level in (Level.WARN, Level.ERROR) and e.level >= prev:
            out.append(e)
        prev = e.level if e.level in (Level.WARN, Level.ERROR) else Level.OK
    return out
