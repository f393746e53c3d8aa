"""The benchmark's progress bar with ETA on stderr, drawn by tqdm: redrawn in place on a terminal, one line
per update otherwise (a log file or CI output gets readable lines, not carriage returns)."""

from __future__ import annotations

import sys
import time
from typing import TextIO

from tqdm import tqdm


class ProgressBar:
    """``update(done, note)`` after each finished item; the ETA comes from the rate of the items done since
    the bar started.

    ``already``: items done before the bar started (reused runs): counted in the bar, not in the rate
    (tqdm's ``initial``)."""

    def __init__(self, total: int, *, stream: TextIO | None = None, enabled: bool = True, already: int = 0):
        self.total = max(int(total), 0)
        self.already = max(int(already), 0)
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.t0 = time.perf_counter()
        self.done = self.already
        tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._bar = (
            tqdm(total=self.total, initial=self.already, file=self.stream, dynamic_ncols=True, leave=True)
            if enabled and tty
            else None
        )

    def line(self, done: int, note: str = "") -> str:
        """The text of the bar after ``done`` items."""
        elapsed = time.perf_counter() - self.t0
        return tqdm.format_meter(done, self.total, elapsed, initial=self.already, postfix=note or None)

    def update(self, done: int, note: str = "") -> None:
        """Move the bar to ``done`` items with ``note`` (the last finished item) beside it."""
        step, self.done = done - self.done, done
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.set_postfix_str(note[:120], refresh=False)
            self._bar.update(step)
            if done >= self.total:
                self._bar.close()
            return
        self.stream.write(self.line(done, note) + "\n")
        self.stream.flush()
