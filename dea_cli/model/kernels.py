"""Compiled kernels of the actuator's model (numba): each force term of eq. (4) and of the terms beyond it, written
once, and the plant's right-hand side built from them.

The plant's scalar parameters are the columns of ``PlantArrays.scal``, named by ``PlantSlot`` (a row from
``plant_row``); the state of an axis is ``[x, v, z_1 .. z_nz, y2, w2, h, e, d]`` (y2, w2: the second-mode mass; h:
the Bouc-Wen hysteretic displacement; e: the voltage across the film behind the electrode's RC, kV; d: the drift
level, 0 .. about 1). Every kernel is pinned against an independent integrator by ``tests/test_simulate.py``.
"""

from __future__ import annotations

from collections.abc import Sequence
from enum import IntEnum

import numba
import numpy as np

from .parameters import ModelParameters

__all__ = [
    "STATES_BEYOND_UNITS",
    "PlantSlot",
    "actuation_gain",
    "bouc_wen_advance",
    "bouc_wen_rate",
    "coupling_force",
    "mode_force",
    "passive_force",
    "plant_derivs",
    "plant_row",
    "spring_force",
    "unit_forces",
    "unit_rate",
    "unit_update",
    "viscoelastic_force",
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


def plant_row(
    mp: ModelParameters,
    *,
    cubic: float = 0.0,
    second_mode: Sequence[float] | None = None,
    hysteresis: Sequence[float] | None = None,
    drift: Sequence[float] | None = None,
    electrode_rc: float = 0.0,
) -> np.ndarray:
    """One axis's row of ``PlantArrays.scal`` (the slots of ``PlantSlot``): the model's scalars of eq. (4) and the
    effects given (an effect's zero, or a zero time constant for the drift, is none)."""
    row = np.zeros(len(PlantSlot))
    row[: PlantSlot.CUBIC] = mp.scalars()
    row[PlantSlot.CUBIC] = cubic
    if second_mode is not None and len(second_mode):
        row[PlantSlot.M2 : PlantSlot.C2 + 1] = second_mode
    if hysteresis is not None and len(hysteresis) and hysteresis[0] > 0:
        row[PlantSlot.BW_K : PlantSlot.BW_X + 1] = hysteresis
    if drift is not None and len(drift) and drift[1] > 0:
        row[PlantSlot.DRIFT : PlantSlot.DRIFT + len(drift)] = drift
    row[PlantSlot.RC] = electrode_rc
    return row


# The terms of the model, each written once: the plant below, the model's rhs and force decomposition
# (dea_cli.model.equations), the controllers (dea_cli.control.kernels) and the exported C call these. Scalar
# arithmetic, so each also compiles for arrays (numba specializes on the argument types).


@numba.njit(cache=True, inline="always")
def actuation_gain(a, b, c, x):  # pragma: no cover - compiled
    """``a x^2 + b x + c``: the actuation force of eq. (3) per U^2, N/kV^2."""
    return a * x * x + b * x + c


@numba.njit(cache=True, inline="always")
def spring_force(p, q, cubic, x):  # pragma: no cover - compiled
    """``p x + q x^2 + cubic x^3``: the elastic force of eq. (2), with the cubic stiffening beyond eq. (4) (0: none),
    N."""
    return p * x + q * x * x + cubic * x * x * x


@numba.njit(cache=True, inline="always")
def passive_force(eta0, p, q, cubic, x, v, visco):  # pragma: no cover - compiled
    """``eta0 x' + p x + q x^2 + cubic x^3 + sum_i k_i z_i``: the forces of eq. (4) that oppose the actuation
    (``visco`` the rheological units' sum), N."""
    return eta0 * v + spring_force(p, q, cubic, x) + visco


@numba.njit(cache=True, inline="always")
def viscoelastic_force(k, z):  # pragma: no cover - compiled
    """``sum_i k_i z_i``, summed in order (Python and the compiled loops sum alike), N."""
    acc = 0.0
    for j in range(k.shape[0]):
        acc += k[j] * z[j]
    return acc


@numba.njit(cache=True, inline="always")
def unit_rate(v, k, eta, z):  # pragma: no cover - compiled
    """``z' = x' - (k / eta) z``: a Maxwell unit of eq. (4) (``k z = eta (x' - z')``)."""
    return v - k / eta * z


@numba.njit(cache=True, inline="always")
def unit_update(z, decay, gain, v):  # pragma: no cover - compiled
    """Each Maxwell unit over one sample with the velocity held, in place: ``z <- decay z + gain v``, the exact
    solution of ``unit_rate`` (``decay, gain`` from ``ModelParameters.unit_coefficients``)."""
    for j in range(z.shape[0]):
        z[j] = decay[j] * z[j] + gain[j] * v


@numba.njit(cache=True)
def unit_forces(k, decay, gain, v):  # pragma: no cover - compiled
    """``sum_i k_i z_i`` along a velocity record ``v`` (N,), the units from rest, each sample's ``unit_update``."""
    z = np.zeros(k.shape[0])
    out = np.empty(v.shape[0])
    for t in range(v.shape[0]):
        unit_update(z, decay, gain, v[t])
        out[t] = viscoelastic_force(k, z)
    return out


@numba.njit(cache=True, inline="always")
def mode_force(k2, c2, x, v, y2, w2):  # pragma: no cover - compiled
    """``k2 (x - y2) + c2 (x' - w2)``: the force of a second-mode mass (at y2, moving at w2) on the moving mass, N
    (a term beyond eq. (4))."""
    return k2 * (x - y2) + c2 * (v - w2)


@numba.njit(cache=True, inline="always")
def coupling_force(fraction, stiffness, fa_j, x_j):  # pragma: no cover - compiled
    """``fraction fa_j + stiffness x_j``: the force another axis j exerts on this one, its actuation force ``fa_j``
    (eq. (3), N) shared by ``fraction``, and its displacement ``x_j`` pulling through ``stiffness`` (N/m) (a term
    beyond eq. (4): the cross-coupling of a 2-DOF DEA, eq. (36))."""
    return fraction * fa_j + stiffness * x_j


@numba.njit(cache=True, inline="always")
def bouc_wen_rate(v, h, yield_m):  # pragma: no cover - compiled
    """``h' = v - (|v| h + v |h|) / (2 yield_m)``: the Bouc-Wen hysteretic displacement (n = 1, A = 1,
    beta = gamma = 1 / (2 yield_m)); its force is ``stiffness h`` (a term beyond eq. (4))."""
    beta = 0.5 / yield_m
    return v - beta * (abs(v) * h + v * abs(h))


@numba.njit(cache=True, inline="always")
def bouc_wen_advance(h, dx, yield_m):  # pragma: no cover - compiled
    """``bouc_wen_rate``'s state after x moves by ``dx`` in one direction, solved exactly: with ``u = h sgn(dx)``,
    ``du = |dx|`` while u < 0, then ``du = (1 - u / yield_m) |dx|`` toward the yield."""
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
    """Time derivative of the plant state s (axes, ns) under the voltages u, into ``out``; fa: work (axes,);
    kappa (axes, axes, 2): the ``coupling_force`` of axis j on axis i, ``kappa[i, j] = (fraction, stiffness)``.
    Eq. (4) per axis from the terms above, plus the effects a real DEA adds (coupling, drift, the film's RC)."""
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
        visco = viscoelastic_force(k[i], s[i, 2 : 2 + nz])
        f = fa[i] - passive_force(scal[i, S.ETA0], p, scal[i, S.Q], scal[i, S.CUBIC], x, v, visco)
        for j in range(n_axes):
            if j != i:
                f += coupling_force(kappa[i, j, 0], kappa[i, j, 1], fa[j], s[j, 0])
        for j in range(nz):
            out[i, 2 + j] = unit_rate(v, k[i, j], eta[i, j], s[i, 2 + j])
        m2 = scal[i, S.M2]
        if m2 > 0.0:
            y2 = s[i, 2 + nz]
            w2 = s[i, 3 + nz]
            fs = mode_force(scal[i, S.K2], scal[i, S.C2], x, v, y2, w2)
            f -= fs
            out[i, 2 + nz] = w2
            out[i, 3 + nz] = fs / m2
        else:
            out[i, 2 + nz] = 0.0
            out[i, 3 + nz] = 0.0
        bk = scal[i, S.BW_K]
        if bk > 0.0:
            hb = s[i, 4 + nz]
            f -= bk * hb
            out[i, 4 + nz] = bouc_wen_rate(v, hb, scal[i, S.BW_X])
        else:
            out[i, 4 + nz] = 0.0
        out[i, 0] = v
        out[i, 1] = f / scal[i, S.M]
