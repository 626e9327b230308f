"""The critical slope of a triangle reference: the steepest slope whose tracking error stays within a bound,
found by bisection, and what limits the loop there: the voltage clamp, the amplifier's slew limit and the reaching
law's convergence time T_R of eq. (27) against the triangle's half-period.

Functions of numbers and arrays only; the closed-loop runs they judge are the workflow's
(``dea_cli.workflows.slope``). The paper restricts its triangles to 0.5, 2.0 and 3.0 mm/s and leaves the critical
slope to future work; these are the pieces of that analysis.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .controllers.sliding import EnhancedExponentialReachingLaw, SlidingModeController, reaching_time_bound

__all__ = [
    "LIMITS",
    "NO_LIMIT",
    "SHARE_FLOOR",
    "Bisection",
    "SlopeLimits",
    "bisect_slope",
    "corner_reaching_time",
    "ramp_slew",
    "reaching_times",
    "slew_fraction",
]

SHARE_FLOOR = 0.05
"""A limit is named only when it takes at least this share of the time (clamped samples, samples at the slew limit,
or the reaching after a corner per half-period); below it on all three, the loop's own error is what grows with the
slope."""

LIMITS = ("voltage saturation", "amplifier slew", "reaching time")
"""The limits a slope is judged against, in the order of ``SlopeLimits.shares``."""

NO_LIMIT = "none of the three (the loop's own error)"
"""What ``SlopeLimits.limited_by`` says when no limit takes ``SHARE_FLOOR`` of the time: the error grows with the
slope by the loop itself (its estimates' lag, the model's mismatch with the plant)."""


@dataclass(frozen=True)
class Bisection:
    """A bisection over the slope: the steepest slope tried within the bound, the gentlest tried beyond it, and every
    slope tried with its error, in the order tried."""

    critical: float  # NaN: even the gentlest slope tried is beyond the bound
    beyond: float  # NaN: even the steepest slope tried is within it
    tried: tuple[tuple[float, float], ...]

    @property
    def bracket(self) -> float:
        """How far the critical slope may lie above the one reported: beyond / critical (NaN when unbracketed)."""
        return self.beyond / self.critical if self.critical > 0 and math.isfinite(self.beyond) else math.nan


def bisect_slope(error: Callable[[float], float], bound: float, low: float, high: float, steps: int) -> Bisection:
    """The steepest slope in ``[low, high]`` whose ``error`` is at most ``bound``, by bisection on a log scale.

    ``error(slope)`` is taken to grow with the slope; a NaN error (a run cut short) counts as beyond the bound.
    ``low`` and ``high`` are tried first: when ``low`` is beyond the bound or ``high`` within it there is nothing to
    bisect. Otherwise ``steps`` geometric midpoints of the bracket follow, which ends ``(high / low)^(2^-steps)``
    wide; the critical slope reported is its lower end, a slope that was run and held.
    """
    if not 0 < low < high or not math.isfinite(high):
        raise ValueError(f"need 0 < low < high, got {low:g}, {high:g}")
    tried: list[tuple[float, float]] = []

    def within(slope: float) -> bool:
        e = float(error(slope))
        tried.append((slope, e))
        return math.isfinite(e) and e <= bound

    if not within(low):
        return Bisection(math.nan, low, tuple(tried))
    if within(high):
        return Bisection(high, math.nan, tuple(tried))
    a, b = low, high
    for _ in range(steps):
        m = math.sqrt(a * b)
        if within(m):
            a = m
        else:
            b = m
    return Bisection(a, b, tuple(tried))


def slew_fraction(u: np.ndarray, max_step_kv: float) -> float:
    """The fraction of sample-to-sample changes of the applied voltage ``u`` (kV, one axis) at the amplifier's
    slew limit, ``max_step_kv`` per sample (the limit reached to within a part in a million)."""
    du = np.abs(np.diff(np.asarray(u, dtype=float)))
    return float(np.mean(du >= max_step_kv * (1 - 1e-6))) if du.size else math.nan


def ramp_slew(u_squared: np.ndarray, a_r: np.ndarray, Ts: float, u_max_kv: float) -> float:
    """The largest slew (kV/s) of the voltage a reference demands along its ramps: ``u_squared`` the model inverse's
    U^2 (kV^2) per sample, clamped to ``[0, u_max^2]`` as a controller clamps it, its square root differenced
    between neighbouring samples where the reference's acceleration ``a_r`` is zero (a ramp, to a part in a million
    of its largest value). A triangle's corners (an acceleration of twice the slope over one sample, which no
    amplifier follows) are left out: the fraction of samples the loop spent at the slew limit measures those."""
    u = np.sqrt(np.clip(np.asarray(u_squared, dtype=float), 0.0, u_max_kv**2))
    a = np.abs(np.asarray(a_r, dtype=float))
    ramp = a <= 1e-6 * float(np.max(a, initial=0.0))
    both = ramp[1:] & ramp[:-1]
    du = np.abs(np.diff(u))[both]
    return float(np.max(du)) / Ts if du.size else math.nan


def reaching_times(delta: np.ndarray, v_r: np.ndarray, omega: float, Ts: float) -> np.ndarray:
    """After each corner of a piecewise-linear reference (where ``v_r`` takes a new sign), the time delta (one
    axis, as the loop recorded it) takes to come back within the boundary layer ``|delta| <= omega``, s: the
    reaching phase as the loop ran it (eq. (27) bounds it from above, without K1 and the clamp). A ramp on which it
    never comes back counts whole, to the next corner or the record's end."""
    d = np.abs(np.asarray(delta, dtype=float))
    sign = np.sign(np.asarray(v_r, dtype=float))
    corners = np.flatnonzero((sign[1:] != sign[:-1]) & (sign[1:] != 0)) + 1
    ends = np.append(corners[1:], len(d))
    out = []
    for c, e in zip(corners, ends):
        inside = np.flatnonzero(d[c:e] <= omega)
        out.append((inside[0] if inside.size else e - c) * Ts)
    return np.asarray(out, dtype=float)


def corner_reaching_time(ctl: SlidingModeController, slope: float) -> float:
    """T_R of eq. (27) after a triangle's corner: the reference velocity turns from +slope to -slope, so delta of
    eq. (5) jumps by ``2 xi slope``; with delta' = (xi / m) w U_R (w: the reaching law's weight in eq. (12), m / xi
    in the delta_rate form), eq. (27)'s K2 is the law's times ``xi w / m``. NaN for a law other than eq. (13)."""
    law = ctl.law
    if not isinstance(law, EnhancedExponentialReachingLaw):
        return math.nan
    return reaching_time_bound(2 * ctl.xi * slope, ctl.surface_rate_gain * law.K2, law.alpha, law.beta, law.gamma)


@dataclass(frozen=True)
class SlopeLimits:
    """What limits the loop at one slope, after the lead-in: the share of samples with U^2 clamped, the share at the
    amplifier's slew limit, the slew the ramps demand against the amplifier's, T_R of eq. (27) after a corner and
    the reaching as the loop ran it (mean over the corners, ``reaching_times``) against the half-period (each
    ramp's length)."""

    slope: float  # m/s
    clamped_fraction: float
    slew_fraction: float
    slew_demanded_kv_per_s: float
    slew_limit_kv_per_s: float
    reaching_time_s: float  # eq. (27)
    reached_s: float  # as run
    half_period_s: float

    @property
    def reaching_share(self) -> float:
        """The reaching phase as run per half-period: the share of each ramp spent coming back to the surface."""
        return self.reached_s / self.half_period_s if self.half_period_s > 0 else math.nan

    @property
    def shares(self) -> dict[str, float]:
        """Each limit of ``LIMITS`` as a share of the time the loop spent in it: clamped, at the slew limit,
        reaching (the slew the ramps demand is the model inverse's, beside them: a fast rheological unit's transient
        after a corner can ask for more than the amplifier gives without the loop spending long at its limit)."""
        return dict(zip(LIMITS, (self.clamped_fraction, self.slew_fraction, self.reaching_share)))

    @property
    def limited_by(self) -> str:
        """The limit with the largest share of the time, when it reaches ``SHARE_FLOOR``; else the loop's lag."""
        finite = {k: v for k, v in self.shares.items() if math.isfinite(v)}
        if not finite:
            return NO_LIMIT
        name = max(finite, key=lambda k: finite[k])
        return name if finite[name] >= SHARE_FLOOR else NO_LIMIT
