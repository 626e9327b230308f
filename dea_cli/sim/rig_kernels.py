"""Compiled kernels of the simulated rig (numba): DAC, high-voltage amplifier and laser sensor, per sample.

The rig is a parameter vector whose slots are named by ``RigSlot`` (built by
``dea_cli.backends.sim.rig_params``); the compiled closed loop of ``dea_cli.sim.fastloop`` runs the
same kernels as the simulated rig, so the two agree sample for sample.
"""

from __future__ import annotations

import math
from enum import IntEnum

import numba
import numpy as np

from .plant_kernels import plant_advance

__all__ = ["RigSlot", "drive", "play_open_loop", "quantize", "sense"]


class RigSlot(IntEnum):
    """Slots of the rig parameter vector."""

    DAC_LO = 0  # lowest DAC output, V
    DAC_LSB = 1  # DAC step, V
    DAC_NMAX = 2  # highest DAC code
    GAIN_KV_PER_V = 3  # amplifier gain, kV per V
    AMP_ALPHA = 4  # first-order amplifier lag per sample, 1 - exp(-2 pi f_c Ts)
    AMP_MAX_STEP = 5  # slew-rate limit per sample, kV
    AMP_LIMIT = 6  # amplifier output limit, kV
    RANGE_LO = 7  # sensor range, m
    RANGE_HI = 8
    ANALOG_LO = 9  # sensor analog output for the range, V
    ANALOG_HI = 10
    ADC_LO = 11  # lowest ADC input, V
    ADC_LSB = 12  # ADC step, V
    ADC_NMAX = 13  # highest ADC code


R = RigSlot


@numba.njit(cache=True)
def quantize(v, lo, lsb, nmax, toward_zero):  # pragma: no cover - compiled
    """The converter level for ``v``: the nearest code (or toward zero), clamped to ``[0, nmax]``."""
    steps = (v - lo) / lsb
    if toward_zero:
        steps = math.floor(steps + 1e-9) if v >= 0 else math.ceil(steps - 1e-9)
    code = min(max(np.round(steps), 0.0), nmax)
    return lo + code * lsb


@numba.njit(cache=True)
def drive(u_kv, rp, amp_out):  # pragma: no cover - compiled
    """DAC (toward zero) and amplifier (gain, first-order lag, slew limit, clamp) for one sample, in place."""
    for i in range(u_kv.shape[0]):
        g = rp[R.GAIN_KV_PER_V]
        v = quantize(u_kv[i] / g, rp[R.DAC_LO], rp[R.DAC_LSB], rp[R.DAC_NMAX], True)
        d = min(max(rp[R.AMP_ALPHA] * (v * g - amp_out[i]), -rp[R.AMP_MAX_STEP]), rp[R.AMP_MAX_STEP])
        amp_out[i] = min(max(amp_out[i] + d, -rp[R.AMP_LIMIT]), rp[R.AMP_LIMIT])


@numba.njit(cache=True)
def sense(x_true, rp, beta, filtered, noise, x_out, in_range):  # pragma: no cover - compiled
    """Laser sensor for one sample: lag, noise, range flag, analog scaling, ADC; in place."""
    lo, hi, alo, ahi = rp[R.RANGE_LO], rp[R.RANGE_HI], rp[R.ANALOG_LO], rp[R.ANALOG_HI]
    for i in range(x_true.shape[0]):
        filtered[i] += beta[i] * (x_true[i] - filtered[i])
        x = filtered[i] + noise[i]
        in_range[i] = lo <= x <= hi
        volts = alo + (x - lo) * (ahi - alo) / (hi - lo)
        volts = quantize(min(max(volts, alo), ahi), rp[R.ADC_LO], rp[R.ADC_LSB], rp[R.ADC_NMAX], False)
        x_out[i] = lo + (volts - alo) * (hi - lo) / (ahi - alo)


@numba.njit(cache=True)
def play_open_loop(
    u_cmd, rp, beta, filtered, amp, state, scal, k, eta, kappa, h, nsub, w, noise, x_out, u_out, in_range, xt, vt, zt
):  # pragma: no cover - compiled
    """A block of commands (samples, axes) through DAC, amplifier, plant and sensor, as per-sample steps would
    play it; per row the reading at the end of the sample into the ``*_out``/true-state arrays. Returns the
    rows played: all of them, or up to and including the first reading out of range or not finite."""
    n, na = u_cmd.shape
    nz = k.shape[1]
    xm = np.zeros(na)
    inr = np.zeros(na, dtype=np.bool_)
    for t in range(n):
        drive(u_cmd[t], rp, amp)
        plant_advance(state, amp, scal, k, eta, kappa, h, nsub, w)
        sense(state[:, 0].copy(), rp, beta, filtered, noise[t], xm, inr)
        ok = True
        for i in range(na):
            x_out[t, i] = xm[i]
            u_out[t, i] = amp[i]
            in_range[t, i] = inr[i]
            xt[t, i] = state[i, 0]
            vt[t, i] = state[i, 1]
            for j in range(nz):
                zt[t, i, j] = state[i, 2 + j]
            ok = ok and inr[i] and math.isfinite(xm[i])
        if not ok:
            return t + 1
    return n
