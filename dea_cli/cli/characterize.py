"""`dea sweep`, `dea sinusoid`: the characterization experiments of Section IV-B i on the rig."""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from .app import app
from .common import (
    AllowPullInOpt,
    AxisOpt,
    BackendOpt,
    CaseOpt,
    ConfigArg,
    DpiOpt,
    FormatOpt,
    OutOpt,
    PlotOpt,
    ProfileOpt,
    RealtimeOpt,
    SeedOpt,
    SetOpt,
    _case,
    _command,
    cut_short_kept,
    reports_errors,
    run_writer,
    save_figures,
)
from .console import ProgressBar, console
from .live import LiveOpt, followers, live_session

if TYPE_CHECKING:
    from ..results import Run


def _report(run: Run, path: Path, plot: bool, fmt: str, dpi: float) -> None:
    from ..workflows.characterize import sinusoid_summary, sweep_summary
    from .identify_report import say_run_file
    from .tables import sinusoid_table, sweep_table

    name = run.attrs["case"]
    if run.attrs["kind"] == "sweep":
        console.print(sweep_table(sweep_summary(run), f"{name}: frequency sweep, eq. (31)"))
    else:
        console.print(sinusoid_table(sinusoid_summary(run), f"{name}: sinusoidal voltages, eq. (32)"))
    say_run_file(path, run)
    if plot:
        save_figures(run.plot, path, fmt, dpi)


@app.command(epilog="Example: dea sweep configs/2dof.yaml   |   dea sweep --case conical --profile lab --no-plot")
@reports_errors
def sweep(
    config: ConfigArg = None,
    case: CaseOpt = None,
    set_: SetOpt = None,
    profile: ProfileOpt = None,
    backend: BackendOpt = "sim",
    seed: SeedOpt = None,
    realtime: RealtimeOpt = False,
    out: OutOpt = Path("runs"),
    axis: AxisOpt = None,
    plot: PlotOpt = True,
    fmt: FormatOpt = "png",
    dpi: DpiOpt = 110,
    allow_pull_in: AllowPullInOpt = False,
    live: LiveOpt = None,
) -> None:
    """Frequency sweep, eq. (31), on each axis in turn: the amplitude-frequency response (Fig. 6)."""
    from ..workflows.characterize import run_sweep

    c = _case(config, case, set_, profile, seed)
    writer = run_writer(out, "sweep", c, plot=plot, fmt=fmt)
    bar = ProgressBar(f"sweep {c.name}")
    with live_session(live) as view, cut_short_kept(writer), contextlib.closing(bar):
        run = run_sweep(
            c,
            axis,
            allow_pull_in=allow_pull_in,
            backend=backend,
            realtime=realtime,
            command=_command(),
            subscribers=[writer, bar, *followers(view)],
        )
    _report(run, writer.path, plot, fmt, dpi)


@app.command(epilog="Example: dea sinusoid configs/conical.yaml   |   dea sinusoid --case mes --freq 0.5 --freq 2")
@reports_errors
def sinusoid(
    config: ConfigArg = None,
    case: CaseOpt = None,
    freq: Annotated[list[float] | None, typer.Option("--freq", help="frequency, Hz (repeatable)")] = None,
    set_: SetOpt = None,
    profile: ProfileOpt = None,
    backend: BackendOpt = "sim",
    seed: SeedOpt = None,
    realtime: RealtimeOpt = False,
    out: OutOpt = Path("runs"),
    axis: AxisOpt = None,
    plot: PlotOpt = True,
    fmt: FormatOpt = "png",
    dpi: DpiOpt = 110,
    allow_pull_in: AllowPullInOpt = False,
    live: LiveOpt = None,
) -> None:
    """Sinusoidal voltages, eq. (32), at the config's frequencies: creep and hysteresis (Fig. 7)."""
    from ..workflows.characterize import run_sinusoid

    extra = [f"experiments.sinusoid.frequencies_hz={list(freq)}"] if freq else []
    c = _case(config, case, set_, profile, seed, extra)
    writer = run_writer(out, "sinusoid", c, plot=plot, fmt=fmt)
    bar = ProgressBar(f"sinusoid {c.name}")
    with live_session(live) as view, cut_short_kept(writer), contextlib.closing(bar):
        subs = [writer, bar, *followers(view)]
        run = run_sinusoid(
            c,
            axes=axis,
            allow_pull_in=allow_pull_in,
            backend=backend,
            realtime=realtime,
            command=_command(),
            subscribers=subs,
        )
    _report(run, writer.path, plot, fmt, dpi)
