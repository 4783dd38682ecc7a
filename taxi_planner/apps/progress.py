"""A one-line progress bar with the rate and the time left, on a terminal or in a log."""

from __future__ import annotations

import time
from typing import TextIO

WIDTH = 24
LOG_EVERY_S = 30.0  # not a terminal: one line at most this often (and at the end)


def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    h, rem = divmod(seconds, 3600)
    return f"{h}:{rem // 60:02d}:{rem % 60:02d}" if h else f"{rem // 60}:{rem % 60:02d}"


class Progress:
    """Movements done out of `total`. The time left is extrapolated from the work done,
    measured in `work` units (route length), since long routes take longer."""

    def __init__(self, total: int, work: float, stream: TextIO, skipped: int = 0,
                 failed: int = 0):
        """skipped: movements already done (resumed), failed: how many of them failed."""
        self.total, self.work, self.stream = total, max(work, 1e-9), stream
        self.done, self.failed, self.work_done = skipped, failed, 0.0
        self.skipped = skipped
        self.started = time.perf_counter()
        self.tty = bool(getattr(stream, "isatty", lambda: False)())
        self.last_log = -LOG_EVERY_S

    def update(self, movements: int, failed: int, work: float) -> None:
        """Count `movements` more done, `failed` of them failed, and `work` (m) more done."""
        self.done += movements
        self.failed += failed
        self.work_done += work
        self._show(final=False)

    def line(self) -> str:
        """The bar, counts, rate and the times elapsed and left."""
        elapsed = time.perf_counter() - self.started
        share = self.done / self.total if self.total else 1.0
        bar = "#" * int(WIDTH * share) + "-" * (WIDTH - int(WIDTH * share))
        rate = (self.done - self.skipped) / elapsed if elapsed > 0 else 0.0
        left = elapsed * (self.work - self.work_done) / self.work_done if self.work_done else None
        left_text = "?" if left is None else _clock(left)
        return (f"[{bar}] {self.done}/{self.total} movements, {self.failed} failed, "
                f"{rate:.2f} movements/s, {_clock(elapsed)} elapsed, {left_text} left")

    def _show(self, final: bool) -> None:
        now = time.perf_counter()
        if self.tty:
            print("\r" + self.line(), end="\n" if final else "", file=self.stream, flush=True)
        elif final or now - self.last_log >= LOG_EVERY_S:
            print(self.line(), file=self.stream, flush=True)
            self.last_log = now

    def close(self) -> None:
        """The final line (and a newline on a terminal)."""
        self._show(final=True)
