"""`dea show`, `dea plot`, `dea export`, `dea forces`: what run files hold, their figures, their data."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from ..errors import DataError
from ..names import FORMATS
from .app import app
from .common import DpiOpt, FormatOpt, PlotOpt, choice, expand_paths, reports_errors, save_figures
from .console import console

if TYPE_CHECKING:
    from ..results import Run
    from ..workflows.pull_in import AxisPullIn
    from .tables import Grid

ALLOW_OPTION = "--allow-pull-in"

RunsArg = Annotated[list[Path], typer.Argument(help="run files (.h5) or directories of them")]
ShowArg = Annotated[
    list[Path],
    typer.Argument(
        help="run files (.h5) or directories of them; a model (.model.yaml) or config YAML: its pull-in margins"
    ),
]

_WITH_DATA = ("sweep", "sinusoid", "track")  # kinds whose results are computed from the data
_YAML = (".yaml", ".yml")


def _run_files(paths: list[Path]) -> list[Path]:
    return expand_paths(paths, "*.h5", "run files")


def _pull_in_table(rows: list[AxisPullIn], source: str) -> Grid:
    """Per axis: the model's pull-in voltage, where, and its margin over the limit against the one asked for."""
    from .tables import Grid

    heads = ("axis", "pull-in (kV)", "x there (mm)", "limit (kV)", "margin", "asked", "run")
    t = Grid(f"{source}: pull-in (electromechanical instability) of the model, static", heads)
    for r in rows:
        p = r.pull_in
        x = f"{1e3 * p.displacement_m:.4g}" if math.isfinite(p.displacement_m) else "-"
        if math.isinf(p.displacement_m):
            x = "runs away"
        known = not math.isnan(p.limit_kv)
        verdict = "-" if not known else f"refused without {ALLOW_OPTION}" if r.refused else "ok"
        t.rows.append(
            (
                r.axis,
                f"{p.voltage_kv:.4g}" if p.exists else "none",
                x,
                f"{p.limit_kv:g}" if known else "-",
                ("inf" if math.isinf(p.margin) else f"{100 * p.margin:.1f}%") if known else "-",
                f"{100 * r.required:.3g}%" if known else "-",
                verdict,
            )
        )
    t.caption = (
        "the first fold of the static branch from x = 0 of eq. (4) with the cubic spring and the hysteresis from rest; "
        "margin (U_pull - U_limit) / U_limit"
        + ("" if all(not math.isnan(r.pull_in.limit_kv) for r in rows) else "; no voltage limit known: give the config")
    )
    return t


@app.command(epilog="Example: dea show runs/identify-conical-….h5   |   dea show runs/   (one line per run)")
@reports_errors
def show(
    runs: ShowArg,
    details: Annotated[bool, typer.Option("--details", help="with several runs: every run in full")] = False,
) -> None:
    """What run files hold, at a glance: attributes, segments and results (identified parameters with their
    intervals and the model's pull-in margin, tracking errors, sweep resonances), also for a run cut short or
    still being written. A model or config YAML: the pull-in margin of each axis's model."""
    from ..io.runfile import read_run
    from ..workflows.pull_in import file_pull_in, identified_pull_in
    from .tables import print_results, print_run, runs_table

    for p in [p for p in runs if p.suffix.lower() in _YAML]:
        console.print(_pull_in_table(file_pull_in(p), str(p)))
    runs = [p for p in runs if p.suffix.lower() not in _YAML]
    if not runs:
        return
    files = _run_files(runs)
    if len(files) > 1 and not details:
        good, bad = [], []
        for p in files:
            try:
                good.append(read_run(p, with_data=False))
            except DataError as e:
                bad.append(str(e))
        if good:
            console.print(runs_table(good))
        if bad:
            raise DataError(f"{len(bad)} of {len(files)} files are not readable run files: " + "; ".join(bad))
        return
    for p in files:
        run = read_run(p, with_data=False)
        if run.attrs.get("kind") in _WITH_DATA:
            run = read_run(p)
        print_run(run)
        print_results(run)
        if run.attrs.get("kind") == "identify" and run.attrs.get("identified_models_yaml"):
            console.print(_pull_in_table(identified_pull_in(run), "identified"))
        for line in _coupling_lines(run):
            console.print(line)


def _coupling_lines(run: Run) -> list[str]:
    """The cross-coupling an identification found between the axes (its ``identify/coupling`` group), a line per
    pair with the 95 % interval."""
    g = run.groups.get("identify/coupling")
    if g is None or "values" not in g.data:
        return []
    names = list(g.attrs["param_names"])
    out = []
    for k, pair in enumerate(g.attrs["pairs"]):
        parts = []
        for j, n in enumerate(names):
            v, lo, hi = (float(g.data[key][k][j]) for key in ("values", "ci95_low", "ci95_high"))
            if v == 0.0 and lo == 0.0 and hi == 0.0:
                continue  # not identified in this pair's structure
            scale, unit = (100.0, " %") if n == "fraction" else (1.0, " N/m")
            parts.append(f"{n} {v * scale:.4g}{unit} [{lo * scale:.4g}, {hi * scale:.4g}] (95%)")
        out.append(f"coupling {pair.replace('->', ' -> ')}: {'; '.join(parts)}")
    return out


@app.command(epilog="Example: dea plot runs/control-conical-….h5 --format svg   |   dea plot runs/ --out figures/")
@reports_errors
def plot(
    runs: RunsArg,
    out: Annotated[
        Path | None, typer.Option("--out", help="directory for the figures (default: beside each run)")
    ] = None,
    fmt: FormatOpt = "png",
    dpi: DpiOpt = 110,
    force: Annotated[bool, typer.Option("--force", help="redraw over figures that exist already")] = False,
) -> None:
    """Draw the figures of any run again (also one recorded with --no-plot): Figs. 6-13 by the run's kind."""
    from ..io.runfile import read_run

    choice("--format", fmt, FORMATS)
    if out is not None and out.exists() and not out.is_dir():
        raise DataError(f"--out {out}: is a file; give a directory for the figures")
    files = _run_files(runs)
    for p in files:  # every file checked to be a run before the first figure is written
        read_run(p, with_data=False)
    for p in files:
        run = read_run(p)
        figures = run.plot()
        if not figures:
            kind = str(run.attrs.get("kind", "?"))
            console.print(f"{p}: {'an' if kind[:1] in 'aeiou' else 'a'} {kind} run has no figures")
        save_figures(figures, (out / p.name) if out is not None else p, fmt, dpi, overwrite=force)


@app.command(epilog="Example: dea export runs/sinusoid-mes-….h5 --csv out/")
@reports_errors
def export(
    run: Annotated[Path, typer.Argument(help="run file (.h5)")],
    csv: Annotated[Path, typer.Option("--csv", help="directory for one CSV per segment")],
) -> None:
    """Export a run's segments as plain CSV (header row: column names with units)."""
    from ..io.runfile import read_run
    from ..io.tables import export_csv

    for p in export_csv(read_run(run), csv):
        console.print(str(p))


@app.command(epilog="Example: dea forces runs/sinusoid-conical-….h5 --segment 1Hz")
@reports_errors
def forces(
    run: Annotated[Path, typer.Argument(help="run file (.h5)")],
    segment: Annotated[str | None, typer.Option("--segment", help="only this segment (e.g. 1Hz)")] = None,
    config: Annotated[Path | None, typer.Option("--model", help="config whose model to use")] = None,
    plot: PlotOpt = True,
    fmt: FormatOpt = "png",
    dpi: DpiOpt = 110,
) -> None:
    """Force decomposition of eq. (4) along a run, the model replayed on its voltage (Fig. 9)."""
    from rich.table import Table

    from ..config.case import load_case
    from ..io.runfile import read_run
    from ..workflows.forces import run_forces

    choice("--format", fmt, FORMATS)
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
        from ..report.figures import forces_figure

        figs = []
        for sf in result:
            fig = forces_figure(sf.t, sf.forces.as_dict(), f"{r.attrs.get('case')} {sf.segment}: forces of eq. (4)")
            fig.set_label(f"forces_{sf.segment}")
            figs.append(fig)
        save_figures(figs, run, fmt, dpi)
