"""Progress of a long command: a bar on a terminal, plain lines otherwise (issues 16 and 19).

One helper for every command that runs longer than a few seconds: ``lingp table`` and ``lingp gap
benchmark`` (a step per sweep cell, :mod:`lingp_mpc_ros.sweep`), ``lingp collect`` (a step per
simulated second) and ``lingp demo`` (a step per mission event).
"""

from __future__ import annotations

import sys
import time
from typing import Optional, TextIO


def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    return f"{seconds // 60}:{seconds % 60:02d}"


class Progress:
    """Counts finished steps of ``total`` and shows done/total, elapsed and an estimate of the rest.

    On a tty the bar is redrawn in place (the last message after it); otherwise each step is
    one line ``<label> [k/n] <message> (elapsed m:ss, left ~m:ss)``, which logs and CI keep.
    The estimate is the mean time per finished step times the steps left. ``plain_period_s``
    > 0: of many small steps (a simulated second each), plain lines come at most that often
    (wall time), and at the last step; notes always.
    """

    def __init__(self, total: int, label: str, stream: Optional[TextIO] = None, width: int = 24,
                 plain_period_s: float = 0.0) -> None:
        self.total = int(total)
        self.label = label
        self.stream = stream or sys.stderr
        self.width = width
        self.done = 0
        self.plain_period_s = float(plain_period_s)
        self._t0 = time.monotonic()
        self._last_plain_s = -float("inf")
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())

    def _times(self) -> str:
        elapsed = time.monotonic() - self._t0
        left = "?" if self.done == 0 else "~" + _clock(elapsed / self.done * (self.total - self.done))
        return f"elapsed {_clock(elapsed)}, left {left}"

    def note(self, message: str) -> None:
        """A message that is not a finished step."""
        self._emit(message)

    def advance(self, message: str = "", steps: int = 1) -> None:
        """``steps`` more are done; ``message`` says what."""
        self.done = min(self.total, self.done + steps)
        now = time.monotonic()
        if self._tty or self.done >= self.total or now - self._last_plain_s >= self.plain_period_s:
            self._last_plain_s = now
            self._emit(message)

    def _emit(self, message: str) -> None:
        if self._tty:
            filled = self.width * self.done // max(self.total, 1)
            bar = "#" * filled + "-" * (self.width - filled)
            end = "\n" if self.done >= self.total else ""
            self.stream.write(f"\r\033[K{self.label} [{bar}] {self.done}/{self.total} {self._times()} {message}{end}")
        else:
            self.stream.write(f"{self.label} [{self.done}/{self.total}] {message} ({self._times()})\n")
        self.stream.flush()
