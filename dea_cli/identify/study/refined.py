"""What an optuna study keeps of the refinements of its workers, so that optuna-dashboard and a resumed study
show the true best: the refined point as a trial of its own (user attribute ``refined``, with its intervals),
and the best refinement of all the workers as the study's user attributes ``refined_loss``, ``refined_params``
and ``refined_intervals``."""

from __future__ import annotations

import numpy as np
import optuna

from ..fitting import Fit
from ..intervals import Uncertainty
from ..space import ParameterSpace
from ..unit_order import renumber_combination
from .identity import worker_id
from .storage import open_storage

__all__ = ["REFINED_ATTR", "WORKER_ATTR", "distributions", "record_intervals", "record_refined"]

REFINED_ATTR = "refined"
"""User attribute of a trial that holds a refinement's result, not a sample of the search."""
WORKER_ATTR = "worker"
"""User attribute of a trial: the process evaluating it, ``"MACHINE PID"`` (see ``.identity.worker_id``)."""


def distributions(space: ParameterSpace) -> dict[str, optuna.distributions.BaseDistribution]:
    """The search distribution of every free parameter: its bounds, log scale where the lower bound is positive."""
    return {
        n: optuna.distributions.FloatDistribution(float(lo), float(hi), log=bool(lg))
        for n, lo, hi, lg in zip(space.free, space.lower, space.upper, space.log)
    }


def _intervals(space: ParameterSpace, unc: Uncertainty | None) -> dict[str, list[float] | str]:
    if unc is None:
        return {}
    out: dict[str, list[float] | str] = {
        n: [float(lo), float(hi)] if d else "not determined"
        for n, lo, hi, d in zip(space.free, unc.low95, unc.high95, unc.determined)
    }
    out.update({c.name: [c.low95, c.high95] for c in unc.combinations})
    return out


def record_refined(study: optuna.Study, space: ParameterSpace, fit: Fit | None, unc: Uncertainty | None) -> None:
    """Add the refined point to the study as a complete trial (its loss the study's best when it is the lowest),
    and keep the best refinement of all the workers in the study's user attributes."""
    if fit is None or not np.isfinite(fit.loss):
        return
    params = {
        n: float(np.clip(v, lo, hi)) for n, v, lo, hi in zip(space.free, fit.free_values, space.lower, space.upper)
    }
    intervals = _intervals(space, unc)
    attrs = {REFINED_ATTR: True, WORKER_ATTR: worker_id(), "intervals": intervals}
    study.add_trial(
        optuna.trial.create_trial(params=params, distributions=distributions(space), value=fit.loss, user_attrs=attrs)
    )
    best = study.user_attrs.get("refined_loss")
    if isinstance(best, (int, float)) and np.isfinite(best) and best <= fit.loss:
        return
    study.set_user_attr("refined_loss", float(fit.loss))
    study.set_user_attr("refined_params", params)
    study.set_user_attr("refined_intervals", intervals)
    study.set_user_attr("intervals_method", unc.method if unc is not None else "")


def record_intervals(storage: str | None, study_name: str, space: ParameterSpace, fit: Fit, unc: Uncertainty) -> None:
    """Replace the study's ``refined_intervals`` (and ``intervals_method``) by ``unc`` when ``fit`` is the study's
    best refinement (the intervals computed after it was recorded, e.g. by the bootstrap)."""
    if storage is None:
        return
    study = optuna.load_study(study_name=study_name, storage=open_storage(storage))
    best = study.user_attrs.get("refined_loss")
    if isinstance(best, (int, float)) and best == float(fit.loss):
        intervals = _intervals(space, unc)
        numbers = _band_numbers(study.user_attrs.get("refined_params", {}), space, fit)
        study.set_user_attr("refined_intervals", {renumber_combination(n, numbers): v for n, v in intervals.items()})
        study.set_user_attr("intervals_method", unc.method)


def _band_numbers(params: dict[str, float], space: ParameterSpace, fit: Fit) -> dict[str, str]:
    """Unit number in ``fit`` (numbered by tau, ``..unit_order``) -> its number in the study's ``params`` (the
    bands' numbering): the unit of the study with the same tau."""
    values = dict(zip(space.free, map(float, fit.free_values)))
    out = {}
    for i in range(1, space.n_units + 1):
        same = [j for j in range(1, space.n_units + 1) if params.get(f"tau{j}") == values.get(f"tau{i}")]
        if len(same) == 1:
            out[str(i)] = str(same[0])
    return out
