"""The output bags' zstd level: time and size of compressing a replay's own chunks at levels 1
and 3 (the writer uses pitchstab_ros.bag._mcap.ZSTD_LEVEL).

    ./run shell python bench/bench_zstd.py [--bag bags/reentry_probe] [--repeat 5]

Replays a shipped bag (its vehicle file from config/vehicles) into a temporary output bag,
reads back the uncompressed records of every chunk of that output (what the writer compressed:
the inputs' copies, the warnings, the arrays and the envelopes), and compresses each chunk at
zstd levels 1 and 3, in the same run: CPU time per MiB of chunk (best of ``--repeat``) and the
compressed size as a fraction of the records'. Prints the input shape (topics, messages,
chunks) beside the figures.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import yaml
import zstandard
from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.stream_reader import StreamReader

REPO = Path(__file__).resolve().parents[1]


def replay_chunks(bag: Path, out: Path) -> tuple[list[bytes], int, int]:
    """The uncompressed records of every chunk of the replay of ``bag``, its topic and message
    counts."""
    from pitchstab_ros.replay import ReplayOptions, replay_bag

    vehicle = REPO / "config" / "vehicles" / f"{bag.name}.yaml"
    options = ReplayOptions(params_files=(str(vehicle),), output=str(out), progress=False)
    replay_bag(bag, options)
    (mcap_file,) = out.glob("*.mcap")
    chunks = []
    with mcap_file.open("rb") as f:
        for record in StreamReader(f, emit_chunks=True).records:
            if isinstance(record, Chunk):
                records = record.data
                if record.compression == "zstd":
                    records = zstandard.ZstdDecompressor().decompress(
                        record.data, max_output_size=record.uncompressed_size
                    )
                chunks.append(records)
    with mcap_file.open("rb") as f:
        summary = make_reader(f).get_summary()
        n_topics = len(summary.channels)
        n_messages = summary.statistics.message_count
    with (bag / "metadata.yaml").open() as f:  # the input shape: each input topic's rate
        info = yaml.safe_load(f)["rosbag2_bagfile_information"]
    seconds = info["duration"]["nanoseconds"] * 1e-9
    rates = sorted({round(t["message_count"] / seconds) for t in info["topics_with_message_count"]})
    print(f"input bag {bag.name}: {seconds:.0f} s, topics at {'/'.join(map(str, rates))} Hz")
    return chunks, n_topics, n_messages


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bag", type=Path, default=REPO / "bags" / "reentry_probe")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    sys.path.insert(0, str(REPO))
    with tempfile.TemporaryDirectory() as tmp:
        chunks, n_topics, n_messages = replay_chunks(args.bag, Path(tmp) / "out")
    raw = sum(len(c) for c in chunks)
    print(
        f"replay output of {args.bag.name}: {n_topics} topics, {n_messages} messages, "
        f"{len(chunks)} chunks, {raw / 2**20:.2f} MiB of records"
    )
    print(f"{'zstd level':>10s} {'CPU ms per MiB':>15s} {'size / records':>15s}")
    for level in (1, 3):
        comp = zstandard.ZstdCompressor(level=level)
        best = float("inf")
        size = 0
        for _ in range(args.repeat):
            t0 = time.thread_time()
            size = sum(len(comp.compress(c)) for c in chunks)
            best = min(best, time.thread_time() - t0)
        print(f"{level:10d} {best * 1e3 / (raw / 2**20):15.2f} {size / raw:15.1%}")


if __name__ == "__main__":
    main()
