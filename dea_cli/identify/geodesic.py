"""Levenberg-Marquardt with geodesic acceleration, within box bounds: the last stage of identification's refinement.

A sloppy model's loss has long, narrow, curved valleys (a unit faster than the sampling trading its damping
against eta0 along eta0 + k_i tau_i = const and k_i tau_i^2 = const, curved on the log scale). A trust-region
method (scipy's trf) steps along them by a small fraction per iteration: on the twin of the DEA-MES it stopped
99 noise variances of chi^2 above the optimum that a refinement started at the truth reaches, with every
parameter of that valley's intervals missing the truth. The second-order correction of Transtrum & Sethna
(arXiv:1201.5885, the ``lmaccel`` method of GSL's ``gsl_multifit_nlinear``, not offered by scipy) bends each step
along the valley: from that point it reaches the optimum in 60 iterations, where trf closes about a third of the
remaining gap per 40 evaluations and the same iteration without the correction 32 % of it in 60.

Everything is in the coordinates the caller gives (identification's theta); ``residuals`` takes a batch of
points (sets, n) and returns (sets, M), so a Jacobian is one batched call.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["GeodesicResult", "geodesic_lm"]

ACCELERATION_LIMIT = 0.75
"""A step is taken only if the acceleration's share ``2 |a| / |v|`` (scaled) is at most this (Transtrum's alpha)."""
DIRECTIONAL_STEP = 0.1
"""The step along the velocity of the finite difference for the residuals' second directional derivative."""
EDGE = 1e-10
"""Points are kept this fraction of the bound range inside the bounds (a bound may be degenerate, e.g. k = 0)."""
STALL_STEPS = 5
"""The iteration also stops when this many accepted steps together lowered the loss by less than ``chi2_tol``
noise variances: it creeps along a valley the data cannot resolve (on the conical twin it went on for 40 more
Jacobians, 1.5 s, after its loss had settled within a third of a noise variance, moving only what the records do
not determine), while the model still promises more than ``chi2_tol`` for its undamped step."""
LAMBDA_UP, LAMBDA_DOWN = 2.0, 3.0
"""The damping multiplied on a rejected step, divided on an accepted one ("delayed gratification")."""


@dataclass(frozen=True)
class GeodesicResult:
    """Where the iteration ended: the point, its residuals and Jacobian, the loss r.r (and at the start),
    evaluations, iterations."""

    x: np.ndarray
    fun: np.ndarray
    jac: np.ndarray
    loss: float
    loss_start: float
    nfev: int
    iterations: int
    converged: bool


def _velocity(
    M: np.ndarray, g: np.ndarray, x: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The damped Gauss-Newton step ``-M^-1 g``, re-solved with every coordinate that sits on a bound and would
    be pushed across it held fixed (the active set), and the mask of the coordinates that move. A step that
    crosses a bound from inside is cut back to it by the caller."""
    span = hi - lo
    at_lo, at_hi = x <= lo + 2 * EDGE * span, x >= hi - 2 * EDGE * span
    free = np.ones(len(x), dtype=bool)
    v = np.zeros(len(x))
    while free.any():
        v[:] = 0.0
        v[free] = -np.linalg.solve(M[np.ix_(free, free)], g[free])
        out = free & ((at_lo & (v < 0)) | (at_hi & (v > 0)))
        if not out.any():
            break
        free &= ~out
    return v, free


def _promised(A: np.ndarray, g: np.ndarray, x: np.ndarray, lo: np.ndarray, hi: np.ndarray, scale: np.ndarray) -> float:
    """The decrease of the loss the Gauss-Newton model promises for its (barely damped) step within the bounds."""
    v, _ = _velocity(A + 1e-10 * np.diag(scale), g, x, lo, hi)
    return float(-(2.0 * g @ v + v @ A @ v))


def _acceleration(
    residuals: Callable[[np.ndarray], np.ndarray],
    r: np.ndarray,
    J: np.ndarray,
    M: np.ndarray,
    x: np.ndarray,
    v: np.ndarray,
    free: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
) -> np.ndarray:
    """The geodesic acceleration of the step ``v`` (zero in the coordinates held on a bound): the residuals'
    second directional derivative along ``v`` by a finite difference of ``DIRECTIONAL_STEP``, solved with ``M``."""
    h = DIRECTIONAL_STEP
    d = np.clip(x + h * v, lo, hi) - x
    rvv = (2.0 / h**2) * (residuals((x + d)[None])[0] - r - J @ d)
    a = np.zeros(len(x))
    a[free] = -np.linalg.solve(M[np.ix_(free, free)], (J.T @ rvv)[free])
    return a


def _stalled(accepted_losses: list[float], tol: float) -> bool:
    """Whether the last ``STALL_STEPS`` accepted steps together lowered the loss by less than ``tol``."""
    return len(accepted_losses) > STALL_STEPS and accepted_losses[-STALL_STEPS - 1] - accepted_losses[-1] < tol


def geodesic_lm(
    residuals: Callable[[np.ndarray], np.ndarray],
    jacobian: Callable[[np.ndarray], np.ndarray],
    x0: np.ndarray,
    bounds: tuple[np.ndarray, np.ndarray],
    *,
    max_nfev: int = 1000,
    chi2_tol: float = 0.1,
) -> GeodesicResult:
    """Minimize ``|r(x)|^2`` from ``x0`` within ``bounds``. It stops when the undamped Gauss-Newton step (within
    the bounds) promises less than ``chi2_tol`` noise variances of loss (the variance estimated as
    ``loss / (M - n)``: a change the data cannot tell from noise), when the last ``STALL_STEPS`` steps together
    lowered it by less than that, when no step lowers it, or after ``max_nfev`` evaluations (a Jacobian counts
    n + 1)."""
    outer_lo, outer_hi = (np.asarray(b, dtype=float) for b in bounds)
    lo, hi = outer_lo + EDGE * (outer_hi - outer_lo), outer_hi - EDGE * (outer_hi - outer_lo)
    x = np.clip(np.asarray(x0, dtype=float), lo, hi)
    r = residuals(x[None])[0]
    loss = loss_start = float(r @ r)
    J = jacobian(x)
    n, it = len(x), 0
    nfev, dof = 1 + (n + 1), max(len(r) - n, 1)
    scale = np.full(n, 1e-300)  # Marquardt's: the largest diag(J^T J) so far
    lam, converged = 1e-3, False
    accepted_losses = [loss]
    while nfev < max_nfev:
        A, g = J.T @ J, J.T @ r
        scale = np.maximum(scale, np.diag(A))
        tol = chi2_tol * loss / dof
        if _stalled(accepted_losses, tol) or _promised(A, g, x, lo, hi, scale) < tol:
            converged = True
            break
        it += 1
        accepted = False
        while lam < 1e12 and nfev < max_nfev:
            M = A + lam * np.diag(scale)
            v, free = _velocity(M, g, x, lo, hi)
            if not free.any():
                break
            a = _acceleration(residuals, r, J, M, x, v, free, lo, hi)
            trial = np.clip(x + v + 0.5 * a, lo, hi)
            rt = residuals(trial[None])[0]
            nfev += 2
            lt = float(rt @ rt)
            sv = np.sqrt(scale)
            ratio = 2.0 * np.linalg.norm(a * sv) / max(float(np.linalg.norm(v * sv)), 1e-300)
            if np.isfinite(lt) and lt < loss and ratio <= ACCELERATION_LIMIT:
                x, r, loss, accepted = trial, rt, lt, True
                lam /= LAMBDA_DOWN
                break
            lam *= LAMBDA_UP
        if not accepted:
            converged = nfev < max_nfev  # else no step lowers the loss: a minimum (or a corner of the bounds)
            break
        accepted_losses.append(loss)
        J = jacobian(x)
        nfev += n + 1
    return GeodesicResult(x, r, J, loss, loss_start, nfev, it, converged)
