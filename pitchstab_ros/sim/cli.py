"""``pitchstab_sim``: fly a scenario and publish what the monitor needs, on sim time.

    pitchstab_sim --scenario NAME [--rate-factor X | --as-fast-as-possible]
                  [--record DIR [--overwrite]] [--no-publish]
                  [--wait-for-subscribers N] [--ros-args ...]

The trajectory is computed first with the pure core (:mod:`pitchstab_ros.sim.scenario`), then
played out: at every sample time the node publishes ``/clock`` (rosgraph_msgs/Clock) and then
the samples of that time (see :mod:`pitchstab_ros.sim.timeline` for topics, types and QoS).
Other nodes follow with ``use_sim_time:=true``.

Pacing: ``--rate-factor X`` plays X seconds of flight per wall second; ``--as-fast-as-possible``
drops the real-time target but still publishes at most ``--max-step-rate`` steps (clock ticks)
per wall second, so a subscriber at default QoS (keep last 10) keeps up. ``--wait-for-subscribers
N`` holds the start until ``velocity`` and ``/clock`` each have N matched subscriptions.

``--record DIR`` writes a rosbag2 bag of everything published (same QoS, log time = sim time);
with ``--no-publish`` nothing touches ROS or DDS and the bag is written as fast as the disk goes.
Exit status: 0 on success or SIGINT/SIGTERM, 2 on a bad scenario or argument, 1 on other errors.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from pitchstab_ros.bag import BagError

from .scenario import ScenarioError, load_scenario, scenario_names
from .timeline import Recorder, Step, build_steps, record_steps

NODE_NAME = "pitchstab_sim"


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="pitchstab_sim",
        description="Simulate a flight (Eqs 1-3 with gravity) and publish the monitor's inputs, "
        "the true angle of attack and /clock, or record them as a rosbag2 bag.",
    )
    p.add_argument("--scenario", default="reentry_probe", help="scenario name or YAML path")
    p.add_argument("--list", action="store_true", help="list the shipped scenarios and exit")
    pace = p.add_mutually_exclusive_group()
    pace.add_argument(
        "--rate-factor", type=float, default=1.0, help="sim seconds per wall second (default 1)"
    )
    pace.add_argument(
        "--as-fast-as-possible",
        action="store_true",
        help="no real-time target; only --max-step-rate limits the pace",
    )
    p.add_argument(
        "--max-step-rate",
        type=float,
        default=500.0,
        help="most clock steps (sim times) published per wall second, in every pacing mode "
        "(default 500: about 5x real time for 100 Hz truth; raise it for fast subscribers)",
    )
    p.add_argument("--record", metavar="DIR", help="write a rosbag2 bag of what is published")
    p.add_argument("--overwrite", action="store_true", help="replace an existing bag at DIR")
    p.add_argument("--no-publish", action="store_true", help="no ROS at all: only --record (fast)")
    p.add_argument(
        "--wait-for-subscribers",
        type=int,
        default=0,
        metavar="N",
        help="wait until velocity and /clock each have N matched subscriptions before the "
        "first sample (default 0: start at once; a monitor with use_sim_time has both)",
    )
    p.add_argument(
        "--wait-timeout",
        type=float,
        default=60.0,
        help="start anyway after this many seconds of waiting (default 60; 0: wait forever)",
    )
    p.add_argument(
        "--linger",
        type=float,
        default=1.0,
        help="wall seconds to stay up after the last sample, for late deliveries (default 1)",
    )
    p.add_argument(
        "--start-time",
        type=float,
        default=0.0,
        help="sim time (s) of the flight's start on /clock and in the bag (default 0)",
    )
    return p


def _fail(msg: str, code: int = 2) -> int:
    print(f"pitchstab_sim: {msg}", file=sys.stderr)
    return code


def split_ros_args(argv: list[str]) -> tuple[list[str], list[str]]:
    """(the arguments for this CLI, the whole argv for rclpy.init) through rclpy's own
    ``remove_ros_args``; rclpy is imported only when ``--ros-args`` is present."""
    if "--ros-args" not in argv:
        return argv, []
    from rclpy.utilities import remove_ros_args

    return remove_ros_args(["pitchstab_sim", *argv])[1:], argv


def _bad_args(args: argparse.Namespace) -> str | None:
    """Why the parsed arguments cannot run, or None."""
    if args.rate_factor <= 0.0:
        return f"--rate-factor must be > 0, got {args.rate_factor}"
    if args.max_step_rate <= 0.0:
        return f"--max-step-rate must be > 0 steps/s, got {args.max_step_rate}"
    if args.start_time < 0.0:
        return f"--start-time must be >= 0 s, got {args.start_time}"
    if args.no_publish and not args.record:
        return "--no-publish needs --record DIR (otherwise there is nothing to do)"
    if args.record and Path(args.record).exists() and not args.overwrite:
        return f"{args.record} exists; pass --overwrite to replace it"
    return None


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point (``pitchstab_sim``); returns the exit status."""
    argv, ros_args = split_ros_args(list(sys.argv[1:] if argv is None else argv))
    args = _parser().parse_args(argv)
    if args.list:
        print("\n".join(scenario_names()))
        return 0
    bad = _bad_args(args)
    if bad is not None:
        return _fail(bad)
    try:
        scenario = load_scenario(args.scenario)
        traj, streams = scenario.run()
    except ScenarioError as exc:
        return _fail(str(exc))
    except ValueError as exc:
        return _fail(f"scenario {args.scenario}: {exc}", 1)
    steps = build_steps(streams)
    start_ns = round(args.start_time * 1e9)
    custom = {"scenario": scenario.name, "vehicle": scenario.vehicle_name, "generator": NODE_NAME}
    if traj.stop_reason != "duration":
        print(
            f"pitchstab_sim: {scenario.name}: flight ended at t = {traj.t_end:.2f} s "
            f"({traj.stop_reason})",
            file=sys.stderr,
        )
    if args.no_publish:
        try:
            out = record_steps(
                args.record,
                steps,
                streams.keys(),
                start_ns=start_ns,
                overwrite=args.overwrite,
                custom_data=custom,
            )
        except (BagError, OSError, ValueError) as exc:
            return _fail(f"recording {args.record}: {exc}", 1)
        print(f"pitchstab_sim: {scenario.name}: {len(steps)} steps, {traj.t_end:.2f} s -> {out}")
        return 0
    return _run_ros(args, ros_args, scenario.name, steps, list(streams.keys()), start_ns, custom)


def _run_ros(
    args: argparse.Namespace,
    ros_args: list[str],
    scenario_name: str,
    steps: list[Step],
    keys: list[str],
    start_ns: int,
    custom: dict[str, str],
) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from .publisher import SimNode

    rclpy.init(args=["pitchstab_sim", *ros_args])
    node = None
    recorder = None
    try:
        node = SimNode(args, scenario_name, steps, keys, start_ns)
        if args.record:
            try:
                recorder = Recorder(
                    args.record,
                    keys,
                    names=node.topic_names,
                    start_ns=start_ns,
                    overwrite=args.overwrite,
                    custom_data=custom,
                )
            except (BagError, OSError) as exc:
                return _fail(f"recording {args.record}: {exc}", 1)
            node.recorder = recorder
        rclpy.spin_until_future_complete(node, node.done)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:  # rclpy's RCLError: a signal shut the context down mid-spin
        if rclpy.ok():
            raise
    finally:
        if recorder is not None:
            recorder.close()  # what was published so far is a complete bag
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
