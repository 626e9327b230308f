"""The hardware-abstraction layer's contract: a rig with channels, a sampling time and one verb per sample.

A backend implements ``Rig``; experiments and controllers only ever see it through
``dea_cli.rig.safety.SafeRig``, which enforces the channel limits for every backend.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import TracebackType
from typing import TypeVar

import numpy as np

__all__ = ["Block", "Channel", "Reading", "Rig", "RigWrapper"]

_RigT = TypeVar("_RigT", bound="Rig")


@dataclass(frozen=True)
class Channel:
    """One actuator axis: a high-voltage output and a displacement input."""

    name: str
    voltage_limit_kv: float


@dataclass(frozen=True)
class Reading:
    """What the rig reports at a sample instant.

    x:        measured displacement per channel, m
    u:        voltage the actuator saw over the sample just ended, kV (0 at arm)
    in_range: per channel, False when the sensor is out of its range or has no valid reading
    extras:   backend-specific arrays recorded with the run (the simulation's true states)
    """

    x: np.ndarray
    u: np.ndarray
    in_range: np.ndarray
    extras: dict[str, np.ndarray] = field(default_factory=dict)


@dataclass(frozen=True)
class Block:
    """The readings of a block of samples (``Rig.play_block``): row i is the reading at the end of sample i.

    x, u, in_range: (rows, channels), as in ``Reading``; extras: per name (rows, ...). ``rows`` may be fewer
    than the block's samples when the rig stopped at an invalid reading (then the last row is that reading).
    """

    x: np.ndarray
    u: np.ndarray
    in_range: np.ndarray
    extras: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def rows(self) -> int:
        return len(self.x)

    @classmethod
    def of_readings(cls, readings: list[Reading], channels: int) -> Block:
        """The readings of ``Rig.make_step``, stacked."""
        if not readings:
            e = np.zeros((0, channels))
            return cls(e, e.copy(), np.zeros((0, channels), dtype=bool))
        extras = {k: np.array([r.extras[k] for r in readings]) for k in readings[0].extras}
        stack = [np.array([getattr(r, a) for r in readings]) for a in ("x", "u", "in_range")]
        return cls(stack[0], stack[1], stack[2].astype(bool), extras)

    def head(self, rows: int) -> Block:
        """The first ``rows`` rows."""
        return Block(self.x[:rows], self.u[:rows], self.in_range[:rows], {k: v[:rows] for k, v in self.extras.items()})

    def reading(self, i: int) -> Reading:
        """Row ``i`` as a ``Reading``."""
        return Reading(self.x[i], self.u[i], self.in_range[i], {k: v[i] for k, v in self.extras.items()})


class Rig(ABC):
    """A DEA rig: ``arm()`` once per segment, then ``make_step(u)`` every ``Ts``, ``safe_stop()`` at the end.

    ``make_step(u_kv)`` commands the voltages ``u_kv`` (kV, one per channel) for the next sample
    and returns the reading at the end of that sample. ``play_block(u_kv)`` plays a whole buffered block of
    commands, one row per sample (an open-loop record, as a DAQ's hardware-timed buffered output plays it).
    """

    #: backend name, as registered in the entry-point group ``dea_cli.backends``
    name: str = "?"
    #: units of the arrays a backend puts in ``Reading.extras`` (a wrapper sets its own: its backend's and its own)
    extra_units: Mapping[str, str] = {}

    @property
    @abstractmethod
    def channels(self) -> tuple[Channel, ...]: ...

    @property
    @abstractmethod
    def Ts(self) -> float: ...

    @abstractmethod
    def arm(self) -> Reading:
        """Bring the actuator to rest at 0 kV and return the first reading (start of a segment)."""

    @abstractmethod
    def make_step(self, u_kv: np.ndarray) -> Reading:
        """Apply ``u_kv`` (channels,) over one sample; return the reading at its end."""

    @abstractmethod
    def safe_stop(self) -> None:
        """Set every output to 0 kV at once. Must be safe to call at any time, more than once."""

    def play_block(self, u_kv: np.ndarray, stop: Callable[[], bool] | None = None) -> Block:
        """Apply ``u_kv`` (samples, channels), one row per sample at ``Ts``; the readings at the end of each.

        A backend stops at the first reading that is out of range or not finite and returns the rows up to
        and including it, and, when ``stop()`` turns true (a signal arrived), after the sample it is playing:
        a backend whose block takes no wall time (a simulation) may play it whole. This default plays the rows
        one ``make_step`` at a time; a backend with buffered, hardware-timed I/O overrides it. When a step
        fails or an interrupt arrives mid-block, the exception carries the readings before it as its ``block``
        attribute, so they can be recorded.
        """
        readings: list[Reading] = []
        try:
            for u in u_kv:
                r = self.make_step(u)
                readings.append(r)
                if not (np.all(r.in_range) and np.all(np.isfinite(r.x))):
                    break
                if stop is not None and stop():
                    break
        except BaseException as e:  # a failure, or a second Ctrl-C mid-block: the rows played go with it
            e.block = Block.of_readings(readings, len(self.channels))  # type: ignore[attr-defined]
            raise
        return Block.of_readings(readings, len(self.channels))

    def info(self) -> dict[str, str | float | int]:
        """Facts recorded in the run file (model numbers, serials, plant profile)."""
        return {}

    def health(self) -> dict[str, float | int]:
        """What the backend counted over the run (readings lost or late, a target's watchdog trips), recorded in
        the run file when it ends (prefixed ``backend_``)."""
        return {}

    def close(self) -> None:
        self.safe_stop()

    def __enter__(self: _RigT) -> _RigT:  # the rig itself, as its own type (``with open_rig(...)``: a SafeRig)
        return self

    def __exit__(self, et: type[BaseException] | None, ev: BaseException | None, tb: TracebackType | None) -> None:
        self.close()


class RigWrapper(Rig):
    """A rig in front of another (the safety layer, the real-time pacer): its channels, Ts and facts are the
    backend's."""

    def __init__(self, backend: Rig) -> None:
        self.backend = backend
        self.name = backend.name

    @property
    def channels(self) -> tuple[Channel, ...]:
        return self.backend.channels

    @property
    def Ts(self) -> float:
        return self.backend.Ts

    def info(self) -> dict[str, str | float | int]:
        return self.backend.info()

    def health(self) -> dict[str, float | int]:
        return self.backend.health()
