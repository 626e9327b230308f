"""Variants of the paper's law for an actuator that is not its model, beside the EERLSMC, never
instead of it: the same sliding surface (eq. 5) and reaching law (eq. 13), with the equivalent control of
eq. (9) corrected by an extended-state observer's estimate of the force the model misses (DOB-SMC), and
optionally an integral of the tracking error in the sliding surface.

They take the EERLSMC's gains (the set ``control.gains`` selects) unless ``control.<variant>.<axis>`` gives
their own, plus ``omega_o`` (the observer bandwidth) and ``lam_i`` (the integral's weight).
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np
from pydantic import Field

from ...lazy import lazy_module
from ...model import ModelParameters
from ...validated import Strict
from ..eso import ExtendedStateObserver
from .base import ControlInput, Controller, ControllerSpec
from .sliding import TUNABLE as EERLSMC_TUNABLE
from .sliding import (
    EerlsmcGains,
    EnhancedExponentialReachingLaw,
    SlidingModeController,
    equivalent_force,
    sliding_surface,
)

_k = lazy_module("dea_cli.control.kernels")  # numba, loaded by the first step: a config loads none

if TYPE_CHECKING:
    from ..stability import LinearSignals

__all__ = ["ADAPT_RATE", "SPECS", "CompensatedGains", "CompensatedSMC"]

TUNABLE = (*EERLSMC_TUNABLE, "omega_o")


class CompensatedGains(EerlsmcGains):
    """The EERLSMC's gains (Table III) and the compensation's."""

    omega_o: float | None = Field(
        None,
        gt=0,
        description="extended-state observer bandwidth, rad/s (omega_o Ts < 1); unset: half the highest at which "
        "the sampled loop settles with the rig's sensor lag (dea_cli.control.stability.eso_bandwidth)",
    )
    lam_i: float = Field(0.0, ge=0, description="weight of the integral of the error in the sliding surface, 1/s^2")
    adapt_rate: float = Field(0.0, ge=0, description="adaptation rate of the p and c estimates, 1/s (0: none)")
    adapt_bounds: tuple[float, float] = Field(
        (0.5, 2.0), description="the p and c estimates stay within these multiples of the model's"
    )
    adapt_leak: float = Field(
        1.0,
        ge=0,
        description="leakage of the p and c estimates towards the model's, as a multiple of adapt_rate (sigma "
        "modification: what the records do not excite returns to the model instead of drifting)",
    )


class CompensatedSMC(SlidingModeController):
    """EERLSMC with the ESO's lumped force error subtracted in the equivalent control (DOB-SMC), its velocity
    from the ESO, and ``delta = xi eps' + lambda eps + lam_i int eps`` when ``lam_i > 0``.

    Checked at construction: the surface ``xi s^2 + lambda s + lam_i`` is Hurwitz (every coefficient positive, or
    ``lam_i = 0``), the reaching law's conditions (eq. 13), and the observer's ``omega_o Ts < 1``. On the model
    (d = 0) it is the EERLSMC; with d constant the ESO's estimate converges to it and the loop to the surface.
    """

    name = "eerlsmc_dob"
    compiled = False  # the observer is not in the compiled loop: it runs through the HAL

    def __init__(self, model: ModelParameters, g: CompensatedGains, u_max_kv: float, Ts: float) -> None:
        super().__init__(model, g.xi, g.lam, EnhancedExponentialReachingLaw.from_gains(g), u_max_kv, Ts, g.form)
        if g.omega_o is None:
            raise ValueError("omega_o unset: give it, or build through dea_cli.make_controllers (from the loop check)")
        self.eso = ExtendedStateObserver(model.m, g.omega_o, Ts)
        self.lam_i = g.lam_i
        if not g.adapt_bounds[0] <= 1.0 <= g.adapt_bounds[1]:
            raise ValueError(f"adapt_bounds {g.adapt_bounds} must contain 1 (the model's own value)")
        if g.adapt_rate * Ts >= 0.1:
            rate = f"adapt_rate Ts = {g.adapt_rate * Ts:g}"
            raise ValueError(f"{rate}: the adaptation must be slower than the loop (allowed: < 0.1)")
        self.adapt_rate, self.adapt_bounds, self.adapt_leak = g.adapt_rate, g.adapt_bounds, g.adapt_leak
        self.adapt_n0 = (0.1 * model.c * u_max_kv**2) ** 2  # a tenth of the largest force, squared (see _adapt)
        self._u2 = 0.0
        self._integral = 0.0
        self._started = False
        self.theta_p = self.theta_c = 1.0  # the p and c estimates, as multiples of the model's

    def reset(self) -> None:
        super().reset()
        self._u2, self._integral, self._started = 0.0, 0.0, False
        self.theta_p = self.theta_c = 1.0

    def u_squared(self, s: ControlInput) -> float:
        mp, eso = self.model, self.eso
        g0 = mp.actuation_gain(s.x)
        if not self._started:
            eso.reset(s.x)
            self._started = True
        else:
            passive = _k.passive_force(mp.eta0, self.theta_p * mp.p, mp.q, 0.0, s.x, eso.v, s.viscoelastic)
            eso.make_step(s.x, self._u2 * (self.theta_c * g0) - passive)
            if self.adapt_rate:
                self._adapt(self._u2 * g0, mp.p * s.x)
        gain = self.theta_c * g0
        e = s.x - s.x_r
        self._integral += e * self.Ts
        s2 = replace(s, v=eso.v, viscoelastic=s.viscoelastic + (self.theta_p - 1.0) * mp.p * s.x)
        delta = sliding_surface(self.xi, self.lam, s2) + self.lam_i * self._integral
        self.last_delta = delta
        # eq. (9) on the ESO's velocity, less the force the model misses, plus what the integral term asks
        f_hat = equivalent_force(mp, self.xi, self.lam, s2) - eso.d - mp.m * self.lam_i / self.xi * e
        return float(_k.commanded_u_squared(f_hat, self.w_scale, self.law(delta, self.Ts), gain))

    def _adapt(self, phi_c: float, phi_p: float) -> None:
        """Normalized gradient descent of the ESO's residual force d^2 / 2 in the p and c estimates, projected on
        ``adapt_bounds``: with the residual written ``d = (theta_c - theta_c^) phi_c - (theta_p - theta_p^) phi_p
        + rest``, ``theta_c^ += rate Ts d phi_c / n``, ``theta_p^ -= rate Ts d phi_p / n``, ``n = n0 + phi_c^2 +
        phi_p^2``: the part of the model error that goes with U^2 g(x) and with p x moves into the estimates, at
        ``rate`` (1/s, far slower than the observer), and the ESO keeps only the rest. ``n`` also holds ``n0 = (0.1 c
        U_max^2)^2``, so near U = 0, x = 0 (regressors and residual both small, the residual mostly noise) a step
        stays small instead of dividing noise by almost nothing. Each step also leaks ``rate Ts leak (theta^ - 1)``
        (sigma modification, Ioannou & Kokotovic): at a slow reference the two regressors both follow x, so their
        difference is not excited and the estimates drifted along it (on the conical `paper` actuator at 0.1 Hz from
        1.0 to 0.85 in 20 s, then both to their lower bound and the loop lost track: 20% e_rms); the leak holds
        that direction at the model's value and leaves the excited one to the gradient."""
        n = self.adapt_n0 + phi_c * phi_c + phi_p * phi_p
        k = self.adapt_rate * self.Ts * self.eso.d / n
        r = self.adapt_rate * self.Ts * self.adapt_leak
        lo, hi = self.adapt_bounds
        self.theta_c = min(max(self.theta_c + k * phi_c - r * (self.theta_c - 1.0), lo), hi)
        self.theta_p = min(max(self.theta_p - k * phi_p - r * (self.theta_p - 1.0), lo), hi)

    @property
    def linear_states(self) -> int:  # type: ignore[override]
        return 5 if self.lam_i else 4

    def linearized(self, s: LinearSignals) -> tuple[np.ndarray, np.ndarray]:
        """``u_squared`` at rest: its own states the ESO's x, x' and d, the U^2 applied over the last sample and
        (with ``lam_i``) the error's integral; the adaptation, a product of small signals there, drops out."""
        mp, law = self.model, self.law
        assert isinstance(law, EnhancedExponentialReachingLaw)
        xe, ve, de, u2_last = s.own[:4]
        integral = (s.own[4] if self.lam_i else np.zeros_like(s.x)) + s.x * self.Ts
        passive = mp.eta0 * ve + mp.p * s.x + s.viscoelastic
        xe, ve, de = self.eso.advance(xe, ve, de, s.x, u2_last * mp.c - passive)
        eq12 = super().linearized(replace(s, v=ve))  # eq. (12) on the ESO's velocity, as u_squared builds it
        assert eq12 is not None
        extra = de + mp.m * self.lam_i / self.xi * s.x + self.w_scale * law.layer_gain() * self.lam_i * integral
        u2 = eq12[0] - extra / mp.c
        return u2, np.stack([xe, ve, de, u2, integral][: self.linear_states])

    def make_step(self, s: ControlInput) -> float:
        u = super().make_step(s)
        self._u2 = u * u  # what is applied over the next sample, for the observer
        return u


ADAPT_RATE = 5.0
"""Default adaptation rate of the adaptive variant, 1/s (its estimates settle in about 1 / rate)."""


def _build(name: str, lam_i: bool, adapt: bool) -> object:
    def build(model: ModelParameters, g: Strict, u_max_kv: float, Ts: float) -> Controller:
        gains = g if isinstance(g, CompensatedGains) else CompensatedGains.model_validate(g.model_dump())
        update: dict[str, float] = {}
        if not lam_i:
            update["lam_i"] = 0.0
        elif gains.lam_i == 0.0:  # the integral variant's default: critically damped, double root -lambda / 2 xi
            update["lam_i"] = gains.lam**2 / (4 * gains.xi)
        if not adapt:
            update["adapt_rate"] = 0.0
        elif gains.adapt_rate == 0.0:
            update["adapt_rate"] = ADAPT_RATE
        ctl = CompensatedSMC(model, gains.model_copy(update=update), u_max_kv, Ts)
        ctl.name = name
        return ctl

    return build


SPECS = tuple(
    ControllerSpec(name, summary, _build(name, integral, adapt), CompensatedGains, tunable=TUNABLE)  # type: ignore[arg-type]
    for name, summary, integral, adapt in (
        ("eerlsmc_dob", "EERLSMC with an extended-state observer of the model error (DOB-SMC)", False, False),
        ("eerlsmc_dob_i", "EERLSMC-DOB with an integral sliding surface", True, False),
        ("eerlsmc_adaptive", "EERLSMC-DOB with adaptive estimates of p and c", False, True),
    )
)
