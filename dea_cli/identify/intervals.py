"""What the records determine of an identified eq. (4) model, and how well (95 % intervals).

At the refined point the Jacobian of the normalized residuals, in theta (the log of a log-bounded parameter, the
value of the others), is scaled per parameter to a natural unit: one e-fold for a log parameter; its value, or
1 % of its bound range when that is larger, for the others. Its singular value decomposition gives the variance
``s^2 / sigma_i^2`` along each direction ``v_i`` (``s^2``: the residual variance). A direction along which the
95 % interval reaches one natural unit is not determined by the data, and a parameter is determined only when its
own 95 % half-width (the variance the directions give it) stays below one unit: a log parameter known within a
factor e either way, another within its value. Along a direction among the units' k and tau the half-width is at
most as far as the bounds let the direction go (the box is all a slow unit's k4 is known by). A parameter on or
within 1 % of a bound is never reported as determined (the linearization assumes an interior optimum); it is
flagged.

For the parameters the data leave open, the combinations in the paper's terms that *are* determined are found in
a short catalogue: ``eta0 + eta_i`` (a unit too fast for the records acts as a damper, ``eta_i = k_i tau_i``),
``eta_i`` alone, ``k_i + k_j`` (two units with near-equal relaxation times act as one), ``p + k_i`` (a unit too
slow to relax acts as a spring). Each has its interval from the same covariance (delta method).

The residual variance includes model error, so on an actuator that is not eq. (4) the intervals describe the
fit, not the truth.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from .fitting import Fit, ParameterSpace, Record, _jacobian, residuals

__all__ = ["Combination", "Uncertainty", "combinations", "polish", "uncertainty"]

Z95 = 1.959964
DETERMINED_WIDTH = 1.0
"""A 95 % half-width of at most one natural unit (a factor e for a log parameter): determined."""
INFORMATIVE_SHARE = 0.3
"""A combination says something its determined parts do not when its open parts carry this share of its gradient."""
NEAR_BOUND = 0.01
"""Within this fraction of its (theta) bound range of a bound: flagged, not reported as determined."""


@dataclass(frozen=True)
class Combination:
    """A combination of parameters the records determine though some of its parts are not (e.g. eta0 + eta1)."""

    name: str
    parts: tuple[str, ...]
    value: float
    low95: float
    high95: float


@dataclass(frozen=True)
class Uncertainty:
    """Per free parameter: value, 95 % interval (NaN where not determined), whether the records determine it,
    whether it sits on or near a bound; the directions they leave open; the determined combinations."""

    names: tuple[str, ...]
    value: np.ndarray
    low95: np.ndarray
    high95: np.ndarray
    determined: np.ndarray
    at_bound: np.ndarray  # on a bound (within 1e-6 of its range)
    near_bound: np.ndarray  # within NEAR_BOUND of its range
    rel_se: np.ndarray  # standard error in natural units (relative for log parameters)
    effect_m: np.ndarray  # largest change of x, m, from a 10 % change of the parameter
    open_directions: list[dict[str, float]] = field(default_factory=list)  # per open direction: name -> loading
    combinations: list[Combination] = field(default_factory=list)
    method: str = "linearized"  # or "bootstrap (basic, 20 replicates)"
    seconds: float = 0.0  # what the intervals cost beyond the linearization
    samples: np.ndarray | None = None  # the bootstrap's replicate values (replicates, free), if any

    @property
    def not_determined(self) -> list[str]:
        return [n for n, d in zip(self.names, self.determined) if not d]


def _natural_scale(space: ParameterSpace, values: np.ndarray) -> np.ndarray:
    return np.where(space.log, 1.0, np.maximum(np.abs(values), 0.01 * (space.upper - space.lower)))


def _scaled_svd(
    space: ParameterSpace, v: np.ndarray, J: np.ndarray, r: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The natural scale of each parameter at ``v``, the SVD ``u, sv, vt`` of the Jacobian in natural units, and
    the 95 % half-width along each of its directions (one natural unit or more: not determined)."""
    scale = _natural_scale(space, v)
    u, sv, vt = np.linalg.svd(J * scale, full_matrices=False)
    s = np.sqrt(float(r @ r) / max(len(r) - J.shape[1], 1))
    floor = sv[0] * 1e-14 if sv.size and sv[0] > 0 else 1e-300
    return scale, u, sv, vt, Z95 * s / np.maximum(sv, floor)


UNIT_SHARE = 0.9
"""A direction with at least this much of its squared loading on the units' k and tau lies among the units."""


def _extent(
    th: np.ndarray, lo: np.ndarray, hi: np.ndarray, vt: np.ndarray, scale: np.ndarray, units: np.ndarray
) -> np.ndarray:
    """How far (natural units) each direction (rows of ``vt``, natural units) can go from ``th`` on its longer
    side before a parameter with a tenth or more of its largest loading leaves the bounds, for the directions that
    lie among the units (``units``: a mask of the k and tau parameters, ``UNIT_SHARE``); infinite for the
    others. The units' parameters are log-scaled and a unit too slow or too fast for the records, or two units
    with one relaxation time, leaves a straight valley in them; the others' valleys curve (eta0 against a fast
    unit's damping), and a straight line says nothing of how far they reach."""
    d = np.where(np.abs(vt) >= 0.1 * np.max(np.abs(vt), axis=1, keepdims=True), vt * scale, 0.0)  # theta per unit
    with np.errstate(divide="ignore", invalid="ignore"):
        up = np.where(d > 0, (hi - th) / d, np.where(d < 0, (lo - th) / d, np.inf))
        down = np.where(d < 0, (hi - th) / -d, np.where(d > 0, (th - lo) / d, np.inf))
    among = np.sum(vt[:, units] ** 2, axis=1) >= UNIT_SHARE
    return np.where(among, np.maximum(np.min(up, axis=1), np.min(down, axis=1)), np.inf)


def uncertainty(space: ParameterSpace, experiments: Sequence[Record], fit: Fit) -> Uncertainty:
    """The uncertainty of ``fit`` (refined on ``experiments``) by the scaled Jacobian's singular values, the
    half-width along a direction among the units at most as far as the bounds let it go (``_extent``): a slow
    unit's k4, open, moves p beside it only by its small share of k4's range (linearized, by thousands of e-folds).
    Measured on the twin (bench/bench_intervals.py): with every direction so capped, the conical DEA's coverage
    fell from 87 to 63 % (c and the fast unit, whose spread is that of the curved eta0 valley)."""
    J = fit.jacobian
    v = np.asarray(fit.free_values, dtype=float)
    scale, _, _, vt, hw_dir = _scaled_svd(space, v, J, fit.residual)
    th = space.to_theta(v)
    tlo, thi = space.theta_bounds
    units = np.array([n.startswith(("k", "tau")) for n in space.free])
    var_dir = (np.minimum(hw_dir, _extent(th, tlo, thi, vt, scale, units)) / Z95) ** 2
    cov_n = (vt.T * var_dir) @ vt  # covariance in natural units
    hw = Z95 * np.sqrt(np.maximum(np.diag(cov_n), 0.0))
    span = thi - tlo
    at_bound = (np.abs(th - tlo) < 1e-6 * span) | (np.abs(th - thi) < 1e-6 * span)
    near = (np.abs(th - tlo) < NEAR_BOUND * span) | (np.abs(th - thi) < NEAR_BOUND * span)
    det = (hw <= DETERMINED_WIDTH) & ~near
    half = hw * scale  # in theta
    lo = np.where(det, space.from_theta(th - half), np.nan)
    hi = np.where(det, space.from_theta(th + half), np.nan)
    open_dirs = [
        {n: float(x) for n, x in zip(space.free, vt[i]) if abs(x) > 0.3}
        for i in np.flatnonzero(hw_dir > DETERMINED_WIDTH)
    ]
    scale_x = np.concatenate([np.full(len(ex.x), ex.span * np.sqrt(len(ex.x))) for ex in experiments])
    dtheta = np.where(space.log, np.log(1.1), 0.1 * np.abs(v))
    effect = np.max(np.abs(J * scale_x[:, None]), axis=0) * dtheta
    cov_theta = cov_n * np.outer(scale, scale)
    combos = _informative(_determined_combinations(space, v, cov_theta), space, det, scale)
    return Uncertainty(space.free, v, lo, hi, det, at_bound, near, hw / Z95, effect, open_dirs, combos)


def _determined_step(space: ParameterSpace, th: np.ndarray, J: np.ndarray, r: np.ndarray) -> np.ndarray:
    """The Gauss-Newton step restricted to the directions the records determine (truncated SVD, natural units)."""
    scale, u, sv, vt, hw_dir = _scaled_svd(space, space.from_theta(th), J, r)
    keep = (sv > 0) & (hw_dir <= DETERMINED_WIDTH)
    return -(vt[keep].T @ ((u[:, keep].T @ r) / sv[keep])) * scale


def polish(space: ParameterSpace, experiments: Sequence[Record], fit: Fit, steps: int = 3) -> Fit:
    """``fit`` with at most ``steps`` Gauss-Newton steps in the directions the records determine: a trust-region
    refinement crawls along the valleys of the directions they do not, and stops before what they do determine
    has converged (an interval around such a point misses the truth); these steps converge it and leave the
    rest where it was. Each step is kept only if it lowers the loss; the Jacobian returned is at the point."""
    lo, hi = space.theta_bounds
    th, J, r, nfev = space.to_theta(fit.free_values), fit.jacobian, fit.residual, fit.nfev
    for _ in range(steps):
        trial = np.clip(th + _determined_step(space, th, J, r), lo, hi)
        with np.errstate(over="ignore", invalid="ignore"):
            rt = residuals(space, experiments, space.from_theta(trial)[None])[0]
        nfev += 1
        if not (np.all(np.isfinite(rt)) and rt @ rt < r @ r):
            break
        th, r = trial, rt
        J = _jacobian(space, experiments, th)
        nfev += len(th)
    return Fit(space.from_theta(th), fit.loss_start, float(r @ r), J, r, nfev)


def _informative(
    combos: list[tuple[Combination, np.ndarray]], space: ParameterSpace, det: np.ndarray, scale: np.ndarray
) -> list[Combination]:
    """The combinations that say something the parameters do not: at least one part not determined, carrying
    at least 30 % of the combination's sensitivity (its gradient in natural units); the tightest one per set of
    such parts."""
    open_ = ~np.asarray(det, dtype=bool)
    out: dict[frozenset[str], Combination] = {}
    for c, grad in combos:  # tightest first
        g = grad * scale
        und = frozenset(n for n, o, gi in zip(space.free, open_, g) if o and gi != 0.0)
        if not und or und in out:
            continue
        if np.linalg.norm(g[open_]) >= INFORMATIVE_SHARE * np.linalg.norm(g):
            out[und] = c
    return list(out.values())


def _derivative(space: ParameterSpace, th: np.ndarray, f: Callable[[dict[str, float]], float], j: int) -> float:
    """d f / d theta_j by central differences (f is a sum of products of parameters)."""
    h = 1e-6 * max(1.0, abs(th[j]))
    up, dn = th.copy(), th.copy()
    up[j] += h
    dn[j] -= h
    return (f(space.values(space.from_theta(up))) - f(space.values(space.from_theta(dn)))) / (2 * h)


def _catalogue(space: ParameterSpace) -> list[tuple[str, tuple[str, ...], Callable[[dict[str, float]], float]]]:
    """The combinations in the paper's terms that a set of records may determine when their parts are not."""
    free = set(space.free)
    units = range(1, space.n_units + 1)
    out: list[tuple[str, tuple[str, ...], Callable[[dict[str, float]], float]]] = []
    for i in units:
        k, t = f"k{i}", f"tau{i}"
        out.append((f"eta{i}", (k, t), _sum_of_products((k, t))))
        out.append((f"eta0 + eta{i}", ("eta0", k, t), _sum_of_products(("eta0",), (k, t))))
        out.append((f"p + k{i}", ("p", k), _sum_of_products(("p",), (k,))))
        for j in units:
            if j > i:
                out.append((f"k{i} + k{j}", (k, f"k{j}"), _sum_of_products((k,), (f"k{j}",))))
    return [c for c in out if set(c[1]) & free]


def _sum_of_products(*terms: tuple[str, ...]) -> Callable[[dict[str, float]], float]:
    """The sum of the products of the parameters each term names: ``(("eta0",), ("k1", "tau1"))`` is
    eta0 + k1 tau1."""
    return lambda d: sum(math.prod(d[n] for n in term) for term in terms)


def combinations(space: ParameterSpace, values: np.ndarray, cov_theta: np.ndarray) -> list[Combination]:
    """Every catalogue combination the covariance determines (95 % half-width within a factor e), with its
    interval; the tightest first."""
    return [c for c, _ in _determined_combinations(space, values, cov_theta)]


def _determined_combinations(
    space: ParameterSpace, values: np.ndarray, cov_theta: np.ndarray
) -> list[tuple[Combination, np.ndarray]]:
    """``combinations``, each with its gradient in theta."""
    d0 = space.values(values)
    th = space.to_theta(values)
    found = []
    for name, parts, f in _catalogue(space):
        f0 = f(d0)
        if not f0 > 0:
            continue
        grad = np.array([_derivative(space, th, f, j) if n in parts else 0.0 for j, n in enumerate(space.free)])
        sd = float(np.sqrt(max(grad @ cov_theta @ grad, 0.0))) / f0  # relative: on a log scale
        if Z95 * sd <= DETERMINED_WIDTH:
            c = Combination(name, parts, f0, f0 * np.exp(-Z95 * sd), f0 * np.exp(Z95 * sd))
            found.append((sd, c, grad))
    return [(c, g) for _, c, g in sorted(found, key=lambda x: x[0])]
