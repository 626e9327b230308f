"""Model structure selection: how many rheological units eq. (4) gets, and which terms beyond it
(`identify.structure: auto`).

Each candidate, 1 to ``MAX_UNITS`` units, is identified with its own bounds (``unit_bounds``: overlapping
ranges of the relaxation time spread over the configured span, stiffness over the configured span) and judged by
its error on the held-out records, with a complexity penalty: the score is the mean held-out e_rms times
``1 + PENALTY * (free parameters)``, the lowest score wins. The controller and observer take the chosen model as
they take any eq. (4) model.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from ..model import ModelParameters
from .fitting import CUBIC, ParameterSpace, Record, search_space
from .search import Identification, SearchOptions, TrialsProgress, identify_records
from .space import HYSTERESIS_NAMES
from .unit_order import dealt_to_bands

__all__ = [
    "MAX_UNITS",
    "NEUTRAL",
    "PENALTY",
    "TERM_LABELS",
    "best_structure",
    "judged_error",
    "mode_summary",
    "nested_starts",
    "select_structure",
    "unit_bounds",
]

MAX_UNITS = 6
PENALTY = 0.005
"""Relative penalty per free parameter: a unit (two parameters) must lower the held-out error by about 1 %: the
held-out error itself already punishes a model that fits noise; the penalty breaks near-ties toward fewer units."""


def unit_bounds(bounds: Mapping[str, Any], n: int) -> dict[str, Any]:
    """``bounds`` with ``n`` units: relaxation-time ranges of overlapping decades over the configured tau span (each
    range twice as wide on both sides as its share, within the span), the stiffness over the configured k span."""
    tlo, thi = min(r[0] for r in bounds["tau"]), max(r[1] for r in bounds["tau"])
    klo, khi = min(r[0] for r in bounds["k"]), max(r[1] for r in bounds["k"])
    edges = np.geomspace(tlo, thi, n + 1)
    tau = [[float(max(tlo, edges[i] / 2)), float(min(thi, edges[i + 1] * 2))] for i in range(n)]
    return {**bounds, "k": [[float(klo), float(khi)] for _ in range(n)], "tau": tau}


def best_structure(held_out: Sequence[float], free_parameters: Sequence[int]) -> tuple[int, list[float]]:
    """The index of the best candidate and every candidate's score (mean held-out e_rms, penalized)."""
    scores = [h * (1 + PENALTY * p) if np.isfinite(h) else float("inf") for h, p in zip(held_out, free_parameters)]
    return int(np.argmin(scores)), scores


def mode_summary(mp: ModelParameters) -> dict[str, float]:
    """An identified second mode as its frequency (Hz), damping ratio and mass ratio, and its m2, k2, c2."""
    m2, k2, c2 = mp.second_mode
    w = float(np.sqrt(k2 / m2))
    return {"frequency_hz": w / (2 * np.pi), "damping_ratio": c2 / (2 * m2 * w), "mass_ratio": m2 / mp.m,
            "m2": m2, "k2": k2, "c2": c2}  # fmt: skip


TERM_LABELS = {"second_mode": "a second mode", "cubic": "cubic stiffening", "hysteresis": "hysteresis"}
"""The terms beyond eq. (4) that structure selection may add, as the progress names them."""


NEUTRAL = {CUBIC: 0.0, **dict.fromkeys(HYSTERESIS_NAMES, 0.0)}
"""The values at which a term beyond eq. (4) leaves the model as it is, or (clipped into the bounds) nearly: the
weakest hysteresis the bounds allow (least stiffness, saturating at the least yield). A second mode has none, and a
light, fast one as a start was measured to trap its candidate (`lab` conical: 1.55% held out against 0.71% from its own
search, the start's basin refined instead of the search's 3 Hz mode): its candidate gets no nested start."""


def nested_starts(space: ParameterSpace, results: Sequence[Identification]) -> tuple[dict[str, float], ...]:
    """The identified values of the candidates ``space`` extends (same units, a subset of its terms), with the new
    terms at their ``NEUTRAL`` values, inside ``space``'s bounds: its search evaluates them first, so that a
    richer candidate does not end worse than one it contains (seen on the `lab` conical DEA: 3 units + mode 0.71%
    held out, + mode + cubic from its own search alone 1.52%)."""
    out = []
    for r in results:
        d = {**NEUTRAL, **dealt_to_bands(space, r.space.values(r.free_values))}
        contained = r.space.n_units == space.n_units and set(r.space.free) <= set(space.free)
        if contained and all(n in d for n in space.free):
            out.append({n: float(np.clip(d[n], lo, hi)) for n, lo, hi in zip(space.free, space.lower, space.upper)})
    return tuple(out)


def judged_error(records: Sequence[Record], errors: Sequence[dict[str, float]]) -> float:
    """The mean e_rms of the held-out records no longer than the longest fitted one (of all held-out records when
    none is): a longer record (the eq. (31) sweep, 150 s against 30 s) also measures the creep beyond the fitted
    records' time span, where they leave p and the slow units open, so its error says where the search left them,
    not which structure is right (`paper` 2-DOF Y: the hysteresis candidate 0.41 / 0.57% at 0.5 / 2 Hz, eq. (4)
    3.6 / 2.8%, but the sweep's prediction drifting 30% of its range off over 150 s for the one and 14% for the
    other, each with p at the bottom of its bounds)."""
    longest = max((len(r.x) * r.Ts for r in records if r.role == "fit"), default=np.inf)
    held = [(len(r.x) * r.Ts <= longest, e["e_rms"]) for r, e in zip(records, errors) if r.role != "fit"]
    within = [e for ok, e in held if ok]
    return float(np.mean(within or [e for _, e in held]))


def select_structure(
    records: Sequence[Record],
    fixed: Mapping[str, float],
    bounds: Mapping[str, Any],
    terms: Sequence[str],
    options: SearchOptions,
    progress: TrialsProgress | None = None,
    stage: Callable[[str], None] | None = None,
) -> Identification:
    """Eq. (4) with 1 to ``MAX_UNITS`` units (``unit_bounds`` of ``bounds``), then beside the best of them each term
    beyond eq. (4) of ``terms`` (keys of ``TERM_LABELS`` with ranges in ``bounds``) alone and all together, each
    identified from ``records`` in a study of its own (``options.study_name`` with the candidate's name); the one
    with the best penalized held-out error (``best_structure`` of ``judged_error``), its ``structure`` listing
    every candidate."""
    bounds = dict(bounds)

    def candidate(n: int, extra: tuple[str, ...] = (), nested: Sequence[Identification] = ()) -> Identification:
        space = search_space(fixed, unit_bounds(bounds | {t: None for t in terms if t not in extra}, n))
        label = f"{n} units" + "".join(f" and {TERM_LABELS[t]}" for t in extra)
        if stage:
            stage(label)
        name = f"{options.study_name}-{n}units" + "".join(f"-{t}" for t in extra)
        opts = replace(options, study_name=name, starts=nested_starts(space, nested))
        return identify_records(space, records, opts, progress=progress, stage=stage)

    def held_out(r: Identification) -> float:
        return judged_error(r.records, r.errors)

    results = [candidate(n) for n in range(1, MAX_UNITS + 1)]
    held = [held_out(r) for r in results]
    if terms:  # the terms beyond eq. (4) beside the best number of units: each alone, then all of them
        n_best = results[best_structure(held, [len(r.space.free) for r in results])[0]].space.n_units
        for extra in [(t,) for t in terms] + ([tuple(terms)] if len(terms) > 1 else []):
            results.append(candidate(n_best, extra, results))
            held.append(held_out(results[-1]))
    best, scores = best_structure(held, [len(r.space.free) for r in results])
    return replace(
        results[best],
        structure=[
        {"units": float(r.space.n_units), "second_mode": float(r.space.second_mode), "cubic": float(r.space.cubic),
         "hysteresis": float(r.space.hysteresis), "held_out_e_rms": h, "score": sc, "chosen": float(i == best)}
        for i, (r, h, sc) in enumerate(zip(results, held, scores))
        ],
    )  # fmt: skip
