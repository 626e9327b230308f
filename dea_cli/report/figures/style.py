"""Shared look of the figures: units, legends above the data, readable sizes (no side over ``MAX_INCHES``, text
of at least 8 pt), figure numbers said once, saving in any format matplotlib writes."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

__all__ = ["MAX_INCHES", "MM", "UM", "envelope", "legend_above", "new_figure", "numbered", "row_height", "save_figure"]

MM = 1e3  # m -> mm
UM = 1e6  # m -> µm
MAX_INCHES = 16.0  # the longest side of a figure: 1760 px at the default 110 dpi
_FIGURE_NUMBER = re.compile(r"\(Figs?\. [^)]*\)")


def numbered(title: str, number: str) -> str:
    """``title`` saying its figure number once: `` (number)`` appended unless it names a figure already."""
    return title if _FIGURE_NUMBER.search(title) else f"{title} ({number})"


def row_height(rows: int, height: float, least: float = 1.8) -> float:
    """The height of one of ``rows`` rows of panels: ``height`` while the figure stays within ``MAX_INCHES``
    (less half an inch for the title), never under ``least``."""
    return max(least, min(height, (MAX_INCHES - 0.5) / max(rows, 1)))


def new_figure(label: str, rows: int, cols: int, size: tuple[float, float], **kw: Any) -> tuple[Figure, Any]:
    """A figure of ``rows x cols`` axes (always a 2-D array) labelled ``label`` (the file name suffix)."""
    fig, axes = plt.subplots(rows, cols, figsize=size, squeeze=False, **kw)
    fig.set_label(label)
    return fig, axes


def legend_above(ax: Axes, *twins: Axes, **kw: Any) -> None:
    """A legend in one row above the axes, so it never covers the data; with the lines of ``twins`` (axes
    drawn over it, e.g. a second y scale) too."""
    handles: list[Any] = []
    for a in (ax, *twins):
        handles += a.get_legend_handles_labels()[0]
    if handles:
        ax.legend(
            loc="lower left",
            bbox_to_anchor=(0.0, 1.0),
            handles=handles,
            ncol=len(handles),
            frameon=False,
            fontsize=8,
            borderaxespad=0.2,
            **kw,
        )


def envelope(t: np.ndarray, y: np.ndarray, points: int = 2000) -> tuple[np.ndarray, np.ndarray]:
    """A long line thinned for drawing to about ``points`` points: per bin its minimum and its maximum, in time
    order, so no peak is lost (a 20 Hz sweep sampled at 1 kHz keeps its envelope); short lines as they are. The
    default is a minimum and a maximum per pixel column of a 9 inch panel at 110 dpi."""
    k = 2 * len(y) // points
    if k < 2:
        return t, y
    nb = len(y) // k
    yb = y[: nb * k].reshape(nb, k)
    idx = np.sort(np.stack([np.argmin(yb, axis=1), np.argmax(yb, axis=1)], axis=1), axis=1) + k * np.arange(nb)[:, None]
    idx = np.concatenate([idx.ravel(), np.arange(nb * k, len(y))])
    return t[idx], y[idx]


def save_figure(
    fig: Figure, path: Path, *, fmt: str | None = None, dpi: float = 110, close: bool = True, overwrite: bool = False
) -> Path:
    """Write ``fig`` to ``path`` (its suffix replaced by ``fmt`` when given; an existing file only with
    ``overwrite``); returns the path written."""
    if fmt is not None:
        path = path.with_suffix(f".{fmt}")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.set_layout_engine(None)  # laid out: with the placeholder engine tight_layout leaves, savefig draws twice
    try:
        fmt_ = path.suffix.lstrip(".") or "png"
        # PNG at zlib level 1: 10% larger files, written in half the time (0.75 against 1.32 s for identify's two)
        extra: dict[str, Any] = {"pil_kwargs": {"compress_level": 1}} if fmt_ == "png" else {}
        with open(path, "wb" if overwrite else "xb") as fh:  # exclusive unless asked: never over a file unasked
            try:
                fig.savefig(fh, dpi=dpi, format=fmt_, **extra)
            except BaseException:  # a failed or interrupted write leaves no partial figure
                fh.close()
                path.unlink(missing_ok=True)
                raise
    except FileExistsError:
        raise FileExistsError(
            f"{path}: exists already; a figure never overwrites a file (dea plot --force redraws it, --out puts "
            "it elsewhere)"
        ) from None
    finally:
        if close:
            plt.close(fig)
    return path
