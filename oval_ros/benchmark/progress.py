"""A one-line progress bar with ETA on a text stream (stderr by default), no packages."""

from __future__ import annotations

import sys
import time
from typing import TextIO


def format_duration(seconds: float) -> str:
    """'1h02m', '3m05s' or '42s'."""
    s = max(0, round(seconds))
    h, rem = divmod(s, 3600)
    m, sec = divmod(rem, 60)
    if h:
        return f"{h}h{m:02d}m"
    return f"{m}m{sec:02d}s" if m else f"{sec}s"


def format_bar(done: int, total: int, elapsed: float, width: int = 30) -> str:
    """'[#####.....]  12/40  30%  elapsed 1m00s  ETA 2m20s' (ETA from the mean rate)."""
    frac = done / total if total else 1.0
    filled = round(width * frac)
    eta = elapsed * (total - done) / done if done else float("nan")
    eta_text = format_duration(eta) if done else "?"
    return (f"[{'#' * filled}{'.' * (width - filled)}] {done:>{len(str(total))}}/{total} "
            f"{100 * frac:3.0f}%  elapsed {format_duration(elapsed)}  ETA {eta_text}")


class Progress:
    """Redraws the bar in place with '\\r'; ``close`` ends the line."""

    def __init__(self, total: int, label: str = "", stream: TextIO | None = None) -> None:
        self.total = total
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.done = 0
        self._t0 = time.monotonic()
        self._draw()

    def advance(self, count: int = 1) -> None:
        """``count`` more units are done."""
        self.done = min(self.total, self.done + count)
        self._draw()

    def _draw(self) -> None:
        text = format_bar(self.done, self.total, time.monotonic() - self._t0)
        self.stream.write(f"\r{self.label}{text}")
        self.stream.flush()

    def close(self) -> None:
        """Finish the line."""
        self.stream.write("\n")
        self.stream.flush()
