"""Terminal progress bar: drawn only when stdout is a terminal, silent otherwise (logs, CI, pipes)."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class ProgressBar:
    """Callable ``(done, total)`` progress reporter, redrawn at most ``rate`` times per second."""

    def __init__(self, label: str, stream: TextIO | None = None, width: int = 40, rate: float = 10.0) -> None:
        self.stream = stream if stream is not None else sys.stdout
        self.enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self.label, self.width, self.period = label, width, 1.0 / rate
        self._t0 = time.perf_counter()
        self._last = -1.0

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if done < total and now - self._last < self.period:
            return
        self._last = now
        frac = done / total if total else 1.0
        bar = "#" * int(frac * self.width)
        self.stream.write(f"\r{self.label} [{bar:<{self.width}}] {100 * frac:5.1f}% {now - self._t0:6.1f} s")
        if done >= total:
            self.stream.write("\n")
        self.stream.flush()
