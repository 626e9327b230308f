"""`dea identify`, `dea control`, `dea track`: identification and closed-loop commands."""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape

from ..config.case import CaseConfig
from ..config.identify import INTERVAL_METHODS
from ..errors import DeaError
from ..identify.samplers import SAMPLER_NAMES
from ..io.runfile import check_writable
from ..limits import MAX_ENSEMBLE, MAX_TRIALS
from ..signals.trajectories import TRAJECTORIES
from ..workflows.controllers import controller_choices
from .common import (
    FORMATS,
    BackendOpt,
    CaseOpt,
    ConfigArg,
    DpiOpt,
    FormatOpt,
    ModelOpt,
    OutOpt,
    PlotOpt,
    ProfileOpt,
    RealtimeOpt,
    SeedOpt,
    SetOpt,
    _case,
    _command,
    _model_case,
    app,
    choice,
    cut_short_kept,
    reports_errors,
    run_writer,
    save_figures,
    write_new,
)
from .console import ProgressBar, console, err_console
from .identify_report import report_identify, say_run_file
from .tables import control_table, track_table


def _reference_ranges(ranges_m: dict[str, tuple[float, float]], source: str | None = None) -> str:
    """The range each axis's references were built in: by default what it reached in its 0.1 Hz open-loop record."""
    spans = ", ".join(f"{a} {1e3 * lo:.3g}-{1e3 * hi:.3g} mm" for a, (lo, hi) in ranges_m.items())
    return f"references within the {source or '0.1 Hz open-loop'} range: {spans}"


def _tuned(
    mc: CaseConfig, trials: int, ensemble: int, path: Path, controller: str = "eerlsmc", rig: CaseConfig | None = None
) -> CaseConfig:
    """Tune every axis's ``controller`` (dea control --tune), print the gains beside the configured ones, save
    them as ``<run>.gains.yaml``, return the config with them (for the EERLSMC selected as ``control.retuned``).
    ``rig``: the simulated rig's case, on which the tuned set is checked against the configured one first."""
    import yaml
    from rich.table import Table

    from ..workflows.controllers import controller_spec
    from ..workflows.tune import BANDWIDTH, tune_case
    from .console import TrialsBars

    section = controller_spec(controller).gains_section
    bars = TrialsBars(f"tune {controller}")
    source = f"{_command()} ({trials} trials, ensemble {ensemble}, spread 0.05)"
    try:
        mc, results = tune_case(
            mc,
            controller=controller,
            trials=trials,
            ensemble=ensemble,
            spread=0.05,
            source=source,
            progress=bars,
            rig=rig,
        )
    finally:
        bars.close()
    start = "Table III" if section == "eerlsmc" else "configured"
    t = Table(title=f"{controller} gains: {start} and tuned here")
    for h in ("axis", "gain", start, "tuned"):
        t.add_column(h, justify="right")
    for r in results:
        for k in r.gains:
            t.add_row(r.axis, k, f"{r.table_iii[k]:.4g}", f"{r.gains[k]:.4g}")
        t.add_row(r.axis, "objective", f"{r.objective_table_iii:.3g}", f"{r.objective:.3g}")
        if r.rig_objective == r.rig_objective:  # checked on the rig
            t.add_row(r.axis, "on the rig", f"{r.rig_objective_start:.3g}", f"{r.rig_objective:.3g}")
        if r.kept_start:
            t.add_row(r.axis, "used", f"{start} (the tuned set did worse on the rig)", "")
    r0 = results[0]
    t.caption = (
        f"objective: mean e_rms (%) (+ C_rms of held axes) over axes, frequencies and {r0.ensemble} plants (the "
        f"model's twin, {r0.ensemble - 1} with parameters scaled by exp({r0.spread:g} N(0,1)), each with a sensor "
        "lag from control.tune_sensor_lag_s) + chattering and clamp penalties; on the rig: the best of the search's "
        "finalists there"
    )
    console.print(t)
    gains_path = path.with_suffix(f".{controller}.gains.yaml" if section != "eerlsmc" else ".gains.yaml")
    searched = [k for k in (BANDWIDTH,) if k in results[0].gains]
    write_new(gains_path, yaml.safe_dump({"control": _tuned_section(mc, section, searched)}, sort_keys=False))
    console.print(f"tuned gains: {gains_path} (paste under the config's `control`)")
    return mc


def _tuned_section(mc: CaseConfig, section: str, shared: list[str]) -> dict[str, object]:
    """What a tuning saves under ``control``: the EERLSMC's retuned sets (selected) or the controller's section,
    and the ``shared`` control settings searched with them (the velocity estimator's bandwidth)."""
    assert mc.control is not None
    if section == "eerlsmc":
        out: dict[str, object] = {
            "gains": "retuned",
            "retuned": {n: g.model_dump() for n, g in mc.control.retuned.items()},
        }
    else:
        out = {section: {n: g.model_dump() for n, g in mc.control.section_gains(section).items()}}
    for k in shared:
        out[k] = getattr(mc.control, k)
    return out


# long: the signature is the command's 20 options; the body is 30 lines
@app.command(
    epilog="Example: dea identify configs/conical.yaml   |   dea identify --case mes --data runs/a.h5 --trials 400"
)
@reports_errors
def identify(
    config: ConfigArg = None,
    case: CaseOpt = None,
    data: Annotated[
        list[Path] | None,
        typer.Option(
            "--data", help="fit these records (.h5 runs or .csv) instead of recording on the rig (repeatable)"
        ),
    ] = None,
    validate: Annotated[list[Path] | None, typer.Option("--validate", help="held-out records (repeatable)")] = None,
    x_unit: Annotated[str, typer.Option("--x-unit", help="unit of x in CSV files: m or mm")] = "m",
    u_unit: Annotated[str, typer.Option("--u-unit", help="unit of u in CSV files: kV or V")] = "kV",
    trials: Annotated[
        int | None,
        typer.Option(
            "--trials",
            min=1,
            max=MAX_TRIALS,
            help="optimizer trials per axis, all of them (no stop at a plateau)",
        ),
    ] = None,
    sampler: Annotated[
        str | None, typer.Option("--sampler", help=f"optuna sampler: {', '.join(SAMPLER_NAMES)} (gp needs PyTorch)")
    ] = None,
    sampler_seed: Annotated[int | None, typer.Option("--sampler-seed", help="seed of the sampler")] = None,
    storage: Annotated[
        str | None,
        typer.Option(
            "--storage", help="optuna storage: sqlite:///file.db, postgresql://..., journal:PATH (resumable, shareable)"
        ),
    ] = None,
    study_name: Annotated[str | None, typer.Option("--study-name", help="name of the optuna study")] = None,
    write_config: Annotated[
        Path | None, typer.Option("--write-config", help="write a complete config with the identified models here")
    ] = None,
    intervals: Annotated[
        str | None,
        typer.Option("--intervals", help="95% CIs: linearized (fast) or bootstrap (~ one refinement per replicate)"),
    ] = None,
    set_: SetOpt = None,
    profile: ProfileOpt = None,
    backend: BackendOpt = "sim",
    seed: SeedOpt = None,
    realtime: RealtimeOpt = False,
    out: OutOpt = Path("runs"),
    plot: PlotOpt = True,
    fmt: FormatOpt = "png",
    dpi: DpiOpt = 110,
) -> None:
    """Identify the model of eq. (4): eq. (32) on the rig (or recorded data), Bayesian optimization of
    eq. (33), least-squares refinement; e_m / e_rms of eq. (35) beside Table II (Figs. 8, 9)."""
    from ..workflows.identify import run_identify
    from .console import TrialsBars

    choice("--format", fmt, FORMATS)
    if intervals is not None:
        set_ = [*(set_ or []), f"identify.intervals={choice('--intervals', intervals, INTERVAL_METHODS)}"]
    c = _case(config, case, set_, profile, seed)
    if write_config is not None and write_config.exists():
        raise DeaError(f"--write-config {write_config}: exists already; choose a new path (nothing is overwritten)")
    if write_config is not None:
        check_writable(write_config, "--write-config")
    writer = run_writer(out, "identify", c, plot=plot, fmt=fmt, model_yaml=True)
    bars, bar = TrialsBars(), ProgressBar(f"record {c.name}")
    with cut_short_kept(writer), contextlib.closing(bars), contextlib.closing(bar):
        report = run_identify(
            c,
            data=data or (),
            validate=validate or (),
            x_unit=x_unit,
            u_unit=u_unit,
            trials=trials,
            sampler=sampler,
            sampler_seed=sampler_seed,
            storage=storage,
            study_name=study_name,
            backend=backend,
            realtime=realtime,
            command=_command(),
            subscribers=[writer, bar],
            trials_progress=bars,
            stage_progress=bars.stage,
        )
    path = writer.path
    report_identify(report, path, write_config)
    if plot:
        save_figures(report.plot(), path, fmt, dpi)
    if report.interrupted:
        err_console.print(
            f"[yellow]cut short[/yellow]: {escape(report.interrupted)}; the best result found so far is kept "
            "(run marked aborted)"
        )
        raise typer.Exit(130)


def _checked_gains(mc: CaseConfig, analyze: bool, controllers: list[str] | None = None) -> bool:
    """Warn where a controller's sampled loop or the EERLSMC's boundary layer rings on this loop; with ``analyze``
    print the sampled-loop check of every controller, the Section III-B checks and T_R of eq. (27) (and say the
    command is done)."""
    from ..workflows.controllers import analyze as analyze_case
    from ..workflows.controllers import gain_warnings, loop_checks

    for w in gain_warnings(mc, controllers):
        err_console.print(f"[yellow]warning[/yellow]: {escape(w)}", soft_wrap=True)
    if analyze:
        for r in loop_checks(mc):
            radius = r["radius"]
            what = r["note"] if radius is None else f"spectral radius {radius:.6g}, " + _margin(r["lag_margin_s"])
            eso = f"; observer bandwidth omega_o = {r['omega_o']:.4g} rad/s" if "omega_o" in r else ""
            console.print(f"{r['controller']}, axis {r['axis']}: {escape(what)}{eso}", soft_wrap=True)
        for r in analyze_case(mc):
            console.print(
                f"axis {r['axis']} ({r['form']} form): {r['conditions']}; g Ts = {r['gTs_printed']:.3g} "
                f"(printed), {r['gTs_delta_rate']:.3g} (delta_rate); reaching time bound T_R = "
                f"{r['T_R_s']:.3g} s for delta_0 = {r['delta0']:.3g} (eq. 27)"
            )
    return analyze


def _margin(lag_s: float) -> str:
    from ..control.stability import LAG_CHECKED_S

    if lag_s >= LAG_CHECKED_S:
        return f"settles with every sensor lag up to {1e3 * LAG_CHECKED_S:g} ms"
    return f"rings from a sensor lag of {1e3 * lag_s:.3g} ms" if lag_s > 0 else "rings with no sensor lag"


@app.command(
    epilog="Example: dea control configs/2dof.yaml   |   dea control --case mes --controller pid --controller eerlsmc"
)
@reports_errors
def control(
    config: ConfigArg = None,
    case: CaseOpt = None,
    controller: Annotated[
        list[str] | None,
        typer.Option(
            "--controller",
            help=f"one of {', '.join(controller_choices())} (eerlsmc: the selected gain set); repeatable "
            "(default: the EERLSMC with each shipped gain set)",
        ),
    ] = None,
    freq: Annotated[list[float] | None, typer.Option("--freq", help="frequency, Hz (repeatable)")] = None,
    set_: SetOpt = None,
    profile: ProfileOpt = None,
    backend: BackendOpt = "sim",
    seed: SeedOpt = None,
    realtime: RealtimeOpt = False,
    out: OutOpt = Path("runs"),
    plot: PlotOpt = True,
    fmt: FormatOpt = "png",
    dpi: DpiOpt = 110,
    analyze: Annotated[bool, typer.Option("--analyze", help="print the stability checks and T_R of eq. (27)")] = False,
    model: ModelOpt = None,
    tune: Annotated[bool, typer.Option("--tune", help="tune the EERLSMC gains on the model's simulated loop")] = False,
    tune_trials: Annotated[
        int, typer.Option("--tune-trials", min=1, max=MAX_TRIALS, help="optuna trials per axis")
    ] = 60,
    tune_ensemble: Annotated[
        int,
        typer.Option(
            "--tune-ensemble", min=1, max=MAX_ENSEMBLE, help="plants tuned on: the model's twin + perturbed ones"
        ),
    ] = 6,
) -> None:
    """Eq. (34) tracking at the config's frequencies: open loop against the controllers (Tables IV and V)."""
    from ..workflows.control import run_control
    from ..workflows.controllers import controller_spec

    choice("--format", fmt, FORMATS)
    c = _case(config, case, set_, profile, seed)
    mc = _model_case(c, model)
    if _checked_gains(mc, analyze, controller or None):
        return
    writer = run_writer(out, "control", c, plot=plot, fmt=fmt)
    path = writer.path
    if tune:  # every controller asked for that has gains of its own (the EERLSMC by default)
        for name in dict.fromkeys(n.partition(":")[0] for n in controller or ["eerlsmc"]):
            if controller_spec(name).tunable:
                mc = _tuned(mc, tune_trials, tune_ensemble, path, name, rig=c if backend == "sim" else None)
    bar = ProgressBar(f"control {c.name}")
    with cut_short_kept(writer), contextlib.closing(bar):
        result = run_control(
            c,
            controllers=controller or None,
            frequencies=freq,
            model=mc,
            backend=backend,
            realtime=realtime,
            command=_command(),
            subscribers=[writer, bar],
        )
    console.print(control_table(result.rows, c.name), _reference_ranges(result.ranges_m), sep="\n")
    say_run_file(writer.path, result.run)
    if plot:
        save_figures(result.plot(), writer.path, fmt, dpi)


# long: the signature is the command's 19 options; the body is 30 lines
@app.command(epilog="Example: dea track --traj triangle   |   dea track --case 2dof --traj butterfly")
@reports_errors
def track(
    config: ConfigArg = None,
    case: CaseOpt = None,
    traj: Annotated[
        str,
        typer.Option(
            "--traj",
            help=f"{', '.join(s.name for s in TRAJECTORIES if s.axes == 1)}; 2-DOF: "
            f"{', '.join(s.name for s in TRAJECTORIES if s.axes == 2)}; or a CSV file (t, x[, y])",
        ),
    ] = "triangle",
    controller: Annotated[
        str, typer.Option("--controller", help=f"one of {', '.join(controller_choices())}")
    ] = "eerlsmc",
    x_unit: Annotated[str, typer.Option("--x-unit", help="unit of x in a CSV trajectory: m or mm")] = "m",
    model_range: Annotated[
        bool,
        typer.Option(
            "--model-range",
            help="span the range the model predicts for the 0.1 Hz open-loop record instead of measuring it first",
        ),
    ] = False,
    allow_saturation: Annotated[
        bool,
        typer.Option(
            "--allow-saturation", help="play a trajectory beyond the actuator's range (refused otherwise), saturated"
        ),
    ] = False,
    set_: SetOpt = None,
    profile: ProfileOpt = None,
    backend: BackendOpt = "sim",
    seed: SeedOpt = None,
    realtime: RealtimeOpt = False,
    out: OutOpt = Path("runs"),
    plot: PlotOpt = True,
    fmt: FormatOpt = "png",
    dpi: DpiOpt = 110,
    model: ModelOpt = None,
) -> None:
    """Track a trajectory with one controller (Figs. 10-13); the packaged conical DEA without a config.

    A 0.1 Hz open-loop record is played first: the trajectory spans control.span of the range it reached, and a
    CSV trajectory beyond that range is refused before it is played."""
    from ..workflows.track import run_track

    choice("--format", fmt, FORMATS)
    if config is None and case is None:
        case = "conical"
    c = _case(config, case, set_, profile, seed)
    mc = _model_case(c, model)
    _checked_gains(mc, False, [controller])
    writer = run_writer(out, "track", c, plot=plot, fmt=fmt)
    bar = ProgressBar(f"track {c.name}")
    with cut_short_kept(writer), contextlib.closing(bar):
        r = run_track(
            c,
            traj,
            controller=controller,
            x_unit=x_unit,
            model=mc,
            ranges_m="model" if model_range else "measured",
            allow_saturation=allow_saturation,
            backend=backend,
            realtime=realtime,
            command=_command(),
            subscribers=[writer, bar],
        )
    path = writer.path
    for w in r.feasibility:
        err_console.print(f"[yellow]warning[/yellow]: {escape(w)}", soft_wrap=True)
    console.print(
        track_table(r.run), _reference_ranges(r.ranges_m, "model's predicted 0.1 Hz" if model_range else None), sep="\n"
    )
    if r.closure is not None:
        console.print(f"the drawing closes on itself within {100 * r.closure:.2f}% of its size")
    say_run_file(path, r.run)
    if plot:
        save_figures(r.plot(), path, fmt, dpi)
