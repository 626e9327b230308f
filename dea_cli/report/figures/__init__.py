"""Figures (matplotlib): the only package that imports it. Every function returns matplotlib Figures; the
CLI saves them. Importing this package does not choose a matplotlib backend (the user's stays)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from matplotlib.figure import Figure

from ...results import Run
from .characterize import response_figure, sinusoid_figure, sweep_figure
from .identify import fit_figure, forces_figure, identify_figures
from .slope import slope_figure, slope_figures
from .style import save_figure
from .tracking import TrackingRow, control_figures, drawing_figure, track_figures, tracking_figure

__all__ = [
    "TrackingRow",
    "control_figures",
    "drawing_figure",
    "fit_figure",
    "forces_figure",
    "identify_figures",
    "response_figure",
    "run_figures",
    "save_figure",
    "save_figures",
    "sinusoid_figure",
    "slope_figure",
    "slope_figures",
    "sweep_figure",
    "track_figures",
    "tracking_figure",
]


def run_figures(run: Run) -> list[Figure]:
    """The figures of a run, by its kind: sweep (Fig. 6), sinusoid (Fig. 7), identify (Figs. 7-9 and the
    held-out records), control (Figs. 10, 11), track (Figs. 10-13), slope (e_rms against the triangle's slope, the
    tracking at the critical slope)."""
    kind = run.attrs.get("kind")
    if kind == "sweep":
        return [sweep_figure(run)]
    if kind == "sinusoid":
        return [sinusoid_figure(run)]
    if kind == "identify":
        return identify_figures(run)
    if kind == "control":
        return control_figures(run)
    if kind in ("track", "tracking"):
        return track_figures(run)
    if kind == "slope":
        return slope_figures(run)
    return []


def save_figures(
    figures: Sequence[Figure], stem: Path, *, fmt: str = "png", dpi: float = 110, overwrite: bool = False
) -> list[Path]:
    """Save each figure as ``<stem>_<label>.<fmt>`` (``<stem>.<fmt>`` for an unlabelled one) and close it."""
    out = []
    for fig in figures:
        label = fig.get_label()
        name = f"{stem.name}_{label}" if label else stem.name
        out.append(save_figure(fig, stem.parent / f"{name}.{fmt}", dpi=dpi, overwrite=overwrite))
    return out
