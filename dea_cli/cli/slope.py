"""`dea analyze-slope`: the critical slope of the triangle reference per axis (beyond the paper's Fig. 12A)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..names import FORMATS
from .app import app, registered_names
from .common import (
    AllowPullInOpt,
    CaseOpt,
    ConfigArg,
    DpiOpt,
    FormatOpt,
    ModelOpt,
    OutOpt,
    PlotOpt,
    ProfileOpt,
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
from .console import console


@app.command(
    name="analyze-slope",
    epilog="Example: dea analyze-slope --case conical   |   dea analyze-slope --case mes --set plant.profile=lab "
    "--bound 5",
)
@reports_errors
def analyze_slope(
    config: ConfigArg = None,
    case: CaseOpt = None,
    bound: Annotated[
        float | None,
        typer.Option("--bound", help="the e_rms bound, % (default: the paper's on its triangles, Fig. 12A)"),
    ] = None,
    slopes: Annotated[
        tuple[float, float],
        typer.Option("--slopes", metavar="LOW HIGH", help="the lowest and highest slope bisected, mm/s"),
    ] = (0.1, 100.0),
    steps: Annotated[int, typer.Option("--steps", help="bisection steps after the two ends (0-40)")] = 10,
    controller: Annotated[
        str,
        typer.Option(
            "--controller",
            help="the EERLSMC (its selected gains) or a variant with its reaching law, eq. (13): the compiled loop "
            "runs that family only",
            autocompletion=completes(lambda: registered_names("controllers")),
        ),
    ] = "eerlsmc",
    model_range: Annotated[
        bool,
        typer.Option(
            "--model-range",
            help="span the range the model predicts for the 0.1 Hz open-loop record instead of measuring it first",
        ),
    ] = False,
    set_: SetOpt = None,
    profile: ProfileOpt = None,
    seed: SeedOpt = None,
    out: OutOpt = Path("runs"),
    plot: PlotOpt = True,
    fmt: FormatOpt = "png",
    dpi: DpiOpt = 110,
    model: ModelOpt = None,
    allow_pull_in: AllowPullInOpt = False,
) -> None:
    """The critical slope of the triangle reference per axis: the steepest whose e_rms stays within the bound.

    Per axis, the slope of `dea track --traj triangle` is bisected over simulated closed-loop runs of the EERLSMC
    (the compiled loop, seeded) on the case's plant profile; reported with e_rms at every slope tried and, at the
    critical slope and the gentlest beyond it, the shares of the time the loop spent with U^2 clamped, at the
    amplifier's slew limit and reaching the sliding surface again after a corner, the slew the ramps demand and
    T_R of eq. (27) against the triangle's half-period."""
    from ..workflows.slope import analyze_slope as run_analysis
    from ..workflows.slope import check_inputs
    from .identify_report import say_run_file
    from .tables import slope_table, slopes_tried_table

    choice("--format", fmt, FORMATS)
    check_inputs(bound, slopes, steps)  # before any file: a bad value writes nothing
    c = _case(config, case, set_, profile, seed)
    mc = _model_case(c, model)
    writer = run_writer(out, "slope", c, plot=plot, fmt=fmt)
    with cut_short_kept(writer):
        r = run_analysis(
            c,
            bound_pct=bound,
            controller=controller,
            model=mc,
            ranges_m="model" if model_range else "measured",
            slopes_mm_per_s=slopes,
            steps=steps,
            allow_pull_in=allow_pull_in,
            command=_command(),
            subscribers=[writer],
        )
    console.print(slope_table(r.run), slopes_tried_table(r.run), sep="\n")
    say_run_file(writer.path, r.run)
    if plot:
        save_figures(r.plot, writer.path, fmt, dpi)
