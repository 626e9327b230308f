"""The pull-in check before arming: a run whose voltage could reach the model's electromechanical instability
(``dea_cli.model.stability``) is refused, and what an identified model's pull-in margins are (`dea show`).

A closed loop (`dea control`, `dea track`) can command any voltage up to the channel's limit, so the pull-in
voltage of the model its controllers use (the config's, or the identified one of ``--model``) is compared with
that limit; an open-loop run (`dea sweep`, `dea sinusoid`, the records `dea identify` plays) with the peak of
what it commands on each axis. The model is the axis's with its terms beyond eq. (4) (``beyond_eq4``: the cubic
spring and the hysteresis change where it folds). A margin ``(U_pull - U) / U`` below ``axes[].pull_in_margin``
is refused, naming the axis, unless the run is allowed to (``allow_pull_in``, ``--allow-pull-in``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from pydantic import ValidationError

from ..config.case import CaseConfig, load_case
from ..config.sections import BeyondEq4, ModelSection, prediction_parameters
from ..config.yamlfile import load_yaml, read_text
from ..errors import DataError, DeaError
from ..model.stability import PullIn, pull_in
from ..results import Run

if TYPE_CHECKING:
    from .recording import SegmentPlan

__all__ = [
    "ALLOW_OPTION",
    "AxisPullIn",
    "check_pull_in",
    "file_pull_in",
    "identified_pull_in",
    "plan_peaks",
    "pull_in_margins",
]

ALLOW_OPTION = "--allow-pull-in"
"""The command-line option that runs anyway what the check refuses (``allow_pull_in=True`` in Python)."""


@dataclass(frozen=True)
class AxisPullIn:
    """One axis's static pull-in (``PullIn``) against the highest voltage a run can command there, and the margin
    its config asks for."""

    axis: str
    pull_in: PullIn
    required: float  # axes[].pull_in_margin, a fraction
    field: str  # where ``required`` is configured
    against: str  # what ``pull_in.limit_kv`` is: the voltage limit, or the peak of the records

    @property
    def refused(self) -> bool:
        """Whether the margin is below the one asked for (the run is refused unless allowed)."""
        margin = self.pull_in.margin
        return not math.isnan(margin) and margin < self.required

    def describe(self) -> str:
        """The axis's pull-in in words: the voltage, where, the margin over the limit and the one asked for."""
        r = self.pull_in
        if not r.exists:
            return f"axis {self.axis}: no pull-in at any voltage"
        if math.isinf(r.displacement_m):
            where = "no static equilibrium above it"
        else:
            where = f"at x = {1e3 * r.displacement_m:.3g} mm"
        text = f"axis {self.axis}: the model's pull-in (electromechanical instability) voltage is {r.voltage_kv:.3g} kV"
        if math.isnan(r.limit_kv):
            return f"{text} ({where})"
        side = "below" if r.margin < 0 else "above"
        return (
            f"{text} ({where}), {100 * abs(r.margin):.1f}% {side} the {r.limit_kv:.3g} kV {self.against} (margin "
            f"{100 * r.margin:.1f}%; {self.field} asks for at least {100 * self.required:.3g}%)"
        )


def pull_in_margins(
    case: CaseConfig, model: CaseConfig | None = None, peaks_kv: Sequence[float] | None = None
) -> list[AxisPullIn]:
    """Per axis of ``case`` (the rig's config: its limits and the margins asked for), the pull-in of ``model``'s
    axis (default: ``case``'s) with its terms beyond eq. (4), against the voltage limit or, for open-loop records,
    the peak each axis is commanded (``peaks_kv``; an axis commanded nothing is left out)."""
    mc = model or case
    rows = []
    for i, (a, ma) in enumerate(zip(case.axes, mc.axes)):
        limit, against = min(a.voltage_limit_kv, ma.voltage_limit_kv), "voltage limit"
        if peaks_kv is not None:
            if not peaks_kv[i] > 0:
                continue
            limit, against = min(float(peaks_kv[i]), limit), "peak of the records"
        result = pull_in(ma.prediction_parameters(), limit)
        rows.append(AxisPullIn(a.name, result, a.pull_in_margin, f"axes.{i}.pull_in_margin", against))
    return rows


def check_pull_in(
    case: CaseConfig,
    model: CaseConfig | None = None,
    peaks_kv: Sequence[float] | None = None,
    *,
    allow: bool = False,
) -> list[AxisPullIn]:
    """``pull_in_margins``, refused with one ``DeaError`` naming each axis whose margin is below the one asked for,
    unless ``allow``."""
    rows = pull_in_margins(case, model, peaks_kv)
    short = [r for r in rows if r.refused]
    if short and not allow:
        raise DeaError(
            "; ".join(r.describe() for r in short)
            + f": refused before arming (nothing was played); pass {ALLOW_OPTION} to run anyway"
        )
    return rows


def plan_peaks(plans: Sequence[SegmentPlan], n_axes: int) -> list[float]:
    """The highest voltage the segments command on each axis, kV (0 where none)."""
    peaks = np.zeros(n_axes)
    for p in plans:
        if len(p.u_cmd):
            peaks = np.maximum(peaks, np.max(np.asarray(p.u_cmd).reshape(len(p.u_cmd), -1), axis=0))
    return [float(v) for v in peaks]


def identified_pull_in(run: Run) -> list[AxisPullIn]:
    """The pull-in of each model an identify run found, against the voltage limits of the config it ran with."""
    text = run.attrs.get("identified_models_yaml")
    if not text:
        return []
    from .models import models_in

    case = CaseConfig.from_yaml(str(run.attrs["config_yaml"]), f"{run.path}: its config")
    return _with_models(case, models_in(str(text), f"{run.path}: its identified models"), str(run.path))


def file_pull_in(path: Path) -> list[AxisPullIn]:
    """The pull-in of the models in a file: an identify run (.h5), its ``.model.yaml`` (against the limits of the
    run file beside it, when there is one; else no margin) or a config."""
    from ..io.runfile import read_run

    if path.suffix == ".h5":
        run = read_run(path, with_data=False)
        if not run.attrs.get("identified_models_yaml"):
            raise DataError(f"{path}: not an identify run (no identified models)")
        return identified_pull_in(run)
    doc = load_yaml(read_text(path, str(path)), str(path))
    if not (isinstance(doc, dict) and set(doc) == {"axes"}):
        return pull_in_margins(load_case(path))
    beside = path.with_name(path.name.removesuffix(".model.yaml") + ".h5")
    case = None
    if path.name.endswith(".model.yaml") and beside.exists():
        case = CaseConfig.from_yaml(str(read_run(beside, with_data=False).attrs["config_yaml"]), str(beside))
    from .models import identified_models

    return _with_models(case, identified_models(path, "dea show"), str(path))


def _with_models(case: CaseConfig | None, models: dict[str, tuple[Any, ...]], source: str) -> list[AxisPullIn]:
    """The pull-in of each model given (axis name -> its `model` and `beyond_eq4` sections), against ``case``'s
    limits for that axis (none without a case, or for an axis it does not have)."""
    axes = {a.name: (i, a) for i, a in enumerate(case.axes)} if case is not None else {}
    rows = []
    for name, (model, extra, *_) in models.items():
        try:
            mp = prediction_parameters(
                ModelSection.model_validate(model), BeyondEq4.model_validate(extra) if extra else None
            )
        except ValidationError as e:
            raise DataError(f"{source}: axis {name}: not a model of eq. (4) ({e.error_count()} problems)") from None
        if name in axes:
            i, a = axes[name]
            result = pull_in(mp, a.voltage_limit_kv)
            rows.append(AxisPullIn(name, result, a.pull_in_margin, f"axes.{i}.pull_in_margin", "voltage limit"))
        else:
            rows.append(AxisPullIn(name, pull_in(mp), math.nan, "", "voltage limit"))
    return rows
