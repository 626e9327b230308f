"""`dea identify`, `dea control`, `dea track`: identification and closed-loop commands."""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape

from ..errors import DeaError
from ..limits import MAX_ENSEMBLE, MAX_TRIALS
from ..names import FORMATS, INTERVAL_METHODS, STRUCTURES
from .app import app, registered_names
from .common import (
    AllowPullInOpt,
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
    choice,
    completes,
    cut_short_kept,
    reports_errors,
    run_writer,
    save_figures,
)
from .console import ProgressBar, console, err_console
from .live import LiveOpt, fan_out, followers, live_session


def _reference_ranges(ranges_m: dict[str, tuple[float, float]], source: str | None = None) -> str:
    """The range each axis's references were built in: by default what it reached in its 0.1 Hz open-loop record."""
    spans = ", ".join(f"{a} {1e3 * lo:.3g}-{1e3 * hi:.3g} mm" for a, (lo, hi) in ranges_m.items())
    return f"references within the {source or '0.1 Hz open-loop'} range: {spans}"


@app.command(
    epilog="Example: dea identify configs/conical.yaml   |   dea identify --case mes --data runs/a.h5 --trials 400",
)
@reports_errors
def identify(
    config: ConfigArg = None,
    case: CaseOpt = None,
    data: Annotated[
        list[Path] | None,
        typer.Option(
            "--data",
            help="fit these records instead of recording on the rig (repeatable): .h5 runs, or a lab's files: "
            ".csv/.tsv/.txt (, ; or tab, decimal comma), MATLAB .mat (v5, v7.3, dSPACE), LabVIEW .tdms",
        ),
    ] = None,
    validate: Annotated[list[Path] | None, typer.Option("--validate", help="held-out records (repeatable)")] = None,
    x_unit: Annotated[str, typer.Option("--x-unit", help="unit of x in data files that name none: m, mm or um")] = "m",
    u_unit: Annotated[str, typer.Option("--u-unit", help="unit of u in data files that name none: kV or V")] = "kV",
    columns: Annotated[
        str | None,
        typer.Option(
            "--columns",
            help="the data files' column (.mat variable, .tdms group/channel) of each role, by name or 0-based "
            "index: t=0,u=2,x='Laser (mm)' (2-DOF: t, u_x, x_x, u_y, x_y); roles not given are found by name",
        ),
    ] = None,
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
        str | None,
        typer.Option(
            "--sampler",
            help="optuna sampler: {samplers} (gp needs PyTorch)",
            autocompletion=completes(lambda: registered_names("samplers")),
        ),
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
        typer.Option(
            "--intervals",
            help="95% CIs: linearized (fast) or bootstrap (~ one refinement per replicate)",
            autocompletion=completes(lambda: INTERVAL_METHODS),
        ),
    ] = None,
    structure: Annotated[
        str | None,
        typer.Option(
            "--structure",
            help="fixed: the config's units; auto: 1 to 6 units, then the config's candidate terms beyond eq. (4) "
            "(second mode, cubic, hysteresis), the one with the best held-out error kept and the margin shown",
            autocompletion=completes(lambda: STRUCTURES),
        ),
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
    allow_pull_in: AllowPullInOpt = False,
    live: LiveOpt = None,
) -> None:
    """Identify the model of eq. (4): eq. (32) on the rig (or recorded data), Bayesian optimization of
    eq. (33), least-squares refinement; e_m / e_rms of eq. (35) beside Table II (Figs. 8, 9)."""
    from ..io.columns import UNITS
    from ..io.runfile import check_writable
    from ..workflows.identify import run_identify
    from .console import TrialsBars
    from .identify_report import report_identify

    choice("--format", fmt, FORMATS)
    choice("--x-unit", x_unit, list(UNITS["x"]))  # refused even when no file needs it
    choice("--u-unit", u_unit, list(UNITS["u"]))
    if intervals is not None:
        set_ = [*(set_ or []), f"identify.intervals={choice('--intervals', intervals, INTERVAL_METHODS)}"]
    if structure is not None:
        set_ = [*(set_ or []), f"identify.structure={choice('--structure', structure, STRUCTURES)}"]
    c = _case(config, case, set_, profile, seed)
    if write_config is not None and write_config.exists():
        raise DeaError(f"--write-config {write_config}: exists already; choose a new path (nothing is overwritten)")
    if write_config is not None:
        check_writable(write_config, "--write-config")
    writer = run_writer(out, "identify", c, plot=plot, fmt=fmt, model_yaml=True)
    bars, bar = TrialsBars(), ProgressBar(f"record {c.name}")
    with live_session(live) as view, cut_short_kept(writer), contextlib.closing(bars), contextlib.closing(bar):
        report = run_identify(
            c,
            data=data or (),
            validate=validate or (),
            x_unit=x_unit,
            u_unit=u_unit,
            columns=columns,
            trials=trials,
            sampler=sampler,
            sampler_seed=sampler_seed,
            storage=storage,
            study_name=study_name,
            backend=backend,
            realtime=realtime,
            command=_command(),
            subscribers=[writer, bar, *followers(view)],
            trials_progress=fan_out(bars, view.trials_progress if view else None),
            stage_progress=fan_out(bars.stage, view.stage_progress if view else None),
            allow_pull_in=allow_pull_in,
        )
    path = writer.path
    report_identify(report, path, write_config)
    if plot:
        save_figures(report.plot, path, fmt, dpi)
    if report.interrupted:
        err_console.print(
            f"[yellow]cut short[/yellow]: {escape(report.interrupted)}; the best result found so far is kept "
            "(run marked aborted)"
        )
        raise typer.Exit(130)


@app.command(
    epilog="Example: dea control configs/2dof.yaml   |   dea control --case mes --controller pid --controller eerlsmc",
)
@reports_errors
def control(
    config: ConfigArg = None,
    case: CaseOpt = None,
    controller: Annotated[
        list[str] | None,
        typer.Option(
            "--controller",
            autocompletion=completes(lambda: registered_names("controllers")),
            help="one of {controllers} (eerlsmc: the selected gain set); repeatable "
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
    allow_pull_in: AllowPullInOpt = False,
    live: LiveOpt = None,
) -> None:
    """Eq. (34) tracking at the config's frequencies: open loop against the controllers (Tables IV and V)."""
    from ..workflows.control import run_control
    from ..workflows.controllers import controller_spec
    from ..workflows.pull_in import check_pull_in
    from .gains import checked_gains, tuned_gains
    from .identify_report import say_run_file
    from .tables import control_table

    choice("--format", fmt, FORMATS)
    c = _case(config, case, set_, profile, seed)
    mc = _model_case(c, model)
    if checked_gains(mc, analyze, controller or None):
        return
    writer = run_writer(out, "control", c, plot=plot, fmt=fmt)
    path = writer.path
    if tune:  # every controller asked for that has gains of its own (the EERLSMC by default)
        check_pull_in(c, mc, allow=allow_pull_in)  # before the tuning, not after it
        for name in dict.fromkeys(n.partition(":")[0] for n in controller or ["eerlsmc"]):
            if controller_spec(name).tunable:
                mc = tuned_gains(mc, tune_trials, tune_ensemble, path, name, rig=c if backend == "sim" else None)
    bar = ProgressBar(f"control {c.name}")
    with live_session(live) as view, cut_short_kept(writer), contextlib.closing(bar):
        result = run_control(
            c,
            controllers=controller or None,
            frequencies=freq,
            model=mc,
            allow_pull_in=allow_pull_in,
            backend=backend,
            realtime=realtime,
            command=_command(),
            subscribers=[writer, bar, *followers(view)],
        )
    console.print(control_table(result.rows, c.name), _reference_ranges(result.ranges_m), sep="\n")
    say_run_file(writer.path, result.run)
    if plot:
        save_figures(result.plot, writer.path, fmt, dpi)


@app.command(epilog="Example: dea track --traj triangle   |   dea track --case 2dof --traj butterfly")
@reports_errors
def track(
    config: ConfigArg = None,
    case: CaseOpt = None,
    traj: Annotated[
        str,
        typer.Option(
            "--traj",
            help="{trajectories}; 2-DOF: {trajectories_2dof}; or a CSV file (t, x[, y])",
            autocompletion=completes(lambda: registered_names("trajectories") + registered_names("trajectories_2dof")),
        ),
    ] = "triangle",
    controller: Annotated[str, typer.Option("--controller", help="one of {controllers}")] = "eerlsmc",
    x_unit: Annotated[
        str, typer.Option("--x-unit", help="unit of x in a CSV trajectory whose header names none: m, mm or um")
    ] = "m",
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
    allow_pull_in: AllowPullInOpt = False,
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
    live: LiveOpt = None,
) -> None:
    """Track a trajectory with one controller (Figs. 10-13).

    A 0.1 Hz open-loop record is played first: the trajectory spans control.span of the range it reached, and a
    CSV trajectory beyond that range is refused before it is played."""
    from ..io.columns import UNITS
    from ..workflows.track import run_track
    from .gains import checked_gains
    from .identify_report import say_run_file
    from .tables import track_table

    choice("--format", fmt, FORMATS)
    choice("--x-unit", x_unit, list(UNITS["x"]))  # refused even when the trajectory is a named one
    c = _case(config, case, set_, profile, seed)
    mc = _model_case(c, model)
    checked_gains(mc, False, [controller])
    writer = run_writer(out, "track", c, plot=plot, fmt=fmt)
    bar = ProgressBar(f"track {c.name}")
    with live_session(live) as view, cut_short_kept(writer), contextlib.closing(bar):
        r = run_track(
            c,
            traj,
            controller=controller,
            x_unit=x_unit,
            model=mc,
            ranges_m="model" if model_range else "measured",
            allow_saturation=allow_saturation,
            allow_pull_in=allow_pull_in,
            backend=backend,
            realtime=realtime,
            command=_command(),
            subscribers=[writer, bar, *followers(view)],
        )
    path = writer.path
    for w in r.feasibility:
        err_console.print(f"[yellow]warning[/yellow]: {escape(w)}", soft_wrap=True)
    console.print(
        track_table(r.run), _reference_ranges(r.ranges_m, "model's predicted 0.1 Hz" if model_range else None), sep="\n"
    )
    if r.contour_m is not None:
        rms, top = (1e6 * v for v in r.contour_m)
        console.print(f"contour error (the pen's distance from the drawn path): RMS {rms:.1f} µm, max {top:.1f} µm")
    if r.closure is not None:
        console.print(f"the drawing closes on itself within {100 * r.closure:.2f}% of its size")
    say_run_file(path, r.run)
    if plot:
        save_figures(r.plot, path, fmt, dpi)
