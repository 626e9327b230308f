"""Parametric-bootstrap intervals of an identified model (``identify.intervals: bootstrap``): the records
simulated again from the identified model with fresh sensor noise of the level the records themselves show,
each refitted from the identified point, and the 95 % interval of each parameter read off the refits'
2.5 and 97.5 percentiles. Unlike the linearized intervals they follow a curved valley of the loss; like them
they describe the basin the fit is in (a second equally good structure elsewhere stays unseen).

A parameter the linearization leaves undetermined stays so, and so does one whose bootstrap interval reaches one
natural unit (a factor e for a log parameter, its value for the others): the same rule as
:mod:`dea_cli.identify.intervals`. Cost: ``replicas`` refinements (printed as the intervals' time).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np

from .fitting import RACE_NFEV, Fit, ParameterSpace, Record, coarse_then_fine, predictions
from .intervals import DETERMINED_WIDTH, Uncertainty, _natural_scale
from .race import noise_sigma

__all__ = ["bootstrap_uncertainty"]

REFIT_NFEV = 4 * RACE_NFEV
"""Coarse evaluations per refit (it starts at the identified point, next to its own optimum)."""


def bootstrap_uncertainty(
    space: ParameterSpace,
    experiments: Sequence[Record],
    fit: Fit,
    unc: Uncertainty,
    replicas: int = 20,
    seed: int = 0,
    stage: Callable[[str], None] | None = None,
) -> Uncertainty:
    """``unc`` (the linearized uncertainty of ``fit``) with its intervals from ``replicas`` parametric-bootstrap
    refits; ``determined`` narrowed to the parameters whose bootstrap interval stays within one natural unit."""
    if replicas < 2:
        raise ValueError(f"bootstrap replicas {replicas}: allowed are 2 or more")
    rng = np.random.default_rng(seed)
    preds = predictions(space, experiments, fit.free_values)
    sigmas = [noise_sigma(r) for r in experiments]
    thetas = []
    for b in range(replicas):
        if stage:
            stage(f"bootstrap refit {b + 1} of {replicas}")
        recs = [replace(r, x=p[0] + rng.normal(0.0, s, len(r.x))) for r, p, s in zip(experiments, preds, sigmas)]
        thetas.append(space.to_theta(coarse_then_fine(space, recs, fit.free_values, REFIT_NFEV).free_values))
    th = np.array(thetas)
    tlo, thi = np.percentile(th, 2.5, axis=0), np.percentile(th, 97.5, axis=0)
    width = (thi - tlo) / 2 / _natural_scale(space, fit.free_values)  # theta of a log parameter is its log
    det = unc.determined & (width <= DETERMINED_WIDTH)
    lo = np.where(det, space.from_theta(tlo), np.nan)
    hi = np.where(det, space.from_theta(thi), np.nan)
    return replace(unc, low95=lo, high95=hi, determined=det, method=f"bootstrap ({replicas} refits)")
