"""`identify.structure: auto` for one axis of a case: the candidate structures (1 to MAX_UNITS units, and beside the
best of them a second mode when `identify.bounds.second_mode` is given, cubic stiffening when `identify.bounds.cubic`
is, hysteresis when `identify.bounds.hysteresis` is, and all of them together), each identified in a study of its
own, judged by penalized held-out error (``judged_error``: of the held-out records within the fitted records'
time span; ``dea_cli.identify.structure``)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np

from ..config.case import CaseConfig
from ..errors import DeaError
from ..identify.fitting import CUBIC, ParameterSpace, Record, search_space
from ..identify.search import Identification, SearchOptions, TrialsProgress, identify_records
from ..identify.space import HYSTERESIS_NAMES
from ..identify.structure import MAX_UNITS, best_structure, unit_bounds
from ..identify.unit_order import dealt_to_bands
from ..model import SCALAR_NAMES

__all__ = ["NEUTRAL", "TERM_LABELS", "auto_structure", "judged_error", "nested_starts"]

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


def auto_structure(
    case: CaseConfig,
    axis: int,
    records: Sequence[Record],
    options: SearchOptions,
    progress: TrialsProgress | None,
    stage: Callable[[str], None] | None,
) -> Identification:
    """`identify.structure: auto`: eq. (4) with 1 to MAX_UNITS units, and the best of them with the terms beyond
    eq. (4) that ``identify.bounds`` or ``identify.candidates`` gives ranges for (``second_mode``, ``cubic``,
    ``hysteresis``: each, and all together), each identified in a study of its own; the one with the best
    penalized held-out error kept (its ``structure`` lists every candidate)."""
    ident = case.identify
    if ident is None:
        raise DeaError(f"case {case.name}: the config has no `identify` section (bounds of the parameters)")
    if not any(r.role != "fit" for r in records):
        raise DeaError("identify.structure: auto needs held-out records (identify.validation, or --validate)")
    mp = case.axes[axis].model.parameters()
    fixed = {f: float(getattr(mp, f)) for f in ident.fixed if f in SCALAR_NAMES}
    bounds = ident.bounds.model_dump()
    tried = ident.candidates.model_dump() if ident.candidates is not None else {}
    bounds |= {t: r for t, r in tried.items() if r is not None and bounds.get(t) is None}
    terms = [t for t in TERM_LABELS if bounds.get(t) is not None]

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
    res = results[best]
    res.structure = [
        {"units": float(r.space.n_units), "second_mode": float(r.space.second_mode), "cubic": float(r.space.cubic),
         "hysteresis": float(r.space.hysteresis), "held_out_e_rms": h, "score": sc, "chosen": float(i == best)}
        for i, (r, h, sc) in enumerate(zip(results, held, scores))
    ]  # fmt: skip
    return res
