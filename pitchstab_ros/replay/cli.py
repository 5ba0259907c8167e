"""``pitchstab_replay BAG [BAG...]``: replay flight bags through the monitor (console script).

Exit codes: 0 done; 1 ``--fail-on`` reached (a WARN/ERROR in the flight data); 2 bad command
line; 3 a bag could not be replayed (unreadable, missing inputs, bad parameters, output in the
way), with a one-line reason; 130 interrupted (SIGINT: the output bags are finished with what was
done). Many bags run in parallel (one process each, up to ``--jobs``), one summary line each.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from .core import ReplayOptions, replay_bag
from .errors import ReplayError
from .mapping import parse_remaps
from .summary import Summary, format_summary, one_line

EXIT_OK = 0
EXIT_GATE = 1
EXIT_USAGE = 2
EXIT_INPUT = 3
EXIT_INTERRUPTED = 130

_GATE = {"warn": ("WARN", "ERROR"), "error": ("ERROR",)}


@dataclass(frozen=True)
class _Outcome:
    bag: str
    summary: Summary | None
    error: str | None


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="pitchstab_replay",
        description=(
            "Replay rosbag2 flight bags (directories or bare .mcap) through the pitch stability "
            "monitor the live node runs; write an output bag with the node's topics, print a "
            "summary, and optionally a report with plots."
        ),
        epilog=(
            "exit codes: 0 done, 1 --fail-on reached, 2 bad command line, 3 a bag could not be "
            "replayed, 130 interrupted"
        ),
    )
    p.add_argument("bags", nargs="+", metavar="BAG", help="rosbag2 directory or .mcap file")
    p.add_argument(
        "-o",
        "--output",
        metavar="OUT",
        help="output bag directory (one BAG), or a directory for the output bags (several); "
        "default: <BAG>_pitchstab beside each input",
    )
    p.add_argument(
        "--params",
        action="append",
        default=[],
        metavar="FILE",
        help="ROS 2 parameters file (config/pitchstab.yaml, a vehicle file ...); repeatable, "
        "later files win",
    )
    p.add_argument(
        "--remap",
        action="append",
        default=[],
        metavar="INPUT:=TOPIC",
        help="read a monitor input from a bag topic, e.g. velocity:=/ap/airspeed; repeatable",
    )
    p.add_argument("--report", metavar="DIR", help="write plots (PNG) and index.html into DIR")
    p.add_argument(
        "--no-inputs", action="store_true", help="do not copy the input topics to the output bag"
    )
    p.add_argument(
        "--no-output", action="store_true", help="write no output bag (summary/report only)"
    )
    p.add_argument(
        "--fail-on",
        choices=sorted(_GATE),
        help="exit 1 if the flight reaches WARN (or ERROR) at any tick",
    )
    p.add_argument("--overwrite", action="store_true", help="replace existing output bags")
    p.add_argument(
        "-j",
        "--jobs",
        type=int,
        default=0,
        metavar="N",
        help="parallel bags (default: the number of CPUs)",
    )
    p.add_argument("--json", metavar="FILE", help="write the summaries as JSON to FILE")
    p.add_argument("-q", "--quiet", action="store_true", help="one summary line even for one bag")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def _work(bag: str, options: ReplayOptions) -> _Outcome:
    try:
        return _Outcome(bag, replay_bag(bag, options), None)
    except ReplayError as exc:
        return _Outcome(bag, None, str(exc))
    except KeyboardInterrupt:
        return _Outcome(bag, None, "interrupted before the replay started")


def _options_for(
    args: argparse.Namespace, bag: str, remaps: dict[str, str], many: bool
) -> ReplayOptions:
    output: str | None = None
    report: str | None = args.report
    if args.output:
        if many:
            name = Path(bag).resolve()
            stem = name.stem if name.is_file() else name.name
            output = str(Path(args.output) / f"{stem}_pitchstab")
        else:
            output = args.output
    if report and many:
        name = Path(bag).resolve()
        report = str(Path(report) / (name.stem if name.is_file() else name.name))
    return ReplayOptions(
        params_files=tuple(args.params),
        remaps=tuple(sorted(remaps.items())),
        output=output,
        write_output=not args.no_output,
        write_inputs=not args.no_inputs,
        report_dir=report,
        overwrite=args.overwrite,
        progress=not args.no_progress and not many,
    )


def _usage_error(args: argparse.Namespace, bags: list[str], options: dict) -> str | None:
    """Why the command line cannot run (two bags writing one output), or None."""
    if args.jobs < 0:
        return "--jobs must be >= 0"
    seen: dict[str, str] = {}
    for b, o in options.items():
        if o.write_output and o.output is not None:
            key = str(Path(o.output).resolve())
            if key in seen:
                return (
                    f"{seen[key]} and {b} would both write {o.output}; "
                    "replay them with separate -o directories"
                )
            seen[key] = b
    return None


def _replay_all(
    args: argparse.Namespace, bags: list[str], options: dict, outcomes: list[_Outcome]
) -> None:
    """Replay every bag (in parallel when there are several) into ``outcomes``, in order; a
    KeyboardInterrupt passes, leaving the outcomes collected before it."""
    if len(bags) == 1:
        outcomes.append(_work(bags[0], options[bags[0]]))
        return
    jobs = args.jobs or os.cpu_count() or 1
    with ProcessPoolExecutor(max_workers=min(jobs, len(bags))) as pool:
        futures = [pool.submit(_work, b, options[b]) for b in bags]
        for b, fut in zip(bags, futures, strict=True):
            try:
                outcomes.append(fut.result())
            except Exception as exc:
                outcomes.append(_Outcome(b, None, f"{b}: worker failed: {exc!r}"))


def _report(args: argparse.Namespace, outcomes: list[_Outcome], many: bool) -> tuple[int, bool]:
    """Print each bag's summary or error; (exit code, whether a replay was interrupted)."""
    code = EXIT_OK
    interrupted = False
    for o in outcomes:
        if o.error is not None:
            print(f"pitchstab_replay: error: {o.error}", file=sys.stderr)
            code = max(code, EXIT_INPUT)
            continue
        assert o.summary is not None
        s = o.summary
        print(one_line(s) if (many or args.quiet) else format_summary(s))
        interrupted = interrupted or s.interrupted
        if args.fail_on and s.max_level in _GATE[args.fail_on]:
            print(
                f"pitchstab_replay: {s.bag}: --fail-on {args.fail_on}: the flight reached "
                f"{s.max_level}",
                file=sys.stderr,
            )
            code = max(code, EXIT_GATE)
    if args.json:
        data = {
            o.bag: (o.summary.to_json() if o.summary is not None else {"error": o.error})
            for o in outcomes
        }
        Path(args.json).write_text(json.dumps(data, indent=2), "utf-8")
    return code, interrupted


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code (the console script exits with it)."""
    args = build_parser().parse_args(argv)
    try:
        remaps = parse_remaps(args.remap)
    except ReplayError as exc:
        print(f"pitchstab_replay: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    bags: list[str] = list(dict.fromkeys(args.bags))
    many = len(bags) > 1
    options = {b: _options_for(args, b, remaps, many) for b in bags}
    problem = _usage_error(args, bags, options)
    if problem is not None:
        print(f"pitchstab_replay: error: {problem}", file=sys.stderr)
        return EXIT_USAGE
    outcomes: list[_Outcome] = []
    interrupted = False
    try:
        _replay_all(args, bags, options, outcomes)
    except KeyboardInterrupt:
        interrupted = True
    code, was_interrupted = _report(args, outcomes, many)
    if interrupted or was_interrupted:
        print("pitchstab_replay: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    return code


if __name__ == "__main__":
    sys.exit(main())
