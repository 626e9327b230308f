"""Terminal presentation (rich): progress bars and summary tables. Displacements shown in mm or um."""

from __future__ import annotations

import contextlib
import math
import sys
from collections.abc import Iterator
from typing import Any

import numpy as np
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table

from .runfile import RunData, run_state

__all__ = ["console", "err_console", "print_run", "progress_bar", "sinusoid_table", "sweep_table"]

# logs and pipes get wide tables instead of 80 columns of wrapped headers
console = Console(width=None if sys.stdout.isatty() else 160)
err_console = Console(stderr=True, width=None if sys.stderr.isatty() else 160)


@contextlib.contextmanager
def progress_bar(total: int, label: str) -> Iterator[Any]:
    """A progress bar over ``total`` samples; yields ``advance(n)``. It appears at the first advance, so an
    error raised before any sample is recorded is not preceded by an empty bar."""
    state: dict[str, Any] = {}

    def advance(n: int) -> None:
        if not state:
            p = Progress(
                TextColumn("[bold]{task.description}"),
                BarColumn(),
                TextColumn("{task.percentage:>3.0f}%"),
                TimeElapsedColumn(),
                TimeRemainingColumn(),
                console=err_console,
                transient=False,
            )
            p.start()
            state["p"], state["task"] = p, p.add_task(label, total=total)
        state["p"].advance(state["task"], n)

    try:
        yield advance
    finally:
        if state:
            state["p"].stop()


def _f(v: float, scale: float = 1.0, digits: int = 3) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v * scale:.{digits}f}"


def sinusoid_table(rows: list[dict[str, Any]], title: str) -> Table:
    t = Table(title=title)
    for h in (
        "axis",
        "f (Hz)",
        "stroke (mm)",
        "creep drift (mm)",
        "loop area (kV mm)",
        "coupling peak (um)",
        "U max (kV)",
        "complete",
    ):
        t.add_column(h, justify="right")
    for r in rows:
        t.add_row(
            r["axis"],
            f"{r['frequency_hz']:g}",
            _f(r["stroke_m"], 1e3),
            _f(r["creep_m"], 1e3),
            _f(r["loop_area_kv_m"], 1e3),
            _f(r["coupling_peak_m"], 1e6, 1),
            _f(r["u_max_kv"], 1, 2),
            "yes" if r["complete"] else "no",
        )
    return t


def sweep_table(rows: list[dict[str, Any]], title: str) -> Table:
    t = Table(title=title)
    for h in (
        "axis",
        "f range (Hz)",
        "peak amplitude (mm)",
        "at (Hz)",
        "resonances (Hz)",
        "coupling peak (um)",
        "complete",
    ):
        t.add_column(h, justify="right")
    for r in rows:
        lo, hi = r["f_range_hz"]
        res = ", ".join(f"{f:.2f}" for f in r["resonances_hz"]) or "none"
        t.add_row(
            r["axis"],
            f"{lo:.3g}-{hi:.3g}",
            _f(r["peak_amplitude_m"], 1e3),
            _f(r["peak_freq_hz"], 1, 2),
            res,
            _f(r["coupling_peak_m"], 1e6, 1),
            "yes" if r["complete"] else "no",
        )
    return t


def _short(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, np.ndarray):
        return np.array2string(v, precision=4, separator=", ")
    s = str(v)
    return s if len(s) <= 60 else s[:57] + "..."


def print_run(run: RunData) -> None:
    """What is in a run, at a glance."""
    a = run.attrs
    console.print(f"[bold]{run.path}[/bold]")
    console.print(f"  state      {run_state(a)}")
    for k in (
        "kind",
        "case",
        "command",
        "backend",
        "seed",
        "channels",
        "Ts",
        "created_utc",
        "finished_utc",
        "dea_version",
        "clamped_samples",
    ):
        if k in a:
            console.print(f"  {k:<10} {_short(a[k])}")
    extra = {k: v for k, v in a.items() if k.startswith("backend_")}
    if extra:
        console.print("  " + ", ".join(f"{k.removeprefix('backend_')}={_short(v)}" for k, v in extra.items()))
    t = Table(title="segments")
    for h in ("segment", "describes", "samples", "duration (s)", "datasets"):
        t.add_column(h)
    for s in run.segments:
        desc = ", ".join(
            f"{k}={_short(v)}"
            for k, v in s.attrs.items()
            if k not in {"index", "n_samples", "complete", "planned_samples", "Ts"}
        )
        planned = s.attrs.get("planned_samples")
        n = s.n_samples
        samples = f"{n}" + (f" of {planned}" if planned and planned != n else "")
        if not s.attrs.get("complete", False):
            samples += " (cut short)"
        dur = n * float(s.attrs.get("Ts", a.get("Ts", 0.0)))
        ds = ", ".join(
            f"{k}{list(v.shape[1:]) if v.ndim > 1 else ''} [{s.units.get(k, '')}]" for k, v in s.data.items()
        )
        t.add_row(s.name, desc, samples, f"{dur:g}", ds)
    console.print(t)
