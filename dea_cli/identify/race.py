"""The least-squares refinement of identification from the search's best trials, and the noise floor it is judged
against: how small the loss of eq. (33) can get on these records when the model is right.

A fit whose loss stays well above the floor is either in a wrong basin (seen on the twin: a 2-DOF X start whose
units ended a decade off, 24% above the truth's loss, while the other start reached it) or a model that misses
something the records hold (the `lab` profile's second mode). The race therefore refines the next start in full
when the best one ends above :data:`FLOOR_SLACK` times the floor, and reports the ratio either way.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import interruption
from .fitting import COARSE_FACTOR, COARSE_FTOL, RACE_NFEV, Fit, ParameterSpace, Record, coarse_then_fine, loss, refine
from .intervals import polish

__all__ = ["FLOOR_SLACK", "Refinement", "floor_ratio", "noise_floor", "noise_sigma", "refine_from_starts"]

FLOOR_SLACK = 1.05
"""A fit whose loss is above this multiple of the noise floor is not taken as the optimum while other starts are
left (the floor's estimate scatters by about 2% on 60 000 samples; the truth's loss on the twin is 0.98-1.01 of it)."""


def noise_sigma(record: Record) -> float:
    """The sensor noise of a record, m (RMS), from the record itself: third differences of white noise have
    variance 20 sigma^2, and a displacement's own third difference at 1 kHz is far below it (a 5 Hz, 1 mm sine:
    3e-8 m against 0.5 um of noise)."""
    return float(np.sqrt(np.mean(np.diff(record.x, 3) ** 2) / 20.0))


def noise_floor(records: Sequence[Record]) -> float:
    """The loss of eq. (33) a model without error would leave on ``records``: each record's noise variance
    (:func:`noise_sigma`) over its squared range, summed."""
    return float(sum((noise_sigma(r) / r.span) ** 2 for r in records))


def floor_ratio(fit: Fit | None, floor: float) -> float:
    """A fit's loss over the noise floor: about 1 when the model explains the records down to the noise."""
    return fit.loss / floor if fit is not None and floor > 0 else float("nan")


@dataclass(frozen=True)
class Refinement:
    """The refined fit (None after a Ctrl-C), why it stopped early, and its loss against the noise floor."""

    fit: Fit | None
    interrupted: str
    noise_floor: float
    starts_refined: int  # in full (coarse, then on every sample)

    @property
    def floor_ratio(self) -> float:
        """:func:`floor_ratio` of the refined fit."""
        return floor_ratio(self.fit, self.noise_floor)


def refine_from_starts(
    space: ParameterSpace,
    exps: Sequence[Record],
    starts: np.ndarray,
    budget: int,
    stage: Callable[[str], None] | None = None,
) -> Refinement:
    """The best least-squares refinement from ``starts`` (the search's best distinct trials), coarse to fine:
    every start refined for ``RACE_NFEV`` evaluations on the records sampled ``COARSE_FACTOR`` times coarser; the
    best on until an iteration gains less than ``COARSE_FTOL``; that on the records themselves by
    geodesic Levenberg-Marquardt (:func:`.fitting.refine_geodesic`), then polished (:func:`.intervals.polish`). While
    the result's loss is above ``FLOOR_SLACK`` times the noise floor, the next start of the race goes the same way
    and the lower loss is kept. ``stage(text)`` hears of each step."""
    floor = noise_floor(exps)
    coarse = {"factor": COARSE_FACTOR, "ftol": COARSE_FTOL}
    try:
        race: list[Fit] = []
        for i, start in enumerate(starts):
            if stage:
                stage(f"refining start {i + 1} of {len(starts)}")
            race.append(refine(space, exps, start, min(RACE_NFEV, budget) if len(starts) > 1 else budget, **coarse))
        nfev = sum(f.nfev for f in race)
        best: Fit | None = None
        done = 0
        for j in np.argsort([f.loss for f in race]):
            if best is not None and best.loss <= FLOOR_SLACK * floor:
                break
            if stage and best is not None:
                stage(f"refining start {j + 1} too: the best stayed {best.loss / floor:.3g}x above the noise floor")
            more = budget - RACE_NFEV if race[j].nfev >= RACE_NFEV and budget > RACE_NFEV else 0
            if stage and best is None and more:
                stage(f"refining the best start ({j + 1})")
            fine = polish(space, exps, coarse_then_fine(space, exps, race[j].free_values, more, stage))
            nfev += fine.nfev
            done += 1
            loss0 = float(loss(space, exps, starts[j][None])[0])
            candidate = Fit(fine.free_values, loss0, fine.loss, fine.jacobian, fine.residual, nfev)
            if best is None or candidate.loss < best.loss:
                best = candidate
    except KeyboardInterrupt as e:
        return Refinement(None, interruption(e), floor, 0)
    return Refinement(best, "", floor, done)
