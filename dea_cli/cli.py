"""The `dea` command line: parse, load the config, call one function, report. Errors exit with code 2."""

from __future__ import annotations

import functools
import shlex
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, TypeVar

import typer
from rich.markup import escape

from . import __version__
from .config import CASES, CaseConfig, case_schema, load_case
from .console import console, err_console, print_run, progress_bar, sinusoid_table, sweep_table
from .errors import DeaError
from .rig import available_backends

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="Model, identify and control dielectric elastomer actuators on a simulated or real rig.",
)

F = TypeVar("F", bound=Callable[..., Any])

ConfigArg = Annotated[Path | None, typer.Argument(help="case config YAML (or use --case)", show_default=False)]
CaseOpt = Annotated[str | None, typer.Option("--case", help=f"packaged case: {', '.join(CASES)}")]
SetOpt = Annotated[list[str] | None, typer.Option("--set", help="override a config field: KEY.PATH=VALUE")]
ProfileOpt = Annotated[str | None, typer.Option("--profile", help="plant profile: twin (the model) or lab")]
BackendOpt = Annotated[str, typer.Option("--backend", help="rig backend (`dea backends` lists them)")]
SeedOpt = Annotated[int | None, typer.Option("--seed", help="seed of the simulated sensor noise")]
OutOpt = Annotated[Path, typer.Option("--out", help="directory for the run file and figure (or a .h5 path)")]
AxisOpt = Annotated[list[str] | None, typer.Option("--axis", help="excite only this axis (repeatable)")]
PlotOpt = Annotated[bool, typer.Option("--plot/--no-plot", help="write the PNG figure")]
ModelOpt = Annotated[
    Path | None, typer.Option("--model", help="build the controller on an identified model (identify run .h5 or YAML)")
]


def reports_errors(fn: F) -> F:
    """Turn a DeaError into one message on stderr and exit code 2; Ctrl-C into exit code 130."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except DeaError as e:
            err_console.print(f"[red]error:[/red] {escape(str(e))}", highlight=False, soft_wrap=True)
            raise typer.Exit(e.exit_code) from None
        except KeyboardInterrupt:
            err_console.print("[yellow]interrupted[/yellow]")
            raise typer.Exit(130) from None

    return wrapper  # type: ignore[return-value]


def _case(
    config: Path | None,
    case: str | None,
    sets: list[str] | None,
    profile: str | None,
    seed: int | None,
    extra: list[str] | None = None,
) -> CaseConfig:
    overrides = list(sets or [])
    if profile is not None:
        overrides.append(f"plant.profile={profile}")
    if seed is not None:
        overrides.append(f"plant.seed={seed}")
    return load_case(config, case=case, overrides=overrides + list(extra or []))


def _model_case(case: CaseConfig, model: Path | None) -> CaseConfig:
    if model is None:
        return case
    from .identify_session import case_with_models

    return case_with_models(case, model)


def _command() -> str:
    return "dea " + shlex.join(sys.argv[1:])


def _record(case: CaseConfig, kind: str, plans: list[Any], out: Path, backend: str, plot: bool) -> Path:
    from . import experiments as E

    path = E.default_run_path(out, kind, case)
    total = sum(len(p.u_cmd) for p in plans)
    try:
        with progress_bar(total, f"{kind} {case.name}") as advance:
            E.record(case, kind, plans, path, backend=backend, command=_command(), progress=advance)
    except (DeaError, KeyboardInterrupt):
        if path.exists():
            err_console.print(
                f"run cut short: what was recorded is kept in {escape(str(path))} (marked aborted)", soft_wrap=True
            )
        raise
    from .runfile import read_run

    run = read_run(path)
    if kind == "sweep":
        rows = E.sweep_summary(run)
        console.print(sweep_table(rows, f"{case.name}: frequency sweep, eq. (31)"))
    else:
        rows = E.sinusoid_summary(run)
        console.print(sinusoid_table(rows, f"{case.name}: sinusoidal voltages, eq. (32)"))
    console.print(f"run file: {path}")
    if plot:
        from . import plots

        fig = (
            plots.plot_sweep(run, rows, path.with_suffix(".png"))
            if kind == "sweep"
            else plots.plot_sinusoid(run, path.with_suffix(".png"))
        )
        console.print(f"figure:   {fig}")
    return path


@app.command()
@reports_errors
def sweep(
    config: ConfigArg = None,
    case: CaseOpt = None,
    set_: SetOpt = None,
    profile: ProfileOpt = None,
    backend: BackendOpt = "sim",
    seed: SeedOpt = None,
    out: OutOpt = Path("runs"),
    axis: AxisOpt = None,
    plot: PlotOpt = True,
) -> None:
    """Frequency sweep, eq. (31), on each axis in turn: the amplitude-frequency response (Fig. 6)."""
    from .experiments import sweep_plan

    c = _case(config, case, set_, profile, seed)
    _record(c, "sweep", sweep_plan(c, axis), out, backend, plot)


@app.command()
@reports_errors
def sinusoid(
    config: ConfigArg = None,
    case: CaseOpt = None,
    freq: Annotated[list[float] | None, typer.Option("--freq", help="frequency, Hz (repeatable)")] = None,
    set_: SetOpt = None,
    profile: ProfileOpt = None,
    backend: BackendOpt = "sim",
    seed: SeedOpt = None,
    out: OutOpt = Path("runs"),
    axis: AxisOpt = None,
    plot: PlotOpt = True,
) -> None:
    """Sinusoidal voltages, eq. (32), at the config's frequencies: creep and hysteresis (Fig. 7)."""
    from .experiments import sinusoid_plan

    extra = [f"experiments.sinusoid.frequencies_hz={list(freq)}"] if freq else []
    c = _case(config, case, set_, profile, seed, extra)
    _record(c, "sinusoid", sinusoid_plan(c, axes=axis), out, backend, plot)


@app.command()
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
    trials: Annotated[int | None, typer.Option("--trials", min=1, help="optimizer trials per axis")] = None,
    sampler: Annotated[str | None, typer.Option("--sampler", help="tpe, gp or cmaes")] = None,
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
    set_: SetOpt = None,
    profile: ProfileOpt = None,
    backend: BackendOpt = "sim",
    seed: SeedOpt = None,
    out: OutOpt = Path("runs"),
    plot: PlotOpt = True,
) -> None:
    """Identify the model of eq. (4): eq. (32) on the rig (or recorded data), Bayesian optimization of
    eq. (33), least-squares refinement; e_m / e_rms of eq. (35) beside Table II (Figs. 8, 9)."""
    from . import experiments as E
    from .console import TrialsBars, identify_tables
    from .identify_session import identify_figures, identify_plans, run_identify

    c = _case(config, case, set_, profile, seed)
    if write_config is not None and write_config.exists():
        raise DeaError(f"--write-config {write_config}: exists already; choose a new path (nothing is overwritten)")
    path = E.default_run_path(out, "identify", c)
    bars = TrialsBars()
    total = 0 if data else sum(len(p.u_cmd) for p in identify_plans(c)) if c.identify else 0
    try:
        with progress_bar(total, f"record {c.name}") as advance:
            report = run_identify(
                c,
                path,
                data=data or (),
                validate=validate or (),
                x_unit=x_unit,
                trials=trials,
                sampler=sampler,
                seed=sampler_seed,
                storage=storage,
                study_name=study_name,
                backend=backend,
                command=_command(),
                record_progress=advance,
                trials_progress=bars,
            )
    except (DeaError, KeyboardInterrupt):
        if path.exists():
            err_console.print(
                f"run cut short: what was recorded is kept in {escape(str(path))} (marked aborted)", soft_wrap=True
            )
        raise
    finally:
        bars.close()
    for t in identify_tables(report):
        console.print(t)
    fixed = ", ".join(f"{k} = {v:g}" for k, v in report.results[0].space.fixed.items()) if report.results else ""
    console.print(f"fixed: {fixed} (eq. 4 is invariant to scaling every force coefficient, so one is held)")
    for r in report.results:
        better = (
            ""
            if r.fit is None
            else f", refined {r.fit.loss:.3g} ({r.search_loss / max(r.fit.loss, 1e-300):.3g}x lower)"
        )
        console.print(
            f"axis {r.axis}: study {r.study_name!r}: {r.new_trials} trials run now, "
            f"{len(r.trial_losses)} complete in the study, "
            f"search loss {r.search_loss:.3g}{better}, {r.seconds:.1f} s"
        )
        poor = r.unc.poorly_constrained(5e-7) if r.unc else []
        if poor:
            err_console.print(
                f"[yellow]warning[/yellow]: axis {r.axis}: these data barely constrain {', '.join(poor)} "
                "(a 10% change moves x by less than the 0.5 um sensor noise, or SE > 50%)",
                soft_wrap=True,
            )
    model_path = path.with_suffix(".model.yaml")
    model_path.write_text(report.model_yaml)
    console.print("identified model (drops into a config's axes):")
    console.print(report.model_yaml, markup=False, highlight=False)
    console.print(f"run file: {path}\nmodel:    {model_path}")
    if write_config is not None:
        write_config.parent.mkdir(parents=True, exist_ok=True)
        write_config.write_text(report.identified.to_yaml())
        console.print(f"config:   {write_config}")
    if plot:
        for fig in identify_figures(report):
            console.print(f"figure:   {fig}")
    if report.interrupted:
        err_console.print("[yellow]interrupted[/yellow]: the best result found so far is kept (run marked aborted)")
        raise typer.Exit(130)


@app.command()
@reports_errors
def control(
    config: ConfigArg = None,
    case: CaseOpt = None,
    controller: Annotated[
        list[str] | None, typer.Option("--controller", help="eerlsmc (default), pid, smc, supertwisting; repeatable")
    ] = None,
    freq: Annotated[list[float] | None, typer.Option("--freq", help="frequency, Hz (repeatable)")] = None,
    set_: SetOpt = None,
    profile: ProfileOpt = None,
    backend: BackendOpt = "sim",
    seed: SeedOpt = None,
    out: OutOpt = Path("runs"),
    analyze: Annotated[bool, typer.Option("--analyze", help="print the stability checks and T_R of eq. (27)")] = False,
    model: ModelOpt = None,
) -> None:
    """Eq. (34) tracking at the config's frequencies: open loop against the controllers (Tables IV and V)."""
    from . import experiments as E
    from .console import control_table
    from .control import analyze as analyze_case
    from .control import gain_warnings, run_control

    c = _case(config, case, set_, profile, seed)
    mc = _model_case(c, model)
    for w in gain_warnings(mc):
        err_console.print(f"[yellow]warning[/yellow]: {escape(w)}", soft_wrap=True)
    if analyze:
        for r in analyze_case(mc):
            console.print(
                f"axis {r['axis']} ({r['form']} form): {r['conditions']}; g Ts = {r['gTs_printed']:.3g} "
                f"(printed), {r['gTs_delta_rate']:.3g} (delta_rate); reaching time bound T_R = "
                f"{r['T_R_s']:.3g} s for delta_0 = {r['delta0']:.3g} (eq. 27)"
            )
        return
    path = E.default_run_path(out, "control", c)
    try:
        with progress_bar(0, f"control {c.name}") as advance:
            rows = run_control(
                c,
                path,
                controllers=controller or ["eerlsmc"],
                frequencies=freq,
                backend=backend,
                command=_command(),
                progress=advance,
                model=mc,
            )
    except (DeaError, KeyboardInterrupt):
        if path.exists():
            err_console.print(
                f"run cut short: what was recorded is kept in {escape(str(path))} (marked aborted)", soft_wrap=True
            )
        raise
    console.print(control_table(rows, c.name))
    console.print(f"run file: {path}")


@app.command()
@reports_errors
def track(
    config: ConfigArg = None,
    case: CaseOpt = None,
    traj: Annotated[
        str,
        typer.Option(
            "--traj",
            help="sine, triangle, chirp, step; 2-DOF: circle, butterfly, "
            "flower, xsine-ytriangle, xstep-ysine; or a CSV file (t, x[, y])",
        ),
    ] = "triangle",
    controller: Annotated[str, typer.Option("--controller", help="eerlsmc, pid, smc, supertwisting")] = "eerlsmc",
    x_unit: Annotated[str, typer.Option("--x-unit", help="unit of x in a CSV trajectory: m or mm")] = "m",
    set_: SetOpt = None,
    profile: ProfileOpt = None,
    backend: BackendOpt = "sim",
    seed: SeedOpt = None,
    out: OutOpt = Path("runs"),
    plot: PlotOpt = True,
    model: ModelOpt = None,
) -> None:
    """Track a trajectory with one controller (Figs. 10-13); the packaged conical DEA without a config."""
    from rich.table import Table

    from . import experiments as E
    from . import plots
    from .track import run_track

    if config is None and case is None:
        case = "conical"
    c = _case(config, case, set_, profile, seed)
    path = E.default_run_path(out, "track", c)
    try:
        with progress_bar(0, f"track {c.name}") as advance:
            r = run_track(
                c,
                traj,
                path,
                controller=controller,
                x_unit=x_unit,
                backend=backend,
                command=_command(),
                progress=advance,
                model=_model_case(c, model),
            )
    except (DeaError, KeyboardInterrupt):
        if path.exists():
            err_console.print(
                f"run cut short: what was recorded is kept in {escape(str(path))} (marked aborted)", soft_wrap=True
            )
        raise
    for w in r.feasibility:
        err_console.print(f"[yellow]warning[/yellow]: {escape(w)}", soft_wrap=True)
    t = Table(title=f"{c.name}: {controller} tracking {traj} (after a {r.start * c.rig.Ts:g} s lead-in from rest)")
    for h in ("axis", "e_m (%)", "e_rms (%)", "chattering (V)"):
        t.add_column(h, justify="right")
    for (axis, e_m, e_rms), ch in zip(r.errors, r.chattering_v):
        t.add_row(axis, f"{e_m:.2f}", f"{e_rms:.2f}", f"{ch:.2f}")
    if traj == "triangle":
        t.caption = "paper (Fig. 12A, planar/conical/DEA-MES): e_m <= 9.88 %, e_rms <= 3.81 % (reference values)"
    console.print(t)
    if r.closure is not None:
        console.print(f"the drawing closes on itself within {100 * r.closure:.2f}% of its size")
    console.print(f"run file: {path}")
    if plot:
        s = r.segment
        x, xr, u = (s.data[k].reshape(s.n_samples, -1) for k in ("x", "x_r", "u"))
        names = [a.name for a in c.axes]
        figs = [
            plots.plot_tracking(
                s.data["t"],
                xr,
                x,
                u,
                names,
                r.start,
                f"{c.name}: {controller}, {traj} (Figs. 10, 11)",
                path.with_suffix(".png"),
            )
        ]
        if len(names) == 2:
            figs.append(
                plots.plot_drawing(xr, x, r.start, f"{c.name}: {traj} (Fig. 13)", path.with_name(f"{path.stem}_xy.png"))
            )
        for f in figs:
            console.print(f"figure:   {f}")


@app.command()
@reports_errors
def show(run: Annotated[Path, typer.Argument(help="run file (.h5)")]) -> None:
    """What is in a run file, at a glance (also one cut short or still being written)."""
    from .runfile import read_run

    print_run(read_run(run, with_data=False))


@app.command()
@reports_errors
def export(
    run: Annotated[Path, typer.Argument(help="run file (.h5)")],
    csv: Annotated[Path, typer.Option("--csv", help="directory for one CSV per segment")],
) -> None:
    """Export a run's segments as plain CSV (header row: column names with units)."""
    from .runfile import read_run
    from .tables import export_csv

    for p in export_csv(read_run(run), csv):
        console.print(str(p))


@app.command()
@reports_errors
def forces(
    run: Annotated[Path, typer.Argument(help="run file (.h5)")],
    segment: Annotated[str | None, typer.Option("--segment", help="only this segment (e.g. 1Hz)")] = None,
    config: Annotated[Path | None, typer.Option("--model", help="config whose model to use")] = None,
    plot: PlotOpt = True,
) -> None:
    """Force decomposition of eq. (4) along a run, the model replayed on its voltage (Fig. 9)."""
    from rich.table import Table

    from .replay import run_forces
    from .runfile import read_run

    r = read_run(run)
    result = run_forces(r, load_case(config) if config else None, segment)
    t = Table(title=f"{run.name}: RMS of each force term of eq. (4), mN")
    names = list(result[0].forces.as_dict()) if result else []
    for h in ["segment", "axis", *names]:
        t.add_column(h, justify="right")
    for sf in result:
        t.add_row(sf.segment, sf.axis, *[f"{(v**2).mean() ** 0.5 * 1e3:.3f}" for v in sf.forces.as_dict().values()])
    console.print(t)
    if plot:
        from . import plots

        for sf in result:
            path = run.with_name(f"{run.stem}_forces_{sf.segment}.png")
            plots.plot_forces(sf.t, sf.forces.as_dict(), f"{r.attrs.get('case')} {sf.segment}: forces of eq. (4)", path)
            console.print(f"figure: {path}")


@app.command()
def schema() -> None:
    """Print the JSON Schema of a case config (for editor validation and completion)."""
    typer.echo(case_schema())


@app.command()
def backends() -> None:
    """List the rig backends (built in and registered under the entry-point group dea_cli.backends)."""
    for name, target in sorted(available_backends().items()):
        typer.echo(f"{name}\t{target}")


@app.command()
def version() -> None:
    """Print the version."""
    typer.echo(__version__)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
