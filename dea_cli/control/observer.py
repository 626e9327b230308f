"""State observer (Proposition 3): the rheological states z_i from the measured displacement.

The paper's observer integrates ``k_i z_i = eta_i (x' - z_i')`` driven by the measured x; here the
velocity comes from a ``VelocityEstimator`` and each unit is integrated exactly over a sample with
the velocity held, ``z <- e^{-Ts/tau} z + tau (1 - e^{-Ts/tau}) v`` (tau = eta/k), which is stable for
any tau, also the DEA-MES unit faster than a sample. By eq. (30) every z_i converges to its true value
once the velocity estimate does, when all k_i, eta_i > 0.

Two velocity estimators: the plain backward difference (half a sample late, and it turns 0.5 um of
noise at 1 kHz into ~0.7 mm/s of jitter), and a steady-state kinematic Kalman filter (alpha-beta filter)
that trades a small lag for a much smoother estimate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..model import ModelParameters
from ..names import VELOCITY_ESTIMATORS
from .kernels import alpha_beta, backward_difference, unit_update, viscoelastic_force

__all__ = [
    "VELOCITY_ESTIMATORS",
    "AlphaBetaVelocity",
    "BackwardDifference",
    "RheologicalObserver",
    "VelocityEstimator",
    "make_velocity",
]


class VelocityEstimator:
    """Velocity from successive displacement measurements at a fixed sample time."""

    def reset(self, x0: float) -> None:
        raise NotImplementedError

    def make_step(self, x_meas: float) -> tuple[float, float]:
        """Take the new measurement; return (displacement estimate, velocity estimate)."""
        raise NotImplementedError


@dataclass
class BackwardDifference(VelocityEstimator):
    """``v_k = (x_k - x_{k-1}) / Ts``."""

    Ts: float
    _last: float = 0.0

    def reset(self, x0: float) -> None:
        self._last = x0

    def make_step(self, x_meas: float) -> tuple[float, float]:
        v = backward_difference(x_meas, self._last, self.Ts)
        self._last = x_meas
        return x_meas, v


@dataclass
class AlphaBetaVelocity(VelocityEstimator):
    """Steady-state Kalman filter of a constant-acceleration-noise kinematic model (alpha-beta filter).

    ``bandwidth_hz`` sets the tracking index ``lambda = sigma_a Ts^2 / sigma_n`` through
    ``sigma_a / sigma_n = (2 pi f)^2``; alpha and beta follow Kalata's closed form.
    """

    Ts: float
    bandwidth_hz: float = 40.0
    alpha: float = field(init=False)
    beta: float = field(init=False)
    _x: float = 0.0
    _v: float = 0.0

    def __post_init__(self) -> None:
        lam = (2 * math.pi * self.bandwidth_hz) ** 2 * self.Ts**2
        r = (4 + lam - math.sqrt(8 * lam + lam * lam)) / 4
        self.alpha = 1 - r * r
        self.beta = 2 * (2 - self.alpha) - 4 * math.sqrt(1 - self.alpha)

    def reset(self, x0: float) -> None:
        self._x, self._v = x0, 0.0

    def make_step(self, x_meas: float) -> tuple[float, float]:
        self._x, self._v = alpha_beta(self._x, self._v, x_meas, self.Ts, self.alpha, self.beta)
        return self._x, self._v


def make_velocity(kind: str, Ts: float, bandwidth_hz: float = 40.0) -> VelocityEstimator:
    """A velocity estimator by name (``VELOCITY_ESTIMATORS``) at sample time Ts (s)."""
    if kind == "backward":
        return BackwardDifference(Ts)
    if kind == "alpha_beta":
        return AlphaBetaVelocity(Ts, bandwidth_hz)
    raise ValueError(f"velocity estimator {kind!r}: allowed are {', '.join(VELOCITY_ESTIMATORS)}")


class RheologicalObserver:
    """Proposition 3: the rheological states z_i from the velocity estimate, each unit integrated exactly over a
    sample (``z <- e^{-Ts/tau} z + tau (1 - e^{-Ts/tau}) v``, tau = eta_i / k_i).

    Parameters
    ----------
    params : ModelParameters
        The model whose units are observed (every k_i, eta_i > 0 for convergence, eq. (30)).
    Ts : float
        Sample time, s.
    velocity : VelocityEstimator
        The velocity estimate from the measured x (``make_velocity``: backward or alpha_beta).
    """

    def __init__(self, params: ModelParameters, Ts: float, velocity: VelocityEstimator) -> None:
        if any(k <= 0 for k in params.k) or any(e <= 0 for e in params.eta):
            raise ValueError("the observer converges only when every k_i and eta_i is positive (Proposition 3)")
        self.decay, self.gain = params.unit_coefficients(Ts)
        self.k = np.asarray(params.k, dtype=float)
        self.velocity = velocity
        self.z = np.zeros(params.rheological_units)
        self.x = 0.0
        self.v = 0.0

    def reset(self, x0: float = 0.0) -> None:
        self.z[:] = 0.0
        self.velocity.reset(x0)
        self.x, self.v = x0, 0.0

    def make_step(self, x_meas: float) -> np.ndarray:
        """Take the measurement at t_k; return z at t_k (from the velocity held over the last sample)."""
        x, v = self.velocity.make_step(x_meas)
        unit_update(self.z, self.decay, self.gain, v)
        self.x, self.v = x, v
        return self.z

    @property
    def viscoelastic_force(self) -> float:
        """sum_i k_i z_i, N."""
        return float(viscoelastic_force(self.k, self.z))
