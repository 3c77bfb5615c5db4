"""Progress bars on stderr (tqdm): one run's simulated time, a campaign's runs, each with an ETA."""

from __future__ import annotations

import sys
from typing import TextIO

from tqdm import tqdm


class ProgressBar:
    """Call with the fraction done in [0, 1]; label: shown before the bar; stream: stderr.
    close() ends the bar (also done when the fraction reaches 1)."""

    STEPS = 1000

    def __init__(self, label: str, stream: TextIO | None = None):
        self.bar = tqdm(
            total=self.STEPS,
            desc=label,
            file=stream if stream is not None else sys.stderr,
            bar_format="{desc} |{bar:30}| {percentage:3.0f}%  {elapsed}, ~{remaining} left",
            mininterval=0.5,
        )

    def __call__(self, fraction: float) -> None:
        n = int(round(min(max(fraction, 0.0), 1.0) * self.STEPS))
        if n > self.bar.n:
            self.bar.update(n - self.bar.n)
        if n >= self.STEPS:
            self.close()

    def close(self) -> None:
        self.bar.close()


def runs_bar(total: int, label: str, disable: bool = False) -> tqdm:
    """A campaign's bar: finished runs of `total`, with the rate and ETA."""
    return tqdm(total=total, desc=label, unit="run", file=sys.stderr, disable=disable, smoothing=0.1)
