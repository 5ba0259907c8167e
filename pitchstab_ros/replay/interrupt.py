"""Ctrl-C during a replay: a flag the replay loop reads between messages, not an exception
raised at whatever bytecode the signal lands on.

A ``KeyboardInterrupt`` raised anywhere can land inside the output bag writer's chunk flush,
after its message counts took the chunk and before the chunk was written and its buffer
cleared: the bag then finished with a metadata.yaml that counted those messages twice (seen
under load in ``test/replay/test_replay_signals.py``), or inside the monitor between two updates
of one channel. With :class:`DeferredSigint` the first SIGINT only sets :attr:`hit`; the loop
stops at the next message, and the output bag is finished with what was done. A second SIGINT
raises ``KeyboardInterrupt`` at once (the user insists).

Only in the main thread and only over Python's own SIGINT handler: a replay in a Dask worker's
thread, or under a caller that installed its own handler, is left as it was.
"""

from __future__ import annotations

import signal
import threading
from types import FrameType, TracebackType

__all__ = ["DeferredSigint"]


class DeferredSigint:
    """``with DeferredSigint() as stop: ... if stop.hit: ...``: SIGINT sets :attr:`hit` inside
    the block (the second raises KeyboardInterrupt); the old handler is back after it."""

    def __init__(self) -> None:
        self.hit = False
        self._old: object = None
        self._installed = False

    def __enter__(self) -> DeferredSigint:
        if (
            threading.current_thread() is threading.main_thread()
            and signal.getsignal(signal.SIGINT) is signal.default_int_handler
        ):
            self._old = signal.signal(signal.SIGINT, self._on_sigint)
            self._installed = True
        return self

    def _on_sigint(self, signum: int, frame: FrameType | None) -> None:
        if self.hit:
            raise KeyboardInterrupt
        self.hit = True

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self._installed:
            signal.signal(signal.SIGINT, self._old)  # type: ignore[arg-type]
            self._installed = False
