"""`identify.structure: auto` for one axis of a case: the candidate structures (1 to MAX_UNITS units, and a
second mode beside the best of them when `identify.bounds.second_mode` is given), each identified in a study of
its own, judged by penalized held-out error (:mod:`dea_cli.identify.structure`)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np

from ..config.case import CaseConfig
from ..errors import DeaError
from ..identify.fitting import Record, search_space
from ..identify.search import Identification, SearchOptions, TrialsProgress, identify_records
from ..identify.structure import MAX_UNITS, best_structure, unit_bounds
from ..model import SCALAR_NAMES

__all__ = ["auto_structure"]


def auto_structure(
    case: CaseConfig,
    axis: int,
    records: Sequence[Record],
    options: SearchOptions,
    progress: TrialsProgress | None,
    stage: Callable[[str], None] | None,
) -> Identification:
    """`identify.structure: auto`: eq. (4) with 1 to MAX_UNITS units, and with ``identify.bounds.second_mode`` the
    best of them with a second mode, each identified in a study of its own; the one with the best penalized held-out
    error kept (its ``structure`` lists every candidate)."""
    ident = case.identify
    if ident is None:
        raise DeaError(f"case {case.name}: the config has no `identify` section (bounds of the parameters)")
    if not any(r.role != "fit" for r in records):
        raise DeaError("identify.structure: auto needs held-out records (identify.validation, or --validate)")
    mp = case.axes[axis].model.parameters()
    fixed = {f: float(getattr(mp, f)) for f in ident.fixed if f in SCALAR_NAMES}
    bounds = ident.bounds.model_dump()
    eq4 = {**bounds, "second_mode": None}

    def candidate(n: int, with_mode: bool) -> Identification:
        space = search_space(fixed, unit_bounds(bounds if with_mode else eq4, n))
        label = f"{n} units" + (" and a second mode" if with_mode else "")
        if stage:
            stage(label)
        opts = replace(options, study_name=f"{options.study_name}-{n}units" + ("-mode" if with_mode else ""))
        return identify_records(space, records, opts, progress=progress, stage=stage)

    def held_out(r: Identification) -> float:
        return float(np.mean([e["e_rms"] for e in r.errors if e["role"] != "fit"]))

    results = [candidate(n, False) for n in range(1, MAX_UNITS + 1)]
    held = [held_out(r) for r in results]
    if bounds.get("second_mode"):  # the mode beside the best number of units
        n_best = results[best_structure(held, [len(r.space.free) for r in results])[0]].space.n_units
        results.append(candidate(n_best, True))
        held.append(held_out(results[-1]))
    best, scores = best_structure(held, [len(r.space.free) for r in results])
    res = results[best]
    res.structure = [
        {"units": float(r.space.n_units), "second_mode": float(r.space.second_mode), "held_out_e_rms": h,
         "score": sc, "chosen": float(i == best)}
        for i, (r, h, sc) in enumerate(zip(results, held, scores))
    ]  # fmt: skip
    return res
