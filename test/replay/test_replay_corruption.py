"""Damaged flight bags never end the replay with a traceback (issue 11, point 1).

The corruption fuzz: seeded damage (overwrites up to 50 kB, bit flips, cut and duplicated
ranges, garbage 8-byte times over records) of the first 2 s of the shipped reentry_probe bag,
replayed through ``pitchstab_replay``'s ``main()`` in-process, a few cases through the console
script. Every case exits 0 or 3 within 60 s with no traceback, and every output bag it leaves
reads back with rosbags and with the mcap library's reader. The generator and the checks are
bench/fuzz_replay.py's (which runs 2000 cases); here ``PITCHSTAB_FUZZ_CASES`` cases (default
200) with the seed ``PITCHSTAB_FUZZ_SEED`` (default fixed, so the verdict is reproducible;
printed either way).
"""

from __future__ import annotations

import os
import struct
import sys
from collections import Counter
from pathlib import Path

import pytest
from replay_helpers import REPO

sys.path.insert(0, str(REPO / "bench"))
import fuzz_replay

from pitchstab_ros.bag import open_bag
from pitchstab_ros.replay import ReplayOptions, replay_bag

pytestmark = pytest.mark.slow(50)  # seconds on a quiet machine: the scheduling order (conftest)

DEFAULT_SEED = 20261217
SUBPROCESS_CASES = 3


@pytest.fixture(scope="module")
def inputs(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    """The first 2 s of the shipped bag, zstd and uncompressed (read-only for the tests)."""
    return fuzz_replay.make_inputs(tmp_path_factory.mktemp("fuzz_inputs"), 2.0)


def test_corruption_fuzz(inputs: list[Path], tmp_path: Path) -> None:
    seed = fuzz_replay.seed_from_env(DEFAULT_SEED)
    n = int(os.environ.get("PITCHSTAB_FUZZ_CASES", "200"))
    print(f"corruption fuzz: seed {seed} (PITCHSTAB_FUZZ_SEED), {n} cases (PITCHSTAB_FUZZ_CASES)")
    outcomes: Counter[tuple[str, int | None]] = Counter()
    failures = []
    for number in range(n):
        case = fuzz_replay.run_case(inputs, tmp_path, seed, number, child=number < SUBPROCESS_CASES)
        outcomes[(case.kind, case.code)] += 1
        if case.failure:
            failures.append(fuzz_replay.describe(case, seed))
    print(dict(sorted(outcomes.items(), key=str)))
    assert not failures, "\n".join(failures)
    assert {kind for kind, _ in outcomes} == set(fuzz_replay.KINDS)


def _log_times_of_last_chunk(raw: bytes) -> list[int]:
    """Offsets of the log times of the message records in the last uncompressed chunk."""
    fields = fuzz_replay.time_fields(raw)
    chunk_starts = [at for at, what in fields if what == "chunk"][::2]
    last = chunk_starts[-1]
    return [at for at, what in fields if what == "log" and at > last]


def test_garbage_times_in_a_salvaged_chunk_never_reach_the_monitor(
    inputs: list[Path], tmp_path: Path
) -> None:
    """A truncated bag whose cut chunk holds garbage log times: the replay reads the rest, its
    clock stays within the flight, and the damage report names the chunk and the count."""
    plain = inputs[1]
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_bytes((plain / "metadata.yaml").read_bytes())
    mcap = next(plain.glob("*.mcap"))
    raw = bytearray(mcap.read_bytes())
    logs = _log_times_of_last_chunk(bytes(raw))
    assert len(logs) > 20
    garbage = [2**63 + 5, 1_789_079_871 * 10**9, 2**64 - 1]
    for at, t in zip(logs[2:5], garbage, strict=True):
        struct.pack_into("<Q", raw, at, t)
    cut = logs[len(logs) // 2]  # inside a later record of the chunk: no CRC can vouch for it
    (bag / mcap.name).write_bytes(bytes(raw[:cut]))
    src = open_bag(plain)
    t0, t1 = src.start_ns / 1e9, src.end_ns / 1e9
    s = replay_bag(bag, ReplayOptions(output=str(tmp_path / "out")))
    assert s.messages_read > 0 and s.ticks > 0
    assert t0 <= s.start_s <= s.end_s <= t1, (s.start_s, s.end_s)
    hits = [d for d in s.damage if "outside" in d and "3 message(s)" in d]
    assert len(hits) == 1 and mcap.name in hits[0] and "chunk" in hits[0], s.damage
    assert fuzz_replay.check_output(tmp_path / "out") == ""


def test_found_by_the_fuzz(inputs: list[Path], tmp_path: Path) -> None:
    """Cases the fuzz once failed, kept: seed 1274412822 case 509 (a 17.6 kB range cut out of
    the uncompressed bag: the salvaged chunk held a record with a broken CDR header, which the
    replay copied into an output bag that rosbags could not read back)."""
    for seed, number in ((1274412822, 509),):
        case = fuzz_replay.run_case(inputs, tmp_path, seed, number)
        assert not case.failure, fuzz_replay.describe(case, seed)
