"""Decimation of a long record to what a screen shows: the minimum and maximum of each bucket of rows."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["BUCKETS", "Envelope", "Rows"]

Rows = Callable[[int, int], tuple[np.ndarray, np.ndarray]]  # rows lo..hi of a record: t (k,), values (k, columns)

BUCKETS = 800
"""Buckets per trace at most: each drawn as its minimum and maximum (1600 points, a wide screen's pixels)."""


class Envelope:
    """The minimum and maximum of each bucket of rows, as an oscilloscope draws a long record: no peak is lost
    to decimation (the minimum drawn at the bucket's first instant, the maximum at its last). Up to ``2 cap`` rows
    are drawn as they are; beyond, buckets hold a power of two of rows so that at most ``cap`` cover them
    (doubled, pairs merged, as the record grows), and rows past the last full bucket are drawn as they are."""

    def __init__(self, columns: int, cap: int = BUCKETS) -> None:
        self.cap = cap
        self.size = 1
        self.done = 0  # rows in full buckets
        self.t = np.zeros(0)  # each bucket's first instant
        self.t_end = np.zeros(0)  # and its last
        self.lo = np.zeros((0, columns))
        self.hi = np.zeros((0, columns))

    def points(self, rows: Rows, n: int) -> tuple[np.ndarray, np.ndarray]:
        """The points to draw of the first ``n`` rows: t (P,) and values (P, columns); ``rows(lo, hi)`` gives
        t (hi - lo,) and values (hi - lo, columns) of rows lo..hi (only the rows not yet in a bucket are read)."""
        if self.size == 1:  # rows as they are while they fit twice the buckets (the points of full buckets)
            if n <= 2 * self.cap:
                return rows(0, n)
            self.size = 1 << int(np.ceil(np.log2(n / self.cap)))
        full = (n - self.done) // self.size * self.size
        if full:
            t, v = rows(self.done, self.done + full)
            b = v.reshape(full // self.size, self.size, -1)
            self.t = np.concatenate([self.t, t[:: self.size]])
            self.t_end = np.concatenate([self.t_end, t[self.size - 1 :: self.size]])
            self.lo = np.concatenate([self.lo, b.min(axis=1)])
            self.hi = np.concatenate([self.hi, b.max(axis=1)])
            self.done += full
            while len(self.t) > self.cap:
                self._merge()
        tail_t, tail_v = rows(self.done, n)
        both = np.stack([self.lo, self.hi], axis=1).reshape(-1, self.lo.shape[1])  # lo, hi of bucket 0, 1, ...
        spans = np.stack([self.t, self.t_end], axis=1).ravel()  # at its first instant and its last
        return np.concatenate([spans, tail_t]), np.concatenate([both, tail_v])

    def _merge(self) -> None:
        """Buckets twice as large: pairs merged (an odd last bucket's rows read again, as rows past the buckets)."""
        if len(self.t) % 2:
            self.t, self.t_end, self.lo, self.hi = self.t[:-1], self.t_end[:-1], self.lo[:-1], self.hi[:-1]
            self.done -= self.size
        self.t, self.t_end = self.t[0::2], self.t_end[1::2]
        self.lo = np.minimum(self.lo[0::2], self.lo[1::2])
        self.hi = np.maximum(self.hi[0::2], self.hi[1::2])
        self.size *= 2
