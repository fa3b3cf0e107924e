"""A rate over the recent past, for progress lines: the first batches of a run carry the
engine's compile (a minute on a new machine), so a rate since the start says little."""

from __future__ import annotations

import math
from collections import deque

#: Seconds of merges the rate looks back over.
RATE_WINDOW = 30.0


class RecentRate:
    """Count per second over the last ``window`` seconds of updates.

    The first update has nothing before it but the start, so its rate is the count since the
    start over the time since the start; later ones reach back to at most ``window`` seconds
    (and at least one update) before them.
    """

    def __init__(self, count: int, now: float, window: float = RATE_WINDOW):
        self.window = window
        self.points = deque([(now, count)])

    def update(self, count: int, now: float) -> float:
        """Record ``count`` at time ``now``; the rate since the window's oldest point."""
        self.points.append((now, count))
        while len(self.points) > 2 and now - self.points[1][0] >= self.window:
            self.points.popleft()
        then, before = self.points[0]
        return (count - before) / (now - then) if now > then else math.nan
