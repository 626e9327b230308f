"""A reference trajectory with its derivatives, what a controller tracks (eq. 34 and the named trajectories)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np

__all__ = ["Reference"]


@dataclass(frozen=True)
class Reference:
    """A reference trajectory per axis with its first and second derivatives, what a controller tracks.

    Parameters
    ----------
    x : ndarray, (N, axes)
        Reference displacement, m.
    v : ndarray, (N, axes)
        Its velocity, m/s.
    a : ndarray, (N, axes)
        Its acceleration, m/s^2.
    """

    x: np.ndarray
    v: np.ndarray
    a: np.ndarray

    @classmethod
    def from_samples(cls, x_r: np.ndarray, Ts: float) -> Reference:
        """Derivatives by central differences (second order at 1 kHz for smooth references)."""
        x = np.asarray(x_r, dtype=float).reshape(len(x_r), -1)
        # along one axis np.gradient returns one array; numpy's stubs type a 2-D input's as the tuple of both axes'
        v = cast(np.ndarray, np.gradient(x, Ts, axis=0))
        a = cast(np.ndarray, np.gradient(v, Ts, axis=0))
        return cls(x, v, a)
