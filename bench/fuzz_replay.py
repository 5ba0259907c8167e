"""Corruption fuzz of pitchstab_replay: damaged copies of a shipped flight bag, replayed.

    python bench/fuzz_replay.py [--cases 2000] [--seed N] [--seconds 6] [--subprocess 5]

The input is the first ``--seconds`` of ``bags/reentry_probe`` (the shipped bag of issue 11),
rewritten with the project's own writer in two forms: zstd chunks as shipped, and uncompressed
chunks (whose message records lie bare in the file, so damage hits their log times directly);
both with small chunks, so a file holds several. Each case damages one copy of the MCAP file in
one of five ways (:data:`KINDS`):

- ``overwrite``: random bytes over a range of random length (log-uniform, 1 B to 50 kB);
- ``bitflip``: 1 to 16 single-bit flips anywhere;
- ``cut``: a range removed (a fifth of them reach the end: a truncation);
- ``duplicate``: a range repeated in place;
- ``times``: garbage 8-byte times (random, 0, 2**63, near the true value) written over 1 to 8
  time fields of records (message log and publish times, chunk header and chunk index times,
  message index entries, Statistics).

and replays it in-process through ``pitchstab_ros.replay.cli.main`` (stdout and stderr
captured), a few cases as a child process of the ``pitchstab_replay`` console script. A case
passes when it exits 0 or 3 within 60 s, prints no traceback, leaves no ``.partial`` directory,
and its output bag (if any) reads back with rosbags (AnyReader, every message deserialized) and
with the ``mcap`` library's reader (CRCs validated). Printed: the seed, the outcome counts per
kind, and every failing case with its seed and case number (rerun one with ``--seed S --only K``).
test/replay/test_replay_corruption.py runs the same generator for a bounded number of cases.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import math
import os
import random
import shutil
import struct
import subprocess
import sys
import tempfile
import time
import traceback
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from mcap.reader import make_reader  # noqa: E402
from rosbags.highlevel import AnyReader  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

from pitchstab_ros.bag import BagWriter, open_bag  # noqa: E402
from pitchstab_ros.replay.cli import main as replay_main  # noqa: E402

SHIPPED = REPO / "bags" / "reentry_probe"
KINDS = ("overwrite", "bitflip", "cut", "duplicate", "times")
MAX_RANGE = 50_000  # bytes: the longest overwritten, cut or duplicated range
CASE_TIMEOUT_S = 60.0
_JAZZY = get_typestore(Stores.ROS2_JAZZY)
_REC = struct.Struct("<BQ")
_U64 = struct.Struct("<Q")
_OP_CHUNK, _OP_MSG_INDEX, _OP_CHUNK_INDEX, _OP_STATISTICS, _OP_MESSAGE = 6, 7, 8, 11, 5
_OP_FOOTER = 2


def make_inputs(directory: Path, seconds: float) -> list[Path]:
    """The first ``seconds`` of the shipped bag as two rosbag2 bags (zstd, uncompressed), with
    the shipped topics, QoS and custom_data; returns their directories."""
    src = open_bag(SHIPPED)
    end = src.start_ns + round(seconds * 1e9)
    msgs = [(t, topic, bytes(d)) for t, topic, d in src.raw_messages() if t <= end]
    out = []
    for name, compression in (("zstd", "zstd"), ("plain", "")):
        path = directory / f"reentry_{name}"
        with BagWriter(
            path, compression=compression, chunk_size=16 * 1024, custom_data=src.custom_data
        ) as w:
            for t in src.topics:
                w.add_topic(t.name, t.msgtype, t.qos_profiles)
            for t, topic, data in msgs:
                w.write_serialized(topic, t, data)
        out.append(path)
    return out


def time_fields(raw: bytes) -> list[tuple[int, str]]:
    """(offset, what) of the 8-byte time fields of an MCAP file's records: message ``log`` and
    ``publish`` times (top level and inside uncompressed chunks), ``chunk`` header and chunk
    ``index`` times, ``message_index`` entries, ``statistics`` start and end."""
    out: list[tuple[int, str]] = []

    def messages(start: int, end: int) -> None:
        pos = start
        while pos + 9 <= end:
            op, length = _REC.unpack_from(raw, pos)
            if op == _OP_MESSAGE:
                out.extend(((pos + 15, "log"), (pos + 23, "publish")))
            pos += 9 + length

    pos = 8
    while pos + 9 <= len(raw):
        op, length = _REC.unpack_from(raw, pos)
        body = pos + 9
        if op == _OP_FOOTER or body + length > len(raw):
            break
        if op == _OP_MESSAGE:
            out.extend(((body + 6, "log"), (body + 14, "publish")))
        elif op == _OP_CHUNK:
            out.extend(((body, "chunk"), (body + 8, "chunk")))
            (clen,) = struct.unpack_from("<I", raw, body + 28)
            if clen == 0:  # uncompressed: the records lie bare
                at = body + 32
                (rlen,) = _U64.unpack_from(raw, at)
                messages(at + 8, at + 8 + rlen)
        elif op == _OP_MSG_INDEX:
            n = struct.unpack_from("<I", raw, body + 2)[0] // 16
            out.extend((body + 6 + 16 * k, "message_index") for k in range(n))
        elif op == _OP_CHUNK_INDEX:
            out.extend(((body, "index"), (body + 8, "index")))
        elif op == _OP_STATISTICS:  # after the message, schema, channel ... chunk counts
            out.extend(((body + 26, "statistics"), (body + 34, "statistics")))
        pos = body + length
    return out


def _span(rng: random.Random, size: int) -> tuple[int, int]:
    """A range [start, start + length) of log-uniform length within a file of ``size`` bytes."""
    length = min(size - 1, round(math.exp(rng.uniform(0.0, math.log(MAX_RANGE)))))
    start = rng.randrange(0, size - length + 1)
    return start, length


def mutate(raw: bytes, kind: str, rng: random.Random) -> tuple[bytes, str]:
    """A damaged copy of ``raw`` and a one-line description of the damage."""
    b = bytearray(raw)
    if kind == "overwrite":
        start, length = _span(rng, len(b))
        b[start : start + length] = rng.randbytes(length)
        return bytes(b), f"{length} random bytes at offset {start}"
    if kind == "bitflip":
        places = [(rng.randrange(len(b)), rng.randrange(8)) for _ in range(rng.randint(1, 16))]
        for at, bit in places:
            b[at] ^= 1 << bit
        return bytes(b), "bits flipped at " + ", ".join(f"{a}.{k}" for a, k in places)
    if kind == "cut":
        start, length = _span(rng, len(b))
        if rng.random() < 0.2:
            return bytes(b[:start]), f"truncated at offset {start}"
        del b[start : start + length]
        return bytes(b), f"{length} bytes cut at offset {start}"
    if kind == "duplicate":
        start, length = _span(rng, len(b))
        b[start:start] = b[start : start + length]
        return bytes(b), f"{length} bytes at offset {start} repeated"
    if kind == "times":
        fields = [at for at, _ in time_fields(raw)]
        hits = rng.sample(fields, min(len(fields), rng.randint(1, 8)))
        for at in hits:
            (true,) = _U64.unpack_from(b, at)
            value = rng.choice(
                [
                    rng.getrandbits(64),
                    0,
                    2**63,
                    2**64 - 1,
                    (true + rng.randint(-(10**18), 10**18)) % 2**64,
                    (true + rng.randint(1, 10**10)) % 2**64,
                ]
            )
            _U64.pack_into(b, at, value)
        return bytes(b), "garbage times at offsets " + ", ".join(map(str, sorted(hits)))
    raise ValueError(f"unknown damage kind {kind!r}")


@dataclass
class Case:
    number: int
    kind: str
    what: str
    code: int | None = None
    failure: str = ""  # empty when the case passed
    seconds: float = 0.0


def check_output(out: Path) -> str:
    """Why the output bag does not read back ("" if it does, or if there is none)."""
    partial = out.with_name(out.name + ".partial")
    if partial.exists():
        return f"{partial} left behind"
    if not out.exists():
        return ""
    try:
        with AnyReader([out]) as reader:  # checks the schemas against their RIHS01 hashes
            n_rosbags = 0
            for conn, _, data in reader.messages():
                _JAZZY.deserialize_cdr(data, conn.msgtype)  # its generated code kept between bags
                n_rosbags += 1
        n_mcap = 0
        for f in sorted(out.glob("*.mcap")):
            with f.open("rb") as fh:
                for _ in make_reader(fh, validate_crcs=True).iter_messages():
                    n_mcap += 1
    except Exception as exc:
        return f"output bag does not read back ({type(exc).__name__}: {exc})"
    if n_rosbags != n_mcap:
        return f"output bag: rosbags reads {n_rosbags} messages, mcap {n_mcap}"
    return ""


def run_case(
    inputs: list[Path], work: Path, seed: int, number: int, *, child: bool = False
) -> Case:
    """Damage a copy of one input (chosen by the case's own generator), replay it, check it."""
    rng = random.Random(f"{seed}:{number}")
    src = inputs[number % len(inputs)]
    kind = KINDS[rng.randrange(len(KINDS))]
    bag = work / f"case{number}"
    shutil.rmtree(bag, ignore_errors=True)
    shutil.copytree(src, bag)
    mcap = next(bag.glob("*.mcap"))
    damaged, what = mutate(mcap.read_bytes(), kind, rng)
    mcap.write_bytes(damaged)
    out = work / f"case{number}_out"
    case = Case(number, kind, f"{src.name}: {what}")
    args = [str(bag), "-o", str(out), "--no-progress", "-q"]
    started = time.perf_counter()
    if child:
        exe = Path(sys.executable).with_name("pitchstab_replay")
        cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "pitchstab_ros.replay.cli"]
        try:
            r = subprocess.run(
                cmd + args, capture_output=True, text=True, timeout=CASE_TIMEOUT_S, check=False
            )
        except subprocess.TimeoutExpired:
            case.failure = f"no exit within {CASE_TIMEOUT_S:.0f} s"
            return case
        case.code, text = r.returncode, r.stdout + r.stderr
    else:
        buf = io.StringIO()
        try:
            with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(buf):
                case.code = replay_main(args)
        except BaseException:  # whatever escapes main is the finding
            case.code = None
            buf.write(traceback.format_exc())
        text = buf.getvalue()
    case.seconds = time.perf_counter() - started
    if "Traceback" in text:
        line = next((x for x in reversed(text.splitlines()) if x.strip()), "")
        case.failure = f"traceback: {line}"
    elif case.code not in (0, 3):
        case.failure = f"exit {case.code}: {text.strip().splitlines()[-1:]}"
    elif case.seconds > CASE_TIMEOUT_S:
        case.failure = f"took {case.seconds:.1f} s"
    else:
        case.failure = check_output(out)
    if not case.failure:
        shutil.rmtree(bag, ignore_errors=True)
        shutil.rmtree(out, ignore_errors=True)
    return case


def seed_from_env(default: int | None = None) -> int:
    """``PITCHSTAB_FUZZ_SEED`` if set, else ``default``, else a fresh random seed."""
    text = os.environ.get("PITCHSTAB_FUZZ_SEED", "").strip()
    if text:
        return int(text)
    return default if default is not None else random.SystemRandom().randrange(2**31)


def describe(case: Case, seed: int) -> str:
    return (
        f"seed {seed} case {case.number} ({case.kind}; {case.what}): exit {case.code}: "
        f"{case.failure}"
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=2000)
    ap.add_argument("--seed", type=int, help="default: PITCHSTAB_FUZZ_SEED or a random one")
    ap.add_argument("--seconds", type=float, default=2.0, help="flight seconds of the input")
    ap.add_argument("--subprocess", type=int, default=5, help="cases run as a child process")
    ap.add_argument("--only", type=int, help="run this one case number")
    ap.add_argument("--keep", type=Path, help="work directory (kept); default: a temporary one")
    args = ap.parse_args()
    seed = args.seed if args.seed is not None else seed_from_env()
    work = args.keep or Path(tempfile.mkdtemp(prefix="pitchstab_fuzz_"))
    work.mkdir(parents=True, exist_ok=True)
    inputs = make_inputs(work, args.seconds)
    sizes = ", ".join(f"{p.name} {next(p.glob('*.mcap')).stat().st_size} B" for p in inputs)
    n_msgs = open_bag(inputs[0]).message_count
    what = f"first {args.seconds:g} s of {SHIPPED.name} ({n_msgs} msgs; {sizes})"
    print(f"fuzz seed {seed}; input: {what}")
    numbers = [args.only] if args.only is not None else list(range(args.cases))
    outcomes: Counter[tuple[str, str]] = Counter()
    failures = []
    started = time.perf_counter()
    for k, number in enumerate(numbers):
        case = run_case(inputs, work, seed, number, child=k < args.subprocess)
        verdict = "FAIL" if case.failure else f"exit {case.code}"
        outcomes[(case.kind, verdict)] += 1
        if case.failure:
            failures.append(case)
            print(describe(case, seed), flush=True)
    wall = time.perf_counter() - started
    print(f"{len(numbers)} cases in {wall:.1f} s ({wall / max(len(numbers), 1) * 1e3:.0f} ms/case)")
    for kind in KINDS:
        row = {v: n for (k, v), n in outcomes.items() if k == kind}
        print(f"  {kind:10s} " + ", ".join(f"{v}: {n}" for v, n in sorted(row.items())))
    print(f"failures: {len(failures)}")
    if args.keep is None:
        shutil.rmtree(work, ignore_errors=True)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
