"""A fit's rheological units numbered by relaxation time, fastest first.

The search gives each unit a band of tau (``.space``); the bands overlap, so a fit may end with unit 2 faster than
unit 1. The units are interchangeable in eq. (4) (a sum over i), so numbering them anew changes no prediction: each
unit keeps its values, its bounds (its band goes with it), its interval and its share of every open direction and
determined combination, under its new number.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Mapping
from dataclasses import replace

import numpy as np

from .fitting import Fit
from .intervals import Combination, Uncertainty
from .rearrange import unit_columns
from .space import ParameterSpace

__all__ = ["dealt_to_bands", "renumber_combination", "renumbered", "tau_permutation"]

_UNIT_NAME = re.compile(r"\b(k|tau|eta)(\d+)\b")


def tau_permutation(space: ParameterSpace, values: np.ndarray) -> np.ndarray | None:
    """The free-vector index each position takes its value from so that tau1 <= tau2 <= ... (``values``: free);
    None when the units are in that order already, or any unit's k or tau is fixed."""
    cols = unit_columns(space)
    if cols is None:
        return None
    ik, it = cols
    order = np.argsort(np.asarray(values, dtype=float)[it], kind="stable")
    if np.array_equal(order, np.arange(len(order))):
        return None
    index = np.arange(len(space.free))
    index[ik] = np.asarray(ik)[order]
    index[it] = np.asarray(it)[order]
    return index


def _new_numbers(space: ParameterSpace, index: np.ndarray) -> dict[str, str]:
    """Old unit number -> new one, as strings, for the permutation ``index`` (``tau_permutation``)."""
    cols = unit_columns(space)
    assert cols is not None
    ik = cols[0]
    old_of_new = [ik.index(int(index[j])) for j in ik]
    return {str(old + 1): str(new + 1) for new, old in enumerate(old_of_new)}


def renumber_combination(text: str, numbers: dict[str, str]) -> str:
    """``text`` (a parameter or combination name, e.g. ``eta0 + eta2``) with each unit's number replaced."""
    return _UNIT_NAME.sub(lambda m: m.group(1) + numbers.get(m.group(2), m.group(2)), text)


def _uncertainty(u: Uncertainty, index: np.ndarray, numbers: dict[str, str]) -> Uncertainty:
    def name(n: str) -> str:
        return renumber_combination(n, numbers)

    per_parameter = ("value", "low95", "high95", "determined", "at_bound", "near_bound", "rel_se", "effect_m")
    return replace(
        u,
        **{f: np.asarray(getattr(u, f))[index] for f in per_parameter},
        open_directions=[{name(n): w for n, w in d.items()} for d in u.open_directions],
        combinations=[
            Combination(name(c.name), tuple(name(p) for p in c.parts), c.value, c.low95, c.high95)
            for c in u.combinations
        ],
        samples=None if u.samples is None else u.samples[:, index],
    )


def renumbered(
    space: ParameterSpace, index: np.ndarray, fit: Fit | None, unc: Uncertainty | None
) -> tuple[ParameterSpace, Fit | None, Uncertainty | None]:
    """``space``, ``fit`` and ``unc`` with the units renumbered by ``index`` (``tau_permutation``): bounds,
    free values, Jacobian columns, intervals, open directions and combinations follow their units."""
    new_space = replace(space, lower=space.lower[index], upper=space.upper[index])
    new_fit = None if fit is None else replace(fit, free_values=fit.free_values[index], jacobian=fit.jacobian[:, index])
    new_unc = None if unc is None else _uncertainty(unc, index, _new_numbers(space, index))
    return new_space, new_fit, new_unc


def dealt_to_bands(space: ParameterSpace, values: Mapping[str, float]) -> dict[str, float]:
    """``values`` (name -> value, e.g. a fit numbered by tau) with its units numbered to fit ``space``'s tau bands:
    the numbering that puts the units' tau least far outside their bands (on a log scale), the given one on a tie."""
    n, free = space.n_units, list(space.free)
    if n < 2 or any(f"tau{i + 1}" not in free or f"tau{i + 1}" not in values for i in range(n)):
        return dict(values)
    lo = [space.lower[free.index(f"tau{i + 1}")] for i in range(n)]
    hi = [space.upper[free.index(f"tau{i + 1}")] for i in range(n)]
    taus = [values[f"tau{i + 1}"] for i in range(n)]

    def outside(order: tuple[int, ...]) -> float:
        return sum(abs(np.log(np.clip(taus[o], lo[b], hi[b]) / taus[o])) for b, o in enumerate(order))

    best = min(itertools.permutations(range(n)), key=outside)
    out = dict(values)
    for b, o in enumerate(best):
        for s in ("k", "tau"):
            out[f"{s}{b + 1}"] = values[f"{s}{o + 1}"]
    return out
