"""A progress bar on stderr for long runs (redrawn in place on a terminal, a few lines otherwise)."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class ProgressBar:
    """Call with the fraction done in [0, 1]. label: shown before the bar; stream: stderr."""

    def __init__(self, label: str, stream: TextIO | None = None, width: int = 30):
        self.label, self.width = label, width
        self.stream = stream if stream is not None else sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.start = time.perf_counter()
        self.shown = -1

    def __call__(self, fraction: float) -> None:
        fraction = min(max(fraction, 0.0), 1.0)
        step = int(fraction * 100) if self.tty else int(fraction * 4) * 25
        if step == self.shown:
            return
        self.shown = step
        filled = int(round(fraction * self.width))
        elapsed = time.perf_counter() - self.start
        eta = elapsed * (1 - fraction) / fraction if fraction > 0 else 0.0
        text = f"{self.label} [{'#' * filled}{'.' * (self.width - filled)}] {fraction * 100:3.0f}%  {elapsed:5.1f} s"
        if 0.05 <= fraction < 1:
            text += f", ~{eta:.0f} s left"
        if self.tty:
            self.stream.write("\r" + text + ("\n" if fraction >= 1 else ""))
        else:
            self.stream.write(text + "\n")
        self.stream.flush()
