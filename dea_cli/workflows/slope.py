"""`dea analyze-slope`: the critical slope of the triangle reference (Fig. 12A) per axis, by bisection over
simulated closed-loop runs, and what limits the loop there.

The paper restricts its triangles to 0.5, 2.0 and 3.0 mm/s (planar, conical, DEA-MES) and leaves "a comprehensive
analysis of the critical slope" to future work. Here, per axis, the slope of `dea track --traj triangle` is bisected
(log scale) for the steepest one whose e_rms (eq. (35), %, after the lead-in, as ``run_track`` measures it) stays
within a bound, by default the paper's 3.81 % (Fig. 12A). Every slope runs the compiled loop
(``dea_cli.sim.fastloop``) on a fresh simulated rig of the case with the same seed: the run `dea track --traj
triangle` makes with that slope and those reference ranges, sample for sample. At the critical slope it reports
the share of samples with U^2 clamped, the share at the amplifier's slew limit with the slew the ramps demand,
and T_R of eq. (27) against the triangle's half-period (``dea_cli.control.slope``).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np
import yaml

from ..backends import open_rig
from ..backends.sim import SimRig
from ..config.case import CaseConfig
from ..control.controllers import SlidingModeController
from ..control.controllers.sliding import EnhancedExponentialReachingLaw
from ..control.slope import (
    Bisection,
    SlopeLimits,
    bisect_slope,
    corner_reaching_time,
    ramp_slew,
    reaching_times,
    slew_fraction,
)
from ..errors import DeaError
from ..io.paper import paper_values
from ..model import required_voltage
from ..results import Run
from ..signals.metrics import tracking_errors
from ..signals.reference import Reference
from ..sim.fastloop import FastRun, fast_closed_loop, has_compiled_twin
from .controllers import control_section, make_controller, make_observers
from .pull_in import check_pull_in
from .recording import Recording, recording_subscribers, run_attrs
from .track import RangeSource, build_reference, given_ranges, measured_ranges

if TYPE_CHECKING:
    from typing_extensions import Unpack

__all__ = ["SLOPES_MM_PER_S", "STEPS", "SlopeAxis", "SlopeResult", "analyze_slope", "check_inputs", "paper_bound"]

SLOPES_MM_PER_S = (0.1, 100.0)
"""The slopes bisected by default, mm/s: from a fifth of the paper's gentlest (planar, 0.5) to where the triangle
of a millimetre's span turns in tens of milliseconds."""

STEPS = 10
"""Bisection steps after the two ends: the bracket ends (1000)^(1/1024), under 1 % wide."""


def paper_bound() -> float:
    """The paper's e_rms bound on its triangles (Fig. 12A), %: the default bound of the critical slope."""
    return float(paper_values()["text_figures"]["triangle_tracking_bound_pct"]["e_rms"])


@dataclass(frozen=True)
class SlopeAxis:
    """One axis's critical slope: the bisection (every slope tried with its e_rms), e_rms at the slope it reports,
    what limits the loop there (at the gentlest slope tried, when even that one is beyond the bound) and at the
    gentlest slope tried beyond the bound (None when none was)."""

    axis: str
    key: str  # the axis's key among the paper's (planar, conical, mes, 2dof_x, ...)
    bisection: Bisection
    e_rms_pct: float
    limits: SlopeLimits
    beyond: SlopeLimits | None

    @property
    def critical_m_per_s(self) -> float:
        """The steepest slope tried within the bound, m/s (NaN: none held)."""
        return self.bisection.critical

    @property
    def limited_by(self) -> str:
        """The limit with the largest share of the time where the bound breaks: at the gentlest slope tried
        beyond it (a limit can set in abruptly: a slow amplifier's limit cycle), else at the slope reported."""
        return (self.beyond or self.limits).limited_by


@dataclass
class SlopeResult:
    """What `dea analyze-slope` found: per axis the critical slope and its limits, the bound, and the run."""

    run: Run
    controller: str
    bound_pct: float
    axes: list[SlopeAxis]
    ranges_m: dict[str, tuple[float, float]]

    @property
    def path(self) -> Path | None:
        return self.run.path

    def plot(self) -> list[Any]:
        """e_rms against the slope per axis, the bound and the critical slope marked, and the tracking at the
        critical slope (Fig. 12A), as matplotlib Figures."""
        return self.run.plot()


@dataclass(frozen=True)
class _Trial:
    """One slope run: the reference, its lead-in, the compiled loop's record and e_rms per axis."""

    slope: float
    ref: Reference
    n0: int
    loop: FastRun
    e_rms: tuple[float, ...]


def check_inputs(bound_pct: float | None, slopes_mm_per_s: Sequence[float], steps: int) -> None:
    """Refuse a bound that is not a positive percentage, slopes not ``0 < lowest < highest`` (mm/s) or a number of
    bisection steps outside 0-40, with one clear error each (``DeaError``), before anything runs."""
    if bound_pct is not None and not (math.isfinite(bound_pct) and bound_pct > 0):
        raise DeaError(f"--bound {bound_pct:g}: the e_rms bound must be a positive number of percent")
    lo, hi = (float(s) for s in slopes_mm_per_s)
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
        raise DeaError(f"--slopes {lo:g} {hi:g}: need 0 < lowest < highest slope (mm/s)")
    if not 0 <= steps <= 40:
        raise DeaError(f"--steps {steps}: allowed are 0 to 40 bisection steps")


def _with_slope(mc: CaseConfig, slope: float) -> CaseConfig:
    """The model config with ``control.triangle_slope_m_per_s`` set to ``slope``."""
    c = control_section(mc).model_copy(update={"triangle_slope_m_per_s": slope})
    return mc.model_copy(update={"control": c})


def _loop(case: CaseConfig, mc: CaseConfig, controller: str, ref: Reference, seed: int | None) -> FastRun:
    """The compiled loop of ``controller`` (built on ``mc``) on a fresh simulated rig of ``case``."""
    ctls = [cast(SlidingModeController, make_controller(mc, i, controller)) for i in range(len(mc.axes))]
    return fast_closed_loop(SimRig(case, seed), ctls, make_observers(mc), ref)


def _limits(case: CaseConfig, mc: CaseConfig, controller: str, t: _Trial, i: int, seed: int | None) -> SlopeLimits:
    """What limits axis ``i`` at the trial's slope, after the lead-in. The clamped samples after the lead-in are
    the trial's less those of a run of the lead-in alone (the loop is causal and seeded: the same samples)."""
    n0, Ts, ref = t.n0, case.rig.Ts, t.ref
    lead = _loop(case, mc, controller, Reference(ref.x[:n0], ref.v[:n0], ref.a[:n0]), seed) if n0 else None
    clamped = float(t.loop.saturated[i]) - (float(lead.saturated[i]) if lead is not None else 0.0)
    after = max(t.loop.completed - n0, 1)
    slew = case.plant.amplifier.slew_rate_kv_per_s
    a = mc.axes[i]
    u2 = required_voltage(a.model.parameters(), ref.x[:, i], ref.v[:, i], ref.a[:, i], Ts)[n0:]
    ctl = cast(SlidingModeController, make_controller(mc, i, controller))
    law = cast(EnhancedExponentialReachingLaw, ctl.law)
    reached = reaching_times(t.loop.delta[n0:, i], ref.v[n0 : t.loop.completed, i], law.omega, Ts)
    return SlopeLimits(
        slope=t.slope,
        clamped_fraction=clamped / after,
        slew_fraction=slew_fraction(t.loop.u[n0:, i], slew * Ts),
        slew_demanded_kv_per_s=ramp_slew(u2, ref.a[n0:, i], Ts, a.voltage_limit_kv),
        slew_limit_kv_per_s=slew,
        reaching_time_s=corner_reaching_time(ctl, t.slope),
        reached_s=float(np.mean(reached)) if reached.size else math.nan,
        half_period_s=float(np.ptp(ref.x[n0:, i])) / t.slope,
    )


def analyze_slope(
    case: CaseConfig,
    *,
    bound_pct: float | None = None,
    controller: str = "eerlsmc",
    model: CaseConfig | None = None,
    ranges_m: RangeSource = "measured",
    slopes_mm_per_s: tuple[float, float] = SLOPES_MM_PER_S,
    steps: int = STEPS,
    allow_pull_in: bool = False,
    **recording: Unpack[Recording],
) -> SlopeResult:
    """The critical slope of the triangle reference per axis: the steepest whose e_rms stays within the bound.

    Parameters
    ----------
    case : CaseConfig
        The simulated rig's case (its ``plant.profile``: twin, lab or paper).
    bound_pct : float, optional
        The e_rms bound, % (default: the paper's on its triangles, Fig. 12A, 3.81 %).
    controller : str
        A controller the compiled loop runs: the EERLSMC (default, with the selected gains) or a variant of it.
    model : CaseConfig, optional
        The config whose models the controllers and observers use (default: ``case``).
    ranges_m : sequence of (float, float), "measured" or "model"
        Per axis, the range (min, max of x, m) the triangle spans ``control.span`` of: as `dea track`,
        ``"measured"`` (default) plays the 0.1 Hz open-loop record first (recorded in the run), ``"model"`` takes
        the range the model predicts for it.
    slopes_mm_per_s : (float, float)
        The lowest and highest slope bisected, mm/s.
    steps : int
        Bisection steps after the two ends (the bracket ends ``(high / low)^(2^-steps)`` wide).
    allow_pull_in : bool
        Run even when the controllers' model has its pull-in voltage within ``axes[].pull_in_margin`` of the
        voltage limit (refused before any run otherwise, as `dea track` refuses it).
    **recording : Recording
        ``seed`` (default: the config's ``plant.seed``), ``command``, ``path`` (an HDF5 file), ``subscribers``;
        the backend is the simulated rig (``sim``), never paced.

    Returns
    -------
    SlopeResult
        Per axis the critical slope (m/s; NaN when even the lowest slope is beyond the bound), e_rms at each slope
        tried, the limits at the critical slope; the run; ``.plot()`` draws e_rms against the slope.

    Examples
    --------
    >>> import dea_cli as dea
    >>> r = dea.analyze_slope(dea.load_case(case="conical"), steps=4)
    >>> [(a.axis, a.critical_m_per_s > 2e-3) for a in r.axes]   # above the paper's 2.0 mm/s
    [('x', True)]

    See Also
    --------
    [`run_track`][dea_cli.run_track]: one trajectory tracked, the triangle at ``control.triangle_slope_m_per_s``.
    """
    check_inputs(bound_pct, slopes_mm_per_s, steps)
    bound = paper_bound() if bound_pct is None else float(bound_pct)
    lo, hi = (float(s) for s in slopes_mm_per_s)
    if recording.get("backend", "sim") != "sim" or recording.get("realtime"):
        raise DeaError("the critical slope runs the compiled loop of the simulated rig: no other backend, not paced")
    mc = model or case
    check_pull_in(case, mc, allow=allow_pull_in)  # a closed loop can command the limit
    names = [a.name for a in case.axes]
    for i in range(len(names)):
        if not has_compiled_twin(make_controller(mc, i, controller)):
            raise DeaError(
                f"--controller {controller}: the critical slope runs the compiled loop, which covers the EERLSMC "
                "family (the enhanced exponential reaching law of eq. (13)) only"
            )
    seed = recording.get("seed")
    attrs = {**run_attrs(case, "slope", "sim", recording.get("command", ""), seed=seed), "trajectory": "triangle"}
    attrs |= {"controller": controller, "bound_pct": bound, "slopes_m_per_s": [lo * 1e-3, hi * 1e-3]}
    attrs["bisection_steps"] = int(steps)
    given = given_ranges(mc, ranges_m)
    trials: dict[float, _Trial] = {}
    with Run(attrs, recording_subscribers(recording)) as run:
        if given is None:  # the triangles span control.span of the 0.1 Hz open-loop ranges, as dea track measures
            with open_rig(case, "sim", seed=seed) as rig:
                given = measured_ranges(case, mc, rig, run)
        ranges = given
        run.set_attrs(reference_ranges_m_yaml=yaml.safe_dump({n: list(r) for n, r in zip(names, ranges)}))

        def trial(slope: float) -> _Trial:
            if slope not in trials:
                x_r, n0, _ = build_reference(_with_slope(mc, slope), "triangle", ranges_m=ranges)
                ref = Reference.from_samples(x_r, case.rig.Ts)
                loop = _loop(case, mc, controller, ref, seed)
                full = loop.completed == len(x_r)  # else the stroke left the sensor's range: beyond any bound
                e = tuple(
                    tracking_errors(x_r[n0:, i], loop.x[n0:, i])["e_rms"] if full else math.nan
                    for i in range(len(names))
                )
                trials[slope] = _Trial(slope, ref, n0, loop, e)
            return trials[slope]

        axes = []
        for i, a in enumerate(case.axes):
            b = bisect_slope(functools.partial(_axis_error, trial, i), bound, lo * 1e-3, hi * 1e-3, int(steps))
            t = trial(b.critical if math.isfinite(b.critical) else lo * 1e-3)
            over = trial(b.beyond) if math.isfinite(b.beyond) and b.beyond != t.slope else None
            past = _limits(case, mc, controller, over, i, seed) if over is not None else None
            found = SlopeAxis(a.name, case.axis_key(a), b, t.e_rms[i], _limits(case, mc, controller, t, i, seed), past)
            axes.append(found)
            _record_axis(run, found, t, controller)
        run.set_attrs(slope_yaml=yaml.safe_dump([_row(s) for s in axes], sort_keys=False))
    return SlopeResult(run, controller, bound, axes, dict(zip(names, ranges)))


def _axis_error(trial: Callable[[float], _Trial], i: int, slope: float) -> float:
    return trial(slope).e_rms[i]


def _limit_values(lim: SlopeLimits | None, prefix: str = "") -> dict[str, Any]:
    """The limits' fields (the amplifier's slew limit apart: one per row), NaN for none."""
    names = [f.name for f in dataclasses.fields(SlopeLimits) if f.name != "slew_limit_kv_per_s"]
    return {f"{prefix}{k}": getattr(lim, k) if lim is not None else math.nan for k in names}


def _row(s: SlopeAxis) -> dict[str, Any]:
    """An axis's result as plain values (the run's ``slope_yaml``, one row per axis): the limits at the slope
    reported, then (``beyond_*``) at the gentlest slope beyond the bound (NaN when none was tried)."""
    return {
        "axis": s.axis,
        "key": s.key,
        "critical_m_per_s": s.bisection.critical,
        "beyond_m_per_s": s.bisection.beyond,
        "e_rms_pct": s.e_rms_pct,
        "slew_limit_kv_per_s": s.limits.slew_limit_kv_per_s,
        "limited_by": s.limited_by,
        **_limit_values(s.limits),
        **_limit_values(s.beyond, "beyond_"),
    }


def _record_axis(run: Run, s: SlopeAxis, t: _Trial, controller: str) -> None:
    """The axis's bisection as a result group (every slope tried, in order, with e_rms) and the run at the slope it
    reports as a segment (the reference, x, the applied voltage, delta)."""
    tried = np.array(s.bisection.tried, dtype=float).reshape(-1, 2)
    attrs = {k: v for k, v in _row(s).items() if k != "axis"}
    run.add_group(f"slope/{s.axis}", attrs, {"slope_m_per_s": tried[:, 0], "e_rms_pct": tried[:, 1]})
    n, Ts = t.loop.completed, float(run.attrs["Ts"])
    seg_attrs: dict[str, Any] = {"kind": "critical_slope", "axis": s.axis, "controller": controller}
    seg_attrs |= {"trajectory": "triangle", "slope_m_per_s": t.slope, "lead_in_samples": t.n0}
    data = {
        "t": (np.arange(n) * Ts, "s"),
        "x_r": (t.ref.x[:n], "m"),
        "x": (t.loop.x, "m"),
        "u": (t.loop.u, "kV"),
        "delta": (t.loop.delta, "m/s"),
    }
    run.add_segment(f"critical_{s.axis}", seg_attrs, data)
