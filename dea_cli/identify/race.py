"""The least-squares refinement of identification from the search's best trials, and the noise floor it is judged
against: how small the loss of eq. (33) can get on these records when the model is right.

A fit whose loss stays well above the floor is either in a wrong basin (seen on the twin: a 2-DOF X start whose
units ended a decade off, 24% above the truth's loss, while the other start reached it) or a model that misses
something the records hold (the `lab` profile's second mode). The race therefore refines the next start in full
when the best one ends above ``FLOOR_SLACK`` times the floor; far above it (``FAR_ABOVE``), the next
trials of the search too (a planar search stopped at 13 421x the floor, both starts in its basin); still above
it, the fit's units rearranged in their tau bands (``.rearrange``: on the twin this brought the 2-DOF X seeds
that ended 1.24-1.25x the floor and DEA-MES seeds at 1.12x and 1.70x to 0.99-1.0x). At the floor, a fit with two
units that act as one is offered a fast unit for eta0's damping (``.rearrange.damping_to_fast_unit``): a
basin 0.1-0.2% above the truth's loss, 47-136 noise variances of chi^2, where 3 of 20 conical fits ended with
every interval of the fast unit, eta0 and c wrong. It reports the ratio either way.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from ..errors import interruption
from .fitting import COARSE_FACTOR, COARSE_FTOL, RACE_NFEV, Fit, ParameterSpace, Record, coarse_then_fine, loss, refine
from .intervals import polish
from .rearrange import damping_to_fast_unit, unit_rearrangements

__all__ = [
    "FAR_ABOVE",
    "FLOOR_SLACK",
    "REARRANGED_STARTS",
    "SPARE_STARTS",
    "Refinement",
    "floor_ratio",
    "noise_floor",
    "noise_sigma",
    "rearranged",
    "refine_from_starts",
    "split_starts",
]

FLOOR_SLACK = 1.05
"""A fit whose loss is above this multiple of the noise floor is not taken as the optimum while other starts are
left (the floor's estimate scatters by about 2% on 60 000 samples; the truth's loss on the twin is 0.98-1.01 of it)."""
FAR_ABOVE = 2.0
"""A fit whose loss is above this multiple of the floor after every start (a search stopped in a wrong basin, seen
on the planar twin: 7447x) has the next trials of the search raced too (``spare`` starts)."""
SPARE_STARTS = 2
"""How many of the next trials the search offers as ``spare`` starts."""
REARRANGED_STARTS = 6
"""After every start, a fit still above the floor races at most this many of its unit rearrangements
(``.rearrange.unit_rearrangements``, lowest loss first) until one reaches the floor."""
REARRANGED_GAIN = 0.99
"""The best rearrangement is refined in full only if its race ended this factor below the fit's loss."""
FAST_UNIT = "a fast unit for eta0's damping"
"""The stage of a fit at the floor offered ``.rearrange.damping_to_fast_unit``: always refined in full (from the
conical fits of that basin the coarse race stalls 330 noise variances above the fit; on every sample it ends 47
below, at the truth's optimum)."""


def split_starts(trials: np.ndarray, refine_starts: int) -> tuple[np.ndarray, np.ndarray]:
    """The search's trials (rows, best first) as the starts a refinement races (the best ``refine_starts``) and its
    spare ones (the next ``SPARE_STARTS``)."""
    starts, spare = np.split(trials[: refine_starts + SPARE_STARTS], [refine_starts])
    return starts, spare


def noise_sigma(record: Record) -> float:
    """The sensor noise of a record, m (RMS), from the record itself: third differences of white noise have
    variance 20 sigma^2, and a displacement's own third difference at 1 kHz is far below it (a 5 Hz, 1 mm sine:
    3e-8 m against 0.5 um of noise)."""
    return float(np.sqrt(np.mean(np.diff(record.x, 3) ** 2) / 20.0))


def noise_floor(records: Sequence[Record]) -> float:
    """The loss of eq. (33) a model without error would leave on ``records``: each record's noise variance
    (``noise_sigma``) over its squared range, summed."""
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
    rearranged: int = 0  # unit rearrangements raced (the fit stayed above the floor), see REARRANGED_STARTS

    @property
    def floor_ratio(self) -> float:
        """``floor_ratio`` of the refined fit."""
        return floor_ratio(self.fit, self.noise_floor)


def refine_from_starts(
    space: ParameterSpace,
    exps: Sequence[Record],
    starts: np.ndarray,
    budget: int,
    stage: Callable[[str], None] | None = None,
    spare: np.ndarray | None = None,
) -> Refinement:
    """The best least-squares refinement from ``starts`` (the search's best trials), coarse to fine: every start
    refined for ``RACE_NFEV`` evaluations on the records sampled ``COARSE_FACTOR`` times coarser; the best on until
    an iteration gains less than ``COARSE_FTOL``; that on the records themselves by geodesic Levenberg-Marquardt
    (``.fitting.refine_geodesic``), then polished (``.intervals.polish``). While the result's loss is above
    ``FLOOR_SLACK`` times the noise floor, the next start of the race goes the same way and the lower loss is kept.
    If it ends above ``FAR_ABOVE`` times the floor, the ``spare`` starts (the next trials) race the same way, those
    whose race ends ``REARRANGED_GAIN`` below the fit refined in full; if above ``FLOOR_SLACK``, the fit's units are
    rearranged in the tau bands (``rearranged``). ``stage(text)`` hears of each step."""
    floor = noise_floor(exps)
    try:
        best, done = _race(space, exps, starts, budget, floor, stage)
        if best is not None and spare is not None and len(spare) and best.loss > FAR_ABOVE * floor:
            if stage:
                stage(f"the best stayed {best.loss / floor:.3g}x above the noise floor: {len(spare)} more trials")
            more, extra = _race(space, exps, spare, budget, floor, stage, REARRANGED_GAIN * best.loss, "spare start")
            done += extra
            if more is not None:
                nfev = best.nfev + more.nfev
                best = replace(more if more.loss < best.loss else best, nfev=nfev)
        raced = 0
        if best is not None and best.loss > FLOOR_SLACK * floor:
            best, raced = rearranged(space, exps, best, floor, budget, stage)
        elif best is not None:
            fast = damping_to_fast_unit(space, best.free_values)  # refined in full: its coarse race stalls
            best, raced = rearranged(space, exps, best, floor, budget, stage, fast, np.inf, FAST_UNIT)
    except KeyboardInterrupt as e:
        return Refinement(None, interruption(e), floor, 0)
    return Refinement(best, "", floor, done, raced)


def _race(
    space: ParameterSpace,
    exps: Sequence[Record],
    starts: np.ndarray,
    budget: int,
    floor: float,
    stage: Callable[[str], None] | None,
    beat: float = np.inf,
    label: str = "start",
) -> tuple[Fit | None, int]:
    """``refine_from_starts`` on ``starts`` alone: the best fit and how many starts were refined in full; only
    starts whose coarse race ended below ``beat`` go on (none may: a model with error, every real actuator, leaves
    every start above the floor, and spare starts would cost two full refinements each time)."""
    race: list[Fit] = []
    for i, start in enumerate(starts):
        if stage:
            stage(f"refining {label} {i + 1} of {len(starts)}")
        nfev_cap = min(RACE_NFEV, budget) if len(starts) > 1 else budget
        race.append(refine(space, exps, start, nfev_cap, factor=COARSE_FACTOR, ftol=COARSE_FTOL))
    nfev = sum(f.nfev for f in race)
    best: Fit | None = None
    done = 0
    for j in np.argsort([f.loss for f in race]):
        if (best is not None and best.loss <= FLOOR_SLACK * floor) or race[j].loss >= beat:
            break
        if stage and best is not None:
            stage(f"refining {label} {j + 1} too: the best stayed {best.loss / floor:.3g}x above the noise floor")
        more = budget - RACE_NFEV if race[j].nfev >= RACE_NFEV and budget > RACE_NFEV else 0
        if stage and best is None and more:
            stage(f"refining the best {label} ({j + 1})")
        fine = polish(space, exps, coarse_then_fine(space, exps, race[j].free_values, more, stage))
        nfev += fine.nfev
        done += 1
        loss0 = float(loss(space, exps, starts[j][None])[0])
        candidate = Fit(fine.free_values, loss0, fine.loss, fine.jacobian, fine.residual, nfev)
        if best is None or candidate.loss < best.loss:
            best = candidate
    return best, done


def rearranged(
    space: ParameterSpace,
    exps: Sequence[Record],
    fit: Fit,
    floor: float,
    budget: int,
    stage: Callable[[str], None] | None = None,
    starts: np.ndarray | None = None,
    gain: float = REARRANGED_GAIN,
    label: str = "rearranging the units in the tau bands",
) -> tuple[Fit, int]:
    """``fit`` or a better one from its units rearranged in the tau bands, and how many rearrangements raced:
    ``starts`` (by default the ``.rearrange.unit_rearrangements`` of ``fit``), lowest loss first, each refined
    ``RACE_NFEV`` times on the coarse records until one ends within ``FLOOR_SLACK`` of the floor (at most
    ``REARRANGED_STARTS``); the best refined like a start (coarse, then on every sample, polished) if its race ended
    ``gain`` times below ``fit``'s loss, and kept if it ends lower."""
    if starts is None:
        starts = unit_rearrangements(space, fit.free_values)
    if not len(starts):
        return fit, 0
    nfev = fit.nfev + len(starts)
    race: list[Fit] = []
    for j in np.argsort(loss(space, exps, starts))[:REARRANGED_STARTS]:
        if stage:
            stage(f"{label} ({len(race) + 1}): {fit.loss / floor:.3g}x the floor")
        race.append(refine(space, exps, starts[j], RACE_NFEV, factor=COARSE_FACTOR, ftol=COARSE_FTOL))
        nfev += race[-1].nfev
        if race[-1].loss <= FLOOR_SLACK * floor:
            break
    lead = min(race, key=lambda f: f.loss)
    if lead.loss < gain * fit.loss:
        fine = polish(space, exps, coarse_then_fine(space, exps, lead.free_values, max(budget - RACE_NFEV, 0), stage))
        nfev += fine.nfev
        if fine.loss < fit.loss:
            return replace(fine, loss_start=fit.loss_start, nfev=nfev), len(race)
    return replace(fit, nfev=nfev), len(race)
