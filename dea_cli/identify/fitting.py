"""Parameter identification of eq. (4), the numerics: the records, loss eq. (33), local refinement. Pure
numpy/scipy; the parameter space is in ``.space`` (re-exported here), the uncertainty of a fit in
``.intervals``, the Bayesian search that drives it in ``dea_cli.identify``.

The model is invariant to scaling every force coefficient (m, eta0, p, q, k_i, eta_i, a, b, c) by one
factor, so one of them must be fixed; the measured moving mass m by default.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from ..model.integration import batch_coefficients, simulate_records
from .geodesic import geodesic_lm
from .space import CUBIC, DEFAULT_BOUNDS, MODE_NAMES, ParameterSpace, search_space

__all__ = [
    "CUBIC",
    "DEFAULT_BOUNDS",
    "MODE_NAMES",
    "Fit",
    "ParameterSpace",
    "Record",
    "loss",
    "refine",
    "refine_geodesic",
    "residuals",
    "search_space",
]


@dataclass(frozen=True)
class Record:
    """One record used for fitting or validation: held voltage u (kV) and measured x (m), both (N,)."""

    name: str
    u: np.ndarray
    x: np.ndarray
    Ts: float
    role: str = "fit"  # or "validation"
    kind: str = ""  # sinusoid, sweep, csv
    frequency_hz: float | None = None

    @property
    def span(self) -> float:
        return float(np.max(self.x) - np.min(self.x))


def _normalized(x_pred: np.ndarray, ex: Record) -> np.ndarray:
    return (x_pred - ex.x) / (ex.span * np.sqrt(len(ex.x)))


def predictions(space: ParameterSpace, experiments: Sequence[Record], free_batch: np.ndarray) -> list[np.ndarray]:
    """Model displacement (sets, N_j) for each experiment, every parameter set of ``free_batch`` (sets, free); each
    experiment simulated at its own Ts (one batched call per sample time)."""
    models = [space.model(v) for v in np.atleast_2d(free_batch)]
    out: list[np.ndarray] = [np.empty(0)] * len(experiments)
    for Ts in dict.fromkeys(ex.Ts for ex in experiments):
        at = [j for j, ex in enumerate(experiments) if ex.Ts == Ts]
        co = batch_coefficients(models, Ts)
        for j, x in zip(at, simulate_records(co, [experiments[j].u for j in at], models[0].n_states)):
            out[j] = x
    return out


def residuals(
    space: ParameterSpace,
    experiments: Sequence[Record],
    free_batch: np.ndarray,
    corrections: Sequence[np.ndarray] | None = None,
) -> np.ndarray:
    """Normalized output errors (sets, sum N_j): ``(x_P - x_E) / (range_j sqrt(N_j))`` of every experiment, with
    ``corrections[j]`` (N_j,) added to the model's x_P if given (see ``refine``)."""
    preds = predictions(space, experiments, free_batch)
    if corrections is not None:
        preds = [p + d for p, d in zip(preds, corrections)]
    return np.concatenate([_normalized(p, ex) for p, ex in zip(preds, experiments)], axis=1)


def loss(space: ParameterSpace, experiments: Sequence[Record], free_batch: np.ndarray) -> np.ndarray:
    """Eq. (33) normalized per experiment, one value per parameter set.

    ``J = sum_j mean_t (y_jE - y_jP)^2 / (max y_jE - min y_jE)^2``: eq. (33)'s squared output error summed
    over the experiments, each divided by its length and its squared range so that a long low-frequency
    record does not drown the short high-frequency ones. ``sqrt(J / M)`` is the RMS of e_rms / 100.
    A set whose simulation diverges gets ``inf``.
    """
    with np.errstate(over="ignore", invalid="ignore"):
        r = residuals(space, experiments, free_batch)
        out = np.sum(r * r, axis=1)
    return np.where(np.isfinite(out), out, np.inf)


@dataclass(frozen=True)
class Fit:
    """A local refinement: the free values, the loss before and after, and the final Jacobian (theta)."""

    free_values: np.ndarray
    loss_start: float
    loss: float
    jacobian: np.ndarray
    residual: np.ndarray
    nfev: int


def _jacobian(space: ParameterSpace, experiments: Sequence[Record], theta: np.ndarray) -> np.ndarray:
    """Forward differences in theta, all perturbed sets simulated in one batch (a diverging one's residuals held as
    ``_finite_residuals`` holds them: a NaN or an inf would stop the least-squares solver)."""
    h = 1e-6 * np.maximum(1.0, np.abs(theta))
    thetas = np.vstack([theta, theta + np.diag(h)])
    r = _finite_residuals(space, experiments, thetas)
    return ((r[1:] - r[0]) / h[:, None]).T


COARSE_FACTOR = 4
"""Refinements race on the records resampled 4 times coarser (250 Hz of a 1 kHz record, 25 samples per period at the
paper's highest 10 Hz; see ``coarsened``), then the best goes on with the records as they are."""
RACE_NFEV = 30
"""Evaluations each start gets before the race keeps the best."""
COARSE_FTOL = 1e-6
"""A coarse refinement stops when an iteration lowers the loss by less than this fraction (not sooner: along the
valleys of a sloppy model the loss falls slowly for a long way, e.g. a slow unit trading k_i against p)."""
FINE_NFEV = 1200
"""Most residual evaluations of the last stage (``refine_geodesic``, a Jacobian counts n + 1), on the records
themselves, from the best coarse optimum: about 70 iterations of 14 parameters."""


def coarsened(ex: Record, factor: int) -> Record:
    """``ex`` sampled ``factor`` times coarser: the voltage held over each group of samples with the same mean U^2
    (the actuation force of eq. (3) goes with U^2), x at the start of each group."""
    n = len(ex.u) // factor
    if factor <= 1 or n < 2:
        return ex
    u2 = np.asarray(ex.u[: n * factor], dtype=float).reshape(n, factor) ** 2
    x = ex.x[: n * factor : factor]
    return Record(ex.name, np.sqrt(u2.mean(axis=1)), x, ex.Ts * factor, ex.role, ex.kind, ex.frequency_hz)


def coarse_corrections(
    space: ParameterSpace, experiments: Sequence[Record], coarse: Sequence[Record], values: np.ndarray
) -> list[np.ndarray]:
    """What the model on the coarse records misses of the model on the records, at ``values``: x_P of each record at
    the coarse instants minus x_P of its coarse record (the full approximation scheme of multigrid). Added to the
    coarse predictions, it makes the coarse loss the loss itself at ``values``, and its optimum the optimum of the
    records to first order, not that of a model discretized 4 times coarser (whose discretization error is several
    times the sensor noise)."""
    fine = predictions(space, experiments, values[None])
    crude = predictions(space, coarse, values[None])
    out = []
    for f, c, ex, cx in zip(fine, crude, experiments, coarse):
        step = len(ex.x) // len(cx.x)
        out.append(f[0, : len(cx.x) * step : step] - c[0])
    return out


CORRECTION_NFEV = 30
"""A coarse refinement renews its ``coarse_corrections`` after this many evaluations."""


def refine(
    space: ParameterSpace,
    experiments: Sequence[Record],
    start: np.ndarray,
    max_nfev: int = 200,
    *,
    factor: int = 1,
    ftol: float = 1e-10,
) -> Fit:
    """Least-squares refinement (scipy trf, within the bounds, in theta) of the loss from ``start``, on the records
    sampled ``factor`` times coarser (``coarsened``) with the ``coarse_corrections``, renewed every
    ``CORRECTION_NFEV`` evaluations until a pass lowers the loss by less than ``ftol`` (the Fit's Jacobian and
    residual are the coarse ones)."""
    exps = [coarsened(ex, factor) for ex in experiments]
    lo, hi = space.theta_bounds
    th = np.clip(space.to_theta(start), lo, hi)
    loss_start, nfev = float("nan"), 0
    while True:
        corr = coarse_corrections(space, experiments, exps, space.from_theta(th)) if factor > 1 else None
        budget = min(CORRECTION_NFEV, max_nfev - nfev) if factor > 1 else max_nfev
        res, r0 = _trf(space, exps, th, corr, budget, ftol)
        loss_start = loss_start if nfev else r0
        nfev += int(res.nfev)
        th = res.x
        if factor <= 1 or nfev >= max_nfev or 2 * res.cost >= r0 * (1 - ftol):
            break
    return Fit(space.from_theta(th), loss_start, float(2 * res.cost), res.jac, res.fun, nfev)


def coarse_then_fine(
    space: ParameterSpace,
    experiments: Sequence[Record],
    start: np.ndarray,
    coarse_nfev: int,
    stage: Callable[[str], None] | None = None,
) -> Fit:
    """``refine`` on the records ``COARSE_FACTOR`` times coarser (at most ``coarse_nfev`` evaluations, none
    when 0) until an iteration gains less than ``COARSE_FTOL``, then on the records themselves by
    ``refine_geodesic`` (at most ``FINE_NFEV``; announced to ``stage``); the Fit's ``nfev`` counts both."""
    nfev = 0
    if coarse_nfev > 0:
        coarse = refine(space, experiments, start, coarse_nfev, factor=COARSE_FACTOR, ftol=COARSE_FTOL)
        start, nfev = coarse.free_values, coarse.nfev
    if stage:
        stage("refining on every sample")
    fine = refine_geodesic(space, experiments, start, FINE_NFEV)
    return Fit(fine.free_values, fine.loss_start, fine.loss, fine.jacobian, fine.residual, nfev + fine.nfev)


def refine_geodesic(space: ParameterSpace, experiments: Sequence[Record], start: np.ndarray, max_nfev: int) -> Fit:
    """Levenberg-Marquardt with geodesic acceleration (``.geodesic.geodesic_lm``) on the records from
    ``start``, within the bounds, until its Gauss-Newton step promises less than a tenth of a noise variance."""
    res = geodesic_lm(
        lambda thetas: _finite_residuals(space, experiments, thetas),
        lambda th: _jacobian(space, experiments, th),
        space.to_theta(start),
        space.theta_bounds,
        max_nfev=max_nfev,
    )
    return Fit(space.from_theta(res.x), res.loss_start, res.loss, res.jac, res.fun, res.nfev)


def _finite_residuals(
    space: ParameterSpace, exps: Sequence[Record], thetas: np.ndarray, corrections: Sequence[np.ndarray] | None = None
) -> np.ndarray:
    """``residuals`` at a batch of theta (sets, n), a diverging simulation's held within +-1e3 (refinements avoid
    it; a normalized residual of 1 is already an error of the record's range times sqrt(N), and a finite but huge
    one would overflow the Jacobian's differences)."""
    with np.errstate(over="ignore", invalid="ignore"):
        r = residuals(space, exps, space.from_theta(thetas), corrections)
    return np.clip(np.nan_to_num(r, nan=1e3, posinf=1e3, neginf=-1e3), -1e3, 1e3)


def _trf(
    space: ParameterSpace,
    exps: Sequence[Record],
    th0: np.ndarray,
    corrections: Sequence[np.ndarray] | None,
    max_nfev: int,
    ftol: float,
) -> tuple[Any, float]:
    """scipy's trf on the (corrected) residuals from ``th0``: its result and the loss at ``th0``."""

    def fun(th: np.ndarray) -> np.ndarray:
        return _finite_residuals(space, exps, th[None], corrections)[0]

    r0 = fun(th0)
    lo, hi = space.theta_bounds
    res = least_squares(
        fun,
        th0,
        jac=lambda th: _jacobian(space, exps, th),  # the corrections are constant: they leave it as it is
        bounds=(lo, hi),
        x_scale="jac",
        max_nfev=max_nfev,
        ftol=ftol,
        xtol=1e-10,
        gtol=1e-10,
    )
    return res, float(r0 @ r0)
