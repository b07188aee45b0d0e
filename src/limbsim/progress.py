"""A text progress bar on stderr (rate and ETA, no dependency): of a sweep, a pendulum fit's
starts and an animation's frames."""

from __future__ import annotations

import math
import sys
import time
from typing import IO


class Progress:
    """A text progress bar on stderr with rate and ETA (no dependency).

    On a terminal the bar is redrawn in place (at most every 0.2 s); elsewhere (a log file, CI)
    one line is printed at most every 10 s and at the end. ``already`` counts work done before
    this session (a resumed sweep): it fills the bar but not the rate.
    """

    def __init__(self, total: int, label: str, *, unit: str = "runs", already: int = 0,
                 stream: IO[str] | None = None, enabled: bool = True) -> None:
        self.total = max(int(total), 1)
        self.label = label
        self.unit = unit
        self.done = int(already)
        self.already = int(already)
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.start = time.perf_counter()
        self._last = -math.inf
        self.note = ""

    def update(self, n: int = 0, note: str | None = None) -> None:
        """Advance by ``n`` and redraw (throttled)."""
        self.done = min(self.total, self.done + int(n))
        if note is not None:
            self.note = note
        now = time.perf_counter()
        if now - self._last >= (0.2 if self.tty else 10.0) or self.done >= self.total:
            self._last = now
            self._draw(now)

    def line(self, now: float | None = None) -> str:
        """The current bar as text."""
        now = time.perf_counter() if now is None else now
        frac = self.done / self.total
        width = 24
        filled = int(round(frac * width))
        elapsed = now - self.start
        new = self.done - self.already
        rate = new / elapsed if elapsed > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else math.inf
        text = (f"{self.label} [{'#' * filled}{'.' * (width - filled)}] {100 * frac:3.0f}% "
                f"{self.done}/{self.total} {self.unit}, {rate:,.0f} {self.unit}/s, "
                f"elapsed {_duration(elapsed)}, ETA {_duration(eta)}")
        return text + (f" {self.note}" if self.note else "")

    def _draw(self, now: float) -> None:
        if not self.enabled:
            return
        self._drawn = (self.done, self.note)
        if self.tty:
            self.stream.write("\r" + self.line(now) + "\x1b[K")
        else:
            self.stream.write(self.line(now) + "\n")
        self.stream.flush()

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Draw the final state and end the line."""
        if self.enabled:
            if getattr(self, "_drawn", None) != (self.done, self.note):
                self._draw(time.perf_counter())
            if self.tty:
                self.stream.write("\n")
                self.stream.flush()


def _duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    seconds = max(0.0, seconds)
    if seconds < 60:
        return f"{seconds:.0f} s"
    if seconds < 3600:
        return f"{int(seconds // 60)} min {int(seconds % 60):02d} s"
    return f"{int(seconds // 3600)} h {int(seconds % 3600 // 60):02d} min"
