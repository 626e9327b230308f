"""The cross-coupling of a multi-axis actuator identified from records that drive one axis and not the others:
the undriven axis's displacement is the coupling's signature (eq. (36)'s C_m, C_rms in open loop).

With the axes' models identified (each from its own records), the force of the driven axis j on an undriven axis
i is ``coupling_force`` (``dea_cli.model.kernels``): a fraction of j's actuation force, and, as a candidate, a
stiffness through j's displacement. The coupled model's prediction (``simulate_coupled``, every axis together)
is fitted to the undriven axis's record by least squares. The structure (fraction alone, or with the stiffness)
is chosen by the held-out error with the complexity penalty of the other structure candidates (``best_structure``).
Each coupling's 95 % interval is linearized at the optimum as identification's are (``dea_cli.identify.intervals``):
``s^2 (J^T J)^-1`` with the residual variance ``s^2``, so it describes the fit, not the truth, when the axes are
not their models.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from ..model import ModelParameters
from ..model.integration import simulate_coupled
from .intervals import Z95
from .structure import best_structure

__all__ = ["COUPLING_NAMES", "CouplingFit", "CouplingRecord", "coupling_matrix", "identify_coupling"]

COUPLING_NAMES = ("fraction", "stiffness")
"""The coupling's parameters, in the order of ``coupling_force``'s (fraction of the other's actuation force, the
stiffness of its displacement, N/m)."""

FRACTION_BOUNDS = (-1.0, 1.0)
"""The fraction's range (a config's ``axes[].coupling.<other>.fraction``)."""


@dataclass(frozen=True)
class CouplingRecord:
    """A record of every axis with one driven: the held voltages u (N, axes), kV, and the displacements x (N, axes),
    m (row k: measured before u[k] is applied)."""

    name: str
    u: np.ndarray
    x: np.ndarray
    Ts: float
    driven: int
    role: str = "fit"  # or "validation"


@dataclass(frozen=True)
class CouplingFit:
    """The identified coupling of axis ``source`` onto axis ``onto``: per parameter of ``names`` its value and 95 %
    interval; the RMS error of the undriven axis's prediction on the fitted and held-out records (m); the penalized
    held-out score of every structure tried."""

    onto: int
    source: int
    names: tuple[str, ...]
    values: np.ndarray
    low95: np.ndarray
    high95: np.ndarray
    fit_rms_m: float
    held_out_rms_m: float
    scores: dict[str, float]
    records: tuple[str, ...]

    @property
    def structure(self) -> str:
        return "+".join(self.names)

    def value(self, name: str) -> float:
        return float(self.values[self.names.index(name)]) if name in self.names else 0.0


def coupling_matrix(fits: Sequence[CouplingFit], n_axes: int) -> np.ndarray:
    """The coupling (axes, axes, 2) ``simulate_coupled`` and the plant take, from the fits (zeros elsewhere)."""
    out = np.zeros((n_axes, n_axes, 2))
    for f in fits:
        out[f.onto, f.source] = [f.value(n) for n in COUPLING_NAMES]
    return out


def _predict(
    models: Sequence[ModelParameters], onto: int, source: int, theta: np.ndarray, rec: CouplingRecord
) -> np.ndarray:
    kap = np.zeros((len(models), len(models), 2))
    kap[onto, source, : len(theta)] = theta
    return simulate_coupled(models, kap, rec.u, rec.Ts)[:-1, onto]


def _residuals(
    models: Sequence[ModelParameters], onto: int, source: int, theta: np.ndarray, recs: Sequence[CouplingRecord]
) -> np.ndarray:
    return np.concatenate([_predict(models, onto, source, theta, r) - r.x[:, onto] for r in recs])


def _rms(
    models: Sequence[ModelParameters], onto: int, source: int, th: np.ndarray, recs: Sequence[CouplingRecord]
) -> float:
    if not recs:
        return float("nan")
    return float(np.mean([np.sqrt(np.mean(_residuals(models, onto, source, th, [r]) ** 2)) for r in recs]))


def _fit(
    models: Sequence[ModelParameters],
    onto: int,
    source: int,
    recs: Sequence[CouplingRecord],
    stiffness_bounds: tuple[float, float] | None,
) -> tuple[np.ndarray, np.ndarray]:
    """The least-squares coupling (its fraction, and the stiffness when bounded) and its covariance."""
    lo = [FRACTION_BOUNDS[0]] + ([stiffness_bounds[0]] if stiffness_bounds else [])
    hi = [FRACTION_BOUNDS[1]] + ([stiffness_bounds[1]] if stiffness_bounds else [])
    base = _residuals(models, onto, source, np.zeros(len(lo)), recs)  # the prediction is nearly linear in theta:
    cols = []  # a linear start from unit responses, then least squares on the full model
    for j in range(len(lo)):
        e = np.zeros(len(lo))
        e[j] = 1.0 if j == 0 else max(abs(lo[j]), abs(hi[j]), 1.0) * 1e-3
        cols.append((_residuals(models, onto, source, e, recs) - base) / e[j])
    start = np.clip(np.linalg.lstsq(np.stack(cols, axis=1), -base, rcond=None)[0], lo, hi)
    sol = least_squares(
        lambda th: _residuals(models, onto, source, th, recs),
        start,
        bounds=(lo, hi),
        x_scale=[abs(v) if v else 1.0 for v in start],
        method="trf",
    )
    J = sol.jac
    dof = max(len(sol.fun) - len(lo), 1)
    s2 = float(sol.fun @ sol.fun) / dof
    cov = s2 * np.linalg.pinv(J.T @ J)
    return sol.x, cov


def identify_coupling(
    models: Sequence[ModelParameters],
    records: Sequence[CouplingRecord],
    stiffness_bounds: tuple[float, float] | None = None,
) -> list[CouplingFit]:
    """The coupling of every driven axis onto every other, from ``records`` (each drives one axis; fitted:
    ``role == "fit"``, the others held out). ``stiffness_bounds`` (N/m): also try the stiffness term, kept when the
    penalized held-out error says so (the fraction alone otherwise). A pair no fitted record drives is left out."""
    out = []
    n = len(models)
    for source in range(n):
        for onto in range(n):
            if onto == source:
                continue
            driven = [r for r in records if r.driven == source]
            fit = [r for r in driven if r.role == "fit"]
            held = [r for r in driven if r.role != "fit"]
            if not fit:
                continue
            tries: dict[str, tuple[tuple[str, ...], np.ndarray, np.ndarray]] = {}
            for bounds in (None, stiffness_bounds) if stiffness_bounds else (None,):
                names = COUPLING_NAMES[: 1 + (bounds is not None)]
                th, cov = _fit(models, onto, source, fit, bounds)
                tries["+".join(names)] = (names, th, cov)
            keys = list(tries)
            held_rms = [_rms(models, onto, source, tries[k][1], held) for k in keys]
            best, scores = (0, held_rms) if not held else best_structure(held_rms, [len(tries[k][0]) for k in keys])
            names, th, cov = tries[keys[best]]
            half = Z95 * np.sqrt(np.maximum(np.diag(cov), 0.0))
            out.append(
                CouplingFit(
                    onto,
                    source,
                    names,
                    th,
                    th - half,
                    th + half,
                    _rms(models, onto, source, th, fit),
                    held_rms[best],
                    dict(zip(keys, map(float, scores))),
                    tuple(r.name for r in fit),
                )
            )
    return out
