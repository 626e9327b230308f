"""The `dea reproduce` report: ``report.md`` with Tables I-V beside the paper's values, the figures, the rig's
fidelity checks and the qualitative checks CI gates on.

Ratios are reproduced / paper for errors (below 1: the reproduction tracks or predicts better). The paper's
values come from ``paper_values.yaml`` and are only compared against, never used as results.
"""

from __future__ import annotations

import math
import os
import platform
from dataclasses import dataclass
from importlib.metadata import version
from pathlib import Path

from .control import ControlRow
from .reference import paper_table_ii, paper_tracking, paper_values
from .reproduce import CaseOutcome, Reproduction

__all__ = ["Check", "checks", "write_report"]

TABLE_III_NAMES = ("lam", "K1", "K2", "beta", "omega", "xi", "gamma", "alpha")  # the paper's column order


@dataclass
class Check:
    what: str
    ok: bool
    detail: str


def _f(v: float, digits: int = 2) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{v:.{digits}f}"


def _g(v: float) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{v:.4g}"


def _ratio(mine: float, paper: float) -> tuple[str, str]:
    """``(ratio, verdict)`` of an error: better / close / worse than the paper."""
    if not (math.isfinite(mine) and math.isfinite(paper)) or paper == 0:
        return "-", "missing"
    r = mine / paper
    return f"{r:.2g}", "better" if r < 0.9 else "close" if r <= 1.1 else "worse"


def _fidelity(mine: float, paper: float) -> tuple[str, str]:
    """A property of the actuator (the open loop): near the paper's (within x1.5) or far."""
    if not (math.isfinite(mine) and math.isfinite(paper)) or paper == 0:
        return "-", "missing"
    r = mine / paper
    return f"{r:.2g}", "near" if 1 / 1.5 <= r <= 1.5 else "far"


def _table(head: list[str], rows: list[list[str]]) -> list[str]:
    return ["| " + " | ".join(head) + " |", "|" + "---|" * len(head), *("| " + " | ".join(r) + " |" for r in rows)]


def _table_ii_cells(o: CaseOutcome) -> list[tuple[str, str, float, float, float]]:
    """``(axis, key, f, e_m, e_rms)`` of every fitted eq. (32) record."""
    out = []
    if o.identify is None:
        return out
    for res in o.identify.results:
        for ex, err in zip(o.identify.experiments[res.axis], res.errors):
            if ex.role == "fit" and ex.frequency_hz is not None:
                out.append((res.axis, res.key, float(ex.frequency_hz), float(err["e_m"]), float(err["e_rms"])))
    return out


def _result_controller(rows: list[ControlRow]) -> str:
    names = {r.controller for r in rows}
    return (
        "eerlsmc:retuned"
        if "eerlsmc:retuned" in names
        else "eerlsmc:table_iii"
        if "eerlsmc:table_iii" in names
        else "eerlsmc"
    )


def checks(rep: Reproduction) -> list[Check]:
    """What CI gates on: every cell present and finite, and the paper's qualitative results."""
    out: list[Check] = []
    for o in rep.outcomes:
        name = o.config.name
        cells = _table_ii_cells(o)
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
        worst = max((r for *_, r in cells), default=float("nan"))
        out.append(Check(f"{name}: identified-model e_rms below 10%", worst < 10, f"worst {_f(worst)}%"))
        if o.plan.control is None:
            continue
        rows, ctl = o.control_rows, _result_controller(o.control_rows)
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
                        f"e_rms {_f(cl.e_rms)}% ({ctl}) vs {_f(ol.e_rms)}% open loop",
                    )
                )
                if len(o.config.axes) > 1:
                    ok = cl.c_m < ol.c_m / 2 and cl.c_rms < ol.c_rms / 2
                    out.append(
                        Check(
                            f"{name} {a.name} {f:g} Hz: cross-coupling reduced by more than half",
                            bool(ok),
                            f"C_m {_f(cl.c_m * 1e6, 1)} vs {_f(ol.c_m * 1e6, 1)} um, C_rms {_f(cl.c_rms * 1e6, 1)} vs "
                            f"{_f(ol.c_rms * 1e6, 1)} um",
                        )
                    )
    return out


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
        f"- Plant profile: {', '.join(sorted(prof))} "
        + (
            "(`twin`: the simulated actuator is eq. (4) with the paper's Table I parameters, plus the rig's DAC, "
            "amplifier, sensor noise and quantization)"
            if prof == {"twin"}
            else "(`lab`: Table I plus effects eq. (4) does not have: extra rheological units, cubic stiffening, "
            "a second mode, sensor lag; see the README)"
        ),
        f"- Seeds: {seeds}; EERLSMC tuning seed 0",
        f"- Versions: {vers}; Python {platform.python_version()} on {platform.machine()}, {os.cpu_count()} cores",
        f"- Wall time: {rep.wall_s:.0f} s"
        + "".join(
            f"; {o.config.name} " + ", ".join(f"{k} {v:.0f} s" for k, v in o.seconds.items()) for o in rep.outcomes
        ),
        "",
        "This is a *simulated* rig, not the authors' hardware: the controller and the identification run exactly "
        "as they would on a rig, but the actuator is a model (`twin`) or a model with deliberate, documented "
        "imperfections (`lab`). Where the reproduction is better than the paper, it is mostly because the simulated "
        "actuator is closer to eq. (4) than a real elastomer; the open-loop columns below measure how close the "
        "simulated actuator is to the authors' (ratios near 1 mean a faithful rig). Paper values are references, "
        "never inputs. Ratios are reproduced / paper: below 1 is better than the paper.",
        "",
    ]
    if rep.interrupted:
        lines[1:1] = ["", f"**Cut short: {rep.interrupted}.** What ran is reported; the rest is missing.", ""]
    return lines


def _table_i(o: CaseOutcome) -> list[str]:
    t = paper_values()["table_I_model_parameters"]
    out: list[str] = []
    for res, a in zip(o.identify.results if o.identify else [], o.config.axes):
        col = t["columns"].index(res.key)
        true, ident = a.model.parameters(), res.model
        names = ["m", "eta0", "p", "q", "a", "b", "c"]
        units = [f"k{i + 1}" for i in range(len(ident.k))] + [f"eta{i + 1}" for i in range(len(ident.k))]
        ci = dict(zip(res.unc.names, zip(res.unc.low95, res.unc.high95))) if res.unc else {}
        rows = []
        for n in names + units:
            i = int(n[-1]) - 1 if n[:-1] in ("k", "eta") else None

            def get(mp, n=n, i=i):
                return (mp.k if n[0] == "k" else mp.eta)[i] if i is not None else getattr(mp, n)

            paper = t.get(n, [float("nan")] * 5)[col]
            lo, hi = ci.get(n, (float("nan"), float("nan")))
            rows.append(
                [
                    n,
                    _g(paper),
                    _g(get(true) if i is None or i < len(true.k) else float("nan")),
                    _g(get(ident)),
                    f"[{_g(lo)}, {_g(hi)}]" if math.isfinite(lo) else "-",
                ]
            )
        for i in range(len(ident.k)):
            tau = f"tau{i + 1}"
            lo, hi = ci.get(tau, (float("nan"), float("nan")))
            pt = t[f"eta{i + 1}"][col] / t[f"k{i + 1}"][col] if f"k{i + 1}" in t else float("nan")
            tt = true.eta[i] / true.k[i] if i < len(true.k) else float("nan")
            rows.append(
                [
                    tau + " (s)",
                    _g(pt),
                    _g(tt),
                    _g(ident.eta[i] / ident.k[i]),
                    f"[{_g(lo)}, {_g(hi)}]" if math.isfinite(lo) else "-",
                ]
            )
        out += [f"**{res.key}** (identified in {res.seconds:.1f} s)", ""]
        out += [*_table(["parameter", "paper (Table I)", "simulation's true", "identified", "95% CI"], rows), ""]
    return out


def _table_ii(o: CaseOutcome) -> list[str]:
    rows = []
    for _axis, key, f, e_m, e_rms in _table_ii_cells(o):
        p_m, p_rms = paper_table_ii(key).get(f, (float("nan"), float("nan")))
        r_m, _v_m = _ratio(e_m, p_m)
        r_rms, v_rms = _ratio(e_rms, p_rms)
        rows.append([key, f"{f:g}", _f(p_m), _f(e_m, 3), r_m, _f(p_rms), _f(e_rms, 3), r_rms, v_rms])
    return _table(
        ["axis", "f (Hz)", "paper e_m", "e_m", "ratio", "paper e_rms", "e_rms", "ratio", "e_rms vs paper"], rows
    )


def _table_iii(o: CaseOutcome) -> list[str]:
    t = paper_values()["table_III_controller_parameters"]
    c = o.config.control
    tuned = {r.axis: r.gains for r in o.tuned}
    rows = []
    for a in o.config.axes:
        key = o.config.axis_key(a)
        used = c.eerlsmc[a.name] if c is not None else None
        for j, n in enumerate(TABLE_III_NAMES):
            mine = _g(getattr(used, n)) if used else "-"
            tuned_n = tuned[a.name].get(n) if a.name in tuned else None
            rows.append(
                [
                    key,
                    n,
                    _g(t[key][j]),
                    mine,
                    _g(tuned_n) if tuned_n is not None else ("-" if a.name not in tuned else f"({mine})"),
                ]
            )
        if used is not None:
            rows.append([key, "form", "(eq. 12 / 13)", used.form, used.form])
    return _table(["axis", "gain", "paper (Table III)", "used as Table III", "tuned on the identified model"], rows)


def _tracking(o: CaseOutcome) -> list[str]:
    multi = len(o.config.axes) > 1
    by = {(r.axis, r.frequency_hz, r.controller): r for r in o.control_rows}
    ctls = sorted({r.controller for r in o.control_rows if r.controller != "open loop"})
    head = ["axis", "f (Hz)", "controller", "paper e_m", "e_m", "paper e_rms", "e_rms", "ratio", "vs paper"]
    if multi:
        head += ["paper C_m", "C_m", "paper C_rms", "C_rms"]
    rows = []
    for a in o.config.axes:
        key = o.config.axis_key(a)
        for f, p in paper_tracking(key).items():
            for ctl in ["open loop", *ctls]:
                r = by.get((a.name, f, ctl))
                col = "open_loop" if ctl == "open loop" else "eerlsmc"
                mine = r.e_rms if r else float("nan")
                ratio, verdict = (_fidelity if ctl == "open loop" else _ratio)(mine, p[f"{col}_e_rms"])
                row = [
                    key,
                    f"{f:g}",
                    ctl,
                    _f(p[f"{col}_e_m"]),
                    _f(r.e_m if r else float("nan")),
                    _f(p[f"{col}_e_rms"]),
                    _f(mine),
                    ratio,
                    verdict,
                ]
                if multi:
                    row += [
                        _f(p[f"{col}_C_m"] * 1e6, 0),
                        _f(r.c_m * 1e6 if r else float("nan"), 1),
                        _f(p[f"{col}_C_rms"] * 1e6, 0),
                        _f(r.c_rms * 1e6 if r else float("nan"), 1),
                    ]
                rows.append(row)
    return _table(head, rows)


def _resonances(o: CaseOutcome) -> list[str]:
    paper = paper_values()["text_figures"]["conical_resonances_hz"]
    out = []
    for r in o.sweep_rows:
        found = ", ".join(f"{f:.2f}" for f in r["resonances_hz"]) or "none"
        line = (
            f"- {o.config.name} axis {r['axis']}: resonances of the eq. (31) sweep at {found} Hz "
            f"(peak {r['peak_freq_hz']:.2f} Hz)"
        )
        if o.config.name == "conical":
            line += f"; paper (Fig. 6B): about {', '.join(f'{f:g}' for f in paper)} Hz" + (
                ". Eq. (4) has one mass, so one resonance: the `twin` plant cannot show two; the `lab` profile adds "
                "a second mode near 3 Hz"
                if o.config.plant.profile == "twin"
                else ""
            )
        out.append(line)
    return out


DRAWINGS = ("circle", "butterfly", "flower")
FIGURE_LABELS = {10: "Figs. 10, 11", 12: "Fig. 12", 13: "Fig. 13"}


def write_report(rep: Reproduction) -> tuple[Path, list[Check]]:
    """Write ``<out>/report.md``; returns its path and the checks (also in the report)."""
    lines = _header(rep)
    res = checks(rep)
    failed = [c for c in res if not c.ok]
    lines += [
        "## Checks (CI gates on these)",
        "",
        f"{len(res) - len(failed)} of {len(res)} hold." + (" **Failed:**" if failed else ""),
        "",
    ]
    lines += [f"- {'FAIL' if not c.ok else 'ok'}: {c.what} ({c.detail})" for c in (failed or res)] + [""]
    sections = [
        ("I", "Table I: identified parameters", _table_i),
        (
            "II",
            "Table II: model prediction errors, eq. (35), % (fitted eq. (32) records)",
            lambda o: [*_table_ii(o), ""],
        ),
        ("III", "Table III: EERLSMC gains", lambda o: [*_table_iii(o), ""]),
        (
            "IV",
            "Table IV: tracking errors, eq. (34), % (open loop: the paper's normalized 'No controller')",
            lambda o: [*_tracking(o), ""],
        ),
        ("V", "Table V: the 2-DOF DEA, e in %, C in um", lambda o: [*_tracking(o), ""]),
    ]
    for table, title, render in sections:
        outs = [o for o in rep.outcomes if table in o.plan.tables and (table != "IV" or len(o.config.axes) == 1)]
        if table == "V":
            outs = [o for o in outs if len(o.config.axes) > 1]
        if outs:
            lines += [f"## {title}", ""]
            for o in outs:
                lines += render(o)
    lines += [
        "## Fidelity of the simulated rig",
        "",
        "- Open loop ('No controller' rows of Tables IV and V): ratio to the paper per cell, `near` within x1.5.",
        *[line for o in rep.outcomes for line in _resonances(o)],
        "",
    ]
    tracks = [(o, t) for o in rep.outcomes for t in o.tracks]
    if tracks:
        bound = paper_values()["text_figures"]["triangle_tracking_bound_pct"]
        rows = [
            [
                o.config.name,
                t.name,
                ", ".join(f"{a} {_f(m)} / {_f(r)}" for a, m, r in t.errors),
                f"{100 * t.closure:.2f}%" if t.closure is not None and t.name in DRAWINGS else "-",
            ]
            for o, t in tracks
        ]
        lines += [
            "## Complex trajectories (Figs. 12, 13)",
            "",
            f"Paper (Fig. 12A, triangles): e_m <= {bound['e_m']}%, e_rms <= {bound['e_rms']}%. After a 2 s"
            " lead-in, in % of each axis's reference range; a step's e_m includes the jump itself."
            " Closure: the gap between the "
            "ends of the last period of a drawing, in % of its size.",
            "",
        ]
        lines += [*_table(["case", "trajectory", "e_m / e_rms (%) per axis", "closure (2-D)"], rows), ""]
    lines += ["## Figures", ""]
    figs: dict[int, list[Path]] = {}
    for o in rep.outcomes:
        for n, ps in o.figures.items():
            figs.setdefault(n, []).extend(ps)
    for n in sorted(figs):
        lines += [
            f"- {FIGURE_LABELS.get(n, f'Fig. {n}')}: "
            + ", ".join(f"[{p.name}]({p.relative_to(rep.out).as_posix()})" for p in figs[n])
        ]
    runs = [p for o in rep.outcomes for p in o.runs]
    lines += ["", "## Runs (HDF5)", "", *[f"- {p.relative_to(rep.out).as_posix()}" for p in runs], ""]
    path = rep.out / "report.md"
    path.write_text("\n".join(lines))
    return path, res
