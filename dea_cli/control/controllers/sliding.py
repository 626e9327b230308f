"""Sliding-mode control on the model of eq. (4): the EERLSMC of eqs. (5)-(13) and two baselines that differ
only in the reaching law (conventional sign-function SMC, super-twisting).

``delta = xi eps' + lambda eps`` (eq. 5), the equivalent force F_hat of eq. (9), and
``U^2 = (F_hat + W) / (a x^2 + b x + c)`` (eq. 12), with the reaching law's W entering in one of two forms:

* ``printed``: W = U_R as eq. (12) is printed, which gives ``delta' = (xi / m) U_R`` (eq. 19);
* ``delta_rate``: W = (m / xi) U_R, which gives ``delta' = U_R`` as eq. (13) defines it.

On a discrete loop the boundary layer of eq. (21) is a linear gain ``g = K1 + K2 / omega`` (times xi/m in
the printed form); ``g Ts`` above about 2 oscillates: ``discrete_gain`` lets callers check it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial
from typing import TYPE_CHECKING, Literal

import numpy as np
from pydantic import Field

from ...lazy import lazy_module
from ...model import ModelParameters
from ...validated import Pos, Strict
from .base import ControlInput, Controller, ControllerSpec

_k = lazy_module("dea_cli.control.kernels")  # numba, loaded by the first step: a config loads none

if TYPE_CHECKING:
    from ..stability import LinearSignals

__all__ = [
    "EERLSMC",
    "SPECS",
    "EerlsmcGains",
    "EnhancedExponentialReachingLaw",
    "SignReachingLaw",
    "SlidingModeController",
    "SuperTwisting",
    "discrete_gain",
    "equivalent_force",
    "reaching_time_bound",
    "sliding_surface",
]

Form = Literal["printed", "delta_rate"]
SpringAt = Literal["x", "x_r"]


class EerlsmcGains(Strict):
    """Table III: the sliding surface (lambda, xi) and the reaching law of eq. (13)."""

    lam: Pos = Field(description="lambda of eq. (5)")
    K1: Pos
    K2: Pos
    beta: Pos
    omega: Pos = Field(description="boundary-layer width of sat(delta / omega), eq. (21)")
    xi: Pos = Field(description="xi of eq. (5)")
    gamma: Pos = Field(lt=1, description="power of eq. (13); < 1 for a finite reaching time (eq. 27)")
    alpha: Pos
    form: Form = Field(
        "delta_rate",
        description="printed: U_R added to the force as eq. (12) prints it (delta' = xi/m U_R); "
        "delta_rate: (m/xi) U_R, so that delta' = U_R as eq. (13) defines it",
    )


def sliding_surface(xi: float, lam: float, s: ControlInput) -> float:
    """Eq. (5): ``delta = xi (x' - x_r') + lambda (x - x_r)``."""
    return float(_k.sliding_surface(xi, lam, s.x, s.v, s.x_r, s.v_r))


def equivalent_force(mp: ModelParameters, xi: float, lam: float, s: ControlInput, spring_at: SpringAt = "x") -> float:
    """Eq. (9): the force that makes delta' = 0 on the model; its spring terms ``p x + q x^2`` on the measured x
    (as printed) or, with ``spring_at="x_r"``, on the reference (then the actuator's own spring acts on the error
    instead of a wrong model's spring being cancelled by feedback)."""
    xs = s.x_r if spring_at == "x_r" else s.x
    return float(_k.equivalent_force(mp.m, mp.eta0, mp.p, mp.q, xi, lam, xs, s.v, s.viscoelastic, s.v_r, s.a_r))


@dataclass(frozen=True)
class EnhancedExponentialReachingLaw:
    """Eq. (13): ``U_R = -[K1 delta + K2 |delta|^gamma / (alpha + (1-alpha) e^{-beta |delta|}) sat(delta/omega)]``."""

    K1: float
    K2: float
    alpha: float
    beta: float
    gamma: float
    omega: float

    def __post_init__(self) -> None:
        for name in ("K1", "K2", "alpha", "beta", "gamma", "omega"):
            if not getattr(self, name) > 0:
                raise ValueError(f"EERLSMC needs {name} > 0 (Section III-B), got {getattr(self, name)}")
        if not self.gamma < 1:
            raise ValueError(f"EERLSMC needs gamma < 1 for a finite reaching time (eq. 27), got {self.gamma}")

    @classmethod
    def from_gains(cls, g: EerlsmcGains) -> EnhancedExponentialReachingLaw:
        """The law of a gain set's K1, K2, alpha, beta, gamma and omega (Table III)."""
        return cls(g.K1, g.K2, g.alpha, g.beta, g.gamma, g.omega)

    def __call__(self, delta: float, Ts: float) -> float:
        return float(_k.eerl_reaching_law(delta, self.K1, self.K2, self.alpha, self.beta, self.gamma, self.omega))

    def boundary_gain(self) -> float:
        """Slope of U_R near delta = 0 (gamma -> 0 and e^{-beta |delta|} -> 1): K1 + K2 / omega."""
        return self.K1 + self.K2 / self.omega

    def layer_gain(self) -> float:
        """Secant slope of U_R across the boundary layer, ``-U_R(omega) / omega`` (with gamma > 0 the slope at
        small delta is lower, ``K2 |delta|^gamma / omega``: this is the largest linear gain inside the layer)."""
        return -self(self.omega, 0.0) / self.omega

    def reset(self) -> None:
        pass


@dataclass(frozen=True)
class SignReachingLaw:
    """Conventional SMC: ``U_R = -K1 delta - K sgn(delta)`` (chatters by design)."""

    K: float
    K1: float = 0.0

    def __call__(self, delta: float, Ts: float) -> float:
        return -self.K1 * delta - self.K * (0.0 if delta == 0 else math.copysign(1.0, delta))

    def boundary_gain(self) -> float:
        return math.inf

    def reset(self) -> None:
        pass


class SuperTwisting:
    """Super-twisting: ``U_R = -k1 |delta|^(1/2) sgn(delta) + w``, ``w' = -k2 sgn(delta)``."""

    def __init__(self, k1: float, k2: float) -> None:
        self.k1, self.k2 = k1, k2
        self.w = 0.0

    def __call__(self, delta: float, Ts: float) -> float:
        sgn = 0.0 if delta == 0 else math.copysign(1.0, delta)
        out = -self.k1 * math.sqrt(abs(delta)) * sgn + self.w
        self.w -= self.k2 * sgn * Ts
        return out

    def boundary_gain(self) -> float:
        return math.inf

    def reset(self) -> None:
        self.w = 0.0


class SlidingModeController(Controller):
    """Eq. (12) with a reaching law: ``U^2 = (F_hat + W) / (a x^2 + b x + c)``."""

    name = "smc"
    compiled = True  # the compiled loop (dea_cli.sim.fastloop) has a twin of it, with the EERL law
    hysteresis: tuple[float, float] = (0.0, 1.0)  # a hysteresis feedforward's (stiffness N/m, yield m); 0: none

    def __init__(
        self,
        model: ModelParameters,
        xi: float,
        lam: float,
        reaching_law: EnhancedExponentialReachingLaw | SignReachingLaw | SuperTwisting,
        u_max_kv: float,
        Ts: float,
        form: Form = "delta_rate",
        spring_at: SpringAt = "x",
    ) -> None:
        super().__init__(u_max_kv, Ts)
        if not xi > 0 or not lam > 0:
            raise ValueError(f"the sliding surface needs xi > 0 and lambda > 0 (Hurwitz), got {xi}, {lam}")
        if form not in ("printed", "delta_rate"):
            raise ValueError(f"form {form!r}: allowed are printed, delta_rate")
        if spring_at not in ("x", "x_r"):
            raise ValueError(f"spring_at {spring_at!r}: allowed are x, x_r")
        self.model, self.xi, self.lam, self.law, self.form = model, xi, lam, reaching_law, form
        self.spring_at = spring_at
        self.w_scale = 1.0 if form == "printed" else model.m / xi
        self._vector: np.ndarray | None = None  # parameter_vector, built on first use

    def reset(self) -> None:
        super().reset()
        self.law.reset()

    @property
    def surface_rate_gain(self) -> float:
        """delta' per unit of the reaching law's U_R on the model, ``xi w / m`` (eq. (12)'s weight w: 1 as printed,
        m / xi in the delta_rate form, where delta' = U_R): eq. (27)'s K2 is the law's times this."""
        return self.xi * self.w_scale / self.model.m

    def u_squared(self, s: ControlInput) -> float:
        if isinstance(self.law, EnhancedExponentialReachingLaw):  # the compiled loop's kernel, on its vector
            u2, delta = _k.eerlsmc_u_squared(self.parameter_vector(), s.x, s.v, s.viscoelastic, s.x_r, s.v_r, s.a_r)
            self.last_delta = float(delta)
            return float(u2)
        mp = self.model
        delta = sliding_surface(self.xi, self.lam, s)
        self.last_delta = delta
        f_hat = equivalent_force(mp, self.xi, self.lam, s, self.spring_at)
        return float(_k.commanded_u_squared(f_hat, self.w_scale, self.law(delta, self.Ts), mp.actuation_gain(s.x)))

    def parameter_vector(self) -> np.ndarray:
        """Eq. (12)'s constants with the EERL law, in the slots of ``dea_cli.control.kernels.CtlSlot`` (the
        vector ``eerlsmc_u_squared`` and the compiled loop take), built on first use: the controller's settings
        are fixed once it is built."""
        if self._vector is None:
            law = self.law
            if not isinstance(law, EnhancedExponentialReachingLaw):
                raise ValueError("the compiled EERLSMC runs the EERL reaching law only")
            slot = _k.CtlSlot
            c = np.zeros(max(slot) + 1)
            c[: slot.XI] = self.model.scalars()  # m, eta0, p, q, a, b, c: the PlantSlot order
            for i, value in (
                (slot.XI, self.xi),
                (slot.LAM, self.lam),
                (slot.K1, law.K1),
                (slot.K2, law.K2),
                (slot.ALPHA, law.alpha),
                (slot.BETA, law.beta),
                (slot.GAMMA, law.gamma),
                (slot.OMEGA, law.omega),
                (slot.W_SCALE, self.w_scale),
                (slot.U_MAX, self.u_max),
                (slot.SPRING_REF, float(self.spring_at == "x_r")),
                (slot.HYST_K, self.hysteresis[0]),
                (slot.HYST_Y, self.hysteresis[1]),
            ):
                c[i] = value
            self._vector = c
        return self._vector

    def discrete_gain(self) -> float:
        """``g Ts`` of the boundary layer (delta' = -g delta): above about 2 the discrete loop oscillates."""
        return discrete_gain(self.law.boundary_gain(), self.xi, self.model.m, self.form, self.Ts)

    def linearized(self, s: LinearSignals) -> tuple[np.ndarray, np.ndarray] | None:
        """Eq. (12) at rest with the EERL law at its secant gain across the boundary layer (``layer_gain``),
        eq. (9)'s ``p x`` dropped when the spring is on x_r (``p x_r = 0`` there); None for the sign and
        super-twisting laws."""
        if not isinstance(self.law, EnhancedExponentialReachingLaw):
            return None
        mp = self.model
        delta = self.xi * s.v + self.lam * s.x
        force = mp.eta0 * s.v + s.viscoelastic - mp.m * self.lam / self.xi * s.v
        if self.spring_at == "x":
            force = force + mp.p * s.x
        return (force - self.w_scale * self.law.layer_gain() * delta) / mp.c, s.own


class EERLSMC(SlidingModeController):
    """The paper's controller: eq. (12) with the enhanced exponential reaching law of eq. (13).

    Parameters
    ----------
    model : ModelParameters
        The model of eq. (4) the equivalent control of eq. (9) inverts.
    lam, xi : float
        The sliding surface of eq. (5), ``delta = xi eps' + lambda eps`` (1/s, 1; Table III).
    K1, K2, beta, omega, gamma, alpha : float
        The reaching law of eq. (13) (Table III): ``omega`` is the boundary layer of eq. (21), in the
        units of delta (m/s with xi = 1); ``gamma < 1``.
    u_max_kv : float
        The largest voltage, kV: ``U^2`` is clamped to ``[0, u_max^2]`` (and counted).
    Ts : float
        Sample time, s.
    form : str
        ``printed`` (eq. (12) as printed) or ``delta_rate`` (delta' = U_R, as eq. (13) defines it).
    """

    name = "eerlsmc"

    def __init__(
        self,
        model: ModelParameters,
        *,
        lam: float,
        K1: float,
        K2: float,
        beta: float,
        omega: float,
        xi: float,
        gamma: float,
        alpha: float,
        u_max_kv: float,
        Ts: float,
        form: Form = "delta_rate",
        spring_at: SpringAt = "x",
    ):
        law = EnhancedExponentialReachingLaw(K1, K2, alpha, beta, gamma, omega)
        super().__init__(model, xi, lam, law, u_max_kv, Ts, form, spring_at)


def discrete_gain(boundary_gain: float, xi: float, m: float, form: Form, Ts: float) -> float:
    """``g Ts`` with ``g = boundary_gain`` (delta_rate) or ``(xi / m) boundary_gain`` (printed)."""
    return boundary_gain * Ts * (xi / m if form == "printed" else 1.0)


def reaching_time_bound(delta0: float, K2: float, alpha: float, beta: float, gamma: float) -> float:
    """Eq. (27): ``T_R = |delta0|^(1-gamma) [alpha + (1-alpha) e^{-beta |delta0|}] / (K2 (1 - gamma))``."""
    a = abs(delta0)
    return a ** (1 - gamma) * (alpha + (1 - alpha) * math.exp(-beta * a)) / (K2 * (1 - gamma))


def _eerlsmc(
    model: ModelParameters, e: EerlsmcGains, u_max_kv: float, Ts: float, spring_at: SpringAt = "x"
) -> Controller:
    ctl = EERLSMC(model, **e.model_dump(exclude={"form"}), u_max_kv=u_max_kv, Ts=Ts, form=e.form, spring_at=spring_at)
    ctl.name = "eerlsmc" if spring_at == "x" else "eerlsmc_xr"
    return ctl


def _smc(model: ModelParameters, e: EerlsmcGains, u_max_kv: float, Ts: float) -> Controller:
    ctl = SlidingModeController(model, e.xi, e.lam, SignReachingLaw(K=e.K2, K1=e.K1), u_max_kv, Ts, e.form)
    ctl.name = "smc"
    return ctl


def _supertwisting(model: ModelParameters, e: EerlsmcGains, u_max_kv: float, Ts: float) -> Controller:
    law = SuperTwisting(1.5 * math.sqrt(e.K2), e.K2)
    ctl = SlidingModeController(model, e.xi, e.lam, law, u_max_kv, Ts, e.form)
    ctl.name = "supertwisting"
    return ctl


TUNABLE = ("lam", "K1", "K2", "omega")
"""The EERLSMC gains `--tune` searches (the surface's lambda, the reaching law's K1, K2 and boundary layer)."""

SPECS = (
    ControllerSpec(
        "eerlsmc",
        "the paper's EERLSMC, eqs. (5)-(13)",
        _eerlsmc,
        EerlsmcGains,
        tunable=TUNABLE,
        required=True,
    ),
    ControllerSpec(
        "eerlsmc_xr",
        "EERLSMC with eq. (9)'s spring terms on the reference x_r",
        partial(_eerlsmc, spring_at="x_r"),
        EerlsmcGains,
        tunable=TUNABLE,
    ),
    ControllerSpec("smc", "sign-function SMC on the EERLSMC's surface", _smc, EerlsmcGains, section="eerlsmc"),
    ControllerSpec(
        "supertwisting", "super-twisting SMC on the EERLSMC's surface", _supertwisting, EerlsmcGains, section="eerlsmc"
    ),
)
