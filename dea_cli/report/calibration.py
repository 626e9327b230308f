"""How hard the simulated actuator is, against the paper's: the calibration targets of the `paper`
profile, shared by ``bench/calibrate_paper.py`` and the `dea reproduce` report.

Two errors measure how far an actuator is from eq. (4), and both are properties of the actuator rather than
of a controller: the identified model's prediction error on the fitted eq. (32) records (Table II) and the
open-loop ("No controller") error of Tables IV / V. A third measures it for control: the paper's law (the
EERLSMC with the gains the run selects, built on the identified model) in closed loop, the EERLSMC column of
Tables IV / V. An actuator that matches the first two yet makes the paper's gains lose track is not the
authors'. Their ratios to the paper's say whether the simulated actuator is as hard as the authors' real ones;
the paper's values are references only.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from ..io.paper import paper_table_ii, paper_tracking, paper_values
from ..workflows.control import ControlRow, result_controller
from ..workflows.identify import IdentifyReport
from .reproduce import Check

__all__ = [
    "CLOSED_LOOP",
    "IDENTIFIED",
    "OPEN_LOOP",
    "CalibrationCell",
    "calibration_cells",
    "calibration_checks",
    "closed_loop_cells",
    "fitted_errors",
    "identified_cells",
    "open_loop_cells",
    "resonance_check",
]

IDENTIFIED = "identified model"
OPEN_LOOP = "open loop"
CLOSED_LOOP = "paper's law"
BANDS = {IDENTIFIED: (0.7, 1.4), OPEN_LOOP: (0.8, 1.25), CLOSED_LOOP: (0.5, 2.0)}
"""Target ratio (simulated / paper) of each kind of cell."""
IDENTIFIED_WIDE = (0.5, 2.0)
"""Every identified-model cell must be in this band ..."""
IDENTIFIED_MIN_SHARE = 0.8
"""... and at least this share of them (16 of 20) in BANDS[IDENTIFIED]."""
CLOSED_LOOP_MIN_SHARE = 0.8
"""At least this share of the paper's-law cells (16 of 20) in BANDS[CLOSED_LOOP] ..."""
LOST_TRACK = 3.0
"""... and none above this ratio (the loop has lost track)."""
RESONANCE_TOLERANCE = 0.15
"""A resonance counts as the paper's (Fig. 6B, about 3 and 6 Hz) within this fraction of its frequency."""


@dataclass(frozen=True)
class CalibrationCell:
    """One e_rms of the simulated actuator beside the paper's (both in %)."""

    key: str  # axis key, e.g. conical or 2dof_x
    kind: str  # IDENTIFIED, OPEN_LOOP or CLOSED_LOOP
    frequency_hz: float
    e_rms: float
    paper_e_rms: float

    @property
    def ratio(self) -> float:
        ok = math.isfinite(self.e_rms) and math.isfinite(self.paper_e_rms) and self.paper_e_rms > 0
        return self.e_rms / self.paper_e_rms if ok else float("nan")

    @property
    def band(self) -> tuple[float, float]:
        return BANDS[self.kind]

    @property
    def in_band(self) -> bool:
        lo, hi = self.band
        return lo <= self.ratio <= hi


def identified_cells(key: str, e_rms: Mapping[float, float]) -> list[CalibrationCell]:
    """Table II cells: the identified model's e_rms per fitted frequency (those the paper has)."""
    paper = paper_table_ii(key)
    return [CalibrationCell(key, IDENTIFIED, f, e, paper[f][1]) for f, e in sorted(e_rms.items()) if f in paper]


_COLUMN = {OPEN_LOOP: "open_loop_e_rms", CLOSED_LOOP: "eerlsmc_e_rms"}
"""The column of Tables IV / V each kind of tracking cell is compared with."""


def _tracking_cells(key: str, e_rms: Mapping[float, float], kind: str) -> list[CalibrationCell]:
    """Tables IV / V cells of ``kind``: e_rms per eq. (34) frequency (those the paper has)."""
    paper = paper_tracking(key)
    return [CalibrationCell(key, kind, f, e, paper[f][_COLUMN[kind]]) for f, e in sorted(e_rms.items()) if f in paper]


def open_loop_cells(key: str, e_rms: Mapping[float, float]) -> list[CalibrationCell]:
    """Tables IV / V open-loop cells: e_rms per eq. (34) frequency (those the paper has)."""
    return _tracking_cells(key, e_rms, OPEN_LOOP)


def closed_loop_cells(key: str, e_rms: Mapping[float, float]) -> list[CalibrationCell]:
    """Tables IV / V EERLSMC cells: the paper's law's e_rms per eq. (34) frequency (those the paper has)."""
    return _tracking_cells(key, e_rms, CLOSED_LOOP)


def fitted_errors(report: IdentifyReport | None) -> list[tuple[str, str, float, float, float]]:
    """``(axis, key, f, e_m, e_rms)`` of every fitted eq. (32) record of an identification (Table II)."""
    out: list[tuple[str, str, float, float, float]] = []
    if report is None:
        return out
    for res in report.results:
        for ex, err in zip(report.experiments[res.axis], res.errors):
            if ex.role == "fit" and ex.frequency_hz is not None:
                out.append((res.axis, res.key, float(ex.frequency_hz), float(err["e_m"]), float(err["e_rms"])))
    return out


def calibration_cells(report: IdentifyReport | None, control_rows: Sequence[ControlRow]) -> list[CalibrationCell]:
    """The cells that say how hard the actuator is: the identified model's (Table II, from ``report``), the
    open loop's and the paper's law's (Tables IV / V, from the ``open loop`` rows of ``control_rows`` and those
    of the EERLSMC set the run's result stands on, ``result_controller``)."""
    ident: dict[str, dict[float, float]] = {}
    for _axis, key, f, _e_m, e_rms in fitted_errors(report):
        ident.setdefault(key, {})[f] = e_rms
    law = result_controller(control_rows)
    loops: dict[str, dict[str, dict[float, float]]] = {OPEN_LOOP: {}, CLOSED_LOOP: {}}
    for r in control_rows:
        kind = OPEN_LOOP if r.controller == "open loop" else CLOSED_LOOP if r.controller == law else None
        if kind is not None:
            loops[kind].setdefault(r.key, {})[r.frequency_hz] = r.e_rms
    return [c for k, d in ident.items() for c in identified_cells(k, d)] + [
        c for kind, per_key in loops.items() for k, d in per_key.items() for c in _tracking_cells(k, d, kind)
    ]


def resonance_check(resonances_hz: Sequence[float]) -> Check:
    """The conical sweep shows a resonance near each of the paper's (Fig. 6B)."""
    targets = paper_values()["text_figures"]["conical_resonances_hz"]
    near = [any(abs(r - t) <= RESONANCE_TOLERANCE * t for r in resonances_hz) for t in targets]
    found = ", ".join(f"{r:.2f}" for r in resonances_hz) or "none"
    want = " and ".join(f"{t:g}" for t in targets)
    return Check(
        f"conical sweep resonances near {want} Hz (within {RESONANCE_TOLERANCE:.0%})", all(near), f"found {found} Hz"
    )


def calibration_checks(cells: Iterable[CalibrationCell], conical_resonances_hz: Sequence[float] | None) -> list[Check]:
    """The calibration targets over the cells measured (and the conical sweep, when it ran)."""
    cells = list(cells)
    ident = [c for c in cells if c.kind == IDENTIFIED]
    ol = [c for c in cells if c.kind == OPEN_LOOP]
    cl = [c for c in cells if c.kind == CLOSED_LOOP]
    out = []
    if ident:
        lo, hi = BANDS[IDENTIFIED]
        n_in, need = sum(c.in_band for c in ident), math.ceil(IDENTIFIED_MIN_SHARE * len(ident))
        wlo, whi = IDENTIFIED_WIDE
        n_wide = sum(wlo <= c.ratio <= whi for c in ident)
        worst = min(ident, key=lambda c: -abs(math.log(c.ratio)) if c.ratio > 0 else -math.inf)
        out.append(
            Check(
                f"identified-model e_rms within {lo:g}-{hi:g}x of Table II in at least {need} of {len(ident)} cells",
                n_in >= need,
                f"{n_in} of {len(ident)}",
            )
        )
        out.append(
            Check(
                f"every identified-model cell within {wlo:g}-{whi:g}x",
                n_wide == len(ident),
                f"{n_wide} of {len(ident)}; farthest {worst.key} {worst.frequency_hz:g} Hz at {worst.ratio:.2f}x",
            )
        )
    if ol:
        lo, hi = BANDS[OPEN_LOOP]
        n_in = sum(c.in_band for c in ol)
        out.append(
            Check(
                f"open-loop e_rms within {lo:g}-{hi:g}x of Tables IV/V in every cell",
                n_in == len(ol),
                f"{n_in} of {len(ol)}; range {min(c.ratio for c in ol):.2f}-{max(c.ratio for c in ol):.2f}x",
            )
        )
    if cl:
        lo, hi = BANDS[CLOSED_LOOP]
        n_in, need = sum(c.in_band for c in cl), math.ceil(CLOSED_LOOP_MIN_SHARE * len(cl))
        worst = max(cl, key=lambda c: c.ratio if math.isfinite(c.ratio) else math.inf)
        out.append(
            Check(
                f"the paper's law's e_rms within {lo:g}-{hi:g}x of Tables IV/V in at least {need} of {len(cl)} cells",
                n_in >= need,
                f"{n_in} of {len(cl)}; range {min(c.ratio for c in cl):.2f}-{max(c.ratio for c in cl):.2f}x",
            )
        )
        lost = [c for c in cl if not c.ratio <= LOST_TRACK]
        out.append(
            Check(
                f"the paper's law never loses track (no cell above {LOST_TRACK:g}x the paper's e_rms)",
                not lost,
                f"{len(lost)} of {len(cl)} above; largest {worst.key} {worst.frequency_hz:g} Hz at {worst.ratio:.2f}x",
            )
        )
    if conical_resonances_hz is not None:
        out.append(resonance_check(conical_resonances_hz))
    return out
