"""The hardware-abstraction layer's contract: a rig with channels, a sampling time and one verb per sample.

A backend implements :class:`Rig`; experiments and controllers only ever see it through
:class:`dea_cli.rig.safety.SafeRig`, which enforces the channel limits for every backend.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from types import TracebackType
from typing import ClassVar

import numpy as np

__all__ = ["Channel", "Reading", "Rig"]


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


class Rig(ABC):
    """A DEA rig: ``arm()`` once per segment, then ``make_step(u)`` every ``Ts``, ``safe_stop()`` at the end.

    ``make_step(u_kv)`` commands the voltages ``u_kv`` (kV, one per channel) for the next sample
    and returns the reading at the end of that sample.
    """

    #: backend name, as registered in the entry-point group ``dea_cli.backends``
    name: str = "?"
    #: units of the arrays a backend puts in ``Reading.extras``
    extra_units: ClassVar[dict[str, str]] = {}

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

    def info(self) -> dict[str, str | float | int]:
        """Facts recorded in the run file (model numbers, serials, plant profile)."""
        return {}

    def close(self) -> None:
        self.safe_stop()

    def __enter__(self) -> Rig:
        return self

    def __exit__(self, et: type[BaseException] | None, ev: BaseException | None, tb: TracebackType | None) -> None:
        self.close()
