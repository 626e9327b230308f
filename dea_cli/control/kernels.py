"""Compiled kernels of the control loop (numba), each law written once: the velocity estimators and the observer
of Proposition 3, the sliding surface, the equivalent force, the enhanced exponential reaching law, eq. (12)'s U^2
and its clamp, and the hysteresis feedforward (the whole closed loop on the simulated rig, compiled, is
``dea_cli.sim.loop_kernel``).

The Python classes (``RheologicalObserver``, ``SlidingModeController`` and its variants) call the same kernels,
so the compiled loop reproduces the loop through the hardware-abstraction layer sample for sample
(``tests/test_control.py``); the exported C is generated from them (``dea_cli.interop.c_export``). The model's
force terms come from ``dea_cli.model.kernels``.
"""

from __future__ import annotations

import math
from enum import IntEnum

import numba

from ..model.kernels import (
    PlantSlot,
    actuation_gain,
    bouc_wen_advance,
    coupling_force,
    passive_force,
    unit_update,
    viscoelastic_force,
)

__all__ = [
    "CtlSlot",
    "alpha_beta",
    "backward_difference",
    "clamped_voltage",
    "commanded_u_squared",
    "coupling_feedforward",
    "eerl_reaching_law",
    "eerlsmc_u_squared",
    "equivalent_force",
    "hysteresis_feedforward",
    "sliding_surface",
    "unit_update",
    "viscoelastic_force",
]


class CtlSlot(IntEnum):
    """Slots of an axis's EERLSMC parameter vector (``SlidingModeController.parameter_vector``) after its model's
    scalars, which fill slots 0-6 in the order of ``PlantSlot`` (M, ETA0, P, Q, A, B, C)."""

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


@numba.njit(cache=True, inline="always")
def alpha_beta(x, v, x_meas, Ts, alpha, beta):  # pragma: no cover - compiled
    """One step of the alpha-beta filter: the new (displacement, velocity) estimate."""
    xp = x + Ts * v
    r = x_meas - xp
    return xp + alpha * r, v + beta / Ts * r


@numba.njit(cache=True, inline="always")
def backward_difference(x_meas, x_last, Ts):  # pragma: no cover - compiled
    """``v_k = (x_k - x_{k-1}) / Ts``."""
    return (x_meas - x_last) / Ts


@numba.njit(cache=True, inline="always")
def sliding_surface(xi, lam, x, v, x_r, v_r):  # pragma: no cover - compiled
    """Eq. (5): ``delta = xi (v - v_r) + lambda (x - x_r)``."""
    return xi * (v - v_r) + lam * (x - x_r)


@numba.njit(cache=True, inline="always")
def equivalent_force(m, eta0, p, q, xi, lam, x, v, visco, v_r, a_r):  # pragma: no cover - compiled
    """Eq. (9): the force that makes delta' = 0 on the model (its passive forces, without the terms beyond eq. (4),
    and the inertia of the reference and of the surface), N."""
    return passive_force(eta0, p, q, 0.0, x, v, visco) + m * (a_r - lam / xi * (v - v_r))


@numba.njit(cache=True, inline="always")
def eerl_reaching_law(delta, K1, K2, alpha, beta, gamma, omega):  # pragma: no cover - compiled
    """Eq. (13) with the saturation of eq. (21): the enhanced exponential reaching law U_R."""
    a = abs(delta)
    y = delta / omega
    sat = y if -1.0 <= y <= 1.0 else math.copysign(1.0, y)  # eq. (21)
    return -(K1 * delta + K2 * a**gamma / (alpha + (1 - alpha) * math.exp(-beta * a)) * sat)


@numba.njit(cache=True, inline="always")
def commanded_u_squared(f_hat, w_scale, u_r, gain):  # pragma: no cover - compiled
    """Eq. (12): ``U^2 = (F_hat + w_scale U_R) / g(x)``, the reaching law's U_R scaled by ``w_scale`` (1 as
    printed, m / xi for delta' = U_R) and ``g(x)`` the actuation gain, kV^2."""
    return (f_hat + w_scale * u_r) / gain


@numba.njit(cache=True, inline="always")
def clamped_voltage(u2, u_max):  # pragma: no cover - compiled
    """The voltage (kV) for a requested U^2, clamped to ``[0, u_max^2]`` (never a negative voltage, never above
    the limit; not finite: 0), and whether it was clamped."""
    hi = u_max * u_max
    if not math.isfinite(u2) or u2 < 0.0:
        return 0.0, True
    if u2 > hi:
        return math.sqrt(hi), True
    return math.sqrt(u2), False


@numba.njit(cache=True, inline="always")
def hysteresis_feedforward(hs, x_r, k_h, yield_m):  # pragma: no cover - compiled
    """The identified Bouc-Wen force ``k_h h`` along the reference, N: ``hs = [h, last x_r]`` (from rest) advanced
    in place to ``x_r`` (``bouc_wen_advance``)."""
    hs[0] = bouc_wen_advance(hs[0], x_r - hs[1], yield_m)
    hs[1] = x_r
    return k_h * hs[0]


@numba.njit(cache=True, inline="always")
def coupling_feedforward(fraction, stiffness, ga, gb, gc, x, u):  # pragma: no cover - compiled
    """The model's coupling force on an axis from the others, N: ``coupling_force`` of each axis j (its row's
    ``fraction[j]``, ``stiffness[j]``, zero for the axis itself), its actuation force eq. (3) from its measured
    ``x[j]`` and its last command ``u[j]`` (``ga, gb, gc``: its a, b, c), summed in axis order. The coupled
    EERLSMC subtracts it from eq. (9)'s passive forces: the actuation then leaves it to the other axis."""
    acc = 0.0
    for j in range(x.shape[0]):
        acc += coupling_force(fraction[j], stiffness[j], u[j] * u[j] * actuation_gain(ga[j], gb[j], gc[j], x[j]), x[j])
    return acc


@numba.njit(cache=True)
def eerlsmc_u_squared(c, x, v, visco, x_r, v_r, a_r):  # pragma: no cover - compiled
    """Eq. (12) for one axis with the parameter vector ``c`` (slots ``CtlSlot``): ``(U^2, delta)``."""
    delta = sliding_surface(c[C.XI], c[C.LAM], x, v, x_r, v_r)
    xs = x_r if c[C.SPRING_REF] != 0.0 else x
    f = equivalent_force(c[M.M], c[M.ETA0], c[M.P], c[M.Q], c[C.XI], c[C.LAM], xs, v, visco, v_r, a_r)
    ur = eerl_reaching_law(delta, c[C.K1], c[C.K2], c[C.ALPHA], c[C.BETA], c[C.GAMMA], c[C.OMEGA])
    return commanded_u_squared(f, c[C.W_SCALE], ur, actuation_gain(c[M.A], c[M.B], c[M.C], x)), delta
