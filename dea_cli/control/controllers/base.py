"""The controller contract: one ``make_step`` per sample, voltage out, within [0, U_max]; and the registry entry
that says how a controller is built from its gains, where those live in a config and which are tuned."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ...lazy import lazy_module
from ...model import ModelParameters
from ...validated import Strict

_k = lazy_module("dea_cli.control.kernels")  # numba, loaded by the first step: a config loads none

if TYPE_CHECKING:
    from ..stability import LinearSignals

__all__ = ["ControlInput", "Controller", "ControllerSpec"]


@dataclass(frozen=True)
class ControlInput:
    """What a controller sees at sample k: the state estimate and the reference with its derivatives."""

    x: float  # displacement estimate, m
    v: float  # velocity estimate, m/s
    viscoelastic: float  # sum_i k_i z_i from the observer, N
    x_r: float  # reference, m
    v_r: float = 0.0  # m/s
    a_r: float = 0.0  # m/s^2
    x_axes: np.ndarray | None = None  # every axis's measured displacement at this sample, m (a multi-axis loop)
    u_axes: np.ndarray | None = None  # every axis's command over the last sample, kV (zeros at the first)


class Controller(ABC):
    """Returns the voltage (kV) for the next sample. ``U^2`` is clamped to ``[0, u_max^2]`` here and the
    clamped samples are counted (the rig's safety layer clamps again, whatever a controller asks)."""

    name = "?"
    linear_states = 0  # states of its own in ``linearized``

    def __init__(self, u_max_kv: float, Ts: float) -> None:
        if not u_max_kv > 0 or not Ts > 0:
            raise ValueError("u_max_kv and Ts must be positive")
        self.u_max = u_max_kv
        self.Ts = Ts
        self.saturated = 0
        self.steps = 0
        self.last_delta = 0.0

    def reset(self) -> None:
        self.saturated = 0
        self.steps = 0
        self.last_delta = 0.0

    @abstractmethod
    def u_squared(self, s: ControlInput) -> float:
        """The requested U^2 (kV^2), before clamping."""

    def make_step(self, s: ControlInput) -> float:
        u, clamped = _k.clamped_voltage(self.u_squared(s), self.u_max)
        self.steps += 1
        self.saturated += clamped
        return float(u)

    def linearized(self, s: LinearSignals) -> tuple[np.ndarray, np.ndarray] | None:
        """The law linearized at rest for the sampled-loop check (``dea_cli.control.stability``): the row of the
        U^2 it commands at sample k and the rows of its ``linear_states`` own states at k+1, from the rows of what
        it sees; None for a law with no linearization there (a discontinuous one)."""
        return None

    @property
    def saturation_fraction(self) -> float:
        return self.saturated / self.steps if self.steps else 0.0


@dataclass(frozen=True)
class ControllerSpec:
    """A controller kind as the registry knows it.

    ``build(model, gains, u_max_kv, Ts)`` makes one axis's controller from its gains, a ``gains`` model
    validated under ``control.<section>.<axis>`` of a config (``section`` is another controller's name when
    the gains are shared: SMC and super-twisting reuse the EERLSMC's surface and gains); ``tunable`` are
    the gains ``--tune`` searches (log scale, around the configured values).
    """

    name: str
    summary: str
    build: Callable[[ModelParameters, Any, float, float], Controller]
    gains: type[Strict]
    section: str = ""
    tunable: tuple[str, ...] = ()
    required: bool = False  # every control config must give these gains
    beyond_eq4: bool = False  # built on the model with the axis's terms beyond eq. (4) (prediction_parameters)

    @property
    def gains_section(self) -> str:
        """The config section (under ``control``) holding this controller's gains."""
        return self.section or self.name
