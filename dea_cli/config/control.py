"""The `control` section of a case config: tracking settings, the EERLSMC gain sets, and one gains section per
controller of the registry (``control.<controller>.<axis>``)."""

from __future__ import annotations

from types import GenericAlias
from typing import TYPE_CHECKING, Any, Literal, TypeAlias

from pydantic import Field, create_model, model_validator

from ..control.controllers import CONTROLLERS, EerlsmcGains
from ..limits import MAX_LIST
from ..names import VELOCITY_ESTIMATORS
from ..validated import FieldProblem, Pos, Strict

__all__ = ["GAIN_SETS", "ControlSection", "RetunedGains"]


class RetunedGains(Strict):
    """EERLSMC gains retuned by `dea control --tune` (the rest of the set stays Table III's)."""

    lam: Pos
    K1: Pos
    K2: Pos
    omega: Pos
    source: str = Field("", description="how they were tuned (command, ensemble, seed)")


GAIN_SETS = ("table_iii", "retuned")


class _ControlBase(Strict):
    """Trajectory tracking (Section IV-B iii)."""

    if TYPE_CHECKING:  # a field ``_control_section`` adds (the required controller's), declared for mypy only
        eerlsmc: dict[str, EerlsmcGains]

    frequencies_hz: list[Pos] = Field(
        min_length=1, max_length=MAX_LIST, description="eq. (34) frequencies (Table IV / V)"
    )
    cycles: Pos = Field(3.0, description="cycles tracked at each frequency")
    min_duration_s: Pos = Field(5.0, description="shortest record, s")
    span: float = Field(0.8, gt=0, le=1, description="reference span as a fraction of the 0.1 Hz open-loop stroke")
    u_margin: float = Field(0.9, gt=0, le=1, description="a reference may need at most this fraction of the limit")
    velocity: Literal[VELOCITY_ESTIMATORS] = Field("alpha_beta", description="velocity estimator")  # type: ignore[valid-type]
    velocity_bandwidth_hz: Pos = 40.0
    hold_m: float = Field(1e-3, description="2-DOF: the other axis holds this displacement under control, m")
    triangle_slope_m_per_s: Pos = Field(
        2e-3, description="slope limit of triangle references (the paper: 0.5, 2.0, 3.0 mm/s), m/s"
    )
    track_period_s: Pos = Field(10.0, description="period of `dea track` trajectories, s")
    tune_sensor_lag_s: tuple[float, float] = Field(
        (0.0, 1e-3),
        description="sensor lag range of the `--tune` ensemble's perturbed plants (each draws one, uniform), s; "
        "a laser sensor's averaging and output filters (LK-H085: at most 1 ms at a 1 kHz loop)",
    )
    retuned: dict[str, RetunedGains] = Field(
        default_factory=dict, description="per axis name: lambda, K1, K2, omega retuned for a 1 ms loop"
    )
    gains: Literal["table_iii", "retuned"] = Field(
        "table_iii", description="the EERLSMC gain set `--controller eerlsmc` uses"
    )

    @model_validator(mode="after")
    def _gain_sets(self) -> _ControlBase:
        lo, hi = self.tune_sensor_lag_s
        if not 0 <= lo <= hi <= 0.1:
            raise FieldProblem("tune_sensor_lag_s", f"needs 0 <= min <= max <= 0.1 s, got [{lo:g}, {hi:g}]")
        eerlsmc = self.eerlsmc
        for name in self.retuned:
            if name not in eerlsmc:
                raise FieldProblem(f"retuned.{name}", f"no axis {name!r} under control.eerlsmc")
        if self.gains == "retuned":
            missing = [n for n in eerlsmc if n not in self.retuned]
            if missing:
                raise FieldProblem("gains", f"'retuned' needs control.retuned for axis {', '.join(missing)}")
        return self

    def gain_set(self, axis: str, which: str | None = None) -> EerlsmcGains:
        """The EERLSMC gains of an axis: Table III, or Table III with the retuned lambda, K1, K2, omega."""
        which = which or self.gains
        e = self.eerlsmc[axis]
        if which not in GAIN_SETS:
            raise ValueError(f"gain set {which!r}: allowed are {', '.join(GAIN_SETS)}")
        if which == "table_iii":
            return e
        r = self.retuned[axis]
        return e.model_copy(update={"lam": r.lam, "K1": r.K1, "K2": r.K2, "omega": r.omega})

    def section_gains(self, section: str) -> dict[str, Strict]:
        """The per-axis gains of a controller section (``eerlsmc``, ``pid``, ...)."""
        return dict(getattr(self, section))


def _control_section() -> type[_ControlBase]:
    """The `control` section: the common settings and one gains section per registered controller."""
    fields: dict[str, Any] = {}
    for spec in CONTROLLERS:
        if spec.gains_section == spec.name:
            default: Any = ... if spec.required else {}
            gains = GenericAlias(dict, (str, spec.gains))  # dict[str, spec.gains], built at runtime
            fields[spec.name] = (gains, Field(default, description=f"per axis name: {spec.summary}"))
    return create_model("ControlSection", __base__=_ControlBase, __doc__=_ControlBase.__doc__, **fields)


if TYPE_CHECKING:
    # What mypy knows of the model built at runtime: the common settings and the eerlsmc gains (the other
    # controllers' sections, one per registry entry, are read by name: ``section_gains``).
    ControlSection: TypeAlias = _ControlBase
else:
    ControlSection = _control_section()
