"""Stability of the sampled closed loop: the model of eq. (4) linearized at rest under a sliding-mode controller
with the observer of Proposition 3 and its velocity estimator, one force held per sample (ZOH).

Continuous-time reasoning says the surface of eq. (5) with a positive reaching gain is stable for any gains; on a
1 ms loop it is not: the velocity estimator's lag and the sample hold can make the loop ring. The check here is
the spectral radius of the one-sample map of the linearized loop (the model's states, the estimator's and the
observer's), below 1 for a loop that settles. With eq. (9)'s springs on the reference (``eerlsmc_xr``) the
actuator's own spring acts on the error, and the EERLSMC's retuned gains on the planar DEA give 1.018 here with
the alpha-beta velocity (a 49 Hz mode; the simulated loop rings at 43 Hz, 44 um RMS), below 1 with the backward
difference or with the variant's tuned gains (both track in simulation).
"""

from __future__ import annotations

import numpy as np

from ..model import ModelParameters
from ..model.simulate import zero_order_hold
from .observer import AlphaBetaVelocity, BackwardDifference, VelocityEstimator

__all__ = ["sampled_loop_radius"]


def sampled_loop_radius(
    model: ModelParameters,
    *,
    xi: float,
    lam: float,
    gain: float,
    w_scale: float,
    velocity: VelocityEstimator,
    Ts: float,
    spring_on_reference: bool,
    sensor_lag_s: float = 0.0,
) -> float:
    """Largest |eigenvalue| of the sampled loop linearized at x = x_r = 0, U^2 g(x) = the commanded force.

    The force held over a sample is eq. (9) plus ``w_scale`` times the reaching law linearized in its boundary
    layer, ``-gain delta`` (``gain``: its secant slope across the layer for eq. (13)), on the estimator's
    displacement and velocity and the observer's units; ``spring_on_reference`` drops eq. (9)'s ``p x`` (it
    is ``p x_r = 0`` at rest). The plant is the model itself, integrated exactly over the sample, read through the
    sensor's first-order lag of ``sensor_lag_s`` as the simulated rig's sensor has it (``f += b (x - f)``,
    ``b = 1 - exp(-Ts / lag)``). With the EERLSMC's gains the loop settles with a lag of 0-2 ms and rings from about
    3 ms (conical Table III: radius 0.9769 at 0, 0.9945 at 2 ms, 1.0020 at 3.4 ms).
    """
    A = model.linear_matrix()
    n, nz = A.shape[0], model.rheological_units  # the plant's states (a second mode too), the observer's units
    B = np.zeros(n)
    B[1] = 1.0 / model.m
    Ad, Bd = zero_order_hold(A, B, Ts)
    N = n + 3 + nz  # the plant, the sensor's filter, the estimator's last displacement and velocity, the units
    f_last, x_last, v_last = np.eye(N)[n], np.eye(N)[n + 1], np.eye(N)[n + 2]
    b = 1.0 - np.exp(-Ts / sensor_lag_s) if sensor_lag_s > 0 else 1.0
    x_meas = f_last + b * (np.eye(N)[0] - f_last)
    if isinstance(velocity, AlphaBetaVelocity):
        r = x_meas - (x_last + Ts * v_last)
        x_hat, v_hat = x_last + Ts * v_last + velocity.alpha * r, v_last + velocity.beta / Ts * r
    elif isinstance(velocity, BackwardDifference):
        x_hat, v_hat = x_meas, (x_meas - x_last) / Ts
    else:
        raise ValueError(f"velocity estimator {type(velocity).__name__}: allowed are alpha_beta, backward")
    decay, unit_gain = model.unit_coefficients(Ts)
    z_hat = np.eye(N)[n + 3 :] * decay[:, None] + np.outer(unit_gain, v_hat)
    delta = xi * v_hat + lam * x_hat
    force = model.eta0 * v_hat + np.asarray(model.k) @ z_hat - model.m * lam / xi * v_hat - w_scale * gain * delta
    if not spring_on_reference:
        force = force + model.p * x_hat
    T = np.zeros((N, N))
    T[:n, :n] = Ad
    T[:n] += np.outer(Bd, force)
    T[n], T[n + 1], T[n + 2], T[n + 3 :] = x_meas, x_hat, v_hat, z_hat
    return float(np.max(np.abs(np.linalg.eigvals(T))))
