"""Parametric bootstrap intervals over the sensor noise (`dea identify --intervals bootstrap`).

The identified model's predictions of the fitted records, plus white Gaussian noise of each record's residual RMS
(at least its sensor noise, ``.race.noise_sigma``), make a replicate of the records; each replicate is identified
again by the same race as the records were (``.race.refine_from_starts``), from a search trial of its own with
the fit's starts as spares (``VARIED_STARTS``), not from the fit itself (refits warm-started at the fit stay in
the sloppy valleys they start in: 31 % coverage on the conical twin; refits that share the fit's starts, 78 %).
A replicate whose refit ends above the loss the fit leaves on it (beyond the chi-square depth of
``depth_slack``) ended in another basin and is dropped; the others' units are matched back to the fit's
(``matched_units``: the tau bands overlap). The spread of the replicates' values in theta gives each parameter its
95 % interval (``BOOTSTRAP_KIND``: their reflected quantiles joined with the linearized interval), and a
parameter whose interval spans more than a natural unit either way (a factor e for a log parameter), or that the
linearization finds open (``.intervals``), is not determined; the determined combinations are the linearization's.
The cost is about one refinement per replicate.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.special import chdtri  # chi-square's inverse survival function: scipy.stats costs 0.4 s to import

from ..model.integration import one_blas_thread
from .fitting import Fit, ParameterSpace, Record, loss, predictions
from .intervals import DETERMINED_WIDTH, Z95, Uncertainty, _natural_scale
from .race import noise_sigma, refine_from_starts, split_starts
from .rearrange import unit_columns
from .search import Identification, SearchOptions
from .study.refined import record_intervals

__all__ = [
    "BOOTSTRAP_KIND",
    "BootstrapKind",
    "Replicates",
    "bootstrap_intervals",
    "bootstrap_replicates",
    "depth_slack",
    "matched_units",
    "with_bootstrap",
]

BootstrapKind = Literal["percentile", "basic", "normal", "hull"]
BOOTSTRAP_KIND: BootstrapKind = "hull"
"""How the replicates make an interval (chosen by coverage, bench/bench_intervals.py): ``percentile`` takes their
2.5-97.5 % quantiles; ``basic`` reflects them about the fit (corrects a shift of the estimator, to first order);
``normal``: the fit +- 1.96 standard deviations of the replicates; ``hull``: the smallest interval holding both the
``basic`` one and the linearized one. Measured on the same twin fits (10 seeds, 20 replicates), conical / planar:
hull 98 % of 62 / 91 % of 32, percentile 97 / 84 %, normal 95 / 88 %, basic 65 / 59 % (linearized 97 % of 64 /
94 % of 62): the only kind at or above 85 % on both."""

VARIED_STARTS = True
"""Each replicate refined from a trial of the search of its own (the next best after those the fit used), the fit's
starts its spare ones: replicates that share their starts end near them along the directions the records leave
flat, and their spread there is the optimizer's, not the data's."""


@dataclass(frozen=True)
class Replicates:
    """The free values identified on each replicate of the records (replicates, free), each one's loss over the loss
    the model that made it (the fit) leaves on it, how far above that a refit may end (``depth_slack``), the time,
    and how many were asked for."""

    values: np.ndarray
    truth_ratios: np.ndarray
    slack: float
    seconds: float
    asked: int

    @property
    def cut_short(self) -> bool:
        return len(self.values) < self.asked

    @property
    def kept(self) -> np.ndarray:
        """The replicates whose refinement reached the depth of the model that made them: a loss at most ``1 + slack``
        times the fit's own loss on that replicate (a refit above it ended in another basin: a failure of the
        optimizer on that replicate, not a spread of the data). Measured on the conical twin: refits 0.9994-1.00003
        of it, those in another basin (k3, tau3 off by a factor 4-17) 1.0017-1.0031, all within 2 % of the floor."""
        return self.truth_ratios <= 1.0 + self.slack


def depth_slack(n_free: int, n_samples: int) -> float:
    """How far above the loss of the model that made a replicate its refit may end, relative: the 95 % quantile of
    chi-square with ``n_free`` degrees of freedom over ``n_samples`` (the loss is about chi-square / samples times the
    noise variance: a refit within it is inside the joint 95 % confidence region of that model)."""
    return float(chdtri(n_free, 0.05)) / max(n_samples, 1)


def replicate_records(
    space: ParameterSpace, exps: Sequence[Record], values: np.ndarray, rng: np.random.Generator
) -> list[Record]:
    """The fitted model's x of each record plus white noise of the record's residual RMS (at least its sensor noise)."""
    out = []
    for ex, p in zip(exps, predictions(space, exps, values[None])):
        sigma = max(float(np.sqrt(np.mean((p[0] - ex.x) ** 2))), noise_sigma(ex))
        out.append(replace(ex, x=p[0] + rng.normal(0.0, sigma, len(ex.x))))
    return out


def bootstrap_replicates(
    space: ParameterSpace,
    exps: Sequence[Record],
    fit: Fit,
    starts: np.ndarray,
    spare: np.ndarray | None,
    budget: int,
    replicates: int,
    seed: int,
    stage: Callable[[str], None] | None = None,
    varied: np.ndarray | None = None,
) -> Replicates:
    """``replicates`` identifications of replicates of ``exps`` (noise seeds ``(seed, i)``), each refined from
    ``starts`` (and ``spare``) as the fit was, or with ``varied`` (rows: points, e.g. the search's next trials)
    from ``varied[i % len(varied)]`` alone, ``starts`` its spare ones; a Ctrl-C keeps the ones done (``cut_short``)."""
    t0 = time.perf_counter()
    vals, truth = [], []
    try:
        for i in range(replicates):
            recs = replicate_records(space, exps, fit.free_values, np.random.default_rng([seed, i]))
            if varied is not None and len(varied):
                ref = refine_from_starts(space, recs, varied[i % len(varied)][None], budget, None, starts)
            else:
                ref = refine_from_starts(space, recs, starts, budget, None, spare)
            if ref.fit is None:  # interrupted within the refinement
                break
            vals.append(ref.fit.free_values)
            truth.append(ref.fit.loss / float(loss(space, recs, fit.free_values[None])[0]))
            if stage:
                stage(f"bootstrap replicate {i + 1} of {replicates}")
    except KeyboardInterrupt:
        pass  # the replicates done are kept; cut_short says the rest is missing
    values = np.reshape(vals, (-1, len(space.free)))
    slack = depth_slack(len(space.free), sum(len(r.x) for r in exps))
    return Replicates(values, np.asarray(truth, dtype=float), slack, time.perf_counter() - t0, replicates)


def matched_units(space: ParameterSpace, fit_values: np.ndarray, samples: np.ndarray) -> np.ndarray:
    """``samples`` (replicates, free) with each replicate's units reordered to match the fit's, each to the one nearest
    in log tau (an optimal assignment): the units' tau bands overlap, and a replicate may find the fit's units in each
    other's bands (the conical twin: 15 of 20 replicates of one fit had its 0.03 s and 0.005 s units swapped), the
    same model under other labels. Samples as they are when a unit is fixed or there is one."""
    cols = unit_columns(space)
    if cols is None:
        return samples
    ik, it = cols
    ref = np.log(np.asarray(fit_values, dtype=float)[it])
    out = np.array(samples, dtype=float)
    for row in out:
        mine, slot = linear_sum_assignment(np.abs(np.log(row[it])[:, None] - ref[None, :]))
        order = mine[np.argsort(slot)]  # the replicate's unit that goes to slot j
        row[ik], row[it] = row[ik][order], row[it][order]
    return out


def _interval(th: np.ndarray, samples: np.ndarray, kind: BootstrapKind) -> tuple[np.ndarray, np.ndarray]:
    """The 95 % interval (theta) of each column of ``samples`` about ``th``."""
    q_lo, q_hi = np.quantile(samples, [0.025, 0.975], axis=0)
    if kind == "percentile":
        return q_lo, q_hi
    if kind == "basic":
        return 2 * th - q_hi, 2 * th - q_lo
    sd = np.std(samples, axis=0, ddof=1)
    return th - Z95 * sd, th + Z95 * sd


def bootstrap_intervals(
    space: ParameterSpace, fit: Fit, linear: Uncertainty, reps: Replicates, kind: BootstrapKind = BOOTSTRAP_KIND
) -> Uncertainty:
    """``linear`` (the linearized uncertainty of ``fit``: its open directions, effects and determined combinations kept)
    with each parameter's interval and standard error from the replicates. The combinations stay the linearization's:
    the replicates' spread of a combination with a part the records leave open is the spread about the fit, whose own
    place along that valley is where the search left it (conical twin, 10 fits: the replicates' intervals of the
    combinations held the truth in 31 of 53, the linearized ones in 20 of 21). A parameter is determined when both
    say so: replicates refined from the same starts do not travel a direction the records leave flat (two units
    with one relaxation time: k3 came out "determined" by 12 replicates, each ending where it started along
    k2 + k3 = const), which the Jacobian's singular values see; a parameter near a bound is never determined. Only
    the ``Replicates.kept`` replicates count, their units matched to the fit's (``matched_units``); fewer
    than 2: ``linear`` as it is."""
    v = np.asarray(fit.free_values, dtype=float)
    kept = matched_units(space, v, reps.values[reps.kept])
    if len(kept) < 2:
        return linear
    th, samples = space.to_theta(v), space.to_theta(kept)
    scale = _natural_scale(space, v)
    lo_t, hi_t = _interval(th, samples, "basic" if kind == "hull" else kind)
    if kind == "hull":
        with np.errstate(invalid="ignore"):
            lo_t = np.fmin(lo_t, np.where(linear.determined, space.to_theta(linear.low95), np.nan))
            hi_t = np.fmax(hi_t, np.where(linear.determined, space.to_theta(linear.high95), np.nan))
    hw = np.maximum(th - lo_t, hi_t - th) / scale
    det = (hw <= DETERMINED_WIDTH) & linear.determined
    lo = np.where(det, space.from_theta(lo_t), np.nan)
    hi = np.where(det, space.from_theta(hi_t), np.nan)
    rel_se = np.std(samples, axis=0, ddof=1) / scale
    dropped = (
        f"; {len(reps.values) - len(kept)} that ended in another basin dropped" if len(kept) < len(reps.values) else ""
    )
    return replace(
        linear, low95=lo, high95=hi, determined=det, rel_se=rel_se,
        method=f"bootstrap ({kind}, {len(kept)} replicates{dropped})", seconds=reps.seconds, samples=kept,
    )  # fmt: skip


def with_bootstrap(
    res: Identification,
    options: SearchOptions,
    replicates: int,
    stage: Callable[[str], None] | None = None,
    kind: BootstrapKind = BOOTSTRAP_KIND,
) -> Identification:
    """``res`` with its intervals from ``replicates`` bootstrap replicates of its fitted records, each refined from
    the starts its own refinement had (``options``: refine_starts, refine_max_nfev, the seed); their cost added to
    ``stage_seconds['intervals']``; with a storage, the study's ``refined_intervals`` updated when this fit is the
    study's best. Cut short, ``res`` keeps its linearized intervals and says so in ``interrupted``."""
    if res.fit is None or res.unc is None or res.interrupted or replicates < 2:
        return res
    fit, linear = res.fit, res.unc  # the replaces below keep both (bound here: res is rebound)
    exps = [r for r in res.records if r.role == "fit"]
    starts, spare = split_starts(res.trial_params, options.refine_starts)
    used = len(starts) + len(spare)
    varied = res.trial_params[used : used + replicates] if VARIED_STARTS else None
    with one_blas_thread():
        reps = bootstrap_replicates(
            res.space, exps, fit, starts, spare, options.refine_max_nfev, replicates, options.seed, stage, varied
        )
    stage_seconds = {**res.stage_seconds, "intervals": res.stage_seconds.get("intervals", 0.0) + reps.seconds}
    res = replace(res, stage_seconds=stage_seconds, seconds=res.seconds + reps.seconds)
    if reps.cut_short:
        why = f"the bootstrap was cut short after {len(reps.values)} of {replicates} replicates"
        return replace(res, interrupted=f"{why} (the linearized intervals are kept)")
    unc = bootstrap_intervals(res.space, fit, linear, reps, kind)
    res = replace(res, unc=unc)
    record_intervals(options.storage, res.study_name, res.space, fit, unc)
    return res
