"""`dea reproduce`: the whole framework over the batch files, in the order a lab runs it.

Per case: the eq. (31) sweep (Fig. 6) -> eq. (32) records and identification (Tables I, II, Figs. 7-9) ->
EERLSMC gains tuned on the *identified* model (Table III) -> eq. (34) tracking, open loop against EERLSMC
with Table III and with the tuned gains (Tables IV, V, Figs. 10, 11) -> the critical triangle slope (beyond the
paper, `dea analyze-slope`) -> trajectories (Figs. 12, 13). Every
step writes its HDF5 run under ``<out>/runs`` and its figures under ``<out>/figures``; the report is
written by ``dea_cli.report``.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..config.case import CaseConfig, load_case
from ..errors import DataError, DeaError, interruption
from ..limits import check_seed
from ..workflows.characterize import sweep_plan, sweep_summary
from ..workflows.control import ControlRow, run_control
from ..workflows.controllers import default_controllers, make_controller
from ..workflows.identify import IdentifyReport, run_identify
from ..workflows.recording import record
from ..workflows.slope import STEPS, SlopeResult, analyze_slope
from ..workflows.track import RangeSource, TrackResult, run_track
from ..workflows.tune import TuneResult, tune_case
from .batch import BatchFile, Plan, merge_plan

__all__ = ["CaseOutcome", "Check", "Reproduction", "case_overrides", "check_out", "run_reproduce", "table_iii_only"]

Say = Callable[[str], None]


@dataclass
class Check:
    """One check of the report: what is checked, whether it holds, and the numbers behind it."""

    what: str
    ok: bool
    detail: str


@dataclass
class CaseOutcome:
    """What one case produced; a step that did not run leaves its field empty."""

    plan: Plan
    config: CaseConfig
    sweep_rows: list[dict[str, Any]] = field(default_factory=list)
    identify: IdentifyReport | None = None
    identified: CaseConfig | None = None
    tuned: list[TuneResult] = field(default_factory=list)
    control_rows: list[ControlRow] = field(default_factory=list)
    not_run: dict[str, str] = field(default_factory=dict)  # a variant beyond the paper that was refused -> why
    reference_ranges_m: dict[str, tuple[float, float]] = field(default_factory=dict)  # axis -> 0.1 Hz open loop
    tracks: list[TrackResult] = field(default_factory=list)
    slope: SlopeResult | None = None  # the critical triangle slope per axis (batches with ``slope: true``)
    figures: dict[int, list[Path]] = field(default_factory=dict)
    runs: list[Path] = field(default_factory=list)
    seconds: dict[str, float] = field(default_factory=dict)

    def add_figures(self, number: int, paths: Sequence[Path]) -> None:
        self.figures.setdefault(number, []).extend(paths)


@dataclass
class Reproduction:
    outcomes: list[CaseOutcome]
    batches: list[BatchFile]
    out: Path
    profile: str | None
    quick: bool
    seed: int | None
    planned: list[str] = field(default_factory=list)
    allow_pull_in: bool = False  # the pull-in check before arming overridden (``--allow-pull-in``)
    wall_s: float = 0.0
    interrupted: str = ""
    traceback: str = ""


def case_overrides(plan: Plan, profile: str | None, quick: bool, seed: int | None) -> list[str]:
    """The ``--set`` overrides of one case: the plant profile, the seed and, with ``quick``, shorter records."""
    out = [f"plant.profile={profile}"] if profile else []
    if seed is not None:
        out += [f"plant.seed={seed}", f"identify.seed={seed}"]
    if quick:
        q = plan.quick
        out += [
            f"experiments.sinusoid.cycles={q.sinusoid_cycles}",
            f"experiments.sinusoid.min_duration_s={q.sinusoid_min_duration_s}",
            f"experiments.sweep.T={q.sweep_T}",
            f"control.cycles={q.control_cycles}",
            f"control.min_duration_s={q.control_min_duration_s}",
            f"control.track_period_s={q.track_period_s}",
            "identify.refine_starts=1",
        ]
    return out


def _timed(outcome: CaseOutcome, step: str, fn: Callable[[], Any]) -> Any:
    t0 = time.perf_counter()
    try:
        return fn()
    finally:
        outcome.seconds[step] = outcome.seconds.get(step, 0.0) + time.perf_counter() - t0


def table_iii_only(case: CaseConfig) -> CaseConfig:
    """The config with its shipped retuned gains dropped: those were tuned on the Table I model, which is the
    simulated plant itself; a reproduction must not start from knowledge of the plant it identifies."""
    data = case.model_dump(mode="json")
    if data.get("control"):
        data["control"].update(retuned={}, gains="table_iii")
    return CaseConfig.model_validate(data)


def check_out(out: Path) -> None:
    """Refuse an ``out`` that is a file or already holds a reproduction (nothing is overwritten)."""
    if out.exists() and not out.is_dir():
        raise DeaError(f"--out {out}: is a file; give a directory")
    if (out / "report.md").exists() or any((out / "runs").glob("*.h5")):
        raise DeaError(f"--out {out}: already holds a reproduction; choose another directory (--out DIR)")


def _sweep_step(o: CaseOutcome, rep: Reproduction, say: Say) -> None:
    from .figures import save_figure, sweep_figure

    c = o.config
    say(f"{c.name}: eq. (31) sweep")
    path = rep.out / "runs" / f"sweep-{c.name}.h5"
    o.runs.append(path)
    run = _timed(
        o,
        "sweep",
        lambda: record(c, "sweep", sweep_plan(c), path=path, command="dea reproduce", allow_pull_in=rep.allow_pull_in),
    )
    o.sweep_rows = sweep_summary(run)
    o.add_figures(6, [save_figure(sweep_figure(run), rep.out / "figures" / f"fig6-sweep-{c.name}.png")])


def _identify_step(o: CaseOutcome, rep: Reproduction, say: Say) -> IdentifyReport:
    from .figures import identify_figures, save_figure, sinusoid_figure

    c, plan = o.config, o.plan
    trials = plan.quick.identify_trials if rep.quick else plan.identify_trials
    say(f"{c.name}: eq. (32) records and identification ({trials or c.identify.trials} trials per axis)")  # type: ignore[union-attr]
    path = rep.out / "runs" / f"identify-{c.name}.h5"
    o.runs.append(path)
    report = _timed(
        o,
        "identify",
        lambda: run_identify(c, trials=trials, command="dea reproduce", path=path, allow_pull_in=rep.allow_pull_in),
    )
    o.identify = report
    figs = rep.out / "figures"
    o.add_figures(7, [save_figure(sinusoid_figure(report.run), figs / f"fig7-sinusoids-{c.name}.png")])
    for fig in identify_figures(report.run):
        label = str(fig.get_label())  # fit_<axis> (Fig. 8) or forces_<axis> (Fig. 9), as new_figure set it
        number = 8 if label.startswith("fit_") else 9
        o.add_figures(number, [save_figure(fig, figs / f"fig{number}-{c.name}_{label}.png")])
    return report


def _buildable(o: CaseOutcome, mc: CaseConfig, variant: str, say: Say) -> bool:
    """Whether a variant beyond the paper can be built on the tuned model (its checks before arming pass); if
    not, it is left out of the case's tables with the reason (``CaseOutcome.not_run``) and the paper's law runs."""
    try:
        for i in range(len(mc.axes)):
            make_controller(mc, i, variant)
    except DeaError as e:
        o.not_run[variant] = str(e)
        say(f"{mc.name}: {variant} not run: {e}")
        return False
    return True


def _control_step(o: CaseOutcome, rep: Reproduction, mc: CaseConfig, say: Say) -> CaseConfig:
    from .figures import control_figures, save_figures

    c, plan, name = o.config, o.plan, o.config.name
    assert plan.control is not None
    if plan.control.tune:
        n, ens = plan.tuning(rep.quick)
        say(f"{name}: tuning EERLSMC on the identified model ({n} trials, ensemble {ens})")
        mc, o.tuned = _timed(
            o, "tune", lambda: tune_case(mc, trials=n, ensemble=ens, source=f"dea reproduce ({n} trials)", rig=c)
        )
        o.identified = mc
    variants = [v for v in plan.control.variants if _buildable(o, mc, v, say)]
    say(f"{name}: eq. (34) tracking, open loop, EERLSMC" + "".join(f", {v}" for v in variants))
    path = rep.out / "runs" / f"control-{name}.h5"
    o.runs.append(path)
    names = [*default_controllers(mc), *variants]
    result = _timed(
        o,
        "control",
        lambda: run_control(
            c, controllers=names, command="dea reproduce", model=mc, path=path, allow_pull_in=rep.allow_pull_in
        ),
    )
    o.control_rows = result.rows
    o.reference_ranges_m = result.ranges_m
    o.add_figures(10, save_figures(control_figures(result.run), rep.out / "figures" / f"fig10-control-{name}"))
    return mc


def _slope_step(o: CaseOutcome, rep: Reproduction, mc: CaseConfig, say: Say) -> None:
    """The critical triangle slope per axis on the rig, the controllers on the model the tracking uses, within the
    0.1 Hz open-loop ranges the control step measured (measured here when it did not run)."""
    from .figures import save_figures, slope_figures

    c, name = o.config, o.config.name
    steps = o.plan.quick.slope_steps if rep.quick else STEPS
    say(f"{name}: the critical triangle slope ({steps} bisection steps)")
    path = rep.out / "runs" / f"slope-{name}.h5"
    o.runs.append(path)
    ranges: RangeSource = [o.reference_ranges_m[a.name] for a in c.axes] if o.reference_ranges_m else "measured"

    def run() -> SlopeResult:  # timed with its figures: what the step adds to a reproduction
        r = analyze_slope(
            c,
            model=mc,
            ranges_m=ranges,
            steps=steps,
            command="dea reproduce",
            path=path,
            allow_pull_in=rep.allow_pull_in,
        )
        o.add_figures(12, save_figures(slope_figures(r.run), rep.out / "figures" / f"fig12-slope-{name}"))
        return r

    o.slope = _timed(o, "slope", run)


def _track_step(o: CaseOutcome, rep: Reproduction, mc: CaseConfig, traj: str, say: Say) -> None:
    from .figures import save_figures, track_figures

    c, name = o.config, o.config.name
    say(f"{name}: tracking {traj}")
    path = rep.out / "runs" / f"track-{name}-{traj}.h5"
    o.runs.append(path)
    ranges: RangeSource = [o.reference_ranges_m[a.name] for a in c.axes] if o.reference_ranges_m else "measured"
    r = _timed(
        o,
        "track",
        lambda: run_track(
            c, traj, command="dea reproduce", model=mc, ranges_m=ranges, path=path, allow_pull_in=rep.allow_pull_in
        ),
    )
    o.tracks.append(r)
    number = 13 if len(c.axes) == 2 else 12
    figs = track_figures(r.run, r.segment, f"{name}: EERLSMC, {traj} (Fig. {number})")
    for f in figs[1:]:
        f.set_label("xy")
    o.add_figures(number, save_figures(figs, rep.out / "figures" / f"fig{number}-{name}-{traj}"))


def _run_case(o: CaseOutcome, rep: Reproduction, say: Say) -> None:
    if o.plan.sweep:
        _sweep_step(o, rep, say)
    report = _identify_step(o, rep, say)
    if report.interrupted:
        raise KeyboardInterrupt(report.interrupted)
    mc = o.identified = table_iii_only(report.identified)  # gains come from Table III and this run's tuning only
    if o.plan.control is not None:
        mc = _control_step(o, rep, mc, say)
    if o.plan.slope:
        _slope_step(o, rep, mc, say)
    for traj in o.plan.track:
        _track_step(o, rep, mc, traj, say)


def run_reproduce(
    batches: Sequence[BatchFile],
    out: Path,
    *,
    profile: str | None = None,
    quick: bool = False,
    seed: int | None = None,
    cases: Sequence[str] | None = None,
    allow_pull_in: bool = False,
    say: Say = lambda _m: None,
) -> Reproduction:
    """Run every case of the batches (merged: each step once per case), or only ``cases`` among them; Ctrl-C
    stops after saving what ran. ``allow_pull_in`` runs every step even where the model's pull-in voltage comes
    within ``axes[].pull_in_margin`` of what it commands (each step refuses before arming otherwise)."""
    t0 = time.perf_counter()
    check_seed(seed, "--seed")
    plans = merge_plan(batches)
    if cases:
        known = [p.case for p in plans]
        unknown = [c for c in cases if c not in known]
        if unknown:
            raise DataError(f"--case {', '.join(unknown)}: not a case of these batches; allowed: {', '.join(known)}")
        plans = [p for p in plans if p.case in cases]
    configs = [load_case(case=p.case, overrides=case_overrides(p, profile, quick, seed)) for p in plans]  # fail early
    check_out(out)
    try:
        (out / "runs").mkdir(parents=True, exist_ok=True)
        (out / "figures").mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise DeaError(f"--out {out}: cannot create the report directories ({e})") from None
    rep = Reproduction(
        [], list(batches), out, profile, quick, seed, planned=[p.case for p in plans], allow_pull_in=allow_pull_in
    )
    try:
        for plan, c in zip(plans, configs):
            o = CaseOutcome(plan, c)
            rep.outcomes.append(o)
            _run_case(o, rep, say)
    except KeyboardInterrupt as e:
        rep.interrupted = interruption(e)
    except DeaError as e:  # e.g. a safety stop on a hardware rig: report what ran, then fail
        rep.interrupted = f"stopped by an error: {e}"
    except Exception as e:  # a bug: still report what ran; the CLI prints the traceback
        rep.interrupted = f"stopped by an unexpected error: {type(e).__name__}: {e}"
        rep.traceback = traceback.format_exc()
    rep.wall_s = time.perf_counter() - t0
    return rep
