"""The EERLSMC with the cross-coupling fed forward, beside the paper's law, for an actuator of several axes: the
force the model's coupling (``axes[].coupling``, ``dea_cli.model.kernels.coupling_force``) predicts from the other
axes, from their measured displacement and their commands of the last sample, subtracted from eq. (9)'s passive
forces (``dea_cli.control.kernels.coupling_feedforward``), so the axis's own actuation leaves it to them. The
surface, the reaching law and the observer stay the paper's; there is no disturbance observer.

The paper's model does not include the coupling (its conclusion); the paper's EERLSMC rejects it as a disturbance.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from ...lazy import lazy_module
from ...model import ModelParameters
from .base import ControlInput, ControllerSpec
from .sliding import TUNABLE, EerlsmcGains, EnhancedExponentialReachingLaw, SlidingModeController

_k = lazy_module("dea_cli.control.kernels")  # numba, compiled on the first step: a config loads none

__all__ = ["SPECS", "CouplingFeedforwardSMC"]


class CouplingFeedforwardSMC(SlidingModeController):
    """Eq. (12) with eq. (9)'s passive forces less the coupling force of the other axes. ``coupling`` (5, axes):
    the axis's row of the model's coupling (fraction, stiffness of each axis onto this one, zero for itself) and
    every axis's actuation coefficients a, b, c (``set_coupling``; none: the EERLSMC itself)."""

    name = "eerlsmc_coupl"

    def __init__(self, model: ModelParameters, g: EerlsmcGains, u_max_kv: float, Ts: float) -> None:
        super().__init__(model, g.xi, g.lam, EnhancedExponentialReachingLaw.from_gains(g), u_max_kv, Ts, g.form)
        self.coupling: np.ndarray | None = None

    def set_coupling(
        self, fraction: Sequence[float], stiffness: Sequence[float], gains: Sequence[tuple[float, float, float]]
    ) -> None:
        """The model's coupling onto this axis from each axis (in the loop's axis order) and their a, b, c."""
        g = np.asarray(gains, dtype=float).reshape(-1, 3)
        self.coupling = np.ascontiguousarray(np.vstack([fraction, stiffness, g.T]), dtype=float)

    def feedforward(self, s: ControlInput) -> float:
        """The coupling force the model predicts on this axis at this sample, N (0 without the other axes)."""
        c = self.coupling
        if c is None or s.x_axes is None or s.u_axes is None:
            return 0.0
        return float(_k.coupling_feedforward(c[0], c[1], c[2], c[3], c[4], s.x_axes, s.u_axes))

    def u_squared(self, s: ControlInput) -> float:
        return super().u_squared(replace(s, viscoelastic=s.viscoelastic - self.feedforward(s)))


SPECS = (
    ControllerSpec(
        "eerlsmc_coupl",
        "EERLSMC with the model's cross-coupling from the other axes fed forward (axes[].coupling)",
        CouplingFeedforwardSMC,
        EerlsmcGains,
        tunable=TUNABLE,
    ),
)
