"""The EERLSMC with hysteresis feedforward, beside the paper's law: the force of the axis's identified Bouc-Wen
term (beyond eq. (4), ``axes[].beyond_eq4.hysteresis``) along the reference, added to the equivalent force of
eq. (9), so the surface, the reaching law and the observer stay the paper's.

The hysteretic state is driven by the reference x_r, not by the measured x: a rate-independent term integrated on
noisy increments drifts toward zero (every |dx| of noise pulls it in), while x_r is clean and, when the loop
tracks, is where the actuator is. It starts at rest (x = 0, h = 0), where the actuator starts.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ...lazy import lazy_module
from ...model import ModelParameters
from .base import ControlInput, ControllerSpec
from .sliding import TUNABLE, EerlsmcGains, EnhancedExponentialReachingLaw, SlidingModeController

_k = lazy_module("dea_cli.control.kernels")  # numba, compiled on the first step: a config loads none

__all__ = ["SPECS", "HysteresisFeedforwardSMC"]


class HysteresisFeedforwardSMC(SlidingModeController):
    """Eq. (12) with ``F_hat + k_h h(x_r)`` in place of eq. (9)'s ``F_hat``: ``h`` the Bouc-Wen state along the
    reference (``dea_cli.control.kernels.hysteresis_feedforward``, the compiled loop's), ``k_h`` and the yield from
    ``model.hysteresis``."""

    name = "eerlsmc_hyst"

    def __init__(self, model: ModelParameters, g: EerlsmcGains, u_max_kv: float, Ts: float) -> None:
        if not model.hysteresis:
            raise ValueError(
                "needs the axis's hysteresis term (axes[].beyond_eq4.hysteresis: stiffness, yield_m); identify it "
                "with identify.bounds.hysteresis, then pass the model (--model)"
            )
        super().__init__(model, g.xi, g.lam, EnhancedExponentialReachingLaw.from_gains(g), u_max_kv, Ts, g.form)
        self.hysteresis = (float(model.hysteresis[0]), float(model.hysteresis[1]))  # stiffness N/m, yield m
        self._hs = np.zeros(2)  # the Bouc-Wen state along the reference and the last x_r, from rest

    @property
    def h(self) -> float:
        """The Bouc-Wen state along the reference, m."""
        return float(self._hs[0])

    def reset(self) -> None:
        super().reset()
        self._hs[:] = 0.0

    def u_squared(self, s: ControlInput) -> float:
        force = _k.hysteresis_feedforward(self._hs, s.x_r, *self.hysteresis)
        return super().u_squared(replace(s, viscoelastic=s.viscoelastic + force))


SPECS = (
    ControllerSpec(
        "eerlsmc_hyst",
        "EERLSMC with the identified Bouc-Wen hysteresis force fed forward along the reference",
        HysteresisFeedforwardSMC,
        EerlsmcGains,
        tunable=TUNABLE,
        beyond_eq4=True,
    ),
)
