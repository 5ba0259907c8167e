"""Replay one bag through the monitor the live node runs, into an output bag (no rclpy).

The sample sequence is the node's: every input message becomes a :class:`Sample` stamped by its
``header.stamp`` or, for std_msgs/msg/Float64, by its log time (the receive time the recorder
saw); the bag's log time is the clock that drives ``Monitor.advance`` (STALE on silent inputs)
and the 1 Hz ``/diagnostics``. Each assessment is written on the node's output topics, with the
node's types and QoS (:data:`pitchstab_ros.monitor.OUTPUT_TOPICS`), at the log time of the
input message that completed it.
"""

from __future__ import annotations

import math
import statistics
import struct
import sys
import time
from array import array
from collections import Counter, deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pitchstab_ros import paths
from pitchstab_ros.bag import (
    QOS_SENSOR_DATA,
    BagError,
    BagSource,
    BagWriter,
    QosProfile,
    open_bag,
)
from pitchstab_ros.monitor import (
    INPUT_NAMES,
    OUTPUT_TOPICS,
    Assessment,
    ConfigError,
    InputError,
    Level,
    Monitor,
    MonitorConfig,
    Sample,
    Signal,
    StatusFields,
    WarningGate,
    config_from_parameters,
    diagnostic_statuses,
    load_params_files,
    multiarray_fields,
    sample_from_message,
    warning_status,
)
from pitchstab_ros.monitor.outputs import resolve_topic

from .errors import ReplayError
from .mapping import InputBinding, bind_inputs
from .messages import diagnostic_array, envelope_message, multiarray_message, status_message
from .summary import Summary, Trace, summarize

NODE_NAME = "pitchstab_monitor"
CLOCK_TOPIC = "/clock"
CLOCK_TYPE = "rosgraph_msgs/msg/Clock"
FLOAT64 = "std_msgs/msg/Float64"
TIMER_PERIOD_S = 1.0  # the node's timer: advance, latched warning, /diagnostics
WARNING_PERIOD_S = 1.0
_F64 = struct.Struct("<d")
_PROGRESS_MIN_MESSAGES = 200_000


@dataclass(frozen=True)
class ReplayOptions:
    """How to replay (plain data: it crosses into the worker processes).

    ``output``: the output bag directory (None: ``<bag>_pitchstab`` beside the input);
    ``write_output``: False runs without an output bag (the summary and report only).
    """

    params_files: tuple[str, ...] = ()
    remaps: tuple[tuple[str, str], ...] = ()
    output: str | None = None
    write_output: bool = True
    write_inputs: bool = True
    report_dir: str | None = None
    overwrite: bool = False
    progress: bool = False
    node_name: str = NODE_NAME


@dataclass
class _Input:
    binding: InputBinding
    signal: Signal
    accepted: int = 0
    conversion_errors: int = 0
    first_error: str = ""
    t: array[float] = field(default_factory=lambda: array("d"))
    v: array[float] = field(default_factory=lambda: array("d"))


def default_output(bag: Path) -> Path:
    """``<bag dir>_pitchstab`` beside a bag directory, ``<stem>_pitchstab`` beside a file."""
    bag = bag.resolve()
    if bag.is_file():
        return bag.with_name(bag.stem + "_pitchstab")
    return bag.with_name(bag.name + "_pitchstab")


def ns_to_seconds(t_ns: int) -> float:
    """Log time, ns -> s, as the node converts its clock (``nanoseconds * 1e-9``)."""
    return t_ns * 1e-9


def load_config(params_files: Sequence[str]) -> tuple[MonitorConfig, dict[str, Any]]:
    """The monitor configuration from the parameter files (defaults when none).

    Raises
    ------
    ReplayError
        With the ConfigError's one-line reason (naming the file and key).
    """
    try:
        values = load_params_files(list(params_files)) if params_files else {}
        return config_from_parameters(values), values
    except ConfigError as exc:
        raise ReplayError(f"--params: {exc}") from None


def _with_vehicle(params_files: Sequence[str], source: BagSource) -> tuple[tuple[str, ...], str]:
    """The parameter files, with the bag's own vehicle first when none of them names a vehicle.

    Bags recorded by ``pitchstab_sim`` say which shipped vehicle flew in metadata.yaml's
    ``custom_data`` (``vehicle``); any ``--params`` vehicle wins over it. Returns the files and a
    note saying which vehicle the replay assumes, so a summary never hides it.
    """
    files = tuple(params_files)
    try:
        given = load_params_files(list(files)) if files else {}
    except ConfigError as exc:
        raise ReplayError(f"--params: {exc}") from None
    if any(k.startswith("vehicle.") and k != "vehicle.name" for k in given):
        return files, f"vehicle: {given.get('vehicle.name', '?')} (from --params)"
    name = source.custom_data.get("vehicle", "")
    if name:
        try:
            f = str(paths.vehicle_file(name))
        except FileNotFoundError:
            pass
        else:
            return (f, *files), f"vehicle: {name} (named by the bag's custom_data; {f})"
    default = config_from_parameters({}).values.get("vehicle.name", "?")
    return files, (
        f"vehicle: {default} (the parameter table's default: the bag names none; "
        "pass --params VEHICLE.yaml for the vehicle that flew)"
    )


def _qos_of(source: BagSource, topic: str) -> tuple[QosProfile, ...] | QosProfile:
    profiles = source.topic(topic).qos_profiles
    return profiles if profiles else QOS_SENSOR_DATA


def replay_bag(bag: str | Path, options: ReplayOptions) -> Summary:
    """Replay ``bag``; returns the :class:`Summary` (output bag and report written as asked).

    Raises
    ------
    ReplayError
        Unreadable bag, missing required inputs, bad parameters, output in the way. A
        KeyboardInterrupt ends the replay early: the output bag is finished with what was done
        and the summary says ``interrupted``.
    """
    started = time.perf_counter()
    bag_path = Path(bag)
    try:
        source = open_bag(bag_path)
    except BagError as exc:
        raise ReplayError(str(exc)) from None
    params_files, vehicle_note = _with_vehicle(options.params_files, source)
    cfg, values = load_config(params_files)

    fixed = {n: values[f"inputs.{n}.type"] for n in INPUT_NAMES if f"inputs.{n}.type" in values}
    wanted = cfg.used_inputs
    bindings, why_not = bind_inputs(source, wanted, dict(options.remaps), fixed)
    for name, b in list(bindings.items()):
        if b.message_count == 0:
            why_not[name] = f"topic {b.topic} has no messages"
            del bindings[name]
    missing = [n for n in cfg.required_inputs if n not in bindings]
    if missing:
        reasons = "; ".join(f"{n}: {why_not.get(n, 'not found')}" for n in missing)
        bad = ", ".join(f"{t} ({r})" for t, r in source.undecodable_topics.items())
        undecodable = f"; undecodable: {bad}" if bad else ""
        msg = (
            f"{source.path}: missing required input(s) {', '.join(missing)} ({reasons}); "
            f"the bag has {source.describe_topics()}{undecodable}; "
            f"map them with --remap INPUT:=TOPIC"
        )
        raise ReplayError(msg)

    summary = Summary(bag=str(source.path))
    summary.notes.append(vehicle_note)
    summary.undecodable = dict(source.undecodable_topics)
    for name in wanted:
        if name not in bindings:
            summary.notes.append(f"optional input {name} not in the bag ({why_not.get(name, '')})")

    inputs = {n: _Input(b, Signal(n)) for n, b in bindings.items()}
    by_topic: dict[str, list[_Input]] = {}
    for inp in inputs.values():
        by_topic.setdefault(inp.binding.topic, []).append(inp)
    has_clock = any(
        t.name == CLOCK_TOPIC
        and t.msgtype == CLOCK_TYPE
        and t.name not in source.undecodable_topics
        for t in source.topics
    )
    read_topics = list(by_topic) + ([CLOCK_TOPIC] if has_clock and options.write_inputs else [])

    out_path: Path | None = None
    writer: BagWriter | None = None
    if options.write_output:
        out_path = Path(options.output) if options.output else default_output(bag_path)
        if out_path.resolve() == source.path.resolve():
            raise ReplayError(f"{out_path}: the output bag would replace the input bag")
        try:
            writer = BagWriter(
                out_path,
                overwrite=options.overwrite,
                custom_data={
                    "pitchstab_ros.source_bag": str(source.path),
                    "pitchstab_ros.params": ",".join(options.params_files),
                    "pitchstab_ros.generator": "pitchstab_replay",
                },
            )
        except BagError as exc:
            raise ReplayError(str(exc)) from None
    try:
        return _run(source, cfg, options, inputs, by_topic, read_topics, writer, summary, started)
    except BaseException:
        if writer is not None:
            writer.abort()
        raise


def _run(
    source: BagSource,
    cfg: MonitorConfig,
    options: ReplayOptions,
    inputs: dict[str, _Input],
    by_topic: dict[str, list[_Input]],
    read_topics: list[str],
    writer: BagWriter | None,
    summary: Summary,
    started: float,
) -> Summary:
    node = options.node_name
    out_topics = {k: resolve_topic(t.name, node) for k, t in OUTPUT_TOPICS.items()}
    if writer is not None:
        for key, t in OUTPUT_TOPICS.items():
            qos = QosProfile(
                reliability="reliable" if t.reliable else "best_effort",
                durability="transient_local" if t.transient_local else "volatile",
                depth=t.depth,
            )
            writer.add_topic(out_topics[key], t.msgtype, qos)
        if options.write_inputs:
            for topic in read_topics:
                writer.add_topic(topic, source.topic(topic).msgtype, _qos_of(source, topic))

    monitor = Monitor(cfg)
    gate = WarningGate(WARNING_PERIOD_S)
    trace = Trace()
    keep_inputs = options.report_dir is not None
    decoders: dict[str, Callable[[bytes | memoryview], object]] = {}
    fast_f64: dict[str, bool] = {}
    for topic in by_topic:
        fast_f64[topic] = source.topic(topic).msgtype == FLOAT64
        decoders[topic] = source.decoder(topic)
    now = math.nan
    now_ns = 0
    n_read = 0
    write_inputs = writer is not None and options.write_inputs

    hw = cfg.vehicle_name  # the node's hardware_id
    latched: dict[str, Any] = {"msg": None, "t": -math.inf, "warnings": 0, "ticks": 0}

    def publish_warning(msg: object, t_ns: int, t_clock: float) -> None:
        assert writer is not None
        writer.write(out_topics["warning"], t_ns, msg)
        latched.update(msg=msg, t=t_clock, warnings=latched["warnings"] + 1)

    def emit(assessments: list[Assessment], t_ns: int, t_s: float) -> None:
        """Publish as the node does: the warning first (when the gate says so), then the
        coefficients, the forecast and the envelope."""
        for a in assessments:
            trace.add(a, t_s)
            latched["ticks"] += 1
            if writer is None:
                continue
            if gate.should_publish(a):
                publish_warning(status_message(warning_status(a, node, hw), hw), t_ns, t_s)
            label, data = multiarray_fields(a, "coefficients")
            writer.write(out_topics["coefficients"], t_ns, multiarray_message(label, data))
            label, data = multiarray_fields(a, "forecast")
            writer.write(out_topics["forecast"], t_ns, multiarray_message(label, data))
            writer.write(out_topics["envelope"], t_ns, envelope_message(a))

    total = sum(max(source.topic(t).message_count, 0) for t in read_topics)
    clock = {"timer": -math.inf}
    # The node's clock runs on the stamps' time base (sim time); a bag's log time may not (a
    # recorder on wall time, stamps in sim time). The clock here is the log time plus the
    # median offset stamp - log time of the last stamped samples (0 for Float64 inputs, which
    # are stamped by their log time).
    offsets: deque[float] = deque(maxlen=64)
    failures: Counter[str] = Counter()

    def failed(what: str, exc: Exception) -> None:
        failures[
            f"{what}: {type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
        ] += 1

    def start(t_ns: int, t_s: float) -> None:
        """The node latches a first status at start-up, before the first tick."""
        if writer is None:
            return
        first = Assessment(
            t_s,
            Level.STALE,
            "stale_input",
            f"No assessment yet: waiting for the inputs ({', '.join(monitor.required_inputs)}).",
        )
        publish_warning(status_message(warning_status(first, node, hw), hw), t_ns, t_s)

    def on_clock(t_ns: int, t_s: float) -> None:
        """The node's 1 Hz timer at bag time ``t_s``, after all the messages of that time:
        ``Monitor.advance`` (STALE ticks for silent inputs), the latched warning again when
        a second has passed without one, ``/diagnostics``."""
        t_clock = t_s + (statistics.median(offsets) if offsets else 0.0)
        if t_clock < clock["timer"]:
            return
        clock["timer"] = t_clock + TIMER_PERIOD_S
        try:
            ticks = monitor.advance(t_clock)
        except Exception as exc:  # the monitor must not stop the replay
            failed("Monitor.advance", exc)
            ticks = []
        if ticks:
            emit(ticks, t_ns, t_s)
        if writer is None:
            return
        if not 0.0 <= t_clock - latched["t"] < WARNING_PERIOD_S - 1e-6:
            publish_warning(latched["msg"], t_ns, t_clock)
        statuses = diagnostic_statuses(monitor, t_clock, node)
        statuses.append(
            StatusFields(
                Level.OK,
                f"{node}: node",
                f"replay, {latched['ticks']} ticks and {latched['warnings']} warnings published",
                "",
                (
                    ("executor", "pitchstab_replay"),
                    ("ticks_published", str(latched["ticks"])),
                    ("warnings_published", str(latched["warnings"])),
                    ("use_sim_time", "true"),
                ),
            )
        )
        writer.write(out_topics["diagnostics"], t_ns, diagnostic_array(statuses, t_clock, hw))

    progress = _Progress(source, total, options.progress)
    route: dict[str, tuple[bool, tuple[_Input, ...], Any]] = {}
    for topic in read_topics:
        copy = writer.serialized_writer(topic) if write_inputs and writer is not None else None
        route[topic] = (fast_f64.get(topic, False), tuple(by_topic.get(topic, ())), copy)
    push = monitor.push
    unpack_f64 = _F64.unpack_from
    interrupted = False
    try:
        for t_ns, topic, data in source.raw_messages(read_topics):
            if t_ns != now_ns or n_read == 0:
                # the clock moves on: every message of the last log time has been pushed
                if n_read:
                    on_clock(now_ns, now)
                else:
                    start(t_ns, ns_to_seconds(t_ns))
                now_ns = t_ns
                now = ns_to_seconds(t_ns)
            n_read += 1
            fast, targets, copy = route[topic]
            if copy is not None:
                copy(t_ns, data)
            if not targets:
                continue
            if fast and len(data) == 12 and data[0] == 0 and data[1] == 1:
                # std_msgs/msg/Float64 in little-endian CDR: the sample sample_from_message
                # makes (receive time, data), without building a message object; a test holds
                # the two equal.
                value = unpack_f64(data, 4)[0]
                for inp in targets:
                    sample = Sample(now, inp.signal, value)
                    if keep_inputs:
                        inp.t.append(now)
                        inp.v.append(value)
                    try:
                        ticks = push(sample)
                    except Exception as exc:  # counted and reported
                        failed("Monitor.push", exc)
                        continue
                    if ticks:
                        emit(ticks, now_ns, now)
            else:
                for inp, sample in _convert(topic, data, targets, decoders[topic], now):
                    if keep_inputs:
                        inp.t.append(sample.t)
                        inp.v.append(sample.value)
                    if math.isfinite(sample.t):
                        offsets.append(sample.t - now)
                    try:
                        ticks = push(sample)
                    except Exception as exc:  # counted and reported
                        failed("Monitor.push", exc)
                        continue
                    if ticks:
                        emit(ticks, now_ns, now)
            if progress.active and not n_read & 4095:
                progress.update(n_read)
        if n_read:
            on_clock(now_ns, now)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        progress.close()

    summary.interrupted = interrupted
    summary.messages_read = n_read
    if n_read:
        summary.start_s = ns_to_seconds(source.start_ns)
        summary.end_s = now
    status = monitor.input_status(now if math.isfinite(now) else 0.0)
    for name, inp in inputs.items():
        st = status.get(name)
        entry: dict[str, Any] = {
            "name": name,
            "topic": inp.binding.topic,
            "msgtype": inp.binding.msgtype,
            "how": inp.binding.how,
            "accepted": st.accepted if st else 0,
            "rejected": dict(st.rejected) if st else {},
        }
        if inp.conversion_errors:
            entry["rejected"]["conversion"] = inp.conversion_errors
            summary.damage.append(
                f"{inp.binding.topic}: {inp.conversion_errors} message(s) not converted to "
                f"{name} samples ({inp.first_error})"
            )
        summary.inputs.append(entry)
    summary.damage = list(source.damage) + summary.damage
    for what, n in failures.items():
        summary.damage.append(f"the monitor raised {n} time(s): {what} (input skipped)")
    summary.notes += list(source.notes)
    summary.monitor = {
        "resets": monitor.resets,
        "ticks_skipped": monitor.ticks_skipped,
        "internal_errors": monitor.internal_errors,
    }
    summarize(trace, summary)
    if writer is not None:
        try:
            summary.output = str(writer.close())
        except BagError as exc:
            raise ReplayError(str(exc)) from None
    if options.report_dir is not None:
        from .report import write_report  # matplotlib only when a report is asked for

        summary.report = str(
            write_report(
                Path(options.report_dir), summary, trace, {n: (i.t, i.v) for n, i in inputs.items()}
            )
        )
    summary.elapsed_s = time.perf_counter() - started
    return summary


def _convert(
    topic: str,
    data: bytes | memoryview,
    targets: Sequence[_Input],
    decoder: Callable[[bytes | memoryview], object],
    now: float,
) -> list[tuple[_Input, Sample]]:
    """Decode one message and convert it for each input it feeds; failures are counted."""
    try:
        msg = decoder(data)
    except Exception as exc:
        for inp in targets:
            inp.conversion_errors += 1
            inp.first_error = inp.first_error or f"{topic}: {str(exc).splitlines()[0]}"
        return []
    out = []
    for inp in targets:
        b = inp.binding
        try:
            out.append((inp, sample_from_message(b.name, b.msgtype, msg, now)))
        except InputError as exc:
            inp.conversion_errors += 1
            inp.first_error = inp.first_error or str(exc)
    return out


class _Progress:
    """A rich progress bar on stderr for long bags (only on a terminal)."""

    def __init__(self, source: BagSource, total: int, wanted: bool) -> None:
        self.active = bool(wanted and total >= _PROGRESS_MIN_MESSAGES and sys.stderr.isatty())
        self._bar: Any = None
        if self.active:
            from rich.progress import Progress

            self._bar = Progress(transient=True)
            self._bar.start()
            self._task = self._bar.add_task(f"replay {source.path.name}", total=total)

    def update(self, n: int) -> None:
        if self._bar is not None:
            self._bar.update(self._task, completed=n)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()
            self._bar = None
