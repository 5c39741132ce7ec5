"""A throttled progress line on stderr: evaluations done, failures, best so far, time left.

Never on stdout, which ``--json`` owns.  The evaluator calls :meth:`Progress.record`
once per candidate it answers and :meth:`Progress.close` at the end.
"""

from __future__ import annotations

import math
import sys
import time
from typing import TextIO

__all__ = ["Progress"]


class Progress:
    """Throttled progress line on stderr: evaluations done, best so far, time left.

    Parameters
    ----------
    total : int or None
        Evaluations expected (the budget); unknown if None.
    interval : float
        Minimum seconds between two lines [s].
    stream : text stream, optional
        Defaults to ``sys.stderr`` (never stdout: ``--json`` owns it).
    """

    def __init__(
        self, total: int | None = None, interval: float = 2.0, stream: TextIO | None = None
    ) -> None:
        self.total = total
        self.interval = float(interval)
        self.stream = stream
        self.done = 0
        self.calls = 0
        self.failed = 0
        self.best = math.inf
        self._t0 = time.monotonic()
        self._call_time = 0.0
        self._last = -math.inf

    def record(self, value: float | None, cached: bool, status: str) -> None:
        """Count one candidate (``value`` None for vector objectives)."""
        self.done += 1
        if not cached:
            self.calls += 1
            self._call_time = time.monotonic() - self._t0
        if status != "ok":
            self.failed += 1
        elif value is not None and value < self.best:
            self.best = value
        now = time.monotonic()
        if now - self._last >= self.interval:
            self._last = now
            self._print()

    def close(self) -> None:
        """Print the final line."""
        self._print(final=True)

    def _print(self, final: bool = False) -> None:
        stream = self.stream if self.stream is not None else sys.stderr
        elapsed = time.monotonic() - self._t0
        parts = [f"{self.done}" + (f"/{self.total}" if self.total else "") + " evaluations"]
        if self.failed:
            parts.append(f"{self.failed} failed")
        if math.isfinite(self.best):
            parts.append(f"best {self.best:.6g}")
        parts.append(f"elapsed {_duration(elapsed)}")
        if final:
            parts.append("done")
        elif self.total and self.calls >= 5:  # a rate from fewer is noise
            left = self._call_time / self.calls * max(0, self.total - self.done)
            parts.append(f"about {_duration(left)} left")
        print("optimize: " + ", ".join(parts), file=stream, flush=True)


def _duration(s: float) -> str:
    if s < 60:
        return f"{s:.0f} s"
    if s < 3600:
        return f"{s / 60:.1f} min"
    return f"{s / 3600:.1f} h"
