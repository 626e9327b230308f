"""Compiled kernels of the control loop (numba): the observer of Proposition 3, the sliding surface, the
equivalent force and the reaching law of the EERLSMC (the whole closed loop on the simulated rig, compiled, is
``dea_cli.sim.loop_kernel``).

The Python classes (``RheologicalObserver``,
``EERLSMC``) call the same kernels, so the compiled loop reproduces the
loop through the hardware-abstraction layer sample for sample (``tests/test_control.py``).
"""

from __future__ import annotations

import math
from enum import IntEnum

import numba

from ..model.kernels import PlantSlot, actuation_gain

__all__ = [
    "CtlSlot",
    "alpha_beta",
    "dot",
    "eerl_reaching_law",
    "eerlsmc_u_squared",
    "equivalent_force",
    "sliding_surface",
    "unit_update",
]


class CtlSlot(IntEnum):
    """Slots of an axis's EERLSMC parameter vector in the compiled loop after its model's scalars, which fill
    slots 0-6 in the order of ``PlantSlot`` (M, ETA0, P, Q, A, B, C)."""

    XI = 7
    LAM = 8
    K1 = 9
    K2 = 10
    ALPHA = 11
    BETA = 12
    GAMMA = 13
    OMEGA = 14
    W_SCALE = 15  # 1 (printed form) or m / xi (delta_rate form)
    U_MAX = 16  # the controller's voltage limit, kV
    SPRING_REF = 17  # 1: eq. (9)'s spring terms p x + q x^2 on the reference x_r (0: on the measured x)
    HYST_K = 18  # hysteresis feedforward: the Bouc-Wen term's stiffness, N/m (0: none)
    HYST_Y = 19  # its yield displacement, m


C = CtlSlot
M = PlantSlot  # the model's scalars


@numba.njit(cache=True)
def alpha_beta(x, v, x_meas, Ts, alpha, beta):  # pragma: no cover - compiled
    """One step of the alpha-beta filter: the new (displacement, velocity) estimate."""
    xp = x + Ts * v
    r = x_meas - xp
    return xp + alpha * r, v + beta / Ts * r


@numba.njit(cache=True)
def unit_update(z, decay, gain, v):  # pragma: no cover - compiled
    """Each rheological unit over one sample with the velocity held, in place: ``z <- decay z + gain v``."""
    for j in range(z.shape[0]):
        z[j] = decay[j] * z[j] + gain[j] * v


@numba.njit(cache=True)
def dot(a, b):  # pragma: no cover - compiled
    """A plain sequential dot product (the Python and the compiled loop sum in the same order)."""
    acc = 0.0
    for j in range(a.shape[0]):
        acc += a[j] * b[j]
    return acc


@numba.njit(cache=True)
def sliding_surface(xi, lam, x, v, x_r, v_r):  # pragma: no cover - compiled
    """Eq. (5): ``delta = xi (v - v_r) + lambda (x - x_r)``."""
    return xi * (v - v_r) + lam * (x - x_r)


@numba.njit(cache=True)
def equivalent_force(m, eta0, p, q, xi, lam, x, v, visco, v_r, a_r):  # pragma: no cover - compiled
    """Eq. (9): the force that makes delta' = 0 on the model, N."""
    return eta0 * v + p * x + q * x * x + visco + m * (a_r - lam / xi * (v - v_r))


@numba.njit(cache=True)
def eerl_reaching_law(delta, K1, K2, alpha, beta, gamma, omega):  # pragma: no cover - compiled
    """Eq. (13) with the saturation of eq. (21): the enhanced exponential reaching law U_R."""
    a = abs(delta)
    y = delta / omega
    sat = y if -1.0 <= y <= 1.0 else math.copysign(1.0, y)  # eq. (21)
    return -(K1 * delta + K2 * a**gamma / (alpha + (1 - alpha) * math.exp(-beta * a)) * sat)


@numba.njit(cache=True)
def eerlsmc_u_squared(c, x, v, visco, x_r, v_r, a_r):  # pragma: no cover - compiled
    """Eq. (12) for one axis with the parameter vector ``c`` (slots ``CtlSlot``): ``(U^2, delta)``."""
    delta = sliding_surface(c[C.XI], c[C.LAM], x, v, x_r, v_r)
    xs = x_r if c[C.SPRING_REF] != 0.0 else x
    f = equivalent_force(c[M.M], c[M.ETA0], c[M.P], c[M.Q], c[C.XI], c[C.LAM], xs, v, visco, v_r, a_r)
    ur = eerl_reaching_law(delta, c[C.K1], c[C.K2], c[C.ALPHA], c[C.BETA], c[C.GAMMA], c[C.OMEGA])
    return (f + c[C.W_SCALE] * ur) / actuation_gain(c[M.A], c[M.B], c[M.C], x), delta
