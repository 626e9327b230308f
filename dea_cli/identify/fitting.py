"""Parameter identification of eq. (4), the numerics: parameter space, loss eq. (33), local refinement. Pure
numpy/scipy; the uncertainty of a fit is in :mod:`.intervals`, the Bayesian search that drives it in
:mod:`dea_cli.identify`.

Parameters are searched in the paper's terms with one change: each rheological unit is given by its
stiffness ``k_i`` and relaxation time ``tau_i = eta_i / k_i`` (bounds on tau_i in separate decades keep
the units in order, which removes the permutation symmetry of the units). Positive parameters are
searched on a log scale.

The model is invariant to scaling every force coefficient (m, eta0, p, q, k_i, eta_i, a, b, c) by one
factor, so one of them must be fixed; the measured moving mass m by default.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from ..model import SCALAR_NAMES, ModelParameters
from ..model.simulate import batch_coefficients, simulate_records
from .geodesic import geodesic_lm

__all__ = [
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


MODE_NAMES = ("mode_hz", "mode_zeta", "mode_mass")
"""The second mode's parameters (a term beyond eq. (4)): frequency (Hz) and damping ratio of the mass on its spring
and damper, and that mass as a fraction of m."""


def parameter_names(n_units: int, second_mode: bool = False) -> list[str]:
    """All identifiable names: m, eta0, p, q, a, b, c, k1..kn, tau1..taun (and the second mode's)."""
    units = [*(f"k{i + 1}" for i in range(n_units)), *(f"tau{i + 1}" for i in range(n_units))]
    return [*SCALAR_NAMES, *units, *(MODE_NAMES if second_mode else ())]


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


@dataclass(frozen=True)
class ParameterSpace:
    """Free parameters with their bounds, and the fixed ones with their values."""

    n_units: int
    free: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    fixed: Mapping[str, float]
    second_mode: bool = False  # a second mechanical mode beyond eq. (4) (MODE_NAMES)

    def __post_init__(self) -> None:
        names = parameter_names(self.n_units, self.second_mode)
        missing = [n for n in names if n not in self.free and n not in self.fixed]
        if missing:
            raise ValueError(f"parameters neither free nor fixed: {missing}")
        if not np.all(self.lower < self.upper):
            raise ValueError("every lower bound must be below its upper bound")

    @property
    def log(self) -> np.ndarray:
        """Searched on a log scale: the parameters whose lower bound is positive."""
        return self.lower > 0

    def to_theta(self, values: np.ndarray) -> np.ndarray:
        v = np.asarray(values, dtype=float)
        return np.where(self.log, np.log(np.where(self.log, np.maximum(v, 1e-300), 1.0)), v)

    def from_theta(self, theta: np.ndarray) -> np.ndarray:
        t = np.asarray(theta, dtype=float)
        with np.errstate(over="ignore"):  # a wide interval's end beyond float range is +inf, which is what it means
            return np.where(self.log, np.exp(np.where(self.log, t, 0.0)), t)

    @property
    def theta_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.to_theta(self.lower), self.to_theta(self.upper)

    def values(self, free_values: np.ndarray) -> dict[str, float]:
        d = dict(self.fixed)
        d.update({n: float(v) for n, v in zip(self.free, free_values)})
        return d

    def model(self, free_values: np.ndarray) -> ModelParameters:
        d = self.values(free_values)
        n = self.n_units
        k = [d[f"k{i + 1}"] for i in range(n)]
        eta = [d[f"k{i + 1}"] * d[f"tau{i + 1}"] for i in range(n)]
        mode: tuple[float, ...] = ()
        if self.second_mode:
            m2, w = d["mode_mass"] * d["m"], 2 * np.pi * d["mode_hz"]
            mode = (m2, m2 * w * w, 2 * d["mode_zeta"] * m2 * w)
        return ModelParameters(*(d[s] for s in SCALAR_NAMES), k, eta, mode)

    def free_values_of(self, mp: ModelParameters) -> np.ndarray:
        """The free values of a model (e.g. to start a search from it)."""
        d = {s: getattr(mp, s) for s in SCALAR_NAMES}
        for i, (k, e) in enumerate(zip(mp.k, mp.eta)):
            d[f"k{i + 1}"], d[f"tau{i + 1}"] = k, e / k
        if self.second_mode and mp.second_mode:
            m2, k2, c2 = mp.second_mode
            w = np.sqrt(k2 / m2)
            d["mode_hz"], d["mode_zeta"], d["mode_mass"] = w / (2 * np.pi), c2 / (2 * m2 * w), m2 / mp.m
        return np.array([d.get(n, np.nan) for n in self.free])  # NaN: a second mode the model does not have


DEFAULT_BOUNDS: dict[str, Any] = {
    "eta0": (1e-4, 10.0),
    "p": (1.0, 1e4),
    "q": (0.0, 500.0),
    "a": (0.0, 10.0),
    "b": (0.0, 1.0),
    "c": (1e-4, 1.0),
    "k": [(1.0, 1e4), (1.0, 1e4), (0.1, 1e3), (1e-3, 100.0)],
    "tau": [(1e-4, 0.05), (5e-3, 2.0), (0.05, 50.0), (10.0, 1e6)],
}
"""The generic search bounds of the packaged configs, ``[low, high]`` (log scale where low > 0); nothing in them is
taken from Table I. Rheological units by stiffness k (N/m) and relaxation time tau = eta / k (s), in increasing
decades of tau so the units keep their order."""
FORCE_COEFFICIENTS = SCALAR_NAMES  # m x'' + eta0 x' + p x + q x^2 = U^2 (a x^2 + b x + c): all forces
"""Parameters one of which must be fixed: eq. (4) is invariant to scaling them all by one factor."""


def search_space(fixed: Mapping[str, float], bounds: Mapping[str, Any] | None = None) -> ParameterSpace:
    """The parameter space of eq. (4): every parameter not in ``fixed`` is searched within ``bounds``.

    Parameters
    ----------
    fixed : mapping
        Name -> value of the parameters held (e.g. ``{"m": 0.023}``, the measured moving mass, kg); at least
        one force coefficient (m, eta0, p, q, a, b, c, or a k_i) must be fixed.
    bounds : mapping, optional
        ``[low, high]`` per scalar name, and lists ``k`` (N/m), ``tau`` (s) with one range per rheological
        unit (their length is the number n of units); :data:`DEFAULT_BOUNDS` when None. With ``second_mode``
        (a mapping of ``frequency_hz``, ``damping_ratio``, ``mass_ratio`` ranges) a second mode is identified too.

    Returns
    -------
    ParameterSpace
        The free parameters with their bounds and the fixed ones with their values.
    """
    b = dict(DEFAULT_BOUNDS if bounds is None else bounds)
    n = len(b.get("k") or [])
    if n == 0 or len(b.get("tau") or []) != n:
        raise ValueError("bounds need lists k and tau with one [low, high] per rheological unit, of one length")
    ranges = {s: b.get(s) for s in SCALAR_NAMES}
    ranges.update({f"{name}{i + 1}": r for name in ("k", "tau") for i, r in enumerate(b[name])})
    mode = b.get("second_mode")
    if mode:
        ranges.update(zip(MODE_NAMES, (mode["frequency_hz"], mode["damping_ratio"], mode["mass_ratio"])))
    scale = {*FORCE_COEFFICIENTS, *(f"k{i + 1}" for i in range(n))}
    if not scale & set(fixed):
        raise ValueError(
            "fix one force coefficient (m, the measured moving mass, usually): eq. (4) is invariant to scaling them all"
        )
    unknown = set(fixed) - set(ranges)
    if unknown:
        raise ValueError(f"fixed {sorted(unknown)}: not parameters of eq. (4); allowed: {', '.join(ranges)}")
    free = [name for name in ranges if name not in fixed]
    missing = [name for name in free if ranges[name] is None]
    if missing:
        raise ValueError(f"no bounds for {', '.join(missing)}: give [low, high] or fix them")
    lo = np.array([ranges[name][0] for name in free], dtype=float)
    hi = np.array([ranges[name][1] for name in free], dtype=float)
    return ParameterSpace(n, tuple(free), lo, hi, {k: float(v) for k, v in fixed.items()}, bool(mode))


def _normalized(x_pred: np.ndarray, ex: Record) -> np.ndarray:
    return (x_pred - ex.x) / (ex.span * np.sqrt(len(ex.x)))


def predictions(space: ParameterSpace, experiments: Sequence[Record], free_batch: np.ndarray) -> list[np.ndarray]:
    """Model displacement (sets, N_j) for each experiment, every parameter set of ``free_batch`` (sets, free)."""
    models = [space.model(v) for v in np.atleast_2d(free_batch)]
    Ts = {ex.Ts for ex in experiments}
    if len(Ts) != 1:
        raise ValueError(f"experiments with different sample times {sorted(Ts)}")
    co = batch_coefficients(models, Ts.pop())
    return simulate_records(co, [ex.u for ex in experiments], models[0].n_states)


def residuals(
    space: ParameterSpace,
    experiments: Sequence[Record],
    free_batch: np.ndarray,
    corrections: Sequence[np.ndarray] | None = None,
) -> np.ndarray:
    """Normalized output errors (sets, sum N_j): ``(x_P - x_E) / (range_j sqrt(N_j))`` of every experiment, with
    ``corrections[j]`` (N_j,) added to the model's x_P if given (see :func:`refine`)."""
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
    """Forward differences in theta, all perturbed sets simulated in one batch."""
    h = 1e-6 * np.maximum(1.0, np.abs(theta))
    thetas = np.vstack([theta, theta + np.diag(h)])
    r = residuals(space, experiments, space.from_theta(thetas))
    return ((r[1:] - r[0]) / h[:, None]).T


COARSE_FACTOR = 4
"""Refinements race on the records resampled 4 times coarser (250 Hz of a 1 kHz record, 25 samples per period at the
paper's highest 10 Hz; see :func:`coarsened`), then the best goes on with the records as they are."""
RACE_NFEV = 30
"""Evaluations each start gets before the race keeps the best."""
COARSE_FTOL = 1e-6
"""A coarse refinement stops when an iteration lowers the loss by less than this fraction (not sooner: along the
valleys of a sloppy model the loss falls slowly for a long way, e.g. a slow unit trading k_i against p)."""
FINE_NFEV = 1200
"""Most residual evaluations of the last stage (:func:`refine_geodesic`, a Jacobian counts n + 1), on the records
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
"""A coarse refinement renews its :func:`coarse_corrections` after this many evaluations."""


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
    sampled ``factor`` times coarser (:func:`coarsened`) with the :func:`coarse_corrections`, renewed every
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
    """:func:`refine` on the records ``COARSE_FACTOR`` times coarser (at most ``coarse_nfev`` evaluations, none
    when 0) until an iteration gains less than ``COARSE_FTOL``, then on the records themselves by
    :func:`refine_geodesic` (at most ``FINE_NFEV``; announced to ``stage``); the Fit's ``nfev`` counts both."""
    nfev = 0
    if coarse_nfev > 0:
        coarse = refine(space, experiments, start, coarse_nfev, factor=COARSE_FACTOR, ftol=COARSE_FTOL)
        start, nfev = coarse.free_values, coarse.nfev
    if stage:
        stage("refining on every sample")
    fine = refine_geodesic(space, experiments, start, FINE_NFEV)
    return Fit(fine.free_values, fine.loss_start, fine.loss, fine.jacobian, fine.residual, nfev + fine.nfev)


def refine_geodesic(space: ParameterSpace, experiments: Sequence[Record], start: np.ndarray, max_nfev: int) -> Fit:
    """Levenberg-Marquardt with geodesic acceleration (:func:`.geodesic.geodesic_lm`) on the records from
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
    """:func:`residuals` at a batch of theta (sets, n), a diverging simulation's set to 1e3 (refinements avoid it)."""
    with np.errstate(over="ignore", invalid="ignore"):
        r = residuals(space, exps, space.from_theta(thetas), corrections)
    return np.where(np.isfinite(r), r, 1e3)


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
