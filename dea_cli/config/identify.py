"""The `identify` section of a case config: parameters held fixed, search bounds, records, optimizer."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from ..limits import MAX_LIST, MAX_SEED, MAX_TRIALS
from ..model import SCALAR_NAMES
from ..names import INTERVAL_METHODS, SAMPLER_NAMES, STRUCTURES
from ..validated import FieldProblem, Pos, Strict
from .sections import check_range

__all__ = [
    "INTERVAL_METHODS",
    "HysteresisBounds",
    "IdentifyBounds",
    "IdentifyCandidates",
    "IdentifySection",
    "ModeBounds",
    "ValidationSection",
]


Range = tuple[float, float]


class _PositiveRanges(Strict):
    """Bounds whose every field is a positive ``[low, high]`` range (searched on a log scale)."""

    @model_validator(mode="after")
    def _ranges(self) -> _PositiveRanges:
        for name in type(self).model_fields:
            r = getattr(self, name)
            check_range(r, name)
            if r[0] <= 0:
                raise FieldProblem(name, f"must be positive, got {list(r)}")
        return self


class ModeBounds(_PositiveRanges):
    """Search bounds of a second mechanical mode (beyond eq. (4); for prediction): a mass ``mass_ratio * m`` on a
    spring and damper at ``frequency_hz`` with ``damping_ratio``, attached to the moving mass. Log scales."""

    frequency_hz: Range
    damping_ratio: Range
    mass_ratio: Range


class HysteresisBounds(_PositiveRanges):
    """Search bounds of rate-independent hysteresis (beyond eq. (4); for prediction): a Bouc-Wen spring of
    ``stiffness`` (N/m) saturating after ``yield_m`` (m) of travel from each reversal. Log scales."""

    stiffness: Range
    yield_m: Range


class IdentifyBounds(Strict):
    """Search bounds ``[low, high]`` of eq. (4)'s parameters; a positive ``low`` means a log scale.

    Units are given by ``k`` (stiffness, N/m) and ``tau`` (relaxation time eta/k, s), one range per unit;
    the number of ranges is the number n of rheological units identified.
    """

    m: Range | None = None
    eta0: Range | None = None
    p: Range | None = None
    q: Range | None = None
    a: Range | None = None
    b: Range | None = None
    c: Range | None = None
    k: list[Range] = Field(min_length=1, max_length=8)
    tau: list[Range] = Field(min_length=1, max_length=8)
    second_mode: ModeBounds | None = Field(
        None,
        description="also identify a second mechanical mode (beyond eq. (4): it serves prediction; controllers and "
        "the observer keep eq. (4)); with structure auto, tried beside the best number of units",
    )
    cubic: Range | None = Field(
        None,
        description="also identify cubic stiffening, an extra spring force cubic x^3 in N/m^3 (beyond eq. (4): it "
        "serves prediction); with structure auto, tried beside the best number of units",
    )

    hysteresis: HysteresisBounds | None = Field(
        None,
        description="also identify rate-independent hysteresis, a Bouc-Wen spring (beyond eq. (4): it serves "
        "prediction); with structure auto, tried beside the best number of units",
    )

    @model_validator(mode="after")
    def _ranges(self) -> IdentifyBounds:
        for name in (*SCALAR_NAMES, "cubic"):
            r = getattr(self, name)
            if r is not None:
                check_range(r, name)
        if len(self.k) != len(self.tau):
            raise FieldProblem("tau", f"lists {len(self.tau)} units but k lists {len(self.k)}; they must match")
        for name in ("k", "tau"):
            for i, r in enumerate(getattr(self, name)):
                check_range(r, f"{name}.{i}")
                if r[0] <= 0:
                    raise FieldProblem(f"{name}.{i}", f"must be positive, got {list(r)}")
        return self


class IdentifyCandidates(Strict):
    """Bounds of the terms beyond eq. (4) that ``structure: auto`` tries beside the best number of units, each
    alone and all together (kept only when they lower the held-out error); under ``bounds`` a term is identified
    in every fit instead."""

    second_mode: ModeBounds | None = Field(None, description="a second mechanical mode (see bounds.second_mode)")
    cubic: Range | None = Field(None, description="cubic stiffening, N/m^3 (see bounds.cubic)")
    hysteresis: HysteresisBounds | None = Field(None, description="Bouc-Wen hysteresis (see bounds.hysteresis)")
    coupling_stiffness: Range | None = Field(
        None,
        description="several axes: the cross-coupling's stiffness term, N/m (force on an axis per displacement of "
        "the other), tried beside the fraction of the other's actuation force",
    )

    @model_validator(mode="after")
    def _ranges(self) -> IdentifyCandidates:
        for name in ("cubic", "coupling_stiffness"):
            r = getattr(self, name)
            if r is not None:
                check_range(r, name)
        return self


class ValidationSection(Strict):
    """The held-out records of identification: the eq. (31) sweep and eq. (32) frequencies not fitted."""

    sweep: bool = Field(True, description="hold out the eq. (31) sweep")
    frequencies_hz: list[Pos] = Field(
        default_factory=lambda: [2.0], max_length=MAX_LIST, description="held-out eq. (32) frequencies"
    )


class IdentifySection(Strict):
    """Parameter identification (Section IV-B ii): records, search space, optimizer."""

    fixed: list[str] = Field(
        max_length=MAX_LIST,
        default_factory=lambda: ["m"],
        description="parameters held at their value under `model` (one force coefficient must be fixed: "
        "the model is invariant to scaling them all; m, the measured moving mass, by default)",
    )
    bounds: IdentifyBounds
    frequencies_hz: list[Pos] = Field(
        max_length=MAX_LIST,
        default_factory=lambda: [0.1, 1.0, 5.0, 10.0],
        min_length=1,
        description="eq. (32) records fitted",
    )
    validation: ValidationSection = ValidationSection()
    structure: Literal[STRUCTURES] = Field(  # type: ignore[valid-type]
        "fixed",
        description="fixed: the units of `bounds`; auto: 1 to 6 units (bounds spread over the configured ranges), "
        "then the terms of `candidates` beside the best of them, chosen by the held-out error with a complexity "
        "penalty",
    )
    candidates: IdentifyCandidates | None = Field(
        None, description="terms beyond eq. (4) that structure auto tries (the packaged configs carry generic ones)"
    )
    trials: int = Field(300, ge=1, le=MAX_TRIALS, description="Bayesian-optimization trials per axis")
    batch: int = Field(16, ge=1, le=1024, description="trials proposed and simulated together")
    sampler: Literal[SAMPLER_NAMES] = Field("tpe", description="optuna sampler")  # type: ignore[valid-type]
    seed: int = Field(0, ge=0, le=MAX_SEED, description="seed of the sampler")
    patience: int | None = Field(
        None,
        ge=1,
        le=100_000,
        description="stop the search early when its best loss has improved by less than 1% over this many trials "
        "(null: run every trial)",
    )
    refine_starts: int = Field(2, ge=0, le=20, description="least-squares refinements from the best distinct trials")
    refine_max_nfev: int = Field(600, ge=1, description="residual evaluations per refinement")
    intervals: Literal[INTERVAL_METHODS] = Field(  # type: ignore[valid-type]
        "linearized",
        description="95% intervals: linearized (the Jacobian's singular values; fast) or bootstrap (a parametric "
        "bootstrap over the sensor noise, each replicate refined again: about one refinement per replicate)",
    )
    bootstrap_replicates: int = Field(20, ge=2, le=1000, description="replicates of `intervals: bootstrap`")

    @model_validator(mode="after")
    def _fixed(self) -> IdentifySection:
        n = len(self.bounds.k)
        names = [*SCALAR_NAMES, *(f"k{i + 1}" for i in range(n)), *(f"tau{i + 1}" for i in range(n))]
        for j, f in enumerate(self.fixed):
            if f not in names:
                raise FieldProblem(f"fixed.{j}", f"{f!r} is not a parameter; allowed: {', '.join(names)}")
        for name in SCALAR_NAMES:
            if name not in self.fixed and getattr(self.bounds, name) is None:
                raise FieldProblem(
                    f"bounds.{name}", "missing: a free parameter needs [low, high] bounds (or list it under fixed)"
                )
        scale = {*SCALAR_NAMES, *(f"k{i + 1}" for i in range(n))}
        if not scale & set(self.fixed):
            raise FieldProblem(
                "fixed", "fix one force coefficient (m by default): eq. (4) is invariant to scaling them all"
            )
        return self
