"""Compiled kernels of the simulated plant (numba): eq. (4)'s right-hand side (``dea_cli.model.kernels``) stepped by
RK4 at the held amplifier voltage, the film charged through the electrode's RC exactly at every stage. Pinned
against an independent integrator by ``tests/test_simulate.py``.
"""

from __future__ import annotations

import numba
import numpy as np

from ..model.kernels import PlantSlot, plant_derivs

__all__ = ["film_voltage", "plant_advance", "plant_simulate"]

S = PlantSlot


@numba.njit(cache=True, inline="always")
def film_voltage(u, e0, rc, t):  # pragma: no cover - compiled
    """The voltage across the film ``t`` after it was ``e0``, charged through the electrode's RC ``rc`` from the
    held amplifier voltage ``u`` (``u`` itself without RC)."""
    if rc <= 0.0:
        return u
    return u + (e0 - u) * np.exp(-t / rc)


@numba.njit(cache=True, fastmath=True)
def plant_advance(s, u, scal, k, eta, kappa, h, nsub, w):  # pragma: no cover - compiled
    """Advance the state s (axes, ns) in place by nsub RK4 steps of size h at the constant amplifier voltage u;
    the film sees that voltage through the electrode's RC, solved exactly at every RK4 stage."""
    fa = w[0, :, 0]
    u0 = w[0, :, 1]  # the film's voltage at a sub-step's start, its middle and its end
    um = w[0, :, 2]
    u1 = w[0, :, 3]
    k1 = w[1]
    k2 = w[2]
    k3 = w[3]
    k4 = w[4]
    tmp = w[5]
    n_axes, ns = s.shape
    ie = 5 + k.shape[1]  # the film's voltage (the layout of plant_derivs)
    for n in range(nsub):
        for i in range(n_axes):
            rc, e0 = scal[i, S.RC], s[i, ie]
            u0[i] = film_voltage(u[i], e0, rc, n * h)
            um[i] = film_voltage(u[i], e0, rc, (n + 0.5) * h)
            u1[i] = film_voltage(u[i], e0, rc, (n + 1.0) * h)
        plant_derivs(s, u0, scal, k, eta, kappa, fa, k1)
        for i in range(n_axes):
            for j in range(ns):
                tmp[i, j] = s[i, j] + 0.5 * h * k1[i, j]
        plant_derivs(tmp, um, scal, k, eta, kappa, fa, k2)
        for i in range(n_axes):
            for j in range(ns):
                tmp[i, j] = s[i, j] + 0.5 * h * k2[i, j]
        plant_derivs(tmp, um, scal, k, eta, kappa, fa, k3)
        for i in range(n_axes):
            for j in range(ns):
                tmp[i, j] = s[i, j] + h * k3[i, j]
        plant_derivs(tmp, u1, scal, k, eta, kappa, fa, k4)
        for i in range(n_axes):
            for j in range(ns):
                s[i, j] += h / 6.0 * (k1[i, j] + 2.0 * k2[i, j] + 2.0 * k3[i, j] + k4[i, j])
    for i in range(n_axes):
        s[i, ie] = film_voltage(u[i], s[i, ie], scal[i, S.RC], nsub * h)


@numba.njit(cache=True, fastmath=True)
def plant_simulate(s0, u, scal, k, eta, kappa, h, nsub, w):  # pragma: no cover - compiled
    """States (N + 1, axes, ns) at every sample of the held voltages u (N, axes), from s0."""
    n = u.shape[0]
    out = np.empty((n + 1, s0.shape[0], s0.shape[1]))
    s = s0.copy()
    out[0] = s
    for t in range(n):
        plant_advance(s, u[t], scal, k, eta, kappa, h, nsub, w)
        out[t + 1] = s
    return out
