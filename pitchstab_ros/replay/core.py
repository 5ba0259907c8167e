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
    Assessment,
    ConfigError,
    InputError,
    Monitor,
    MonitorConfig,
    Sample,
    Signal,
    config_from_parameters,
    load_params_files,
    sample_from_message,
)
from pitchstab_ros.monitor.cdr_inputs import CDR_LE, F64_CDR, cdr_sample
from pitchstab_ros.text import first_line

from .errors import ReplayError
from .interrupt import DeferredSigint
from .mapping import InputBinding, bind_inputs
from .outputs import NodeOutputs, OutputFieldError
from .summary import Summary, Trace, summarize

NODE_NAME = "pitchstab_monitor"
CLOCK_TOPIC = "/clock"
CLOCK_TYPE = "rosgraph_msgs/msg/Clock"
FLOAT64 = "std_msgs/msg/Float64"
TIMER_PERIOD_S = 1.0  # the node's timer: advance, latched warning, /diagnostics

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
        Unreadable bag, missing required inputs, bad parameters, output in the way, or an
        output value that its message field cannot hold (the output bag then keeps what was
        written before it). A KeyboardInterrupt ends the replay early: the output bag is
        finished with what was done and the summary says ``interrupted``.
    """
    started = time.perf_counter()
    bag_path = Path(bag)
    try:
        source = open_bag(bag_path)
    except BagError as exc:
        raise ReplayError(str(exc)) from None
    params_files, vehicle_note = _with_vehicle(options.params_files, source)
    cfg, values = load_config(params_files)
    bindings, why_not = _bindings(source, cfg, values, options)

    summary = Summary(bag=str(source.path))
    summary.notes.append(vehicle_note)
    summary.vehicle = cfg.vehicle_name
    summary.undecodable = dict(source.undecodable_topics)
    for name in cfg.used_inputs:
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
    writer = _open_writer(bag_path, source, options)
    try:
        replay = _Replay(source, cfg, options, inputs, by_topic, read_topics, writer)
        return _run(replay, options, summary, started)
    except BaseException:
        if writer is not None:
            writer.abort()
        raise


def _bindings(
    source: BagSource, cfg: MonitorConfig, values: dict[str, Any], options: ReplayOptions
) -> tuple[dict[str, InputBinding], dict[str, str]]:
    """The bag topic of each input the configuration uses, and why the others have none.

    Raises
    ------
    ReplayError
        A required input has no topic with messages (names the inputs, the bag's topics and
        the ``--remap`` to use).
    """
    fixed = {n: values[f"inputs.{n}.type"] for n in INPUT_NAMES if f"inputs.{n}.type" in values}
    bindings, why_not = bind_inputs(source, cfg.used_inputs, dict(options.remaps), fixed)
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
    return bindings, why_not


def _open_writer(bag_path: Path, source: BagSource, options: ReplayOptions) -> BagWriter | None:
    """The output bag's writer (None without an output bag).

    Raises
    ------
    ReplayError
        The output would replace the input, or is in the way (BagWriter's reason).
    """
    if not options.write_output:
        return None
    out_path = Path(options.output) if options.output else default_output(bag_path)
    if out_path.resolve() == source.path.resolve():
        raise ReplayError(f"{out_path}: the output bag would replace the input bag")
    try:
        return BagWriter(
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


class _Replay:
    """One replay in progress: the monitor, the node's outputs, the bag clock, the counts."""

    def __init__(
        self,
        source: BagSource,
        cfg: MonitorConfig,
        options: ReplayOptions,
        inputs: dict[str, _Input],
        by_topic: dict[str, list[_Input]],
        read_topics: list[str],
        writer: BagWriter | None,
    ) -> None:
        self.source = source
        self.inputs = inputs
        self.read_topics = read_topics
        self.writer = writer
        self.monitor = Monitor(cfg)
        self.trace = Trace()
        self.keep_inputs = options.report_dir is not None
        self.outputs = (
            None if writer is None else NodeOutputs(writer, options.node_name, cfg.vehicle_name)
        )
        self.failures: Counter[str] = Counter()
        # The node's clock runs on the stamps' time base (sim time); a bag's log time may not (a
        # recorder on wall time, stamps in sim time). The clock here is the log time plus the
        # median offset stamp - log time of the last stamped samples (0 for Float64 inputs,
        # which are stamped by their log time); ``offset_bound`` bounds that median from above.
        self.offsets: deque[float] = deque(maxlen=64)
        self.offset_bound = -math.inf
        self.timer_due = -math.inf
        self.clock_from = -math.inf  # bag time before which on_clock has nothing to do
        self.now = math.nan
        self.n_read = 0
        self.interrupted = False
        self.output_error: OutputFieldError | None = None
        copy_inputs = writer is not None and options.write_inputs
        self.route: dict[str, tuple[bool, tuple[_Input, ...], Any, Any]] = {}
        for topic in read_topics:
            info = source.topic(topic)
            if copy_inputs:
                assert writer is not None
                writer.add_topic(topic, info.msgtype, _qos_of(source, topic))
            copy = writer.serialized_writer(topic) if copy_inputs and writer else None
            targets = tuple(by_topic.get(topic, ()))
            decoder = source.decoder(topic) if targets else None
            self.route[topic] = (info.msgtype == FLOAT64, targets, copy, decoder)

    def failed(self, what: str, exc: Exception) -> None:
        self.failures[f"{what}: {type(exc).__name__}: {first_line(exc)}"] += 1

    def emit(self, assessments: list[Assessment], t_ns: int, t_s: float) -> None:
        """Record the ticks and write them as the node publishes them."""
        for a in assessments:
            self.trace.add(a, t_s)
        if self.outputs is not None:
            self.outputs.assessments(assessments, t_ns, t_s)

    def on_clock(self, t_ns: int, t_s: float) -> None:
        """The node's 1 Hz timer at bag time ``t_s``, after all the messages of that time:
        ``Monitor.advance`` (STALE ticks for silent inputs), the latched warning again when
        a second has passed without one, ``/diagnostics``."""
        if t_s + self.offset_bound < self.timer_due and self.offsets:
            return  # the clock cannot have reached the timer: skip the median
        t_clock = t_s + (statistics.median(self.offsets) if self.offsets else 0.0)
        if t_clock < self.timer_due:
            return
        self.timer_due = t_clock + TIMER_PERIOD_S
        self._clock_from()
        try:
            ticks = self.monitor.advance(t_clock)
        except Exception as exc:  # the monitor must not stop the replay
            self.failed("Monitor.advance", exc)
            ticks = []
        if ticks:
            self.emit(ticks, t_ns, t_s)
        if self.outputs is not None:
            self.outputs.timer(self.monitor, t_ns, t_clock)

    def push(self, inp: _Input, sample: Sample, t_ns: int, t_s: float) -> None:
        """One sample into the monitor (failures counted), its ticks written."""
        if self.keep_inputs:
            inp.t.append(sample.t)
            inp.v.append(sample.value)
        try:
            ticks = self.monitor.push(sample)
        except Exception as exc:  # counted and reported
            self.failed("Monitor.push", exc)
            return
        if ticks:
            self.emit(ticks, t_ns, t_s)

    def run(self, progress: _Progress, stop: DeferredSigint) -> None:
        """Read every message, in log-time order, into the monitor; until ``stop.hit`` (a
        Ctrl-C, seen between two messages)."""
        try:
            self._loop(progress, stop)
        except KeyboardInterrupt:
            self.interrupted = True
        except OutputFieldError as exc:
            self.output_error = exc
        finally:
            progress.close()

    def _loop(self, progress: _Progress, stop: DeferredSigint) -> None:
        route, push, on_clock, emit = self.route, self.push, self.on_clock, self.emit
        push_value, keep = self.monitor.push_value, self.keep_inputs
        unpack_f64, f64_size = F64_CDR.unpack, F64_CDR.size
        now_ns, now, n_read = -1, math.nan, 0
        try:
            for t_ns, topic, data in self.source.raw_messages(self.read_topics):
                if stop.hit:  # Ctrl-C: stop between two messages (replay/interrupt.py)
                    raise KeyboardInterrupt
                if t_ns != now_ns:
                    # the clock moves on: every message of the last log time has been pushed
                    if n_read:
                        if now >= self.clock_from:
                            on_clock(now_ns, now)
                    elif self.outputs is not None:
                        self.outputs.start(t_ns, ns_to_seconds(t_ns), self.monitor.required_inputs)
                    now_ns, now = t_ns, t_ns * 1e-9  # ns_to_seconds(t_ns), inline
                n_read += 1
                fast, targets, copy, decoder = route[topic]
                if copy is not None:
                    copy(t_ns, data)
                if not targets:
                    continue
                if fast and len(data) == f64_size and (f64 := unpack_f64(data))[0] == CDR_LE:
                    # std_msgs/msg/Float64 in little-endian CDR: the sample sample_from_message
                    # makes (receive time, data), without building a message object; a test
                    # holds the two equal.
                    value = f64[1]
                    for inp in targets:  # push() inlined: the hot path
                        if keep:
                            inp.t.append(now)
                            inp.v.append(value)
                        try:
                            ticks = push_value(inp.signal, now, value)
                        except Exception as exc:  # counted and reported
                            self.failed("Monitor.push", exc)
                            continue
                        if ticks:
                            emit(ticks, now_ns, now)
                else:
                    for inp, sample in _convert(topic, data, targets, decoder, now):
                        if math.isfinite(sample.t):
                            self._offset(sample.t - now)
                        push(inp, sample, now_ns, now)
                if progress.active and not n_read & 4095:
                    progress.update(n_read)
            if n_read:
                on_clock(now_ns, now)
        finally:
            self.n_read = n_read
            self.now = now

    def _offset(self, offset: float) -> None:
        self.offsets.append(offset)
        if offset > self.offset_bound:
            self.offset_bound = offset
            self._clock_from()

    def _clock_from(self) -> None:
        """The clock (log time + median offset) cannot reach the timer before log time
        ``timer_due - offset_bound``: the loop skips on_clock until then."""
        self.clock_from = self.timer_due - (self.offset_bound if self.offsets else 0.0)

    def summarize(self, summary: Summary) -> None:
        """The counts, the inputs' acceptance and the damage into ``summary``."""
        source, monitor, now = self.source, self.monitor, self.now
        summary.interrupted = self.interrupted
        summary.messages_read = self.n_read
        if self.n_read:
            summary.start_s = ns_to_seconds(source.start_ns)
            summary.end_s = now
        status = monitor.input_status(now if math.isfinite(now) else 0.0)
        for name, inp in self.inputs.items():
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
        for what, n in self.failures.items():
            summary.damage.append(f"the monitor raised {n} time(s): {what} (input skipped)")
        summary.notes += list(source.notes)
        summary.monitor = {
            "resets": monitor.resets,
            "ticks_skipped": monitor.ticks_skipped,
            "internal_errors": monitor.internal_errors,
        }
        summarize(self.trace, summary)


def _run(replay: _Replay, options: ReplayOptions, summary: Summary, started: float) -> Summary:
    """Run ``replay``, finish its output bag and report; the summary."""
    total = sum(max(replay.source.topic(t).message_count, 0) for t in replay.read_topics)
    with DeferredSigint() as stop:  # a Ctrl-C ends the loop between messages, not mid-write
        replay.run(_Progress(replay.source, total, options.progress), stop)
        writer = replay.writer
        if writer is not None:
            try:
                summary.output = str(writer.close())
            except BagError as exc:
                raise ReplayError(str(exc)) from None
    if replay.output_error is not None:
        raise ReplayError(_output_error_line(replay, summary))
    replay.summarize(summary)
    if options.report_dir is not None:
        from .report import write_report  # matplotlib only when a report is asked for

        inputs = {n: (i.t, i.v) for n, i in replay.inputs.items()}
        summary.report = str(write_report(Path(options.report_dir), summary, replay.trace, inputs))
    summary.elapsed_s = time.perf_counter() - started
    return summary


def _output_error_line(replay: _Replay, summary: Summary) -> str:
    """The one line of a replay stopped by an output field its value does not fit."""
    exc = replay.output_error
    assert exc is not None and replay.writer is not None
    return (
        f"{replay.source.path}: at log time {exc.log_time_ns * 1e-9:.9f} s the monitor's "
        f"output does not fit its message: {exc}; the replay stopped there, and the output bag "
        f"{summary.output} keeps the {replay.writer.message_count} messages written before it"
    )


def _convert(
    topic: str,
    data: bytes | memoryview,
    targets: Sequence[_Input],
    decoder: Callable[[bytes | memoryview], object],
    now: float,
) -> list[tuple[_Input, Sample]]:
    """Convert one message for each input it feeds (read from its CDR by
    :func:`~pitchstab_ros.monitor.cdr_inputs.cdr_sample` where it can, else decoded);
    failures are counted."""
    fast: list[Sample | None] = []
    for inp in targets:
        b = inp.binding
        try:
            fast.append(cdr_sample(b.name, b.msgtype, data))
        except InputError:
            fast.append(None)  # the decoded path below counts it
    if None not in fast:
        return list(zip(targets, fast, strict=True))  # type: ignore[arg-type]
    try:
        msg = decoder(data)
    except Exception as exc:
        for inp in targets:
            inp.conversion_errors += 1
            inp.first_error = inp.first_error or f"{topic}: {first_line(exc)}"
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
