"""The `dea reproduce` report: ``report.md`` with Tables I-V beside the paper's values, the figures, the rig's
fidelity checks and the qualitative checks CI gates on.

Ratios are reproduced / paper for errors (below 1: the reproduction tracks or predicts better). The paper's
values come from ``paper_values.yaml`` and are only compared against, never used as results.
"""

from __future__ import annotations

import math
import os
import platform
from importlib.metadata import version
from pathlib import Path

from ..control.slope import SHARE_FLOOR
from ..io.paper import paper_table_ii, paper_tracking, paper_values
from ..workflows.control import result_controller
from .calibration import calibration_cells, calibration_checks
from .reproduce import Check, Reproduction
from .tables import (
    calibration,
    critical_slopes,
    fmt,
    md_table,
    resonances,
    table_i,
    table_ii,
    table_ii_cells,
    table_iii,
    tracking,
)

__all__ = ["Check", "checks", "write_report"]


def checks(rep: Reproduction) -> list[Check]:
    """What CI gates on: every cell present and finite, and the paper's qualitative results."""
    out: list[Check] = []
    for o in rep.outcomes:
        name = o.config.name
        cells = table_ii_cells(o)
        want = {(a.name, f) for a in o.config.axes for f in paper_table_ii(o.config.axis_key(a))}
        have = {(a, f) for a, _, f, _, r in cells if math.isfinite(r)}
        if "II" in o.plan.tables:
            missing = sorted(want - have)
            out.append(
                Check(
                    f"{name}: Table II cells present",
                    not missing,
                    f"missing {missing}" if missing else f"{len(have)} cells",
                )
            )
        e = [r for *_, r in cells]
        worst = max(e) if e and all(math.isfinite(r) for r in e) else float("nan")  # a NaN cell fails
        out.append(Check(f"{name}: identified-model e_rms below 10%", worst < 10, f"worst {fmt(worst)}%"))
        if o.plan.control is None:
            continue
        rows, ctl = o.control_rows, result_controller(o.control_rows)
        by = {(r.axis, r.frequency_hz, r.controller): r for r in rows}
        for a in o.config.axes:
            paper = paper_tracking(o.config.axis_key(a))
            for f in paper:
                ol, cl = by.get((a.name, f, "open loop")), by.get((a.name, f, ctl))
                if ol is None or cl is None or not (math.isfinite(ol.e_rms) and math.isfinite(cl.e_rms)):
                    out.append(Check(f"{name} {a.name} {f:g} Hz: tracking cells present", False, "missing or NaN"))
                    continue
                out.append(
                    Check(
                        f"{name} {a.name} {f:g} Hz: EERLSMC better than open loop",
                        cl.e_rms < ol.e_rms,
                        f"e_rms {fmt(cl.e_rms)}% ({ctl}) vs {fmt(ol.e_rms)}% open loop",
                    )
                )
                if len(o.config.axes) > 1:
                    ok = cl.c_m < ol.c_m / 2 and cl.c_rms < ol.c_rms / 2
                    out.append(
                        Check(
                            f"{name} {a.name} {f:g} Hz: cross-coupling reduced by more than half",
                            bool(ok),
                            f"C_m {fmt(cl.c_m * 1e6, 1)} vs {fmt(ol.c_m * 1e6, 1)} µm, "
                            f"C_rms {fmt(cl.c_rms * 1e6, 1)} vs {fmt(ol.c_rms * 1e6, 1)} µm",
                        )
                    )
    if _gates_calibration(rep):
        out += _calibration_checks(rep)
    return out


def _gates_calibration(rep: Reproduction) -> bool:
    """The `paper` profile's calibration targets are checks of a full run on it (quick records are shorter)."""
    return not rep.quick and all(o.config.plant.profile == "paper" for o in rep.outcomes) and bool(rep.outcomes)


def _calibration_checks(rep: Reproduction) -> list[Check]:
    cells = [c for o in rep.outcomes for c in calibration_cells(o.identify, o.control_rows)]
    conical = [r["resonances_hz"] for o in rep.outcomes if o.config.name == "conical" for r in o.sweep_rows]
    return calibration_checks(cells, conical[0] if conical else None)


def _calibration(rep: Reproduction) -> list[str]:
    """How far the simulated actuator is from eq. (4), against the paper's actuators."""
    lines = [
        "## Calibration: how hard the simulated actuator is",
        "",
        "Two errors are properties of the actuator, not of a controller: the identified eq. (4) model's prediction "
        "error (Table II) and the open-loop error (Tables IV, V). A third measures it for control: the paper's law "
        "(the EERLSMC with the gains this run selected, on the identified model) in closed loop. Their ratios to "
        "the paper's say how close the simulated actuator is to the authors' real ones; the `paper` profile is "
        "calibrated to bring them into the target bands (bench/calibrate_paper.py). Below 1: the simulated actuator "
        "is easier than the paper's, so a controller result better than the paper's says less.",
        "",
    ]
    for o in rep.outcomes:
        cells = calibration_cells(o.identify, o.control_rows)
        if cells:
            lines += [f"**{o.config.name}** (profile {o.config.plant.profile})", "", *calibration(cells), ""]
    res = _calibration_checks(rep)
    gate = "checks of this run" if _gates_calibration(rep) else "targets of a full run on profile `paper`; shown only"
    lines += [f"Targets ({gate}):", ""]
    lines += [f"- {'ok' if c.ok else 'miss'}: {c.what} ({c.detail})" for c in res]
    return [*lines, ""]


PROFILE_TEXT = {
    "twin": "`twin`: the simulated actuator is eq. (4) with the paper's Table I parameters, plus the rig's DAC, "
    "amplifier, sensor noise and quantization",
    "lab": "`lab`: Table I plus effects eq. (4) does not have: extra rheological units, cubic stiffening, a second "
    "mode, sensor lag; see the user guide's plant profiles (docs/guide/profiles.md)",
    "paper": "`paper`: Table I plus hysteresis, slow creep, stiffening, a second mode, sensor lag, the electrodes' "
    "RC and drift, with magnitudes calibrated so that the actuator is as far from eq. (4) as the paper's; see the "
    "user guide's plant profiles (docs/guide/profiles.md)",
}


def _header(rep: Reproduction) -> list[str]:
    mods = ("dea-cli", "numpy", "scipy", "optuna", "numba", "h5py", "pydantic")
    vers = ", ".join(f"{m} {version(m)}" for m in mods)
    seeds = ", ".join(
        f"{o.config.name}: plant {o.config.plant.seed}, identify {o.config.identify.seed if o.config.identify else '-'}"
        for o in rep.outcomes
    )
    prof = {o.config.plant.profile for o in rep.outcomes}
    lines = [
        "# dea reproduce: Tables I-V and Figs. 6-13 of the paper, reproduced",
        "",
        f"- Batches: {', '.join(b.name for b in rep.batches)}; mode: "
        + ("quick (CI: fewer trials, shorter records)" if rep.quick else "full"),
        f"- Plant profile: {', '.join(sorted(prof))} (" + "; ".join(PROFILE_TEXT[p] for p in sorted(prof)) + ")",
        f"- Seeds: {seeds}; EERLSMC tuning seed 0",
        *(["- The pull-in check before arming was overridden (`--allow-pull-in`)"] if rep.allow_pull_in else []),
        f"- Versions: {vers}; Python {platform.python_version()} on {platform.machine()}, {os.cpu_count()} cores",
        f"- Wall time: {rep.wall_s:.0f} s"
        + "".join(
            f"; {o.config.name} " + ", ".join(f"{k} {v:.0f} s" for k, v in o.seconds.items()) for o in rep.outcomes
        ),
        "",
        "This is a *simulated* rig, not the authors' hardware: identification and control run exactly as they "
        "would on a rig, but the actuator is eq. (4) with the paper's Table I parameters (`twin`), or that with "
        "deliberate, documented imperfections (`lab`, and `paper`, calibrated to the paper's errors); "
        "the controllers start from the paper's Table III gains and "
        "are tuned on the model identified here. The paper's tables (`paper_values.yaml`) are never read as "
        "input: they appear only in the `paper` columns. Where the reproduction is better than the paper, it is "
        "mostly because the simulated actuator is closer to eq. (4) than a real elastomer; the open-loop rows "
        "measure how close the simulated actuator is to the authors' (ratios near 1: a faithful rig). Ratios are "
        "reproduced / paper: below 1 is better than the paper.",
        "",
    ]
    if rep.interrupted:
        done = {o.config.name for o in rep.outcomes}
        never = [c for c in rep.planned if c not in done]
        lines[1:1] = [
            "",
            f"**Cut short: {rep.interrupted}.** What ran is reported; the rest is missing"
            + (f" (never started: {', '.join(never)})." if never else "."),
            "",
        ]
    return lines


DRAWINGS = ("circle", "butterfly", "flower")
FIGURE_LABELS = {10: "Figs. 10, 11", 12: "Fig. 12", 13: "Fig. 13"}


def _tables(rep: Reproduction) -> list[str]:
    """Tables I-V, each for the cases whose batches ask for it."""
    lines: list[str] = []
    sections = [
        ("I", "Table I: identified parameters", table_i),
        (
            "II",
            "Table II: model prediction errors, eq. (35), % (fitted eq. (32) records)",
            lambda o: [*table_ii(o), ""],
        ),
        ("III", "Table III: EERLSMC gains", lambda o: [*table_iii(o), ""]),
        (
            "IV",
            "Table IV: tracking errors, eq. (34), % (open loop: the paper's normalized 'No controller')",
            lambda o: [*tracking(o), ""],
        ),
        ("V", "Table V: the 2-DOF DEA, e in %, C in µm", lambda o: [*tracking(o), ""]),
    ]
    for table, title, render in sections:
        outs = [o for o in rep.outcomes if table in o.plan.tables and (table != "IV" or len(o.config.axes) == 1)]
        if table == "V":
            outs = [o for o in outs if len(o.config.axes) > 1]
        if outs:
            lines += [f"## {title}", ""]
            for o in outs:
                lines += render(o)
    return lines


def _trajectories(rep: Reproduction) -> list[str]:
    """The complex trajectories (Figs. 12, 13) beside the paper's triangle bound."""
    tracks = [(o, t) for o in rep.outcomes for t in o.tracks]
    if not tracks:
        return []
    bound = paper_values()["text_figures"]["triangle_tracking_bound_pct"]
    rows = [
        [
            o.config.name,
            t.name,
            ", ".join(f"{a} {fmt(m)} / {fmt(r)}" for a, m, r in t.errors),
            f"{100 * t.closure:.2f}%" if t.closure is not None and t.name in DRAWINGS else "-",
            f"{1e6 * t.contour_m[0]:.1f} / {1e6 * t.contour_m[1]:.1f}" if t.contour_m is not None else "-",
        ]
        for o, t in tracks
    ]
    return [
        "## Complex trajectories (Figs. 12, 13)",
        "",
        f"Paper (Fig. 12A, triangles): e_m <= {bound['e_m']}%, e_rms <= {bound['e_rms']}%. After a 2 s"
        " lead-in, in % of each axis's reference range; a step's e_m includes the jump itself."
        " Closure: the gap between the ends of the last period of a drawing, in % of its size. Contour error"
        " (beyond the paper): the distance of the measured point from the drawn path, wherever along it, RMS / max.",
        "",
        *md_table(["case", "trajectory", "e_m / e_rms (%) per axis", "closure (2-D)", "contour (µm, 2-D)"], rows),
        "",
    ]


def _critical_slopes(rep: Reproduction) -> list[str]:
    """The critical triangle slope per case (beyond the paper), beside the slopes the paper restricted them to."""
    outs = [o for o in rep.outcomes if o.slope is not None]
    if not outs:
        return []
    bound = outs[0].slope.bound_pct if outs[0].slope is not None else math.nan
    lines = [
        "## The critical triangle slope (beyond the paper)",
        "",
        "The paper restricts its triangles (Fig. 12A) to the slopes in its column (reference values: the slopes "
        "it ran, not a critical slope) and leaves the critical slope to future work. Here, per axis, the steepest "
        f"slope whose e_rms (eq. (35), after the lead-in) stays within {bound:g}%, the paper's bound on its "
        "triangles: bisected on a log scale over closed-loop runs of the paper's law on this rig (the compiled "
        "loop, seeded), on the identified model with the gains this run selected, within the 0.1 Hz open-loop "
        "range. Beyond: the gentlest slope tried beyond the bound. After the lead-in, at the critical slope / "
        "beyond it: the share of samples with U^2 clamped and at the amplifier's slew limit, and of each ramp "
        "spent reaching the sliding surface again after its corner; at the critical slope: the largest slew the "
        "ramps demand (model inverse, the corner samples left out) against the amplifier's, T_R of eq. (27) after "
        "a corner (delta jumps by 2 xi times the slope there) and the time delta took back into the boundary layer "
        "as the loop ran (eq. (27) leaves out K1 and bounds it from above), against the half-period. `limited by` "
        "names the largest of the three shares of the time the loop spent limited (clamped, at the slew limit, "
        "reaching per half-period) where the bound breaks, when it reaches "
        f"{100 * SHARE_FLOOR:g}%.",
        "",
    ]
    return [*lines, *critical_slopes(outs), ""]


def _figures_and_runs(rep: Reproduction) -> list[str]:
    figs: dict[int, list[Path]] = {}
    for o in rep.outcomes:
        for n, ps in o.figures.items():
            figs.setdefault(n, []).extend(ps)
    lines = ["## Figures", ""]
    for n in sorted(figs):
        links = ", ".join(f"[{p.name}]({p.relative_to(rep.out).as_posix()})" for p in figs[n])
        lines += [f"- {FIGURE_LABELS.get(n, f'Fig. {n}')}: {links}"]
    runs = [p for o in rep.outcomes for p in o.runs if p.exists()]  # a step that failed early wrote none
    return [*lines, "", "## Runs (HDF5)", "", *[f"- {p.relative_to(rep.out).as_posix()}" for p in runs], ""]


def write_report(rep: Reproduction) -> tuple[Path, list[Check]]:
    """Write ``<out>/report.md``; returns its path and the checks (also in the report)."""
    res = checks(rep)
    failed = [c for c in res if not c.ok]
    lines = [
        *_header(rep),
        "## Checks (CI gates on these)",
        "",
        f"{len(res) - len(failed)} of {len(res)} hold." + (" **Failed:**" if failed else ""),
        "",
        *[f"- {'FAIL' if not c.ok else 'ok'}: {c.what} ({c.detail})" for c in (failed or res)],
        "",
        *_tables(rep),
        *_calibration(rep),
        "## Fidelity of the simulated rig",
        "",
        "- Open loop ('No controller' rows of Tables IV and V): ratio to the paper per cell, `near` within x1.5.",
        "- Rows of a controller beyond the paper (e.g. `eerlsmc_adaptive`) stand beside the paper's law,"
        " compared with the paper's EERLSMC values; the checks above judge the paper's law only.",
        *[line for o in rep.outcomes for line in resonances(o)],
        "",
        *_trajectories(rep),
        *_critical_slopes(rep),
        *_figures_and_runs(rep),
    ]
    path = rep.out / "report.md"
    path.write_text("\n".join(lines))
    return path, res
