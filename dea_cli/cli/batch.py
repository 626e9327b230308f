"""`dea reproduce`: Tables I-V and Figs. 6-13 over the batch files of ``experiments/``."""

from __future__ import annotations

import datetime as dt
from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape

from ..errors import DataError, did_you_mean
from ..names import PROFILES
from .app import app
from .common import AllowPullInOpt, ProfileOpt, choice, expand_paths, reports_errors
from .console import console, err_console

NOT_BATCHES = ("paper_values.yaml",)  # experiments/ also holds the paper's tables (for comparison)


def _batch_paths(paths: list[Path]) -> list[Path]:
    """The batch files asked for: paths (a directory: its batch files), or a packaged batch by name (table_iv);
    none: every packaged batch."""
    from ..report.batch import packaged_batches

    if not paths:
        return packaged_batches()
    packaged = {p.stem: p for p in packaged_batches()}
    named = [packaged[str(p)] if str(p) in packaged and not p.exists() else p for p in paths]
    for p in named:
        if not p.exists() and p.suffix == "":
            raise DataError(
                f"{p}: no such batch file or packaged batch{did_you_mean(str(p), packaged)}; the packaged "
                f"ones: {', '.join(packaged)}"
            )
    return expand_paths(named, "*.yaml", "batch files", skip=NOT_BATCHES)


@app.command(
    epilog="Example: dea reproduce --quick   |   dea reproduce table_iv --profile lab --out rep/   |   "
    "dea reproduce table_iv --quick --case conical"
)
@reports_errors
def reproduce(
    batches: Annotated[
        list[Path] | None,
        typer.Argument(
            help="batch files or directories, or packaged batches by name: table_ii, table_iv, table_v, figures "
            "(default: all of them)"
        ),
    ] = None,
    quick: Annotated[bool, typer.Option("--quick", help="fewer trials and shorter records (CI)")] = False,
    profile: ProfileOpt = None,
    seed: Annotated[int | None, typer.Option("--seed", help="seed of the sensor noise and the identification")] = None,
    out: Annotated[
        Path | None, typer.Option("--out", help="report directory (default reports/<date>, never overwritten)")
    ] = None,
    case: Annotated[
        list[str] | None,
        typer.Option("--case", metavar="NAME", help="only this case of the batches (repeatable; default: all)"),
    ] = None,
    allow_pull_in: AllowPullInOpt = False,
) -> None:
    """The whole framework in a lab's order (sweep -> identify -> tune -> control -> track), report.md beside
    the paper's values; exits 1 when a table cell is missing or a qualitative result of the paper fails."""
    from ..report.batch import load_batches
    from ..report.markdown import write_report
    from ..report.reproduce import run_reproduce

    if profile is not None:
        choice("--profile", profile, PROFILES)
    bs = load_batches(_batch_paths(list(batches or [])))
    if out is None:  # reports/<date>, or reports/<date>-2, ... when that already holds a reproduction
        base = Path("reports") / dt.date.today().isoformat()
        out, n = base, 2
        while (out / "report.md").exists() or (out / "runs").exists():
            out, n = base.with_name(f"{base.name}-{n}"), n + 1
    say = lambda m: err_console.print(escape(m))  # noqa: E731
    rep = run_reproduce(
        bs, out, profile=profile, quick=quick, seed=seed, cases=case, allow_pull_in=allow_pull_in, say=say
    )
    path, checks = write_report(rep)
    failed = [c for c in checks if not c.ok]
    console.print(f"report: {path} ({rep.wall_s:.0f} s); checks: {len(checks) - len(failed)} of {len(checks)} hold")
    for c in failed:
        err_console.print(f"[red]FAIL[/red] {escape(c.what)}: {escape(c.detail)}", soft_wrap=True)
    if rep.traceback:
        err_console.print(escape(rep.traceback), highlight=False)
    if rep.interrupted:
        err_console.print(
            f"[yellow]cut short[/yellow]: {escape(rep.interrupted)}; what ran is in {escape(str(out))}", soft_wrap=True
        )
        raise typer.Exit(130 if rep.interrupted.startswith(("interrupted", "terminated")) else 2)
    if failed:
        raise typer.Exit(1)
