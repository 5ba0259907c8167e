"""The monitor node's bulk outputs published from one thread, off the executor's callbacks.

rclpy's ``Publisher.publish`` of serialized bytes (``publish_raw``, rclpy 7.1) holds the GIL for
the whole Fast DDS write: 40-180 µs of CPU for the first matched write after an idle period
(``bench/bench_node_callback.py --gil``). Called from the executor's tick callback, that time
delays the next input callback. :class:`OutputThread` takes the CDR bytes of a tick's
``~/coefficients``, ``~/forecast``, ``~/envelope`` and ``~/identification`` (the warning stays
synchronous and first, in the callback) and publishes them from one thread through rcl's
``rcl_publish_serialized_message`` called with ctypes, which releases the GIL during the write:
the executor thread runs its next callbacks meanwhile.

- The bytes are those the encoders made (the same rcl call as rclpy's ``publish_raw``); one FIFO
  and one thread: the order on every topic is the order of the ticks.
- Bounded: at most ``capacity`` ticks wait; when full, the oldest waiting tick is dropped (a
  ground tool wants the newest), counted in :attr:`OutputThread.dropped`.
- :meth:`OutputThread.drain` waits until every waiting tick is published; :meth:`close` drains,
  then stops the thread. The node closes it before it destroys its publishers; a publisher in use
  by the thread is held by its rclpy handle, so it cannot be destroyed mid-write.
- A lifecycle publisher that is not activated is skipped, as its ``publish`` would.
- Without ctypes access to rcl (:func:`rcl_publish_function` returns None), or with the
  environment variable ``PITCHSTAB_OUTPUT_THREAD=0`` (the benches' baseline, and a way back), the
  node publishes in its callbacks as before.
"""

from __future__ import annotations

import ctypes
import os
import threading
from collections import deque
from collections.abc import Callable, Sequence
from typing import Any

__all__ = ["ENV_SWITCH", "OutputThread", "PublishFn", "rcl_publish_function"]

#: ``PITCHSTAB_OUTPUT_THREAD=0``: no output thread (the node publishes in its callbacks).
ENV_SWITCH = "PITCHSTAB_OUTPUT_THREAD"

#: ``publish(publisher, data)``: writes ``data`` (CDR) on an rclpy publisher; raises on failure.
PublishFn = Callable[[Any, bytes], None]

_OUTPUT_THREAD_NAME = "pitchstab_outputs"


class _Allocator(ctypes.Structure):
    """rcutils_allocator_t (not used by rcl_publish_serialized_message)."""

    _fields_ = (
        ("allocate", ctypes.c_void_p),
        ("deallocate", ctypes.c_void_p),
        ("reallocate", ctypes.c_void_p),
        ("zero_allocate", ctypes.c_void_p),
        ("state", ctypes.c_void_p),
    )


class _SerializedMessage(ctypes.Structure):
    """rcl_serialized_message_t = rcutils_uint8_array_t."""

    _fields_ = (
        ("buffer", ctypes.c_char_p),
        ("buffer_length", ctypes.c_size_t),
        ("buffer_capacity", ctypes.c_size_t),
        ("allocator", _Allocator),
    )


def _loaded_librcl() -> str | None:
    """The path of the librcl.so that rclpy's extension loaded (from /proc/self/maps)."""
    try:
        with open("/proc/self/maps") as f:
            for line in f:
                path = line.rsplit(None, 1)[-1]
                if path.rsplit("/", 1)[-1].startswith("librcl.so"):
                    return path
    except OSError:
        return None
    return None


def rcl_publish_function() -> PublishFn | None:
    """``publish(publisher, data)`` through ``rcl_publish_serialized_message`` of the librcl
    rclpy uses, called with ctypes (the GIL released during the call); None when that library or
    symbol is not found, or when ``PITCHSTAB_OUTPUT_THREAD=0``. Call after rclpy is imported."""
    if os.environ.get(ENV_SWITCH, "").strip() == "0":
        return None
    import rclpy.publisher  # noqa: F401 - loads librcl through rclpy's extension

    path = _loaded_librcl()
    if path is None:
        return None
    try:
        fn = ctypes.CDLL(path).rcl_publish_serialized_message
    except (OSError, AttributeError):
        return None
    fn.argtypes = (ctypes.c_void_p, ctypes.POINTER(_SerializedMessage), ctypes.c_void_p)
    fn.restype = ctypes.c_int

    def publish(publisher: Any, data: bytes) -> None:
        if not getattr(publisher, "is_activated", True):  # a lifecycle publisher, inactive
            return
        msg = _SerializedMessage(data, len(data), len(data))
        handle = publisher.handle
        with handle:  # not destroyed during the write
            ret = fn(handle.pointer, ctypes.byref(msg), None)
        if ret != 0:
            raise RuntimeError(
                f"rcl_publish_serialized_message returned {ret} on {publisher.topic_name}"
            )

    return publish


class OutputThread:
    """One thread that publishes batches of ``(publisher, bytes)`` in the order given.

    Parameters
    ----------
    publish : PublishFn
        Writes one message (:func:`rcl_publish_function`).
    on_error : Callable[[str, BaseException], None]
        Told of a failed write (``where``, the exception); the thread goes on with the next.
    capacity : int
        Batches (ticks) that may wait; beyond, the oldest waiting one is dropped.
    on_published : Callable[[], None] | None
        Called after each batch is written (the node counts its ticks published).
    """

    def __init__(
        self,
        publish: PublishFn,
        on_error: Callable[[str, BaseException], None],
        capacity: int = 64,
        on_published: Callable[[], None] | None = None,
    ) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity!r}")
        self._publish = publish
        self._on_error = on_error
        self._on_published = on_published
        self.capacity = int(capacity)
        self.dropped = 0  # batches dropped because the queue was full
        self.published = 0  # batches written
        self._queue: deque[Sequence[tuple[Any, bytes]]] = deque()
        self._cond = threading.Condition()
        self._busy = False  # a batch is being written
        self._closing = False
        self._thread = threading.Thread(target=self._run, name=_OUTPUT_THREAD_NAME, daemon=True)
        self._thread.start()

    def put(self, batch: Sequence[tuple[Any, bytes]]) -> None:
        """Queue one tick's messages; returns at once."""
        with self._cond:
            if self._closing:
                raise RuntimeError("the output thread is closed")
            if len(self._queue) >= self.capacity:
                self._queue.popleft()
                self.dropped += 1
            self._queue.append(batch)
            self._cond.notify()

    def drain(self, timeout_s: float = 5.0) -> bool:
        """Wait until every queued batch is written; False if ``timeout_s`` passed first."""
        with self._cond:
            return self._cond.wait_for(
                lambda: not (self._queue or self._busy) or not self._thread.is_alive(), timeout_s
            ) and not (self._queue or self._busy)

    def close(self, timeout_s: float = 5.0) -> bool:
        """Write what is queued, then stop the thread; True if it stopped within ``timeout_s``."""
        with self._cond:
            self._closing = True
            self._cond.notify_all()
        self._thread.join(timeout_s)
        return not self._thread.is_alive()

    @property
    def waiting(self) -> int:
        """Batches queued and not yet taken by the thread."""
        return len(self._queue)

    def _run(self) -> None:
        cond = self._cond
        while True:
            with cond:
                self._busy = False
                cond.notify_all()  # drain() waiters
                while not self._queue and not self._closing:
                    cond.wait()
                if not self._queue:  # closing, all written
                    return
                batch = self._queue.popleft()
                self._busy = True
            for publisher, data in batch:
                try:
                    self._publish(publisher, data)
                except Exception as exc:  # never out of the thread: told to the node
                    self._on_error("output thread", exc)
            self.published += 1
            if self._on_published is not None:
                self._on_published()
