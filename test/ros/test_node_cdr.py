"""Corrupted CDR on every input, published raw over DDS: the node never stops, keeps publishing
/diagnostics, and counts each payload that does not decode (``undecodable.<input>``).

One ``pitchstab_monitor`` (stamped types on six inputs, Float64 on two; reliable keep-all input
queues, so every payload is delivered and the counts can be compared exactly) and a probe that
publishes bytes (rclpy publishes a ``bytes`` payload as it is): random bytes of random length,
valid payloads cut short, valid payloads with bits flipped, and valid payloads with a length or
a stamp field overwritten. Whether a payload decodes is judged in this process with rclpy's own
deserializer, independently of the node. Bit flips that do decode give odd values (NaN, huge
stamps), which the monitor judges and counts as it does any sample.
"""

from __future__ import annotations

import itertools
import random
import signal
import time
from collections import Counter

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, TwistStamped, WrenchStamped
from node_harness import CONFIG, NodeProcess, Probe, key_values, write_params
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import FluidPressure, Imu, Temperature
from std_msgs.msg import Float64

RCLError = _rclpy.RCLError

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(240)]

SEED = 20261217
N_PER_INPUT = 400
TYPES = {
    "velocity": ("geometry_msgs/msg/TwistStamped", TwistStamped),
    "altitude": ("geometry_msgs/msg/PointStamped", PointStamped),
    "density": ("std_msgs/msg/Float64", Float64),
    "pressure": ("sensor_msgs/msg/FluidPressure", FluidPressure),
    "temperature": ("sensor_msgs/msg/Temperature", Temperature),
    "thrust": ("geometry_msgs/msg/WrenchStamped", WrenchStamped),
    "alpha": ("std_msgs/msg/Float64", Float64),
    "pitch_rate": ("sensor_msgs/msg/Imu", Imu),
}
ADDED = ("pitch_rate",)  # inputs added after the test was written (their own random streams)
KEEP_ALL = QoSProfile(
    history=HistoryPolicy.KEEP_ALL,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


def _valid(cls: type, rng: random.Random) -> bytes:
    msg = cls()
    if hasattr(msg, "header"):
        msg.header.stamp.sec = int(time.time())
        msg.header.frame_id = "base_link"[: rng.randrange(0, 10)]
    return serialize_message(msg)


def corrupted(cls: type, rng: random.Random) -> bytes:
    """One corrupted payload for ``cls`` (the kinds in turn, sizes and positions at random)."""
    valid = _valid(cls, rng)
    kind = rng.randrange(5)
    if kind == 0:  # random bytes
        return bytes(rng.getrandbits(8) for _ in range(rng.randrange(0, 2 * len(valid) + 8)))
    if kind == 1:  # cut short
        return valid[: rng.randrange(0, len(valid))]
    b = bytearray(valid)
    if kind == 2:  # bits flipped
        for _ in range(rng.randrange(1, 9)):
            i = rng.randrange(len(b))
            b[i] ^= 1 << rng.randrange(8)
    elif kind == 3:  # a 4-byte field (a length, a stamp) overwritten with an extreme value
        i = 4 + 4 * rng.randrange(max(1, (len(b) - 4) // 4))
        b[i : i + 4] = rng.choice([b"\xff\xff\xff\x7f", b"\xf0\xff\xff\xff", b"\x00\x00\x00\x80"])
    else:  # the encapsulation header damaged
        b[: rng.randrange(1, 5)] = bytes(rng.getrandbits(8) for _ in range(4))[:1]
    return bytes(b)


def decodes(data: bytes, cls: type) -> bool:
    try:
        deserialize_message(data, cls)
    except Exception:
        return False
    return True


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cdr")
    flat = {f"inputs.{n}.type": t for n, (t, _) in TYPES.items()}
    flat["inputs.alpha.enabled"] = True
    flat["inputs.pitch_rate.enabled"] = True
    for n in TYPES:
        flat[f"qos_overrides./cdr/{n}.subscription.reliability"] = "reliable"
        flat[f"qos_overrides./cdr/{n}.subscription.history"] = "keep_all"
    params = write_params(tmp / "cdr.yaml", flat)
    vehicle = CONFIG / "vehicles" / "finned_missile.yaml"
    proc = NodeProcess(
        "cdr_monitor", "cdr", [CONFIG / "pitchstab.yaml", vehicle, params], tmp / "cdr.log"
    )
    probe = Probe("pitchstab_cdr_probe")
    ground = Probe("pitchstab_cdr_ground")  # hears /diagnostics in a thread of its own
    diagnostics: list[tuple[float, DiagnosticArray]] = []
    ground.node.create_subscription(
        DiagnosticArray,
        "/diagnostics",
        lambda m: diagnostics.append((time.monotonic(), m)),
        QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE),
    )
    ground.spin_in_background()
    pubs = {
        n: probe.node.create_publisher(cls, proc.topic(n), KEEP_ALL)
        for n, (_, cls) in TYPES.items()
    }

    def node_kv() -> dict[str, str]:
        for _, arr in reversed(diagnostics):
            for st in arr.status:
                if st.name == f"{proc.status_name}: node":
                    return key_values(st)
        return {}

    try:
        ok = probe.spin_until(
            lambda: (
                proc.alive()
                and all(p.get_subscription_count() >= 1 for p in pubs.values())
                and bool(node_kv())
            ),
            60.0,
        )
        assert ok, f"node not discovered:\n{proc.log()}"
        rng = random.Random(SEED)
        # the inputs added later draw from streams of their own: the others' payloads stay
        rngs = {n: random.Random(SEED + i) if n in ADDED else rng for i, n in enumerate(TYPES)}
        print(f"corrupted CDR: seed {SEED}, {N_PER_INPUT} payloads per input")
        bad_sent: Counter = Counter()
        sent: Counter = Counter()
        refused: Counter = Counter()  # payloads the publishing rmw refuses (empty, no header)
        t0 = time.monotonic()
        for i in range(N_PER_INPUT):
            for n, (_, cls) in TYPES.items():
                data = corrupted(cls, rngs[n])
                try:
                    pubs[n].publish(data)
                except RCLError:
                    refused[n] += 1
                    continue
                sent[n] += 1
                bad_sent[n] += not decodes(data, cls)
            if i % 50 == 49:
                probe.spin_once(0.0)
        t1 = time.monotonic()
        print(f"sent {dict(sent)} ({dict(bad_sent)} not decodable); refused {dict(refused)}")

        def counts() -> tuple:
            kv = node_kv()
            return tuple(kv.get(f"{k}.{n}") for n in TYPES for k in ("received", "undecodable"))

        # Until the node has worked through its queues: two /diagnostics in a row after the
        # stream with the same counts (DDS itself drops part of a corrupted stream between
        # processes, so how many arrive is not known in advance).
        seen: list[tuple] = []

        def counted() -> bool:
            arrived = [s for s, _ in diagnostics if s > t1]
            if len(arrived) > len(seen):
                seen.append(counts())
            return len(seen) >= 2 and seen[-1] == seen[-2]

        probe.spin_until(counted, 60.0)
        end = time.monotonic()
        # Two more /diagnostics after everything was counted: the node is still at work.
        probe.spin_until(lambda: sum(s > end for s, _ in diagnostics) >= 2, 30.0)
        yield {
            "proc": proc,
            "kv": node_kv(),
            "diagnostics": diagnostics,
            "bad_sent": bad_sent,
            "sent": sent,
            "window": (t0, t1),
            "statuses": [st for _, arr in diagnostics[-1:] for st in arr.status],
        }
    finally:
        rc = proc.stop(signal.SIGINT)
        ground.close()
        probe.close()
        print(f"node exit status {rc}")
        assert rc == 0, proc.log()[-3000:]


def test_undecodable_payloads_are_counted_and_the_rest_judged(rig):
    kv, bad, sent = rig["kv"], rig["bad_sent"], rig["sent"]
    got = {n: (kv.get(f"undecodable.{n}"), kv.get(f"received.{n}")) for n in TYPES}
    print("undecodable, received:", got)
    assert kv["callback_failures"] == "0", kv
    assert sum(bad.values()) > 0.3 * sum(sent.values()), "too few undecodable payloads sent"
    assert sum(int(kv[f"undecodable.{n}"]) for n in TYPES) > 0, "no payload counted undecodable"
    for n in TYPES:  # never more than was sent of each kind, as judged here by rclpy's decoder
        assert 0 <= int(kv[f"undecodable.{n}"]) <= bad[n], (n, kv, bad)
        assert 0 <= int(kv[f"received.{n}"]) <= sent[n] - bad[n], (n, kv, bad)
    # The decodable ones were judged by the monitor: accepted + rejected = received, per input.
    for st in rig["statuses"]:
        task = st.name.partition(": ")[2]
        if task.endswith(" input") and task[: -len(" input")] in TYPES:
            n = task[: -len(" input")]
            v = key_values(st)
            assert int(v["accepted"]) + int(v["rejected"]) == int(kv[f"received.{n}"]), (n, v)


def test_the_node_stays_alive_and_keeps_its_diagnostics(rig):
    proc = rig["proc"]
    assert proc.alive()
    assert "Traceback" not in proc.log(), proc.log()[-3000:]
    t0, t1 = rig["window"]
    times = [s for s, _ in rig["diagnostics"] if t0 <= s <= t1 + 2.0]
    edges = [t0, *times, t1 + 2.0]
    worst = max(b - a for a, b in itertools.pairwise(edges))
    print(
        f"/diagnostics during the corrupted stream + 2 s: {len(times)}, "
        f"longest silence {worst:.2f} s"
    )
    assert worst < 5.0, f"/diagnostics silent for {worst:.1f} s"
    assert "not valid CDR" in proc.log()  # the log says what was dropped
