"""The generalized dynamic model of a DEA, eq. (4) of the paper.

    m x'' + eta0 x' + p x + q x^2 + sum_i k_i z_i = U^2 (a x^2 + b x + c)
    k_i z_i = eta_i (x' - z_i')                     (rheological units, Maxwell elements)

Units are SI with the voltage in kV: x in m, U in kV, force in N, m in kg.
The state of one axis is ``[x, v, z_1 .. z_n]``. The forces are the terms of ``dea_cli.model.kernels``, each
written once there (numba; on arrays as on scalars).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .kernels import STATES_BEYOND_UNITS, passive_force, plant_derivs, plant_row, spring_force, unit_forces
from .parameters import ModelParameters

__all__ = ["ForceDecomposition", "force_decomposition", "required_voltage", "rhs", "static_equilibrium"]


def rhs(params: ModelParameters, state: np.ndarray, u_kv: float) -> np.ndarray:
    """Time derivative of ``[x, v, z_1..z_n]`` (then ``y2, w2`` of a second mode) under a voltage ``u_kv`` (kV),
    eq. (4) (with the ``cubic`` spring term and the second mode if the model has them): the simulated plant's
    right-hand side (``dea_cli.model.kernels.plant_derivs``) on the model alone, whose state is the first
    ``n_states`` of the plant's."""
    scal, k, eta, kappa = _as_plant(params)
    n = params.n_states
    s = np.zeros((1, STATES_BEYOND_UNITS + params.rheological_units))
    s[0, :n] = state
    out = np.empty_like(s)
    plant_derivs(s, np.array([float(u_kv)]), scal, k, eta, kappa, np.empty(1), out)
    return out[0, :n]


@lru_cache(maxsize=64)
def _as_plant(params: ModelParameters) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The model as a one-axis plant without effects (``PlantArrays``' arrays; its hysteresis left out: the
    model's state has no h)."""
    scal = plant_row(params, cubic=params.cubic, second_mode=params.second_mode)[None, :]
    k = np.array([params.k], dtype=float).reshape(1, -1)
    eta = np.array([params.eta], dtype=float).reshape(1, -1)
    return scal, k, eta, np.zeros((1, 1, 2))


def static_equilibrium(params: ModelParameters, u_kv: float) -> float:
    """Displacement solving p x + q x^2 = U^2 (a x^2 + b x + c), the root reached from x = 0 as U rises.

    At steady state every z_i = 0 and v = 0, so eq. (4) reduces to this quadratic; the root is taken in
    the cancellation-free form ``2 c U^2 / (B + sqrt(B^2 + 4 A c U^2))``, A = q - a U^2, B = p - b U^2.
    """
    u2 = u_kv**2
    A = params.q - params.a * u2
    B = params.p - params.b * u2
    disc = B * B + 4.0 * A * params.c * u2
    # the branch from rest is stable while d/dx of the net force, -(2 A x + B) = -sqrt(disc), is negative; with a
    # stiffening spring (A > 0) it continues past B = 0
    if disc < 0 or B + np.sqrt(max(disc, 0.0)) <= 0:
        raise ValueError(f"no static equilibrium at U = {u_kv} kV (electromechanical instability)")
    return float(2.0 * params.c * u2 / (B + np.sqrt(disc)))


@dataclass(frozen=True)
class ForceDecomposition:
    """The force terms of eq. (4) along a record (the paper's Fig. 9), N; arrays of shape (N,)."""

    elastic: np.ndarray  # p x + q x^2
    actuation: np.ndarray  # U^2 (a x^2 + b x + c)
    viscoelastic: np.ndarray  # sum_i k_i z_i
    damping: np.ndarray  # eta0 x'

    @property
    def inertial(self) -> np.ndarray:
        """m x'' = actuation - elastic - viscoelastic - damping."""
        return self.actuation - self.elastic - self.viscoelastic - self.damping

    def as_dict(self) -> dict[str, np.ndarray]:
        return {
            "elastic": self.elastic,
            "actuation": self.actuation,
            "viscoelastic": self.viscoelastic,
            "damping": self.damping,
            "inertial": self.inertial,
        }


def force_decomposition(
    params: ModelParameters, x: np.ndarray, v: np.ndarray, z: np.ndarray, u_kv: np.ndarray
) -> ForceDecomposition:
    """Forces of eq. (4) from states x (N,), v (N,), z (N, n) and the applied voltage u (N,) in kV."""
    x = np.asarray(x, dtype=float)
    z = np.asarray(z, dtype=float).reshape(len(x), -1)
    u = np.asarray(u_kv, dtype=float)
    return ForceDecomposition(
        elastic=spring_force(params.p, params.q, 0.0, x),
        actuation=u**2 * params.actuation_gain(x),
        viscoelastic=z @ np.asarray(params.k),
        damping=params.eta0 * np.asarray(v, dtype=float),
    )


def required_voltage(
    model: ModelParameters, x_r: np.ndarray, v_r: np.ndarray, a_r: np.ndarray, Ts: float
) -> np.ndarray:
    """The model inverse: U^2 (kV^2) that makes the model follow (x_r, v_r, a_r) exactly, eq. (4) solved for U^2.

    Used to check, before a run, that a reference is reachable within the voltage limit at its frequency.
    The rheological states follow from v_r through the exact one-sample update of the observer.
    Negative values mean the reference asks the actuator to pull, which a DEA cannot.
    """
    decay, gain = model.unit_coefficients(Ts)
    x_r, v_r, a_r = (np.ascontiguousarray(r, dtype=float) for r in (x_r, v_r, a_r))
    visco = unit_forces(np.asarray(model.k, dtype=float), decay, gain, v_r)  # the observer's units, from rest
    force = model.m * a_r + passive_force(model.eta0, model.p, model.q, 0.0, x_r, v_r, visco)
    return force / model.actuation_gain(x_r)
