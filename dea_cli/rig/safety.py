"""Limits enforced for every backend: no command above a channel's limit or below 0 kV leaves the layer."""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from typing import TypeVar

import numpy as np

from ..errors import BackendError, SafetyStop
from .base import Block, Reading, Rig, RigWrapper

__all__ = ["SafeRig"]

_T = TypeVar("_T")


def _numeric(values: object) -> np.ndarray | None:
    """``values`` as an array of floats, or None when it is not one (a string, an object, ragged rows)."""
    try:
        return np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        return None


class SafeRig(RigWrapper):
    """Wraps a backend: clamps every command to ``[0, limit]`` and stops on anything unsafe.

    The limit of a channel is the lower of what the backend reports and ``limits_kv`` (the config's
    ``voltage_limit_kv``), so a backend cannot raise it. A non-finite or wrong-sized command, a reading
    that is NaN or out of the sensor's range, or a backend call that fails sets every output to 0 kV and
    raises ``SafetyStop`` (or ``BackendError``) with the reason; the layer then refuses every
    command until the next ``arm()``. ``clamped`` counts the clamped samples per channel, ``played`` the samples
    the backend applied, and ``last_sent`` is the command that last left the layer.
    """

    def __init__(self, backend: Rig, limits_kv: Sequence[float] | None = None) -> None:
        super().__init__(backend)
        self.extra_units = backend.extra_units
        reported = np.array([c.voltage_limit_kv for c in backend.channels], dtype=float)
        if np.any(~np.isfinite(reported)) or np.any(reported <= 0):
            raise SafetyStop(f"backend {backend.name!r} reports invalid channel limits {reported.tolist()}")
        if limits_kv is not None:
            cfg = _numeric(limits_kv)
            if cfg is None or np.any(~np.isfinite(cfg)) or np.any(cfg <= 0):
                raise SafetyStop(f"invalid voltage limits {limits_kv!r}: each must be a finite number above 0 kV")
            if cfg.shape != reported.shape:
                raise BackendError(f"backend {backend.name!r} has {reported.size} channels, the config {cfg.size} axes")
            reported = np.minimum(reported, cfg)
        self._limits = reported
        self.clamped = np.zeros(len(self._limits), dtype=np.int64)
        self.last_sent = np.zeros(len(self._limits))
        self._k = 0
        self.played = 0  # samples the backend applied, over every segment (a run records them all)
        self._stopped: str | None = None

    @property
    def limits_kv(self) -> np.ndarray:
        return self._limits.copy()

    def _stop(self, reason: str, error: type[Exception] = SafetyStop) -> Exception:
        """Zero the outputs, latch, and build the exception to raise."""
        self._stopped = reason
        self.safe_stop()
        return error(f"{reason}; voltage set to 0 kV")

    def _call(self, what: str, fn: Callable[..., _T], *args: object) -> _T:
        try:
            return fn(*args)
        except SafetyStop as e:  # a stop the backend itself called (e.g. real time lost)
            raise self._stop(str(e)) from e
        except Exception as e:
            raise self._stop(f"backend {self.name!r} failed in {what}: {type(e).__name__}: {e}", BackendError) from e

    @staticmethod
    def _invalid(x: np.ndarray, in_range: np.ndarray) -> np.ndarray:
        return ~np.isfinite(np.asarray(x, dtype=float)) | ~np.asarray(in_range, dtype=bool)

    def _bad_reading(self, x: np.ndarray, bad: np.ndarray) -> Exception:
        what = ", ".join(f"axis {c.name} reads {v * 1e3:.4g} mm" for c, v, b in zip(self.channels, x, bad) if b)
        return self._stop(f"sensor reading out of range or invalid at t = {self._k * self.Ts:.3f} s ({what})")

    def _checked(self, r: Reading) -> Reading:
        bad = self._invalid(r.x, r.in_range)
        if bad.any():
            raise self._bad_reading(np.asarray(r.x, dtype=float), bad)
        return r

    def clamp(self, u_kv: np.ndarray) -> np.ndarray:
        """The command that may leave the layer for a requested ``u_kv``; raises on NaN/inf, a value that is not a
        number, or a wrong size."""
        u = _numeric(u_kv)
        if u is None:
            raise self._stop(f"command {u_kv!r} is not numeric")
        u = u.reshape(-1)
        if u.shape != self._limits.shape:
            raise self._stop(f"command has {u.size} values for {self._limits.size} channels")
        if not np.all(np.isfinite(u)):
            raise self._stop(f"non-finite voltage command {u.tolist()} at t = {self._k * self.Ts:.3f} s")
        safe = self.limited(u)
        self.clamped += safe != u
        return safe

    def limited(self, u_kv: np.ndarray) -> np.ndarray:
        """``u_kv`` (one row per sample, or one sample) within ``[0, limit]`` of each channel: what leaves the layer
        for a finite request."""
        return np.minimum(np.maximum(np.asarray(u_kv, dtype=float), 0.0), self._limits)

    def arm(self) -> Reading:
        self._stopped = None
        self._k = 0
        self.last_sent[:] = 0.0
        return self._checked(self._call("arm", self.backend.arm))

    def make_step(self, u_kv: np.ndarray) -> Reading:
        if self._stopped is not None:
            raise SafetyStop(f"the rig was stopped ({self._stopped}); arm() it again before commanding")
        safe = self.clamp(u_kv)
        self.last_sent[:] = safe
        self._k += 1
        r = self._call("make_step", self.backend.make_step, safe)
        self.played += 1
        return self._checked(r)

    def play_block(self, u_kv: np.ndarray, stop: Callable[[], bool] | None = None) -> Block:
        """Play a block of commands (samples, channels) through the backend's buffered I/O.

        The whole block is checked before any of it is sent (a non-finite value or a wrong shape: nothing is
        played, the outputs go to 0 kV); every command is clamped to ``[0, limit]``. At the first invalid reading
        the outputs go to 0 kV and ``SafetyStop`` is raised with the rows played before it as its
        ``block`` attribute, so the caller can record them. When ``stop()`` turned true the backend may return
        fewer rows than the block (the ones it played); the caller then stops the rig.
        """
        if self._stopped is not None:
            raise SafetyStop(f"the rig was stopped ({self._stopped}); arm() it again before commanding")
        u = _numeric(u_kv)
        if u is None:
            raise self._stop("command block is not numeric (a value that is not a number, or rows of unequal length)")
        if u.ndim != 2 or u.shape[1] != self._limits.size:
            raise self._stop(f"command block of shape {u.shape} for {self._limits.size} channels")
        finite = np.isfinite(u).all(axis=1)
        if not finite.all():
            j = int(np.argmin(finite))
            raise self._stop(f"non-finite voltage command {u[j].tolist()} at t = {(self._k + j) * self.Ts:.3f} s")
        safe = self.limited(u)
        try:
            b = self._call("play_block", functools.partial(self.backend.play_block, stop=stop), safe)
        except (BackendError, SafetyStop) as e:  # the rows the backend played before it failed or stopped are kept
            played_block = getattr(e.__cause__, "block", None)
            if played_block is not None:
                self._count_played(safe, u, played_block.rows)
                e.block = played_block  # type: ignore[union-attr]  # a stop carries its rows (Rig.play_block)
            raise
        except KeyboardInterrupt as e:  # a second signal mid-block: 0 kV now, and the rows played are kept
            self.safe_stop()
            played_block = getattr(e, "block", None)
            if played_block is not None:
                self._count_played(safe, u, played_block.rows)
            raise
        bad = self._invalid(b.x, b.in_range).any(axis=1) if b.rows else np.zeros(0, dtype=bool)
        played = int(np.argmax(bad)) + 1 if bad.any() else b.rows
        self._count_played(safe, u, played)
        if played:
            self.last_sent[:] = safe[played - 1]
        if bad.any():
            err = self._bad_reading(b.x[played - 1], self._invalid(b.x[played - 1], b.in_range[played - 1]))
            err.block = b.head(played - 1)  # type: ignore[attr-defined]  # a stop carries its rows (Rig.play_block)
            raise err
        if b.rows > len(safe) or (b.rows < len(safe) and not (stop is not None and stop())):
            err = self._stop(
                f"backend {self.name!r} returned {b.rows} readings for a block of {len(safe)} samples", BackendError
            )
            err.block = b.head(min(b.rows, len(safe)))  # type: ignore[attr-defined]  # as above
            raise err
        return b

    def tally(self) -> dict[str, float | int | list[int] | list[float]]:
        """What a run records of how its rig ended: samples played, clamped ones per channel, the voltage at the
        stop, and what the backend counted (``Rig.health``)."""
        return {
            "played_samples": self.played,
            "clamped_samples": self.clamped.tolist(),
            "voltage_at_stop_kv": self.last_sent.tolist(),
            **{f"backend_{k}": v for k, v in self.backend.health().items()},
        }

    def _count_played(self, safe: np.ndarray, requested: np.ndarray, rows: int) -> None:
        """The first ``rows`` of a block were played: advance the sample count and count their clamped commands."""
        self._k += rows
        self.played += rows
        self.clamped += np.sum(safe[:rows] != requested[:rows], axis=0)

    def safe_stop(self) -> None:
        self.last_sent[:] = 0.0
        self.backend.safe_stop()

    def close(self) -> None:
        self.backend.close()
