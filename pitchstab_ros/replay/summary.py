"""What a replay found: the trace of assessments, the summary, its text forms.

The :class:`Trace` keeps one row per forecast tick (arrays of floats) and the changes of level or
reason; :func:`summarize` turns it into a :class:`Summary` (plain data: picklable for the worker
processes, JSON for ``summary.json``), printed by :func:`format_summary` (one bag) or
:func:`one_line` (many bags).
"""

from __future__ import annotations

import math
from array import array
from dataclasses import asdict, dataclass, field
from operator import attrgetter
from typing import Any

from pitchstab_ros.monitor import Assessment, Level
from pitchstab_ros.monitor.identify import IDENTIFICATION_LABELS

TRACE_FIELDS: tuple[str, ...] = (  # t, now, level first (Trace.add writes them so)
    "t",
    "now",
    "level",
    "b",
    "c",
    "c_dot",
    "damping_ratio",
    "effective_damping_ratio",
    "envelope_rate",
    "sonin_indicator",
    "critical_altitude_m",
    "critical_altitude_paper_m",
    "critical_altitude_allen_m",
    "time_to_critical_s",
    "envelope_ratio_at_horizon",
    "altitude",
    "V",
    "rho",
    "T",
    "climb_rate",
    "critical_altitude_low_m",
    "critical_altitude_high_m",
    "time_to_critical_low_s",
    "forecast_score",
    "forecast_scored",
)


@dataclass(frozen=True)
class Event:
    """A change of warning level or reason at tick time ``t`` (s) and ``altitude`` (m)."""

    t: float
    altitude: float
    level: str
    reason: str
    message: str
    regime: str


class Trace:
    """Assessments in tick order, as columns (``cols[name]`` arrays) plus the events."""

    def __init__(self) -> None:
        # one row of TRACE_FIELDS per tick, appended at once (the columns are its strides)
        self._rows: array[float] = array("d")
        self._values = attrgetter(*TRACE_FIELDS[3:])  # Assessment's own, after t, now, level
        self.regimes: list[str] = []
        self.events: list[Event] = []
        self._last: tuple[Level, str] | None = None
        self.identification = _IdentificationTrace()

    def __len__(self) -> int:
        return len(self.regimes)

    @property
    def cols(self) -> dict[str, array[float]]:
        """The columns: ``cols[name]`` holds the values of TRACE_FIELDS ``name``, tick by tick
        (a new copy at each call)."""
        rows, k = self._rows, len(TRACE_FIELDS)
        return {name: rows[i::k] for i, name in enumerate(TRACE_FIELDS)}

    def add(self, a: Assessment, now: float) -> None:
        """Record ``a``, computed when the bag clock read ``now`` s."""
        self._rows.extend((a.t, now, a.level, *self._values(a)))
        self.regimes.append(a.regime.value)
        if a.identification:
            self.identification.add(a)
        key = (a.level, a.reason)
        if key != self._last:
            self._last = key
            self.events.append(
                Event(a.t, float(a.altitude), a.level.name, a.reason, a.message, a.regime.value)
            )


_I_IDENTIFIABLE = IDENTIFICATION_LABELS.index("identifiable")
_I_MISMATCH = IDENTIFICATION_LABELS.index("model_mismatch")


class _IdentificationTrace:
    """What the in-flight identification found (identification.enabled): the last identified
    values, the ticks identifiable, converged and with model_mismatch, the first mismatch."""

    def __init__(self) -> None:
        self.ticks = self.identifiable = self.converged = self.mismatch = 0
        self.last: tuple[float, tuple[float, ...], float] | None = None  # t, values, y_id
        self.first_mismatch_t = math.nan

    def add(self, a: Assessment) -> None:
        v = a.identification
        self.ticks += 1
        if v[_I_IDENTIFIABLE] > 0.0:
            self.identifiable += 1
            self.last = (a.t, v, a.critical_altitude_identified_m)
        self.converged += a.identified
        if v[_I_MISMATCH] > 0.0:
            self.mismatch += 1
            if math.isnan(self.first_mismatch_t):
                self.first_mismatch_t = a.t

    def to_dict(self) -> dict[str, Any]:
        if not self.ticks:
            return {}
        out: dict[str, Any] = {
            "ticks": self.ticks,
            "ticks_identifiable": self.identifiable,
            "ticks_converged": self.converged,
            "ticks_model_mismatch": self.mismatch,
            "first_model_mismatch_t": self.first_mismatch_t,
        }
        if self.last is not None:
            t, v, y_id = self.last
            out["last"] = {"t": t, **dict(zip(IDENTIFICATION_LABELS, v, strict=True))}
            out["last"]["critical_altitude_identified_m"] = y_id
        return out


@dataclass
class Summary:
    """The result of one replay (plain data)."""

    bag: str
    output: str | None = None
    report: str | None = None
    start_s: float = math.nan
    end_s: float = math.nan
    messages_read: int = 0
    ticks: int = 0
    inputs: list[dict[str, Any]] = field(default_factory=list)
    levels: dict[str, int] = field(default_factory=dict)
    max_level: str = "OK"
    regimes: list[dict[str, Any]] = field(default_factory=list)
    warnings: list[dict[str, Any]] = field(default_factory=list)
    first_error: dict[str, Any] | None = None
    first_warning: dict[str, Any] | None = None
    critical_altitude: dict[str, Any] = field(default_factory=dict)
    damage: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    undecodable: dict[str, str] = field(default_factory=dict)
    interrupted: bool = False
    monitor: dict[str, int] = field(default_factory=dict)
    elapsed_s: float = math.nan
    t0: float = math.nan  # time of the first tick (the stamps' clock), s; texts count from it
    vehicle: str = ""  # vehicle.name of the parameters the replay ran with
    # The forecast score at the last tick that had one (alpha measured: EWMA of
    # |ln(measured / predicted)| amplitude, see Assessment.forecast_score; NaN without alpha)
    # and the count of forecasts it scored.
    forecast_score: float = math.nan
    forecast_scored: int = 0
    identification: dict[str, Any] = field(default_factory=dict)  # identification.enabled

    def to_json(self) -> dict[str, Any]:
        """JSON-safe dict (NaN and inf as None)."""
        return _json_safe(asdict(self))


def _json_safe(x: Any) -> Any:
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_safe(v) for v in x]
    return x


def _finite(x: float) -> bool:
    return isinstance(x, float) and math.isfinite(x)


def summarize(trace: Trace, summary: Summary) -> Summary:
    """Fill ``summary`` (bag, inputs, counts already set) from the trace."""
    n = len(trace)
    summary.ticks = n
    cols = trace.cols
    summary.t0 = cols["t"][0] if n else math.nan
    levels = [Level(int(v)) for v in cols["level"]]
    summary.levels = {lv.name: sum(1 for x in levels if x is lv) for lv in Level}
    nonstale = [lv for lv in levels if lv is not Level.STALE]
    summary.max_level = max(nonstale).name if nonstale else ("STALE" if levels else "none")

    # regimes: spans of one regime
    regimes: list[dict[str, Any]] = []
    for i, r in enumerate(trace.regimes):
        if regimes and regimes[-1]["regime"] == r:
            regimes[-1]["t_end"] = cols["t"][i]
            regimes[-1]["altitude_end"] = cols["altitude"][i]
            regimes[-1]["ticks"] += 1
        else:
            regimes.append(
                {
                    "regime": r,
                    "t_start": cols["t"][i],
                    "t_end": cols["t"][i],
                    "altitude_start": cols["altitude"][i],
                    "altitude_end": cols["altitude"][i],
                    "ticks": 1,
                }
            )
    summary.regimes = regimes
    summary.warnings = [asdict(e) for e in trace.events]
    summary.first_error = next((asdict(e) for e in trace.events if e.level == "ERROR"), None)
    summary.first_warning = next(
        (asdict(e) for e in trace.events if e.level in ("WARN", "ERROR")), None
    )

    crit = [
        (cols["t"][i], cols["critical_altitude_m"][i], cols["altitude"][i])
        for i in range(n)
        if _finite(cols["critical_altitude_m"][i])
    ]
    ca: dict[str, Any] = {"ticks_with_forecast": len(crit)}
    if crit:
        values = sorted(c[1] for c in crit)
        ca["first"] = {"t": crit[0][0], "value_m": crit[0][1], "altitude_m": crit[0][2]}
        ca["last"] = {"t": crit[-1][0], "value_m": crit[-1][1], "altitude_m": crit[-1][2]}
        ca["min_m"] = values[0]
        ca["max_m"] = values[-1]
        ca["median_m"] = values[len(values) // 2]
        for key in ("critical_altitude_paper_m", "critical_altitude_allen_m"):
            last = next((cols[key][i] for i in range(n - 1, -1, -1) if _finite(cols[key][i])), None)
            ca[f"last_{key.removeprefix('critical_altitude_')}"] = last
        fw = summary.first_warning
        if fw is not None:
            at = next((c for c in crit if c[0] >= fw["t"]), None)
            if at is not None:
                ca["at_first_warning_m"] = at[1]
        band = _band(cols, n)
        if band is not None:
            ca["band"] = band
    summary.critical_altitude = ca
    scores = cols["forecast_score"]
    last = next((i for i in range(n - 1, -1, -1) if _finite(scores[i])), None)
    if last is not None:
        summary.forecast_score = scores[last]
        summary.forecast_scored = int(cols["forecast_scored"][last])
    summary.identification = trace.identification.to_dict()
    return summary


def _band(cols: dict[str, Any], n: int) -> dict[str, Any] | None:
    """The tolerance band (vehicle.tolerance.*) of the last tick that has one, or None."""
    hi = cols["critical_altitude_high_m"]
    i = next((i for i in range(n - 1, -1, -1) if _finite(hi[i])), None)
    if i is None:
        return None
    lo = cols["critical_altitude_low_m"][i]
    return {
        "ticks": sum(1 for j in range(n) if _finite(hi[j])),
        "last_t": cols["t"][i],
        "last_low_m": lo if _finite(lo) else None,
        "last_high_m": hi[i],
        "last_nominal_m": cols["critical_altitude_m"][i],
    }


def _km(x: float | None) -> str:
    if x is None or not _finite(float(x)):
        return "n/a"
    return f"{x / 1000.0:.2f} km"


def _t(x: float | None) -> str:
    if x is None or not _finite(float(x)):
        return "n/a"
    return f"{x:.2f} s"


def format_summary(s: Summary) -> str:
    """The full text summary of one replay (times from the first tick, ``t0``)."""
    t0 = s.t0 if _finite(s.t0) else 0.0

    def rt(x: float | None) -> str:
        return "n/a" if x is None or not _finite(float(x)) else f"{x - t0:+.2f} s"

    lines = [f"pitchstab_replay: {s.bag}"]
    if s.interrupted:
        lines.append("  INTERRUPTED: the results below cover the part replayed")
    span = (
        f"{_t(s.end_s - s.start_s)} of bag time"
        if _finite(s.start_s) and _finite(s.end_s)
        else "empty bag"
    )
    lines.append(f"  {span}; {s.messages_read} input messages; {s.ticks} forecast ticks")
    if _finite(s.t0):
        lines.append(f"  times below from the first tick, t0 = {s.t0:.3f} s (message stamps)")
    for inp in s.inputs:
        rej = inp.get("rejected") or {}
        rej_txt = (
            ", rejected " + ", ".join(f"{k} {v}" for k, v in sorted(rej.items())) if rej else ""
        )
        lines.append(
            f"  input {inp['name']:<11} <- {inp['topic']} ({inp['msgtype']}, by {inp['how']}): "
            f"{inp.get('accepted', 0)} accepted{rej_txt}"
        )
    if s.undecodable:
        for topic, why in s.undecodable.items():
            lines.append(f"  not decodable: {topic}: {why}")
    lv = ", ".join(f"{k} {v}" for k, v in s.levels.items() if v)
    lines.append(f"  levels: {lv or 'no assessment'}; highest (not counting STALE) {s.max_level}")
    if s.regimes:
        lines.append("  regimes:")
        for r in s.regimes:
            lines.append(
                f"    {r['regime']:<22} {rt(r['t_start'])} .. {rt(r['t_end'])}  "
                f"altitude {_km(r['altitude_start'])} -> {_km(r['altitude_end'])}"
            )
    if s.warnings:
        lines.append("  warnings (every change of level or reason):")
        for w in s.warnings:
            lines.append(
                f"    t={rt(w['t']):>10}  y={_km(w['altitude']):>10}  {w['level']:<5} "
                f"{w['reason']}: {w['message']}"
            )
    ca = s.critical_altitude
    if ca.get("ticks_with_forecast"):
        lines.append(
            f"  critical altitude forecast: first {_km(ca['first']['value_m'])} "
            f"(t={rt(ca['first']['t'])}), last {_km(ca['last']['value_m'])} "
            f"(t={rt(ca['last']['t'])}), range {_km(ca['min_m'])} .. {_km(ca['max_m'])}"
            + (
                f", at the first warning {_km(ca['at_first_warning_m'])}"
                if "at_first_warning_m" in ca
                else ""
            )
        )
        lines.append(
            f"    paper's form (last) {_km(ca.get('last_paper_m'))}; "
            f"Allen's (last) {_km(ca.get('last_allen_m'))}"
        )
        band = ca.get("band")
        if band is not None:
            lines.append(
                f"    5-95 % band from the vehicle's tolerances (last, t={rt(band['last_t'])}): "
                f"{_km(band['last_low_m'])} .. {_km(band['last_high_m'])} around "
                f"{_km(band['last_nominal_m'])}; {band['ticks']} ticks with a band"
            )
    else:
        lines.append("  critical altitude forecast: none")
    lines.extend(_identification_lines(s.identification, rt))
    fe = s.first_error
    if fe is not None:
        lines.append(
            f"  FIRST ERROR at t={rt(fe['t'])}, altitude {_km(fe['altitude'])}: "
            f"{fe['reason']}: {fe['message']}"
        )
    else:
        lines.append("  no ERROR")
    for d in s.damage:
        lines.append(f"  damage: {d}")
    for note in s.notes:
        lines.append(f"  note: {note}")
    if s.output:
        lines.append(f"  output bag: {s.output}")
    if s.report:
        lines.append(f"  report: {s.report}")
    return "\n".join(lines)


def _identification_lines(ident: dict[str, Any], rt: Any) -> list[str]:
    """The identified vehicle (identification.enabled), or nothing."""
    if not ident:
        return []
    last = ident.get("last")
    if last is None:
        return [f"  identified vehicle: none (not identifiable in {ident['ticks']} ticks)"]
    out = [
        f"  identified vehicle (t={rt(last['t'])}): C_m_alpha = {last['Cm_alpha']:.4g} +- "
        f"{last['sigma_Cm_alpha']:.2g}, C_m_q + C_m_alphadot = "
        f"{last['Cm_q_plus_Cm_alphadot']:.4g} +- {last['sigma_Cm_q_plus_Cm_alphadot']:.2g} "
        f"1/rad; excitation {last['excitation']:.1f}; "
        f"{'converged' if last['converged'] > 0.0 else 'not converged'}, critical altitude "
        f"{_km(last['critical_altitude_identified_m'])}",
        f"    ticks: {ident['ticks_identifiable']} identifiable, {ident['ticks_converged']} "
        f"converged, {ident['ticks_model_mismatch']} with model_mismatch"
        + (
            f" (first at t={rt(ident['first_model_mismatch_t'])})"
            if ident["ticks_model_mismatch"]
            else ""
        ),
    ]
    return out


def one_line(s: Summary) -> str:
    """One line per bag: highest level, first ERROR, critical altitude, output."""
    t0 = s.t0 if _finite(s.t0) else 0.0

    def _t(x: float) -> str:
        return f"{x - t0:+.2f} s"

    parts = [f"{s.bag}: {s.max_level}"]
    if s.interrupted:
        parts.append("INTERRUPTED")
    parts.append(f"{s.ticks} ticks")
    if s.first_error:
        fe = s.first_error
        parts.append(f"first ERROR t={_t(fe['t'])} y={_km(fe['altitude'])} ({fe['reason']})")
    elif s.first_warning:
        fw = s.first_warning
        parts.append(f"first WARN t={_t(fw['t'])} y={_km(fw['altitude'])} ({fw['reason']})")
    ca = s.critical_altitude
    if ca.get("ticks_with_forecast"):
        parts.append(f"critical altitude {_km(ca['last']['value_m'])}")
    if s.damage:
        parts.append(f"{len(s.damage)} damage report(s)")
    if s.output:
        parts.append(f"-> {s.output}")
    return " | ".join(parts)
