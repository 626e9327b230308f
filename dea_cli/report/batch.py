"""Batch files of `dea reproduce` (``experiments/*.yaml``): which cases, which steps, what quick mode trims.

One file per table of the paper (II, IV, V) and one for the figures. The steps run in the order a lab runs
them (sweep -> identify -> control -> track), each on what the previous one produced.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import Annotated, Literal

from pydantic import ConfigDict, Field, ValidationError, field_validator, model_validator

from ..config.case import CASES, format_errors, load_case
from ..config.yamlfile import load_yaml, read_text
from ..errors import ConfigError
from ..signals.trajectories import TRAJECTORIES
from ..validated import FieldProblem, Strict

__all__ = ["BatchFile", "Plan", "QuickSettings", "load_batches", "merge_plan", "packaged_batches"]


@functools.cache
def _axes_of(case: str) -> int:
    return len(load_case(case=case).axes)


class QuickSettings(Strict):
    """What `--quick` trims (CI): fewer trials and shorter records; every table and case still runs."""

    identify_trials: int = Field(48, ge=1)
    tune_trials: int = Field(24, ge=1)
    tune_ensemble: int = Field(2, ge=1)
    sinusoid_cycles: float = Field(2.0, gt=0)
    sinusoid_min_duration_s: float = Field(5.0, gt=0)
    sweep_T: float = Field(60.0, gt=0, description="eq. (31) sweep duration, s")
    control_cycles: float = Field(2.0, gt=0)
    control_min_duration_s: float = Field(3.0, gt=0)
    track_period_s: float = Field(5.0, gt=0)
    slope_steps: int = Field(6, ge=0, le=40, description="bisection steps of the critical triangle slope")


class ControlStep(Strict):
    tune: bool = Field(True, description="tune the EERLSMC gains on the identified model (--tune) first")
    tune_trials: int = Field(60, ge=1)
    tune_ensemble: int = Field(6, ge=1)
    variants: list[str] = Field(
        default_factory=list,
        description="controllers beyond the paper's law, run beside it (each a registered controller)",
    )

    @field_validator("variants")
    @classmethod
    def _registered(cls, names: list[str]) -> list[str]:
        from ..control.controllers import CONTROLLERS

        unknown = [n for n in names if n not in CONTROLLERS]
        if unknown:
            allowed = ", ".join(CONTROLLERS.names())
            raise ValueError(f"{', '.join(unknown)}: not registered controllers; allowed: {allowed}")
        return names


class BatchFile(Strict):
    """One batch of `dea reproduce`."""

    name: str
    title: str
    tables: list[Literal["I", "II", "III", "IV", "V"]] = Field(default_factory=list, description="report tables")
    figures: list[Annotated[int, Field(ge=6, le=13)]] = Field(
        default_factory=list, description="the paper's figures reproduced (6-13)"
    )
    cases: list[str] = Field(min_length=1, description=f"packaged cases: {', '.join(CASES)}")
    sweep: bool = Field(False, description="record the eq. (31) sweep (Fig. 6)")
    identify_trials: int | None = Field(None, ge=1, description="optuna trials per axis (default: the config's)")
    control: ControlStep | None = Field(None, description="eq. (34) tracking (Tables III-V)")
    track: dict[str, list[str]] = Field(default_factory=dict, description="per case: trajectories (Figs. 12, 13)")
    slope: bool = Field(
        False,
        description="the critical triangle slope per axis, beside the slopes the paper restricted its triangles to "
        "(beyond the paper: `dea analyze-slope`)",
    )
    quick: QuickSettings = QuickSettings()

    @model_validator(mode="after")
    def _known(self) -> BatchFile:
        for j, c in enumerate(self.cases):
            if c not in CASES:
                raise FieldProblem(f"cases.{j}", f"unknown case {c!r}; allowed: {', '.join(CASES)}")
        for c, trajs in self.track.items():
            if c not in self.cases:
                raise FieldProblem(f"track.{c}", f"not one of this batch's cases ({', '.join(self.cases)})")
            fits = [s.name for s in TRAJECTORIES if s.axes <= _axes_of(c)]
            for t in trajs:
                if t not in TRAJECTORIES:
                    raise FieldProblem(
                        f"track.{c}", f"unknown trajectory {t!r}; allowed: {', '.join(TRAJECTORIES.names())}"
                    )
                if t not in fits:
                    raise FieldProblem(f"track.{c}", f"{t!r} needs two axes; allowed for {c}: {', '.join(fits)}")
        if self.control is None and {"III", "IV", "V"} & set(self.tables):
            raise FieldProblem("control", "tables III, IV and V need a control step (e.g. control: {tune: true})")
        if 6 in self.figures and not self.sweep:
            raise FieldProblem("sweep", "figure 6 is the eq. (31) sweep: must be true")
        if {12, 13} & set(self.figures) and not self.track:
            raise FieldProblem("track", "figures 12 and 13 are trajectories: list some per case")
        if {10, 11} & set(self.figures) and self.control is None:
            raise FieldProblem("control", "figures 10 and 11 are the eq. (34) tracking runs: add a control step")
        return self


def packaged_batches() -> list[Path]:
    """The batch files shipped with the package (the same files as the repository's ``experiments/``)."""
    root = resources.files("dea_cli") / "batches"
    return sorted(Path(str(p)) for p in root.iterdir() if p.name.endswith(".yaml"))


def load_batches(paths: Sequence[Path]) -> list[BatchFile]:
    """Validate batch files; a bad one raises one ConfigError naming the file and the field."""
    out = []
    for p in paths:
        if not p.is_file():
            raise ConfigError(f"{p}: no such batch file")
        data = load_yaml(read_text(p, str(p)), str(p))
        try:
            out.append(BatchFile.model_validate(data))
        except ValidationError as e:
            raise ConfigError(format_errors(str(p), e).replace("invalid config", "invalid batch file")) from None
    return out


class Plan(Strict):
    """What one case needs across the batches, merged (each step once)."""

    model_config = ConfigDict(extra="forbid", frozen=False, allow_inf_nan=False)

    case: str
    sweep: bool = False
    identify_trials: int | None = None
    control: ControlStep | None = None
    track: list[str] = Field(default_factory=list)
    slope: bool = False
    tables: list[str] = Field(default_factory=list)
    figures: list[int] = Field(default_factory=list)
    quick: QuickSettings = QuickSettings()

    def tuning(self, quick: bool) -> tuple[int, int]:
        """Trials and ensemble of the case's EERLSMC tuning: ``--quick``'s or the full run's (it must tune)."""
        if self.control is None:
            raise ValueError(f"case {self.case}: the batches run no control step, so nothing is tuned")
        steps = self.quick if quick else self.control
        return steps.tune_trials, steps.tune_ensemble


def merge_plan(batches: Sequence[BatchFile]) -> list[Plan]:
    """Per case in first-seen order: the union of what the batches ask for; where two batches set the same
    number (trials, ensemble, quick settings) the larger wins, and tuning is on if any batch tunes."""
    plans: dict[str, Plan] = {}
    for b in batches:
        for c in b.cases:
            p = plans.setdefault(c, Plan(case=c, quick=b.quick))
            p.sweep = p.sweep or b.sweep
            p.slope = p.slope or b.slope
            if b.identify_trials is not None:
                p.identify_trials = max(p.identify_trials or 0, b.identify_trials)
            if b.control is not None:  # the tuning size comes from the batches that tune
                if p.control is None or not p.control.tune:
                    p.control = b.control.model_copy() if b.control.tune or p.control is None else p.control
                elif b.control.tune:
                    p.control = ControlStep(
                        tune=True,
                        tune_trials=max(p.control.tune_trials, b.control.tune_trials),
                        tune_ensemble=max(p.control.tune_ensemble, b.control.tune_ensemble),
                        variants=p.control.variants,
                    )
                extra = [v for v in b.control.variants if v not in p.control.variants]
                p.control = p.control.model_copy(update={"variants": [*p.control.variants, *extra]})
            q, bq = p.quick.model_dump(), b.quick.model_dump()
            p.quick = QuickSettings(**{k: max(v, bq[k]) for k, v in q.items()})
            p.track += [t for t in b.track.get(c, []) if t not in p.track]
            p.tables += [t for t in b.tables if t not in p.tables]
            p.figures = sorted({*p.figures, *b.figures})
    return list(plans.values())
