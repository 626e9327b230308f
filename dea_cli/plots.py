"""Figures (PNG): the only module that imports matplotlib. Displacements are shown in mm."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from .runfile import RunData

__all__ = ["plot_forces", "plot_sinusoid", "plot_sweep"]

MM = 1e3


def _save(fig: Any, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_sweep(run: RunData, rows: list[dict[str, Any]], path: Path) -> Path:
    """Amplitude-frequency response against the true instantaneous frequency (Fig. 6)."""
    fig, axes = plt.subplots(len(rows), 1, figsize=(7, 3.2 * len(rows)), squeeze=False)
    for ax, r in zip(axes[:, 0], rows):
        ax.plot(r["freq_hz"], r["amplitude_m"] * MM, lw=1.2)
        for f in r["resonances_hz"]:
            ax.axvline(f, color="C3", ls=":", lw=1)
            ax.annotate(f"{f:.2f} Hz", (f, ax.get_ylim()[1]), color="C3", fontsize=8, ha="left", va="top")
        ax.set_xscale("log")
        ax.set_xlabel("instantaneous frequency (Hz)")
        ax.set_ylabel("amplitude (mm)")
        ax.set_title(f"{run.attrs.get('case')} axis {r['axis']}: amplitude-frequency response, eq. (31)")
        ax.grid(True, which="both", alpha=0.3)
    return _save(fig, path)


def plot_sinusoid(run: RunData, path: Path) -> Path:
    """Time response with creep and hysteresis loops x vs U at each frequency (Fig. 7)."""
    names = list(run.attrs["channels"])
    by_axis: dict[str, list[Any]] = {}
    for s in run.segments:
        if s.attrs.get("kind") == "sinusoid" and s.n_samples:
            by_axis.setdefault(s.attrs["axis"], []).append(s)
    fig, axes = plt.subplots(len(by_axis), 2, figsize=(11, 3.6 * max(len(by_axis), 1)), squeeze=False)
    for row, (axis, segs) in zip(axes, by_axis.items()):
        i = names.index(axis)
        for n, s in enumerate(segs):
            x = s.data["x"] if len(names) == 1 else s.data["x"][:, i]
            u = s.data["u"] if len(names) == 1 else s.data["u"][:, i]
            label = f"{s.attrs['frequency_hz']:g} Hz"
            row[0].plot(s.data["t"], x * MM, lw=0.8, color=f"C{n}", label=label)
            if len(names) > 1:
                for j, other in enumerate(names):
                    if j != i:
                        row[0].plot(
                            s.data["t"],
                            s.data["x"][:, j] * MM,
                            lw=0.6,
                            ls="--",
                            color=f"C{n}",
                            label=f"{label}, axis {other} (coupling)",
                        )
            row[1].plot(u, x * MM, lw=0.7, color=f"C{n}", label=label)
        row[0].set_xlabel("t (s)")
        row[0].set_ylabel(f"x_{axis} (mm)")
        row[0].set_title(f"{run.attrs.get('case')} axis {axis}: time response (creep), eq. (32)")
        row[1].set_xlabel(f"U_{axis} (kV)")
        row[1].set_ylabel(f"x_{axis} (mm)")
        row[1].set_title("hysteresis loops")
        for ax in row:
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=7)
    return _save(fig, path)


def plot_forces(t: np.ndarray, forces: dict[str, np.ndarray], title: str, path: Path) -> Path:
    """The force terms of eq. (4) against time (Fig. 9)."""
    fig, ax = plt.subplots(figsize=(8, 3.8))
    for name, f in forces.items():
        ax.plot(t, f, lw=1.0, label=name)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("force (N)")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)
