"""A running count of events among the last ``window`` (late samples of a paced loop, readings a link lost)."""

from __future__ import annotations

from collections import deque

__all__ = ["RecentCount"]


class RecentCount:
    """How many of the last ``window`` events were hits: kept as they come, with no sum over the window per
    event."""

    def __init__(self, window: int) -> None:
        self.window = window
        self.hits = 0
        self._recent: deque[bool] = deque()

    def add(self, hit: bool) -> None:
        """One more event; the oldest leaves once there are ``window``."""
        self._recent.append(hit)
        self.hits += hit
        if len(self._recent) > self.window:
            self.hits -= self._recent.popleft()

    def __len__(self) -> int:
        """Events counted (at most ``window``)."""
        return len(self._recent)

    def clear(self) -> None:
        self._recent.clear()
        self.hits = 0
