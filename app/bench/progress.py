"""A progress bar with ETA on stderr (redrawn in place on a terminal, one line per update otherwise)."""

from __future__ import annotations

import sys
import time
from typing import TextIO


def _hms(seconds: float) -> str:
    s = int(max(seconds, 0.0) + 0.5)
    h, rem = divmod(s, 3600)
    m, s = divmod(rem, 60)
    return f"{h}h{m:02d}m{s:02d}s" if h else f"{m}m{s:02d}s"


class ProgressBar:
    """``update(done, note)`` after each finished item; ETA from the mean time per item so far.

    ``already``: items done before the bar started (reused runs): counted in the bar, not in the rate."""

    def __init__(
        self,
        total: int,
        *,
        stream: TextIO | None = None,
        width: int = 28,
        enabled: bool = True,
        already: int = 0,
    ):
        self.total = max(int(total), 0)
        self.already = max(int(already), 0)
        self.stream = stream or sys.stderr
        self.width = width
        self.enabled = enabled
        self.t0 = time.perf_counter()
        self.done = 0
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())

    def line(self, done: int, note: str = "") -> str:
        """The text of the bar after ``done`` items."""
        elapsed = time.perf_counter() - self.t0
        frac = done / self.total if self.total else 1.0
        filled = int(round(frac * self.width))
        fresh = done - self.already
        eta = elapsed / fresh * (self.total - done) if fresh > 0 else float("nan")
        eta_s = _hms(eta) if fresh > 0 else "?"
        bar = "#" * filled + "." * (self.width - filled)
        return f"[{bar}] {done}/{self.total} {100 * frac:3.0f}% elapsed {_hms(elapsed)} ETA {eta_s}  {note}"

    def update(self, done: int, note: str = "") -> None:
        self.done = done
        if not self.enabled:
            return
        text = self.line(done, note)
        if self._tty:
            self.stream.write("\r\x1b[2K" + text[:200])
            if done >= self.total:
                self.stream.write("\n")
        else:
            self.stream.write(text + "\n")
        self.stream.flush()
