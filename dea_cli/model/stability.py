"""The electromechanical instability (pull-in) of eq. (4): the voltage at which the static equilibrium reached
from rest stops being stable.

At rest (x' = 0, every Maxwell unit relaxed: z_i = 0) eq. (4) leaves the net static force

    F(x, U) = U^2 g(x) - s(x),   g(x) = a x^2 + b x + c,   s(x) = p x + q x^2 + cubic x^3 + h(x)

with the terms beyond eq. (4) as they act at rest: the cubic spring in full; a second mode none (its mass rests
where x is, so its spring k2 (x - y2) carries nothing); the Bouc-Wen hysteresis on its first loading curve from
rest, h(x) = sgn(x) stiffness yield (1 - exp(-|x| / yield)) (what a slow rise from x = 0, h = 0 gives; after a
reversal the hysteretic force sits elsewhere within +- stiffness yield). The rheological units add stiffness only
while they are loaded fast, so the static pull-in is the lowest: a held voltage reaches it.

Along the branch from x = 0, U^2 = s(x) / g(x); it is stable while dF/dx = U^2 g' - s' < 0, i.e. while s / g
rises. Pull-in is the first maximum of s / g (a fold: the equilibrium jumps away), or, when s / g rises towards a
finite limit as |x| grows, that limit (above it no equilibrium exists). Pure numpy/scipy: no files, no configs.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from .parameters import ModelParameters

__all__ = ["PullIn", "pull_in"]

_PER_DECADE = 64  # points per decade of the scan for the first maximum of s / g
_SPAN = 1e6  # the scan reaches this far below the smallest and above the largest length scale of the model
_SMALLEST, _LARGEST = 1e-15, 1e15  # and no further than these, m


@dataclass(frozen=True)
class PullIn:
    """Pull-in of eq. (4)'s static branch from rest: the voltage, the displacement there and the voltage limit
    it is compared with."""

    voltage_kv: float
    """Lowest U at which the branch from x = 0 loses stability, kV; inf when it never does."""
    displacement_m: float
    """x at pull-in, m (+-inf when the equilibrium runs away as U nears it; nan when there is no pull-in)."""
    limit_kv: float
    """The voltage compared with (a channel's limit, or a record's peak), kV; nan: none."""

    @property
    def margin(self) -> float:
        """(U_pull - U_lim) / U_lim: the fraction by which the pull-in voltage lies above the limit (inf: no pull-in;
        nan: no limit)."""
        if math.isnan(self.limit_kv):
            return math.nan
        if math.isinf(self.voltage_kv):
            return math.inf
        return (self.voltage_kv - self.limit_kv) / self.limit_kv

    @property
    def exists(self) -> bool:
        """Whether the branch loses stability at any voltage."""
        return math.isfinite(self.voltage_kv)


def pull_in(params: ModelParameters, limit_kv: float = math.nan) -> PullIn:
    """The pull-in voltage of eq. (4)'s static branch from x = 0 (the first maximum of s(x) / g(x)), followed in
    the direction the actuation c pushes, with its margin over ``limit_kv`` (kV; nan: no margin)."""
    if not (limit_kv > 0 or math.isnan(limit_kv)):
        raise ValueError(f"the voltage limit must be positive, got {limit_kv}")
    p, q, cubic, a, b, c = (float(v) for v in (params.p, params.q, params.cubic, params.a, params.b, params.c))
    kh, yld = params.hysteresis if params.hysteresis else (0.0, 1.0)
    if c == 0.0 and not b > 0:  # no force at rest and none growing with x: x = 0 holds at any voltage
        return PullIn(math.inf, math.nan, limit_kv)
    d = 1.0 if c > 0 or (c == 0.0 and b > 0) else -1.0  # the direction the actuation pushes
    # along y = d x >= 0: the spring's force and the actuation per U^2, both in the direction of the push
    s_coef, g_coef = np.array([cubic, d * q, p, 0.0]), np.array([d * a, b, abs(c)])
    ds_coef, dg_coef = np.polyder(s_coef), np.polyder(g_coef)

    def s(y: np.ndarray) -> np.ndarray:
        return np.polyval(s_coef, y) + kh * yld * -np.expm1(-y / yld)

    def ds(y: np.ndarray) -> np.ndarray:
        return np.polyval(ds_coef, y) + kh * np.exp(-y / yld)

    def rising(y: np.ndarray) -> np.ndarray:  # s' g - s g': the sign of d(s/g)/dy
        return ds(y) * np.polyval(g_coef, y) - s(y) * np.polyval(dg_coef, y)

    end = _first_positive_root(g_coef)  # where the actuation stops pushing (inf: it never does)
    y = _scan((cubic, q, p, a, b, c), yld if kh else 0.0, end)
    with np.errstate(over="ignore", invalid="ignore"):
        r = rising(y)
    down = np.flatnonzero(r <= 0)
    if down.size:
        j = int(down[0])
        y_pull = float(y[0]) if j == 0 else _root(rising, float(y[j - 1]), float(y[j]))
        u2 = float(s(np.array(y_pull)) / np.polyval(g_coef, y_pull))
        if j == 0 and c == 0.0:  # the branch x = 0 itself: stable up to U^2 = s'(0) / g'(0)
            y_pull, u2 = 0.0, float(ds(np.array(0.0)) / b)
        return PullIn(math.sqrt(max(u2, 0.0)), d * y_pull, limit_kv)
    if math.isfinite(end):  # s / g rises to infinity where the actuation ends: stable at any voltage
        return PullIn(math.inf, math.nan, limit_kv)
    top = _limit_at_infinity(s_coef, g_coef)
    if math.isinf(top):
        return PullIn(math.inf, math.nan, limit_kv)
    return PullIn(math.sqrt(top), d * math.inf, limit_kv)  # rises to a ceiling: no equilibrium above it


def _first_positive_root(coef: np.ndarray) -> float:
    """The smallest positive real root of a polynomial (highest power first), inf when it has none."""
    trimmed = np.trim_zeros(coef, "f")
    if len(trimmed) < 2:
        return math.inf
    roots = np.roots(trimmed)
    real = roots[(np.abs(roots.imag) <= 1e-12 * np.abs(roots)) & (roots.real > 0)].real
    return float(real.min()) if real.size else math.inf


def _scan(coefficients: tuple[float, ...], yield_m: float, end: float) -> np.ndarray:
    """Displacements (> 0, below ``end``) to look for the first maximum of s / g on: geometric over the model's
    length scales (c/b, sqrt(c/a), p/q, sqrt(p/cubic), the hysteresis's yield), dense towards ``end``."""
    cubic, q, p, a, b, c = (abs(v) for v in coefficients)
    ratios = [c / b if b else 0.0, math.sqrt(c / a) if a else 0.0, p / q if q else 0.0]
    ratios += [math.sqrt(p / cubic) if cubic else 0.0, yield_m, end if math.isfinite(end) else 0.0]
    scales = [v for v in ratios if 0 < v < math.inf] or [1.0]
    lo, hi = max(min(scales) / _SPAN, _SMALLEST), min(max(scales) * _SPAN, _LARGEST)
    if math.isfinite(end):
        hi = end * (1 - 1e-12)
    lo = min(lo, hi / 10)
    n = max(int(math.log10(hi / lo) * _PER_DECADE), 2)
    y = np.geomspace(lo, hi, n)
    if math.isfinite(end):  # the approach to where the actuation ends, on a scale of its own
        y = np.union1d(y[y < end], end * (1 - np.geomspace(0.5, 1e-12, 12 * _PER_DECADE)))
    return y


def _root(f: Callable[[np.ndarray], np.ndarray], lo: float, hi: float) -> float:
    """Where ``f`` changes sign between ``lo`` (f > 0) and ``hi`` (f <= 0), to rounding."""
    if not f(np.array(hi)) < 0:
        return hi
    return float(brentq(lambda v: float(f(np.array(v))), lo, hi, xtol=1e-300, rtol=4 * np.finfo(float).eps))


def _limit_at_infinity(s_coef: np.ndarray, g_coef: np.ndarray) -> float:
    """s / g as y grows without bound (the hysteresis saturates: it changes no degree), inf when s outgrows g."""
    s_lead, g_lead = np.trim_zeros(s_coef, "f"), np.trim_zeros(g_coef, "f")
    if len(s_lead) > len(g_lead):
        return math.inf
    if len(s_lead) < len(g_lead):
        return 0.0
    return float(s_lead[0] / g_lead[0])
