"""The node's output thread (:mod:`pitchstab_ros.ros.output_thread`): real rclpy publishers and
subscribers over DDS in this process, and the queue's own rules with a publish function the test
holds back.

- rcl's ``rcl_publish_serialized_message`` called through ctypes sends the very bytes rclpy's
  ``publish`` sends (compared as received, raw), on plain and lifecycle publishers; an inactive
  lifecycle publisher sends nothing, as rclpy's would;
- batches are written in the order given on every topic and nothing queued is lost at close;
- a full queue drops the oldest waiting batch and counts it; a failed write is reported and the
  thread goes on; ``drain`` waits for the batch being written; a closed thread refuses more.

Every wait is on a received message, an event or a matched endpoint, with timeouts that only catch
hangs.
"""

from __future__ import annotations

import threading
import time

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.lifecycle import LifecycleNode
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from pitchstab_ros.encode import encode_multiarray
from pitchstab_ros.ros.output_thread import OutputThread, rcl_publish_function

pytestmark = [pytest.mark.ros, pytest.mark.timeout(120)]

KEEP_ALL = QoSProfile(
    history=HistoryPolicy.KEEP_ALL,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
WAIT_S = 30.0  # catches hangs only


class _Rig:
    """A publishing node (plain or lifecycle) and a receiving node that records raw bytes."""

    def __init__(self, lifecycle: bool = False) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        cls = LifecycleNode if lifecycle else Node
        self.pub_node = cls("output_thread_pub", context=self.context)
        self.sub_node = Node("output_thread_sub", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.sub_node)
        self.got: dict[str, list[bytes]] = {}

    def publisher(self, msg_type: type, topic: str, lifecycle: bool = False):
        create = self.pub_node.create_lifecycle_publisher if lifecycle else None
        pub = (create or self.pub_node.create_publisher)(msg_type, topic, KEEP_ALL)
        got = self.got.setdefault(topic, [])
        self.sub_node.create_subscription(msg_type, topic, got.append, KEEP_ALL, raw=True)
        assert self.spin_until(lambda: pub.get_subscription_count() >= 1), f"{topic} unmatched"
        return pub

    def spin_until(self, pred, timeout: float = WAIT_S) -> bool:
        deadline = time.monotonic() + timeout
        while not pred():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.05)
        return True

    def close(self) -> None:
        self.executor.shutdown()
        self.pub_node.destroy_node()
        self.sub_node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def rig():
    r = _Rig()
    yield r
    r.close()


@pytest.fixture
def rcl_publish():
    fn = rcl_publish_function()
    assert fn is not None, "rcl_publish_serialized_message not found in the librcl rclpy loaded"
    return fn


def _envelope_bytes(n: int) -> bytes:
    msg = JointTrajectory(joint_names=["alpha_envelope"])
    for i in range(n):
        p = JointTrajectoryPoint(positions=[0.01 * i, -0.5 * i])
        p.time_from_start.sec = i
        msg.points.append(p)
    return serialize_message(msg)


def test_rcl_publish_sends_the_bytes_rclpy_sends(rig, rcl_publish):
    env = rig.publisher(JointTrajectory, "/ot/envelope")
    arr = rig.publisher(Float64MultiArray, "/ot/array")
    payloads = {
        "/ot/envelope": [_envelope_bytes(0), _envelope_bytes(200)],
        "/ot/array": [encode_multiarray("a,b,c", [1.5, float("nan"), -0.0])],
    }
    for topic, pub in (("/ot/envelope", env), ("/ot/array", arr)):
        for data in payloads[topic]:
            pub.publish(data)  # rclpy
            rcl_publish(pub, data)  # ctypes, rcl
    expected = {t: [d for d in ds for _ in (0, 1)] for t, ds in payloads.items()}
    assert rig.spin_until(lambda: all(len(rig.got[t]) >= len(e) for t, e in expected.items()))
    for topic, sent in expected.items():
        assert [bytes(b) for b in rig.got[topic]] == sent, topic


def test_an_inactive_lifecycle_publisher_sends_nothing(rcl_publish):
    r = _Rig(lifecycle=True)
    try:
        pub = r.publisher(Float64MultiArray, "/ot/lifecycle", lifecycle=True)
        silent = encode_multiarray("x", [1.0])
        marker = encode_multiarray("x", [2.0])
        rcl_publish(pub, silent)  # not activated: dropped, as rclpy's publish drops it
        pub.on_activate(None)
        rcl_publish(pub, marker)
        assert r.spin_until(lambda: len(r.got["/ot/lifecycle"]) >= 1)
        assert [bytes(b) for b in r.got["/ot/lifecycle"]] == [marker]
    finally:
        r.close()


def test_batches_in_order_on_every_topic_and_none_lost_at_close(rig, rcl_publish):
    a = rig.publisher(Float64MultiArray, "/ot/a")
    b = rig.publisher(Float64MultiArray, "/ot/b")
    errors: list = []
    out = OutputThread(rcl_publish, lambda w, e: errors.append((w, e)), capacity=1000)
    n = 300
    sent = {"/ot/a": [], "/ot/b": []}
    for i in range(n):
        da, db = encode_multiarray("seq", [float(i)]), encode_multiarray("seq", [float(-i)])
        sent["/ot/a"].append(da)
        sent["/ot/b"].append(db)
        out.put(((a, da), (b, db)))
    assert out.close(WAIT_S)
    assert (out.published, out.dropped, errors) == (n, 0, [])
    assert rig.spin_until(lambda: all(len(rig.got[t]) >= n for t in sent))
    for topic, data in sent.items():
        assert [bytes(x) for x in rig.got[topic]] == data, topic


class _HeldPublish:
    """A publish function that records what it is given and holds the first call until
    released."""

    def __init__(self, fail_on: object = None) -> None:
        self.written: list = []
        self.started = threading.Event()
        self.release = threading.Event()
        self.fail_on = fail_on

    def __call__(self, publisher, data) -> None:
        self.started.set()
        assert self.release.wait(WAIT_S)
        if data == self.fail_on:
            raise RuntimeError(f"cannot write {data!r}")
        self.written.append((publisher, data))


def test_a_full_queue_drops_the_oldest_waiting_batch_and_counts_it():
    held = _HeldPublish()
    out = OutputThread(held, lambda w, e: None, capacity=3)
    out.put((("p", 0),))
    assert held.started.wait(WAIT_S)  # batch 0 is being written: the thread holds it
    for i in range(1, 6):  # 1..5 queued behind it: room for 3
        out.put((("p", i),))
    assert (out.waiting, out.dropped) == (3, 2)
    held.release.set()
    assert out.close(WAIT_S)
    assert [d for _, d in held.written] == [0, 3, 4, 5]
    assert (out.published, out.dropped) == (4, 2)


def test_drain_waits_for_the_batch_being_written():
    held = _HeldPublish()
    out = OutputThread(held, lambda w, e: None)
    out.put((("p", 0), ("q", 1)))
    assert held.started.wait(WAIT_S)
    assert not out.drain(0.05)  # held: it cannot have finished
    held.release.set()
    assert out.drain(WAIT_S)
    assert [d for _, d in held.written] == [0, 1]
    assert out.close(WAIT_S)


def test_a_failed_write_is_reported_and_the_thread_goes_on():
    held = _HeldPublish(fail_on=1)
    held.release.set()
    errors: list = []
    out = OutputThread(held, lambda w, e: errors.append((w, str(e))))
    out.put((("p", 0), ("p", 1), ("p", 2)))
    out.put((("p", 3),))
    assert out.close(WAIT_S)
    assert [d for _, d in held.written] == [0, 2, 3]
    assert errors == [("output thread", "cannot write 1")]
    assert out.published == 2


def test_a_closed_thread_refuses_more():
    out = OutputThread(lambda p, d: None, lambda w, e: None)
    assert out.close(WAIT_S)
    with pytest.raises(RuntimeError, match="closed"):
        out.put((("p", 0),))
    with pytest.raises(ValueError, match="capacity"):
        OutputThread(lambda p, d: None, lambda w, e: None, capacity=0)
