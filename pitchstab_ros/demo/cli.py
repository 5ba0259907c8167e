"""``pitchstab_demo``: the command line and the run (children, live console, summary, plot)."""

from __future__ import annotations

import argparse
import math
import os
import shutil
import signal
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TextIO

from .children import Child, child_env, monitor_command, sim_command
from .plot import write_plot
from .progress import Pace, PlainProgress, progress_bar
from .recorder import DemoRecorder, FlightRecord, read_bag_truth
from .scenario import (
    DEFAULT_OUT,
    DEFAULT_SCENARIO,
    MONITOR_NODE,
    START_TIMEOUT_S,
    TARGET_WALL_S,
    DemoError,
    DemoScenario,
    check_configuration,
    default_rate_factor,
    load_demo_scenario,
)
from .summary import summary_lines, true_onset


def build_parser() -> argparse.ArgumentParser:
    """Command-line options of ``pitchstab_demo``."""
    p = argparse.ArgumentParser(
        prog="pitchstab_demo",
        description="Simulated flight -> monitor node over DDS: live console, summary and plot.",
    )
    p.add_argument(
        "scenario",
        nargs="?",
        default=DEFAULT_SCENARIO,
        help="scenario name in config/scenarios/ or a scenario file (default %(default)s)",
    )
    p.add_argument(
        "--rate-factor",
        type=float,
        default=None,
        help=f"sim seconds per wall second (default: the flight lasts ~{TARGET_WALL_S:g} s)",
    )
    p.add_argument("--out", default=DEFAULT_OUT, help="output directory (default ./%(default)s/)")
    p.add_argument("--no-plot", action="store_true", help="do not write the PNG")
    p.add_argument(
        "--plain", action="store_true", help="plain lines even on a terminal (as in CI / pipes)"
    )
    return p


def run(args: argparse.Namespace, out: TextIO) -> int:
    """The demo proper (children, live console, summary, plot). Raises DemoError on failure."""
    from rich.console import Console
    from rich.live import Live

    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    workdir = Path(tempfile.mkdtemp(prefix="pitchstab_demo_"))
    try:
        return _run(args, out, out_dir, workdir, Console(file=out), Live)
    finally:
        shutil.rmtree(workdir, ignore_errors=True)


def _run(
    args: argparse.Namespace,
    out: TextIO,
    out_dir: Path,
    workdir: Path,
    console: Any,
    live_cls: Any,
) -> int:
    sc = load_demo_scenario(args.scenario, workdir)
    check_configuration(sc)  # once, before either child starts
    rate = args.rate_factor if args.rate_factor is not None else default_rate_factor(sc.duration)
    if not (math.isfinite(rate) and rate > 0):
        raise DemoError(f"--rate-factor must be > 0, got {rate}", code=2)
    env = child_env()
    os.environ.update(
        {k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")}
    )  # this process's own node joins the same domain
    log_dir = out_dir / "logs"
    log_dir.mkdir(parents=True, exist_ok=True)
    bag = out_dir / f"{sc.name}_bag"
    flight = _Flight(
        sc,
        rate,
        Child("monitor", monitor_command(sc), log_dir / "monitor.log"),
        Child("simulator", sim_command(sc, rate, bag, subscribers=2), log_dir / "sim.log"),
    )
    print(
        f"pitchstab demo: {sc.name} — {sc.duration:g} s of flight at {rate:g}x real time "
        f"(ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}; follow it with "
        f"`ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']} pitchstab_watch`)",
        file=out,
        flush=True,
    )
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from pitchstab_ros.ros.watch import start_spinner, stop_spinner

    context = rclpy.Context()
    # Our own SIGINT/SIGTERM handling stops the children in order; rclpy's would race it.
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    executor = SingleThreadedExecutor(context=context)
    spinner = None
    try:
        node = rclpy.create_node(f"pitchstab_demo_{os.getpid()}", context=context)
        flight.start(node, env)
        executor.add_node(node)
        spinner = start_spinner(executor)
        interactive = console.is_terminal and not args.plain
        wall = flight.fly(out, console, live_cls if interactive else None)
        _report(flight, bag, wall, out_dir, args.no_plot, out)
        print(f"  logs: {log_dir}", file=out, flush=True)
        return 0
    finally:
        flight.stop()
        stop_spinner(executor, spinner)
        flight.destroy()
        rclpy.try_shutdown(context=context)


class _Flight:
    """One demo flight: the two children, this process's watcher and recorder, the pace."""

    def __init__(self, sc: DemoScenario, rate: float, monitor: Child, sim: Child) -> None:
        self.sc, self.rate, self.monitor, self.sim = sc, rate, monitor, sim
        self.record = FlightRecord()
        self.pace = Pace()
        self.watch: Any = None
        self.recorder: DemoRecorder | None = None
        self.t_wall0 = time.monotonic()

    def start(self, node: Any, env: dict[str, str]) -> None:
        """Both children start at once (the simulator computes the flight first). It holds the
        flight until the monitor and this node subscribe to velocity and /clock
        (--wait-for-subscribers 2); this node does so only once it hears the monitor's outputs,
        so no status is missed."""
        from pitchstab_ros.ros.watch import WatchNode, WatchState

        self.t_wall0 = time.monotonic()
        self.watch = WatchNode(WatchState(monitor=MONITOR_NODE), node=node, follow_inputs=False)
        self.recorder = DemoRecorder(self.watch, self.record)
        self.monitor.start(env)
        self.sim.start(env)
        _wait_for_monitor(self.watch, self.monitor, self.sim, time.monotonic() + START_TIMEOUT_S)
        self.watch.follow_inputs()

    def step(self, wall_limit: float) -> bool:
        """One poll; False when the flight is over (raises DemoError when a child failed)."""
        monitor, sim = self.monitor, self.sim
        if monitor.poll() is not None:
            raise DemoError(
                f"the monitor node exited during the flight (code {monitor.poll()}): "
                f"{monitor.last_line()}",
                monitor.tail(),
            )
        with self.watch.lock:
            self.pace.update(self.watch.state.clock)
        code = sim.poll()
        if code is not None:
            if code != 0:
                raise DemoError(
                    f"the simulator failed (exit code {code}): {sim.last_line()}", sim.tail()
                )
            return False
        if time.monotonic() - self.t_wall0 > wall_limit:
            raise DemoError(f"the flight did not finish within {wall_limit:.0f} s wall")
        return True

    def fly(self, out: TextIO, console: Any, live_cls: Any | None) -> float:
        """Follow the flight to its end: a rich Live console (``live_cls``) or plain progress
        lines; returns the wall time (s) since the start."""
        from pitchstab_ros.ros.watch import PlainReporter, render, status_line

        state, sc = self.watch.state, self.sc
        wall_limit = sc.duration / self.rate + START_TIMEOUT_S + 30.0

        def frame() -> Any:
            wall_s = time.monotonic() - self.t_wall0
            bar = progress_bar(state.clock, sc.duration, self.rate, self.pace, wall_s)
            return render(state, progress=bar, height=console.height)

        if live_cls is not None:
            with live_cls(console=console, refresh_per_second=8, transient=False) as live:
                while self.step(wall_limit):
                    with self.watch.lock:
                        live.update(frame())
                    time.sleep(0.125)
                _drain(self.watch, self.recorder)
                with self.watch.lock:
                    live.update(frame())
        else:
            state.on_event = PlainReporter(state, out, status_period_s=0.0).event
            plain = PlainProgress(out, sc.duration)
            while self.step(wall_limit):
                with self.watch.lock:
                    plain.tick(state.clock, status_line(state))
                time.sleep(0.1)
            _drain(self.watch, self.recorder)
            with self.watch.lock:
                plain.tick(sc.duration, status_line(state))
        wall = time.monotonic() - self.t_wall0
        self.stop()
        if state.warnings_received == 0:
            raise DemoError(
                f"no warning received on /{MONITOR_NODE}/warning during the flight",
                self.monitor.tail(),
            )
        return wall

    def stop(self) -> None:
        """Stop both children (SIGINT, wait, kill)."""
        self.sim.stop()
        self.monitor.stop()

    def destroy(self) -> None:
        if self.watch is not None:
            self.watch.destroy()


def _report(
    flight: _Flight, bag: Path, wall: float, out_dir: Path, no_plot: bool, out: TextIO
) -> None:
    """Print the summary of a finished flight, then write the plot (unless ``no_plot``): the
    truth from the simulator's bag when it has ``truth/alpha``, else as received live."""
    sc, record = flight.sc, flight.record
    with flight.watch.lock:
        timeline = list(flight.watch.state.timeline)
        sim_end = flight.watch.state.clock
    live_alpha = len(record.alpha)
    truth = read_bag_truth(bag)
    if truth is not None and truth.alpha:
        truth.forecast_t, truth.critical_altitude = record.forecast_t, record.critical_altitude
        truth.envelopes = record.envelopes
        record = truth
        source = f"recorded by the simulator in {bag}; {live_alpha} received live"
    else:
        source = "received live over DDS"
    onset = true_onset(record)
    lines = summary_lines(
        sc, timeline, record, onset, flight.rate, wall, sim_end, source, flight.pace.factor
    )
    for line in lines:
        print(line, file=out)
    if not no_plot:
        png = write_plot(out_dir / f"{sc.name}.png", sc, record, timeline, onset)
        print(f"  plot: {png}", file=out)


def _wait_for_monitor(watch: Any, monitor: Child, sim: Child, deadline: float) -> None:
    """Until this node's subscriptions to the monitor's outputs (warning, forecast, envelope...)
    are matched to its publishers, so the first statuses are not missed; fails if the monitor
    or the simulator dies meanwhile."""
    subs = [
        sub for sub in watch.node.subscriptions if sub.topic_name.startswith(f"/{MONITOR_NODE}/")
    ]
    while time.monotonic() < deadline:
        code = monitor.poll()
        if code is not None:
            raise DemoError(
                f"the monitor node failed to start (exit code {code}): {monitor.last_line()}",
                monitor.tail(),
            )
        code = sim.poll()
        if code is not None:
            raise DemoError(
                f"the simulator failed (exit code {code}): {sim.last_line()}", sim.tail()
            )
        if subs and all(sub.get_publisher_count() > 0 for sub in subs):
            return
        time.sleep(0.05)
    raise DemoError(
        f"the monitor node did not come up within {START_TIMEOUT_S:g} s", monitor.tail()
    )


def _drain(watch: Any, recorder: DemoRecorder, quiet_s: float = 0.5, max_s: float = 3.0) -> None:
    """After the simulator ends: until no warning or forecast has arrived for ``quiet_s``."""
    t0 = time.monotonic()
    last_n = -1
    last_change = t0
    while time.monotonic() - t0 < max_s:
        with watch.lock:
            n = watch.state.warnings_received + len(recorder.record.envelopes)
        if n != last_n:
            last_n, last_change = n, time.monotonic()
        elif time.monotonic() - last_change >= quiet_s:
            return
        time.sleep(0.05)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``pitchstab_demo``."""
    args = build_parser().parse_args(argv)

    def _term(signum: int, _frame: Any) -> None:
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, _term)
    signal.signal(signal.SIGINT, signal.default_int_handler)  # also when started in background
    try:
        return run(args, sys.stdout)
    except DemoError as exc:
        print(f"pitchstab_demo: {exc}", file=sys.stderr)
        if exc.detail:
            print(_indent(exc.detail), file=sys.stderr)
        return exc.code
    except KeyboardInterrupt:
        print(
            "pitchstab_demo: interrupted; the simulator and the monitor were stopped",
            file=sys.stderr,
        )
        return 130


def _indent(text: str) -> str:
    return "\n".join("  | " + line for line in text.splitlines())
