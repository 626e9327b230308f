"""The EERLSMC closed loop on the simulated rig, compiled end to end (tuning and benchmarks).

Per sample it runs exactly what the loop through the hardware-abstraction layer runs (observer, EERLSMC, the
controller's U^2 clamp, the safety layer's clamp, DAC, amplifier, plant, sensor with the same seeded noise)
with the same compiled kernels (``dea_cli.control.kernels``, ``dea_cli.sim.loop_kernel``), so on a fresh rig it
reproduces that loop sample for sample, thousands of times faster than real time. Only the simulated rig and the
EERLSMC family (the enhanced exponential reaching law) are supported.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ..control.controllers import EnhancedExponentialReachingLaw, SlidingModeController
from ..control.controllers.coupled import CouplingFeedforwardSMC
from ..control.observer import AlphaBetaVelocity, BackwardDifference, RheologicalObserver
from ..signals.reference import Reference
from .loop_kernel import closed_loop
from .plant import Stepper

__all__ = ["FastRun", "LoopState", "SimulatedRig", "compiled_parameters", "fast_closed_loop", "has_compiled_twin"]


@dataclass(frozen=True)
class LoopState:
    """What the compiled loop takes of a fresh simulated rig: its sample time, the voltage limits, DAC / amplifier /
    sensor parameters (``dea_cli.sim.rig_kernels.RigSlot``), the sensor's lag factors, the plant's stepper and the
    sensor noise of the samples to come."""

    Ts: float
    limits_kv: np.ndarray  # (axes,)
    rig_params: np.ndarray
    sensor_beta: np.ndarray  # (axes,)
    stepper: Stepper
    noise: np.ndarray  # (samples + 1, axes), m


class SimulatedRig(Protocol):
    """A simulated rig the compiled loop can run: ``dea_cli.backends.sim.SimRig``."""

    def loop_state(self, samples: int) -> LoopState:
        """Its state for a compiled loop of ``samples`` samples (its noise source advances)."""
        ...


@dataclass(frozen=True)
class FastRun:
    """The compiled loop's record: arrays (N, axes) of what the HAL loop records as ``x``, ``u``, ``delta``."""

    x: np.ndarray  # measured at t_k, m
    u: np.ndarray  # applied over [t_k, t_k+1), kV
    delta: np.ndarray  # the sliding variable
    saturated: np.ndarray  # (axes,) samples with U^2 clamped by the controller
    completed: int  # samples run (fewer when the sensor went out of range)


def has_compiled_twin(controller: object) -> bool:
    """Whether the compiled loop can run ``controller`` (a sliding-mode controller with the EERL law)."""
    return (
        isinstance(controller, SlidingModeController)
        and controller.compiled
        and isinstance(controller.law, EnhancedExponentialReachingLaw)
    )


def compiled_parameters(ctl: SlidingModeController) -> np.ndarray:
    """The parameter vector (slots ``CtlSlot``) of one axis's EERLSMC: the one its Python steps run on."""
    if not isinstance(ctl.law, EnhancedExponentialReachingLaw):
        raise ValueError("the compiled loop runs the EERLSMC reaching law only")
    return ctl.parameter_vector()


def _velocity(observers: Sequence[RheologicalObserver]) -> tuple[int, np.ndarray]:
    vel = observers[0].velocity
    if isinstance(vel, AlphaBetaVelocity):
        return 1, np.array([vel.alpha, vel.beta])
    if isinstance(vel, BackwardDifference):
        return 0, np.zeros(2)
    raise ValueError(f"velocity estimator {type(vel).__name__} has no compiled twin")


def fast_closed_loop(
    rig: SimulatedRig,
    controllers: Sequence[SlidingModeController],
    observers: Sequence[RheologicalObserver],
    ref: Reference,
) -> FastRun:
    """Run the loop of ``dea_cli.control.loop.run_closed_loop`` on the fresh simulated rig ``rig``
    (consumed: its noise source advances)."""
    state = rig.loop_state(len(ref.x))
    na = len(state.limits_kv)
    if len(controllers) != na or len(observers) != na:
        raise ValueError(f"need one controller and one observer per axis ({na})")
    vkind, vab = _velocity(observers)
    cp = np.stack([compiled_parameters(c) for c in controllers])
    cq, coupled = np.zeros((na, 5, na)), np.zeros(na, dtype=np.bool_)
    for i, c in enumerate(controllers):
        if isinstance(c, CouplingFeedforwardSMC) and c.coupling is not None:
            cq[i], coupled[i] = c.coupling, True
    nz = max(len(o.z) for o in observers)
    od, og, okk = np.ones((na, nz)), np.zeros((na, nz)), np.zeros((na, nz))
    for i, o in enumerate(observers):
        od[i, : len(o.z)], og[i, : len(o.z)], okk[i, : len(o.z)] = o.decay, o.gain, o.k
    st, p = state.stepper, state.stepper.plant
    xr, vr, ar = (np.ascontiguousarray(a) for a in (ref.x, ref.v, ref.a))
    x, u, d, sat, done = closed_loop(
        xr,
        vr,
        ar,
        cp,
        cq,
        coupled,
        state.limits_kv,
        od,
        og,
        okk,
        vkind,
        vab,
        state.Ts,
        state.rig_params,
        state.sensor_beta,
        p.scal,
        p.k,
        p.eta,
        p.kappa,
        st.h,
        st.nsub,
        state.noise,
    )
    return FastRun(x[:done], u[:done], d[:done], sat, int(done))
