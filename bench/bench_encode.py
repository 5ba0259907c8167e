"""Cost of encoding one forecast tick's outputs: the package's encoders against the libraries.

    ./run shell python bench/bench_encode.py [--ticks N]

A tick's outputs are ``~/warning`` (DiagnosticStatus, 17 key-values), ``~/coefficients`` and
``~/forecast`` (Float64MultiArray) and ``~/envelope`` (JointTrajectory, 200 points). They are
encoded from the assessments of a real flight (the shipped reentry_probe bag replayed through
the monitor) three ways, timed in the same run:

- ours: :class:`pitchstab_ros.encode.AssessmentEncoder` (numpy and struct into CDR);
- rosbags: the message objects built from the fields (one per point and key-value), then
  ``Typestore.serialize_cdr`` — how the replay encoded before;
- rclpy: the rclpy message objects built from the fields, then ``serialize_message`` — how the
  node published before.

The byte-for-byte equality of the three is held by ``test/encode/test_encode_bytes.py``; the
references here are that test's own builders. Prints the median µs per tick (process CPU time
per repeat) and the ratio of each library to ours.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "test" / "encode"))

from rclpy.serialization import serialize_message  # noqa: E402
from test_encode_bytes import (  # noqa: E402
    rb_envelope,
    rb_multiarray,
    rb_status,
    rc_envelope,
    rc_multiarray,
    rc_status,
    rosbags_bytes,
)

from pitchstab_ros.bag import open_bag  # noqa: E402
from pitchstab_ros.encode import AssessmentEncoder  # noqa: E402
from pitchstab_ros.monitor import (  # noqa: E402
    COEFFICIENT_LABELS,
    FORECAST_LABELS,
    Monitor,
    config_from_parameters,
    load_params_files,
    sample_from_message,
    warning_status,
)


def flight_assessments(limit: int) -> list:
    """The assessments with an envelope of the reentry_probe bag, replayed through the monitor."""
    values = load_params_files(
        [ROOT / "config" / "pitchstab.yaml", ROOT / "config" / "vehicles" / "reentry_probe.yaml"]
    )
    monitor = Monitor(config_from_parameters(values))
    bag = open_bag(ROOT / "bags" / "reentry_probe")
    names = {"/velocity": "velocity", "/altitude": "altitude", "/density": "density"}
    names["/thrust"] = "thrust"
    out = []
    for m in bag.messages(list(names)):
        sample = sample_from_message(names[m.topic], m.msgtype, m.msg, m.log_time_ns * 1e-9)
        out += [a for a in monitor.push(sample) if a.envelope.size]
        if len(out) >= limit:
            break
    return out[:limit]


def ours(enc: AssessmentEncoder, a) -> int:
    n = len(enc.status(warning_status(a), "reentry_probe"))
    n += len(enc.coefficients(a)) + len(enc.forecast(a))
    return n + len(enc.envelope(a))


def with_rosbags(a) -> int:
    c, f = ",".join(COEFFICIENT_LABELS), ",".join(FORECAST_LABELS)
    n = len(rosbags_bytes(rb_status(warning_status(a), "reentry_probe"), _STATUS))
    n += len(rosbags_bytes(rb_multiarray(c, a.coefficient_vector()), _ARRAY))
    n += len(rosbags_bytes(rb_multiarray(f, a.forecast_vector()), _ARRAY))
    return n + len(rosbags_bytes(rb_envelope(a), _TRAJECTORY))


def with_rclpy(a) -> int:
    c, f = ",".join(COEFFICIENT_LABELS), ",".join(FORECAST_LABELS)
    n = len(serialize_message(rc_status(warning_status(a), "reentry_probe")))
    n += len(serialize_message(rc_multiarray(c, a.coefficient_vector())))
    n += len(serialize_message(rc_multiarray(f, a.forecast_vector())))
    return n + len(serialize_message(rc_envelope(a)))


_STATUS = "diagnostic_msgs/msg/DiagnosticStatus"
_ARRAY = "std_msgs/msg/Float64MultiArray"
_TRAJECTORY = "trajectory_msgs/msg/JointTrajectory"


def per_tick_us(fn, items, repeat: int) -> float:
    runs = []
    for _ in range(repeat):
        t0 = time.process_time_ns()
        for a in items:
            fn(a)
        runs.append((time.process_time_ns() - t0) / 1e3 / len(items))
    return statistics.median(runs)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ticks", type=int, default=300, help="assessments encoded per repeat")
    p.add_argument("--repeat", type=int, default=5)
    args = p.parse_args()
    items = flight_assessments(args.ticks)
    enc = AssessmentEncoder()
    points = items[0].envelope.size
    print(
        f"input: {len(items)} ticks of the reentry_probe flight (4 inputs x 50 Hz, 10 Hz "
        f"ticks); per tick ~/warning (17 key-values), ~/coefficients, ~/forecast, ~/envelope "
        f"({points} points); process CPU time, median of {args.repeat}"
    )
    t_ours = per_tick_us(lambda a: ours(enc, a), items, args.repeat)
    t_rb = per_tick_us(with_rosbags, items, args.repeat)
    t_rc = per_tick_us(with_rclpy, items, args.repeat)
    print(f"{'encoder':<34} {'us/tick':>9} {'ratio to ours':>14}")
    print(f"{'ours (pitchstab_ros.encode)':<34} {t_ours:9.1f} {1.0:14.2f}")
    print(f"{'rosbags objects + serialize_cdr':<34} {t_rb:9.1f} {t_rb / t_ours:14.2f}")
    print(f"{'rclpy objects + serialize_message':<34} {t_rc:9.1f} {t_rc / t_ours:14.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
