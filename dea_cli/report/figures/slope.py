"""Figures of a critical-slope run (`dea analyze-slope`): e_rms against the triangle's slope per axis with the bound
and the critical slope marked, and the tracking at each axis's critical slope (Fig. 12A)."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ...io.paper import paper_values
from ...results import Run
from .style import MM, new_figure, numbered
from .tracking import TrackingRow, tracking_figure

__all__ = ["slope_figure", "slope_figures"]


def slope_figure(run: Run) -> Figure:
    """e_rms (%) against the slope (mm/s, log scale) per axis: every slope the bisection tried, the bound, the
    critical slope and, where the paper gives one, its restricted slope (a reference value)."""
    names = [a for a in run.channels if f"slope/{a}" in run.groups]
    fig, axes = new_figure("slope", 1, max(len(names), 1), (6.4 * max(len(names), 1), 4.8))
    bound = float(run.attrs.get("bound_pct", math.nan))
    paper = paper_values()["text_figures"]["triangle_max_slope_mm_per_s"]
    for ax, name in zip(axes[0], names):
        g = run.groups[f"slope/{name}"]
        s, e = np.asarray(g.data["slope_m_per_s"]) * MM, np.asarray(g.data["e_rms_pct"])
        order = np.argsort(s)
        within = np.isfinite(e) & (e <= bound)
        ax.plot(s[order], e[order], color="0.6", lw=0.8, label="e_rms")
        ax.plot(s[within], e[within], "o", color="C2", ms=4, label="within the bound")
        ax.plot(s[~within], np.where(np.isfinite(e[~within]), e[~within], np.nan), "x", color="C3", label="beyond")
        ax.axhline(bound, color="C3", ls="--", lw=0.9, label=f"bound {bound:g}%")
        crit = float(g.attrs.get("critical_m_per_s", math.nan))
        if math.isfinite(crit):
            ax.axvline(crit * MM, color="C2", lw=1.0, label=f"critical {crit * MM:.3g} mm/s")
        key = str(g.attrs.get("key", ""))
        if key in paper:
            ax.axvline(
                float(paper[key]), color="0.3", ls=":", lw=1.0, label=f"paper's slope {paper[key]:g} mm/s (reference)"
            )
        ax.set_xscale("log")
        if np.all(e[np.isfinite(e)] > 0):
            ax.set_yscale("log")  # e_rms spans decades: the bound stays readable
        ax.set_xlabel("triangle slope (mm/s)")
        ax.set_ylabel(f"e_rms (%), axis {name}")
        ax.grid(True, which="both", alpha=0.3)
        _legend(ax)
    fig.suptitle(
        numbered(f"{run.attrs.get('case', '')}: e_rms against the triangle's slope", "Fig. 12A, beyond the paper"),
        fontsize=10,
    )
    return fig


def _legend(ax: Axes) -> None:
    """The legend in rows of two above the panel (six entries do not fit one row)."""
    ax.legend(loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=2, frameon=False, fontsize=8, borderaxespad=0.2)


def slope_figures(run: Run) -> list[Figure]:
    """A critical-slope run: e_rms against the slope (``slope_figure``) and, per axis, the tracking at its
    critical slope (Fig. 12A)."""
    out = [slope_figure(run)]
    segs = [s for s in run.segments if s.attrs.get("kind") == "critical_slope" and s.n]
    rows = []
    for s in segs:
        i = run.channels.index(str(s.attrs["axis"]))
        slope = float(s.attrs["slope_m_per_s"]) * MM
        label = f"axis {s.attrs['axis']}, {slope:.3g} mm/s"
        start = int(s.attrs["lead_in_samples"])
        rows.append(TrackingRow(label, s["t"], s["x_r"][:, i], s["x"][:, i], s["u"][:, i], start))
    if rows:
        title = f"{run.attrs.get('case', '')}: {segs[0].attrs.get('controller', '')}, triangle at the critical slope"
        out.append(tracking_figure(rows, numbered(title, "Fig. 12A"), "critical"))
    return out
