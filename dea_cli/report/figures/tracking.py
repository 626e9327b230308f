"""Figures of tracking: x against x_r with the error, the voltage and the controller's inverse hysteresis
(Figs. 10, 11), and the 2-DOF drawings (Fig. 13)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from ...results import Run, Segment
from .style import MAX_INCHES, MM, UM, legend_above, new_figure, numbered, row_height

__all__ = ["TrackingRow", "control_figures", "drawing_figure", "track_figures", "tracking_figure"]


@dataclass(frozen=True)
class TrackingRow:
    """One row of Figs. 10/11: an axis or a frequency; ``start`` ends the lead-in (or the first cycle)."""

    label: str
    t: np.ndarray
    x_r: np.ndarray
    x: np.ndarray
    u: np.ndarray
    start: int


def _norm(a: np.ndarray) -> np.ndarray:
    return (a - a.min()) / max(a.max() - a.min(), 1e-300)


def _tracking_axes(label: str, n: int) -> tuple[Figure, np.ndarray]:
    """The panels of Figs. 10/11 as an ``(n, 5)`` array: a row of five per TrackingRow or, for one, two rows of
    panels (the time response across two columns above), so the figure is never a thin strip."""
    if n > 1:
        size = (MAX_INCHES, 0.5 + n * row_height(n, 3.1))
        return new_figure(label, n, 5, size, width_ratios=[2.2, 1.6, 1, 1.6, 1])
    fig = plt.figure(figsize=(12, 6.6))
    fig.set_label(label)
    gs = fig.add_gridspec(2, 3)
    cells = (gs[0, :2], gs[1, 0], gs[0, 2], gs[1, 1], gs[1, 2])
    return fig, np.array([[fig.add_subplot(c) for c in cells]], dtype=object)


def tracking_figure(rows: Sequence[TrackingRow], title: str, label: str = "") -> Figure:
    """Figs. 10, 11, one row per axis or frequency: x and x_r against time, the error x - x_r in µm, x
    against x_r, the applied voltage, and the normalized x_r-U-x relation (the controller's inverse
    hysteresis)."""
    fig, axs = _tracking_axes(label, max(len(rows), 1))
    for row, r in zip(axs, rows):
        s = r.start
        row[0].plot(r.t, r.x_r * MM, lw=1.0, color="0.3", ls="--", label="reference x_r")
        row[0].plot(r.t, r.x * MM, lw=0.8, color="C0", label="measured x")
        row[0].axvline(r.t[s], color="0.7", lw=0.8)
        row[0].set_ylabel(f"x (mm), {r.label}")
        legend_above(row[0])
        row[1].plot(r.t[s:], (r.x[s:] - r.x_r[s:]) * UM, lw=0.6, color="C3")
        row[1].axhline(0.0, color="0.5", lw=0.6)
        row[1].set_ylabel("error x - x_r (µm)")
        row[2].plot(r.x_r[s:] * MM, r.x[s:] * MM, lw=0.6)
        row[2].set_xlabel("x_r (mm)")
        row[2].set_ylabel("x (mm)")
        row[3].plot(r.t, r.u, lw=0.6, color="C1")
        row[3].set_ylabel("U (kV)")
        row[4].plot(_norm(r.x_r[s:]), _norm(r.u[s:]), lw=0.6, color="C1", label="U")
        row[4].plot(_norm(r.x_r[s:]), _norm(r.x[s:]), lw=0.6, color="C0", label="x")
        row[4].set_xlabel("normalized x_r")
        row[4].set_ylabel("normalized U, x")
        legend_above(row[4])
        for ax in row:
            ax.grid(True, alpha=0.3)
    for j in (0, 1, 3):
        axs[-1, j].set_xlabel("t (s)")
    fig.suptitle(title, fontsize=10)
    return fig


def drawing_figure(
    x_r: np.ndarray,
    x: np.ndarray,
    start: int,
    title: str,
    label: str = "xy",
    contour_m: tuple[float, float] | None = None,
) -> Figure:
    """The 2-D drawing (Fig. 13): y against x, reference and measured, in mm; with its contour error (RMS, max
    distance of the pen from the drawn path, m) in a corner when given."""
    fig, axes = new_figure(label, 1, 1, (5.5, 5.8))
    ax = axes[0, 0]
    if contour_m is not None:
        text = f"contour error: RMS {1e6 * contour_m[0]:.1f} µm, max {1e6 * contour_m[1]:.1f} µm"
        ax.text(0.02, 0.02, text, transform=ax.transAxes, fontsize=8, va="bottom")
    ax.plot(x_r[start:, 0] * MM, x_r[start:, 1] * MM, color="0.3", ls="--", lw=1.0, label="reference")
    ax.plot(x[start:, 0] * MM, x[start:, 1] * MM, color="C0", lw=0.8, label="measured")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    legend_above(ax)
    fig.suptitle(title, fontsize=10)
    return fig


def track_figures(run: Run, seg: Segment | None = None, title: str | None = None) -> list[Figure]:
    """A `dea track` run: Figs. 10/11 per axis and, for two axes, the x-y drawing (Fig. 13); a ``title`` that
    names its figure (``... (Fig. 12)``) keeps that number, said once."""
    seg = seg or next(run.of_kind("tracking"))
    start = int(seg.attrs.get("lead_in_samples", 0))
    names = run.channels
    title = (
        title or f"{run.attrs.get('case', '')}: {seg.attrs.get('controller', '')}, {seg.attrs.get('trajectory', '')}"
    )
    rows = [
        TrackingRow(f"axis {n}", seg["t"], seg["x_r"][:, i], seg["x"][:, i], seg["u"][:, i], start)
        for i, n in enumerate(names)
    ]
    out = [tracking_figure(rows, numbered(title, "Figs. 10, 11"))]
    if len(names) == 2:
        contour = (
            (float(run.attrs["contour_rms_m"]), float(run.attrs["contour_max_m"]))
            if "contour_rms_m" in run.attrs
            else None
        )
        out.append(drawing_figure(seg["x_r"], seg["x"], start, numbered(title, "Fig. 13"), contour_m=contour))
    return out


def control_figures(run: Run) -> list[Figure]:
    """Figs. 10, 11 of a `dea control` run: per axis and controller, one row per tracking frequency."""
    names, Ts = run.channels, float(run.attrs["Ts"])
    groups: dict[tuple[str, str], list[Segment]] = {}
    for s in run.of_kind("tracking"):
        groups.setdefault((str(s.attrs["axis"]), str(s.attrs["controller"])), []).append(s)
    out = []
    for (axis, ctl), segs in groups.items():
        i = names.index(axis)
        rows = []
        for s in sorted(segs, key=lambda s: float(s.attrs["frequency_hz"])):
            f = float(s.attrs["frequency_hz"])
            start = min(int(round(1.0 / (f * Ts))), s.n - 2)
            rows.append(TrackingRow(f"{f:g} Hz", s["t"], s["x_r"][:, i], s["x"][:, i], s["u"][:, i], start))
        title = f"{run.attrs.get('case', '')} axis {axis}: {ctl} (Figs. 10, 11)"
        out.append(tracking_figure(rows, title, f"{ctl.replace(':', '-')}_{axis}"))
    return out
