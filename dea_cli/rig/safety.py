"""Limits enforced for every backend: no command above a channel's limit or below 0 kV leaves the layer."""

from __future__ import annotations

import numpy as np

from ..errors import SafetyStop
from .base import Channel, Reading, Rig

__all__ = ["SafeRig"]


class SafeRig(Rig):
    """Wraps a backend: clamps every command to ``[0, voltage_limit_kv]`` and stops on a bad reading.

    A non-finite command, or a reading that is NaN or out of the sensor's range, sets every output to
    0 kV and raises :class:`SafetyStop` with the reason. ``clamped`` counts the clamped samples per channel;
    ``last_sent`` is the command that actually left the layer.
    """

    def __init__(self, backend: Rig) -> None:
        self.backend = backend
        self.name = backend.name
        self.extra_units = backend.extra_units
        self._limits = np.array([c.voltage_limit_kv for c in backend.channels], dtype=float)
        if np.any(~np.isfinite(self._limits)) or np.any(self._limits <= 0):
            raise SafetyStop(f"backend {backend.name!r} reports invalid channel limits {self._limits.tolist()}")
        self.clamped = np.zeros(len(self._limits), dtype=np.int64)
        self.last_sent = np.zeros(len(self._limits))

    @property
    def channels(self) -> tuple[Channel, ...]:
        return self.backend.channels

    @property
    def Ts(self) -> float:
        return self.backend.Ts

    @property
    def limits_kv(self) -> np.ndarray:
        return self._limits.copy()

    def info(self) -> dict[str, str | float | int]:
        return self.backend.info()

    def _checked(self, r: Reading) -> Reading:
        x = np.asarray(r.x, dtype=float)
        bad = ~np.isfinite(x) | ~np.asarray(r.in_range, dtype=bool)
        if bad.any():
            self.safe_stop()
            names = [c.name for c, b in zip(self.channels, bad) if b]
            raise SafetyStop(f"sensor reading out of range or invalid on axis {', '.join(names)}; voltage set to 0 kV")
        return r

    def clamp(self, u_kv: np.ndarray) -> np.ndarray:
        """The command that may leave the layer for a requested ``u_kv``; raises on NaN/inf."""
        u = np.asarray(u_kv, dtype=float).reshape(-1)
        if u.shape != self._limits.shape:
            self.safe_stop()
            raise SafetyStop(f"command has {u.size} values for {self._limits.size} channels; voltage set to 0 kV")
        if not np.all(np.isfinite(u)):
            self.safe_stop()
            raise SafetyStop(f"non-finite voltage command {u.tolist()}; voltage set to 0 kV")
        safe = np.minimum(np.maximum(u, 0.0), self._limits)
        self.clamped += safe != u
        return safe

    def arm(self) -> Reading:
        self.last_sent[:] = 0.0
        return self._checked(self.backend.arm())

    def make_step(self, u_kv: np.ndarray) -> Reading:
        safe = self.clamp(u_kv)
        self.last_sent[:] = safe
        return self._checked(self.backend.make_step(safe))

    def safe_stop(self) -> None:
        self.last_sent[:] = 0.0
        self.backend.safe_stop()

    def close(self) -> None:
        self.backend.close()
