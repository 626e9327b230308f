"""Gain tuning's numerics: the gains searched on a log scale around their configured values, a seeded TPE search
of a closed-loop cost (optuna), and the cost of one closed-loop run. What the loops run on (an ensemble of plants,
the compiled loop, a rig to check the finalists on) is the workflow's (``dea_cli.workflows.tune``)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np
import optuna
from optuna.distributions import FloatDistribution

from ..signals.metrics import chattering, prediction_errors
from ..studies import quiet_optuna

__all__ = ["SPAN", "Scored", "best_trials", "gain_ranges", "run_cost", "search_gains"]

SPAN = (1 / 30, 30.0)
"""Every tuned gain is searched within these factors of its configured value (log scale)."""

Scored = list[tuple[dict[str, float], float]]
"""Gain sets with their cost."""


def gain_ranges(
    start: Mapping[str, float], extra: Mapping[str, tuple[float, float]] | None = None
) -> dict[str, FloatDistribution]:
    """Each gain of ``start`` searched within ``SPAN`` of its value on a log scale, and each of ``extra`` (name ->
    (low, high)) within its range."""
    dists = {n: FloatDistribution(v * SPAN[0], v * SPAN[1], log=True) for n, v in start.items()}
    for n, (lo, hi) in (extra or {}).items():
        dists[n] = FloatDistribution(lo, max(hi, lo), log=True)
    return dists


def search_gains(
    cost: Callable[[dict[str, float]], float],
    starts: Sequence[Mapping[str, float]],
    ranges: Mapping[str, FloatDistribution],
    trials: int,
    seed: int,
    progress: Callable[[int, int, float], None] | None = None,
) -> tuple[optuna.Study, list[float]]:
    """The seeded TPE search of ``cost``: the starting sets first, then trials up to ``trials``; the study and
    every trial's cost in order."""
    with quiet_optuna():
        study = optuna.create_study(sampler=optuna.samplers.TPESampler(seed=seed, multivariate=True))
        for s in starts:
            study.enqueue_trial(dict(s))
        values = []
        for k in range(max(trials, len(starts))):
            tr = study.ask(dict(ranges))
            values.append(cost(dict(tr.params)))
            study.tell(tr, values[-1])
            if progress is not None:
                progress(k + 1, trials, study.best_value)
    return study, values


def best_trials(study: optuna.Study, skip: int, count: int) -> Scored:
    """The ``count`` best trials of ``study`` by cost, after the first ``skip`` (the enqueued starts)."""
    done = [(dict(t.params), float(t.value)) for t in study.trials[skip:] if t.value is not None]
    return sorted(done, key=lambda gv: gv[1])[:count]


def run_cost(
    x_ref: np.ndarray,
    x: np.ndarray,
    u: np.ndarray,
    saturated: np.ndarray,
    samples: int,
    axis: int,
    hold_m: float,
    span_m: float,
    weights: tuple[float, float],
) -> float:
    """The cost of one closed-loop run of ``samples`` samples, judged on arrays (N, axes) after its first cycle
    (``saturated``: the clamped samples per axis, of all ``samples``): the tracking axis's e_rms (%, eq. (35)), the
    holding axes' C_rms about ``hold_m`` in % of ``span_m``, and on every axis ``weights[0]`` times the applied
    voltage's chattering (V) plus ``weights[1]`` times its clamped fraction."""
    value = prediction_errors(x_ref[:, axis], x[:, axis])[1]
    for i in range(x.shape[1]):
        if i != axis:
            value += 100 * float(np.sqrt(np.mean((x[:, i] - hold_m) ** 2))) / span_m
        value += weights[0] * 1e3 * chattering(u[:, i]) + weights[1] * saturated[i] / samples
    return value
