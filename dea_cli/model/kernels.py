"""Compiled kernels of the actuator's model (numba): eq. (4)'s force terms and the plant's right-hand side.

The plant's scalar parameters are the columns of ``PlantArrays.scal``, named by ``PlantSlot``; the
state of an axis is ``[x, v, z_1 .. z_nz, y2, w2, h, e, d]`` (y2, w2: the second-mode mass; h: the Bouc-Wen
hysteretic displacement; e: the voltage across the film behind the electrode's RC, kV; d: the drift level, 0 ..
about 1). Every kernel is pinned against an independent
integrator by ``tests/test_simulate.py``.
"""

from __future__ import annotations

from enum import IntEnum

import numba
import numpy as np

__all__ = [
    "STATES_BEYOND_UNITS",
    "PlantSlot",
    "actuation_gain",
    "bouc_wen_advance",
    "plant_derivs",
]


class PlantSlot(IntEnum):
    """Columns of ``PlantArrays.scal``: eq. (4)'s scalars, then the unmodeled effects."""

    M = 0
    ETA0 = 1
    P = 2
    Q = 3
    A = 4
    B = 5
    C = 6
    CUBIC = 7  # cubic stiffening, N/m^3
    M2 = 8  # second-mode mass, kg (0: none)
    K2 = 9  # its spring, N/m
    C2 = 10  # its damper, N s/m
    BW_K = 11  # Bouc-Wen hysteresis: stiffness of the hysteretic spring, N/m (0: none)
    BW_X = 12  # its yield displacement (|h| <= BW_X), m
    DRIFT = 13  # slow drift: fractional rise of the actuation force at drift level d = 1 (0: none)
    DRIFT_TAU = 14  # time constant of the drift level, s
    DRIFT_U = 15  # voltage that drives the drift level to 1 when held, kV
    DRIFT_P = 16  # slow drift: fractional change of the stiffness p at drift level d = 1
    RC = 17  # the electrode's RC: time constant from the amplifier's output to the film's voltage, s (0: none)


S = PlantSlot

STATES_BEYOND_UNITS = 7
"""An axis's states besides its rheological units: x, v, then y2, w2, h, e, d after the units."""


@numba.njit(cache=True, inline="always")
def actuation_gain(a, b, c, x):  # pragma: no cover - compiled
    """``a x^2 + b x + c``: the actuation force of eq. (3) per U^2, N/kV^2."""
    return a * x * x + b * x + c


@numba.njit(cache=True)
def bouc_wen_advance(h, dx, yield_m):  # pragma: no cover - compiled
    """The hysteretic state of the Bouc-Wen term (n = 1, A = 1, beta = gamma = 1 / (2 yield_m), as the plant has
    it: ``h' = v - (|v| h + v |h|) / (2 yield_m)``) after x moves by ``dx`` in one direction, solved exactly: with
    ``u = h sgn(dx)``, ``du = |dx|`` while u < 0, then ``du = (1 - u / yield_m) |dx|`` toward the yield."""
    if dx == 0.0:
        return h
    s = 1.0 if dx > 0.0 else -1.0
    u, r = s * h, abs(dx)
    if u < 0.0:
        if u + r <= 0.0:
            return s * (u + r)
        r += u
        u = 0.0
    return s * (yield_m + (u - yield_m) * np.exp(-r / yield_m))


@numba.njit(cache=True, fastmath=True, inline="always")
def plant_derivs(s, u, scal, k, eta, kappa, fa, out):  # pragma: no cover - compiled
    """Time derivative of the plant state s (axes, ns) under the voltages u, into ``out``; fa: work (axes,)."""
    n_axes = s.shape[0]
    nz = k.shape[1]
    for i in range(n_axes):
        x = s[i, 0]
        fa[i] = u[i] * u[i] * actuation_gain(scal[i, S.A], scal[i, S.B], scal[i, S.C], x)
        tau_d = scal[i, S.DRIFT_TAU]
        if tau_d > 0.0:  # the actuator softens (or heats) with use: d follows (U / U_d)^2 with lag DRIFT_TAU
            d = s[i, 6 + nz]
            fa[i] *= 1.0 + scal[i, S.DRIFT] * d
            r = u[i] / scal[i, S.DRIFT_U]
            out[i, 6 + nz] = (r * r - d) / tau_d
        else:
            out[i, 6 + nz] = 0.0
        out[i, 5 + nz] = 0.0  # the film's voltage is advanced exactly (dea_cli.sim.plant_kernels), not by RK4
    for i in range(n_axes):
        x = s[i, 0]
        v = s[i, 1]
        p = scal[i, S.P] * (1.0 + scal[i, S.DRIFT_P] * s[i, 6 + nz])  # d stays 0 without drift
        f = fa[i] - scal[i, S.ETA0] * v - p * x - scal[i, S.Q] * x * x - scal[i, S.CUBIC] * x * x * x
        for j in range(n_axes):
            if j != i:
                f += kappa[i, j] * fa[j]
        for j in range(nz):
            zj = s[i, 2 + j]
            f -= k[i, j] * zj
            out[i, 2 + j] = v - k[i, j] / eta[i, j] * zj
        m2 = scal[i, S.M2]
        if m2 > 0.0:
            y2 = s[i, 2 + nz]
            w2 = s[i, 3 + nz]
            fs = scal[i, S.K2] * (x - y2) + scal[i, S.C2] * (v - w2)
            f -= fs
            out[i, 2 + nz] = w2
            out[i, 3 + nz] = fs / m2
        else:
            out[i, 2 + nz] = 0.0
            out[i, 3 + nz] = 0.0
        bk = scal[i, S.BW_K]
        if bk > 0.0:  # Bouc-Wen (n = 1, A = 1, beta = gamma = 1 / (2 BW_X)): dh = v - beta (|v| h + v |h|)
            hb = s[i, 4 + nz]
            beta = 0.5 / scal[i, S.BW_X]
            f -= bk * hb
            out[i, 4 + nz] = v - beta * (abs(v) * hb + v * abs(hb))
        else:
            out[i, 4 + nz] = 0.0
        out[i, 0] = v
        out[i, 1] = f / scal[i, S.M]
