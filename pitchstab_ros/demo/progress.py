"""The flight's progress: the measured real-time factor, a rich progress bar, plain 10 % lines."""

from __future__ import annotations

import math
import time
from typing import Any, TextIO


class Pace:
    """The measured real-time factor: sim time over wall time since the first /clock."""

    def __init__(self) -> None:
        self.t0: float | None = None
        self.factor = math.nan

    def update(self, sim_t: float | None) -> None:
        now = time.monotonic()
        if sim_t is None:
            return
        if self.t0 is None:
            self.t0 = now - 1e-9
        elif now - self.t0 > 1.0:
            self.factor = sim_t / (now - self.t0)


def progress_bar(
    sim_t: float | None, duration: float, rate_factor: float, pace: Pace, wall_s: float
) -> Any:
    from rich.progress_bar import ProgressBar
    from rich.table import Table

    done = 0.0 if sim_t is None else min(sim_t, duration)
    measured = f", {pace.factor:.1f}x measured" if math.isfinite(pace.factor) else ""
    g = Table.grid(padding=(0, 1), expand=True)
    g.add_column(no_wrap=True)
    g.add_column(ratio=1)
    g.add_column(no_wrap=True)
    g.add_row(
        "flight",
        ProgressBar(total=duration, completed=done),
        f"{done:6.1f} / {duration:g} s sim  ({rate_factor:g}x{measured}; {wall_s:3.0f} s wall)",
    )
    return g


class PlainProgress:
    """Progress lines every 10 % of the flight when not on a terminal."""

    def __init__(self, out: TextIO, duration: float) -> None:
        self.out = out
        self.duration = duration
        self.next_step = 1

    def tick(self, sim_t: float | None, status: str) -> None:
        if sim_t is None:
            return
        while self.next_step <= 10 and sim_t >= self.duration * self.next_step / 10:
            print(f"[{self.next_step * 10:3d}%] {status}", file=self.out, flush=True)
            self.next_step += 1
