"""The EERLSMC loop on the simulated rig, compiled (numba): observer, control law, safety clamp, DAC,
amplifier, plant and sensor per sample, the same kernels the loop through the hardware-abstraction layer calls
(``dea_cli.sim.fastloop`` drives it; ``tests/test_control.py`` pins it to that loop bit for bit).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..control.kernels import (
    CtlSlot,
    alpha_beta,
    backward_difference,
    clamped_voltage,
    coupling_feedforward,
    eerlsmc_u_squared,
    hysteresis_feedforward,
    unit_update,
    viscoelastic_force,
)
from ..model.kernels import STATES_BEYOND_UNITS
from .plant_kernels import plant_advance
from .rig_kernels import drive, sense

__all__ = ["closed_loop"]

C = CtlSlot


@numba.njit(cache=True)
def closed_loop(
    xr, vr, ar, cp, cq, coupled, limits, od, og, ok, vkind, vab, Ts, rp, beta_s, scal, k, eta, kappa, h, nsub, noise
):  # pragma: no cover - compiled
    """The EERLSMC loop on the simulated rig: per sample the observer (velocity ``vkind`` 0: backward
    difference, 1: alpha-beta with ``vab``), the hysteresis feedforward where ``cp`` holds one, the coupling
    feedforward where ``coupled`` (``cq`` (axes, 5, axes): per axis its ``CouplingFeedforwardSMC.coupling``, from
    every axis's measurement and last command), eq. (12) with the controller's U^2 clamp, the safety layer's
    clamp to ``limits``, then DAC, amplifier, plant and sensor. Returns (x, u, delta, clamped, samples run)."""
    n, na = xr.shape
    ns = STATES_BEYOND_UNITS + k.shape[1]  # the plant's state layout (dea_cli.model.kernels)
    state = np.zeros((na, ns))
    w = np.zeros((6, na, ns))  # RK4 work arrays (the layout plant_advance takes)
    amp, filt, xm = np.zeros(na), np.zeros(na), np.zeros(na)
    inr = np.zeros(na, dtype=np.bool_)
    xe, ve, last, u = np.zeros(na), np.zeros(na), np.zeros(na), np.zeros(na)
    ucmd, ulast = np.zeros(na), np.zeros(na)  # the controllers' commands, and those of the last sample
    hs = np.zeros((na, 2))  # hysteresis feedforward: its state along x_r and the last x_r, from rest
    z = np.zeros(od.shape)
    x_out, u_out, d_out = np.zeros((n, na)), np.zeros((n, na)), np.zeros((n, na))
    sat = np.zeros(na, dtype=np.int64)
    sense(state[:, 0].copy(), rp, beta_s, filt, noise[0], xm, inr)
    for i in range(na):
        xe[i] = xm[i]
        last[i] = xm[i]
    for t in range(n):
        for i in range(na):
            ulast[i] = ucmd[i]
        for i in range(na):
            if vkind == 0:
                v = backward_difference(xm[i], last[i], Ts)
                last[i] = xm[i]
                xe[i] = xm[i]
            else:
                xe[i], ve[i] = alpha_beta(xe[i], ve[i], xm[i], Ts, vab[0], vab[1])
                v = ve[i]
            unit_update(z[i], od[i], og[i], v)
            visco = viscoelastic_force(ok[i], z[i])
            if cp[i, C.HYST_K] > 0.0:
                visco = visco + hysteresis_feedforward(hs[i], xr[t, i], cp[i, C.HYST_K], cp[i, C.HYST_Y])
            if coupled[i]:
                visco = visco - coupling_feedforward(cq[i, 0], cq[i, 1], cq[i, 2], cq[i, 3], cq[i, 4], xm, ulast)
            u2, delta = eerlsmc_u_squared(cp[i], xe[i], v, visco, xr[t, i], vr[t, i], ar[t, i])
            ui, clamped = clamped_voltage(u2, cp[i, C.U_MAX])
            sat[i] += clamped
            ucmd[i] = ui
            u[i] = min(max(ui, 0.0), limits[i])
            d_out[t, i] = delta
            x_out[t, i] = xm[i]
        drive(u, rp, amp)
        plant_advance(state, amp, scal, k, eta, kappa, h, nsub, w)
        for i in range(na):
            u_out[t, i] = amp[i]
        sense(state[:, 0].copy(), rp, beta_s, filt, noise[t + 1], xm, inr)
        for i in range(na):
            if not inr[i] or not math.isfinite(xm[i]):
                return x_out, u_out, d_out, sat, t + 1
    return x_out, u_out, d_out, sat, n
