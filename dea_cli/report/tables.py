"""The tables of the `dea reproduce` report (Tables I-V beside the paper's values, the rig's resonances), as
Markdown lines. Ratios are reproduced / paper for errors: below 1, the reproduction does better."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from ..control.controllers import EerlsmcGains
from ..identify.compare import MERGE, identifiable_errors, merge_groups
from ..io.paper import paper_table_ii, paper_tracking, paper_values
from ..model import SCALAR_NAMES, ModelParameters
from ..workflows.tune import BANDWIDTH
from .calibration import CalibrationCell, fitted_errors
from .reproduce import CaseOutcome

__all__ = [
    "calibration",
    "critical_slopes",
    "fmt",
    "md_table",
    "resonances",
    "table_i",
    "table_ii",
    "table_ii_cells",
    "table_iii",
    "tracking",
]

TABLE_III_NAMES = tuple(n for n in EerlsmcGains.model_fields if n != "form")  # Table III's columns, in order


def fmt(v: float, digits: int = 2) -> str:
    """A number with ``digits`` decimals, or ``-`` when missing or not finite."""
    return "-" if v is None or not math.isfinite(v) else f"{v:.{digits}f}"


def fmt_g(v: float) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{v:.4g}"


def ratio(mine: float, paper: float) -> tuple[str, str]:
    """``(ratio, verdict)`` of an error: better / close / worse than the paper."""
    if not (math.isfinite(mine) and math.isfinite(paper)) or paper == 0:
        return "-", "missing"
    r = mine / paper
    return f"{r:.2g}", "better" if r < 0.9 else "close" if r <= 1.1 else "worse"


def fidelity(mine: float, paper: float) -> tuple[str, str]:
    """A property of the actuator (the open loop): near the paper's (within x1.5) or far."""
    if not (math.isfinite(mine) and math.isfinite(paper)) or paper == 0:
        return "-", "missing"
    r = mine / paper
    return f"{r:.2g}", "near" if 1 / 1.5 <= r <= 1.5 else "far"


def md_table(head: list[str], rows: list[list[str]]) -> list[str]:
    """A Markdown table: the header row, the rule, one line per row."""
    return ["| " + " | ".join(head) + " |", "|" + "---|" * len(head), *("| " + " | ".join(r) + " |" for r in rows)]


def table_ii_cells(o: CaseOutcome) -> list[tuple[str, str, float, float, float]]:
    """``(axis, key, f, e_m, e_rms)`` of every fitted eq. (32) record."""
    return fitted_errors(o.identify)


def table_i(o: CaseOutcome) -> list[str]:
    """Per axis: the paper's Table I, the simulation's true parameters and the identified ones with 95% CIs;
    rheological units merged where their relaxation times are within a factor ``MERGE`` (a record cannot tell
    them apart), then paired by relaxation time with the true ones; each CI is its own row's."""
    t = paper_values()["table_I_model_parameters"]
    out: list[str] = []
    for res, a in zip(o.identify.results if o.identify else [], o.config.axes):
        col = t["columns"].index(res.key)
        true, ident = a.model.parameters(), res.model
        ci = dict(zip(res.unc.names, zip(res.unc.low95, res.unc.high95))) if res.unc else {}
        ci.update({c.name: (c.low95, c.high95) for c in (res.unc.combinations if res.unc else [])})

        def ci_of(name: str, ci: dict[str, tuple[float, float]] = ci) -> str:
            lo, hi = ci.get(name, (float("nan"),) * 2)
            return f"[{fmt_g(lo)}, {fmt_g(hi)}]" if math.isfinite(lo) else "not determined" if name in ci else "-"

        rows = [
            [p, fmt_g(t[p][col]), fmt_g(getattr(true, p)), fmt_g(getattr(ident, p)), ci_of(p)] for p in SCALAR_NAMES
        ]
        paper_k, paper_eta = [t[f"k{i + 1}"][col] for i in range(4)], [t[f"eta{i + 1}"][col] for i in range(4)]
        rows += _unit_rows(
            (paper_k, paper_eta), (list(true.k), list(true.eta)), (list(ident.k), list(ident.eta)), ci_of
        )
        out += [
            f"**{res.key}** (identified in {res.seconds:.1f} s; units within x{MERGE:g} in relaxation time merged, "
            "their k and eta summed, and paired by tau; each row names the paper's / true / identified units it shows)",
            "",
        ]
        prof = o.config.plant.profile
        true_head = "simulation's true" + (f" (its eq. (4) part; {prof} adds more)" if prof != "twin" else "")
        out += [*md_table(["parameter", "paper (Table I)", true_head, "identified", "95% CI"], rows), ""]
        out += [_identifiable(res, true, o), ""]
    return out


Units = tuple[list[float], list[float]]


def _unit_rows(paper: Units, true: Units, ident: Units, ci_of: Callable[[str], str]) -> list[list[str]]:
    """Rows k, eta, tau per merged unit: the true ones by tau, each with the paper's and the identified merged unit
    nearest in tau (within a decade), then any identified unit left unpaired."""
    cols = [(k, e, merge_groups(k, e)) for k, e in (paper, true, ident)]

    def unit(c: int, g: list[int]) -> tuple[float, float, str]:
        k, e, _ = cols[c]
        return sum(k[i] for i in g), sum(e[i] for i in g), "+".join(f"{{}}{i + 1}" for i in g)

    def nearest(c: int, tau: float, used: set[int]) -> int | None:
        cand = [(abs(math.log10(unit(c, g)[1] / unit(c, g)[0] / tau)), j) for j, g in enumerate(cols[c][2])]
        best = min((d, j) for d, j in cand if j not in used) if len(used) < len(cand) else None
        return best[1] if best is not None and best[0] <= 1.0 else None

    pairs: list[tuple[int | None, int | None, int | None]] = []
    used_p: set[int] = set()
    used_i: set[int] = set()
    for j, g in enumerate(cols[1][2]):
        k, e, _ = unit(1, g)
        jp, ji = nearest(0, e / k, used_p), nearest(2, e / k, used_i)
        used_p |= {jp} if jp is not None else set()
        used_i |= {ji} if ji is not None else set()
        pairs.append((jp, j, ji))
    pairs += [(None, None, j) for j in range(len(cols[2][2])) if j not in used_i]
    rows = []
    for r, trio in enumerate(pairs):
        units = [unit(c, cols[c][2][j]) if j is not None else None for c, j in enumerate(trio)]
        for sym in ("k", "eta", "tau"):
            cells = [fmt_g(u[0] if sym == "k" else u[1] if sym == "eta" else u[1] / u[0]) if u else "-" for u in units]
            names = [u[2].format(*[sym] * u[2].count("{}")) if u else "-" for u in units]
            head = f"{sym}, unit {r + 1} by tau" if trio[1] is not None else f"{sym}, identified unit not paired"
            label = head + (" (s)" if sym == "tau" else "") + f" ({' / '.join(names)})"
            ident_name = names[2].replace("+", " + ") if sym != "eta" else ""
            rows.append([label, *cells, ci_of(ident_name) if ident_name and ident_name != "-" else "-"])
    return rows


def _identifiable(res: Any, true: ModelParameters, o: CaseOutcome) -> str:
    """One line: the identified model against the true eq. (4) part by what the records determine."""
    freqs = [r.frequency_hz for r in res.records if r.frequency_hz]
    span = max((len(r.x) * r.Ts for r in res.records), default=30.0)
    e = identifiable_errors(res.model, true, (min(freqs, default=0.1), max(freqs, default=10.0)), (1e-3, span))
    units = "; ".join(f"tau {fmt_g(t)} s: k {fmt_g(k)} -> {fmt_g(ki)}, tau -> {fmt_g(ti)}" for ki, ti, k, t in e.units)
    return (
        f"What the records determine, identified vs the simulation's true eq. (4) part: static gain c/p "
        f"{e.static_gain:.2f}% off, frequency response x/U^2 ({min(freqs, default=0.1):g}-{max(freqs, default=10):g}"
        f" Hz) at most {e.frequency_response:.2f}% off, relaxation modulus p + sum k_i exp(-t/tau_i) (1 ms-"
        f"{span:.0f} s) at most {e.relaxation_modulus:.2f}% off; units merged within x{MERGE:g} in tau and paired by "
        f"tau (true -> identified): {units or 'none paired'}."
    )


def table_ii(o: CaseOutcome) -> list[str]:
    """Table II: e_m / e_rms per fitted record beside the paper's, with the ratios and verdicts."""
    rows = []
    for _axis, key, f, e_m, e_rms in table_ii_cells(o):
        p_m, p_rms = paper_table_ii(key).get(f, (float("nan"), float("nan")))
        r_m, _v_m = ratio(e_m, p_m)
        r_rms, v_rms = ratio(e_rms, p_rms)
        rows.append([key, f"{f:g}", fmt(p_m), fmt(e_m, 3), r_m, fmt(p_rms), fmt(e_rms, 3), r_rms, v_rms])
    return md_table(
        ["axis", "f (Hz)", "paper e_m", "e_m", "ratio", "paper e_rms", "e_rms", "ratio", "e_rms vs paper"], rows
    )


def table_iii(o: CaseOutcome) -> list[str]:
    """Table III: the gains used as Table III and those tuned on the identified model."""
    t = paper_values()["table_III_controller_parameters"]
    c = o.config.control
    tuned = {r.axis: r.gains for r in o.tuned}
    start = {r.axis for r in o.tuned if r.from_start}
    rows = []
    for a in o.config.axes:
        key = o.config.axis_key(a)
        used = c.eerlsmc[a.name] if c is not None else None
        for j, n in enumerate(TABLE_III_NAMES):
            mine = fmt_g(getattr(used, n)) if used else "-"
            tuned_n = tuned[a.name].get(n) if a.name in tuned else None
            rows.append(
                [
                    key,
                    n,
                    fmt_g(t[key][j]),
                    mine,
                    fmt_g(tuned_n) if tuned_n is not None else ("-" if a.name not in tuned else f"{mine} (not tuned)"),
                ]
            )
        if a.name in start:
            rows.append([key, "note", "", "", "no trial beat Table III: it is kept"])
        for r in (r for r in o.tuned if r.axis == a.name and r.kept_start):
            rows.append(
                [
                    key,
                    "note",
                    "",
                    "",
                    f"the tuned set did worse on the rig (objective {r.rig_objective:.3g} against "
                    f"{r.rig_objective_start:.3g}): Table III is kept",
                ]
            )
        bw = tuned.get(a.name, {}).get(BANDWIDTH)
        if bw is not None and c is not None:
            rows.append(
                [key, "velocity estimate (Hz)", "-", fmt_g(c.velocity_bandwidth_hz), f"{fmt_g(bw)} (both sets)"]
            )
        if used is not None:
            rows.append([key, "form", "(eq. 12 / 13)", used.form, used.form])
    return md_table(["axis", "gain", "paper (Table III)", "used as Table III", "tuned on the identified model"], rows)


def tracking(o: CaseOutcome) -> list[str]:
    """Tables IV / V: open loop and each EERLSMC set per frequency beside the paper's values."""
    multi = len(o.config.axes) > 1
    by = {(r.axis, r.frequency_hz, r.controller): r for r in o.control_rows}
    ctls = sorted({r.controller for r in o.control_rows if r.controller != "open loop"})
    head = ["axis", "f (Hz)", "controller", "paper e_m", "e_m", "paper e_rms", "e_rms", "ratio", "vs paper"]
    head.append("actuator: open loop / paper")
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
                r_rms, verdict = (fidelity if ctl == "open loop" else ratio)(mine, p[f"{col}_e_rms"])
                row = [
                    key,
                    f"{f:g}",
                    ctl,
                    fmt(p[f"{col}_e_m"]),
                    fmt(r.e_m if r else float("nan")),
                    fmt(p[f"{col}_e_rms"]),
                    fmt(mine),
                    r_rms,
                    verdict,
                    _open_loop_ratio(by.get((a.name, f, "open loop")), p["open_loop_e_rms"]),
                ]
                if multi:
                    row += [
                        fmt(p[f"{col}_C_m"] * 1e6, 0),
                        fmt(r.c_m * 1e6 if r else float("nan"), 1),
                        fmt(p[f"{col}_C_rms"] * 1e6, 0),
                        fmt(r.c_rms * 1e6 if r else float("nan"), 1),
                    ]
                rows.append(row)
    return [*md_table(head, rows), *(f"- {v} not run: {why}" for v, why in o.not_run.items())]


def _open_loop_ratio(r: object, paper: float) -> str:
    """The actuator's hardness at this frequency: its open-loop e_rms over the paper's (the calibration's)."""
    mine = getattr(r, "e_rms", float("nan"))
    return f"{mine / paper:.2f}x" if math.isfinite(mine) and paper > 0 else "-"


def calibration(cells: list[CalibrationCell]) -> list[str]:
    """Per cell: e_rms beside the paper's, the ratio and whether it is in the `paper` profile's target band."""
    rows = [
        [
            c.key,
            c.kind,
            f"{c.frequency_hz:g}",
            fmt(c.paper_e_rms),
            fmt(c.e_rms),
            f"{c.ratio:.2f}x" if math.isfinite(c.ratio) else "-",
            f"{c.band[0]:g}-{c.band[1]:g}x",
            "in" if c.in_band else "out",
        ]
        for c in cells
    ]
    return md_table(["axis", "error of", "f (Hz)", "paper e_rms", "e_rms", "ratio", "target", "band"], rows)


def resonances(o: CaseOutcome) -> list[str]:
    """The resonances of each swept axis, beside the paper's (Fig. 6B) for the conical DEA."""
    paper = paper_values()["text_figures"]["conical_resonances_hz"]
    out = []
    for r in o.sweep_rows:
        found = ", ".join(f"{f:.2f} Hz" for f in r["resonances_hz"]) or "no resonance"
        line = (
            f"- {o.config.name} axis {r['axis']}: eq. (31) sweep: {found} (largest amplitude at "
            f"{r['peak_freq_hz']:.2f} Hz)"
        )
        if o.config.name == "conical":
            line += f"; paper (Fig. 6B): about {', '.join(f'{f:g}' for f in paper)} Hz" + (
                ". Eq. (4) has one mass, so one resonance: the `twin` plant cannot show two; the `lab` and `paper` "
                "profiles add a second mode near 3 Hz"
                if o.config.plant.profile == "twin"
                else ""
            )
        out.append(line)
    return out


def critical_slopes(outcomes: list[CaseOutcome]) -> list[str]:
    """One row per case and axis: the critical triangle slope beside the slope the paper restricted its triangles to
    (a reference value, not a critical slope), e_rms there, the gentlest slope beyond the bound, what limits the
    loop (at the critical slope / beyond it); then e_rms at every slope tried."""
    paper = paper_values()["text_figures"]["triangle_max_slope_mm_per_s"]
    rows, tried = [], []
    for o, a in ((c, a) for c in outcomes if c.slope is not None for a in c.slope.axes):
        lim, b = a.limits, a.bisection
        ref = float(paper.get(a.key, math.nan))
        crit = b.critical * 1e3
        shown = fmt_g(crit) if math.isfinite(crit) else f"below {fmt_g(lim.slope * 1e3)}"
        if math.isfinite(crit) and not math.isfinite(b.beyond):
            shown = f"at least {shown}"

        def pair(name: str, a: Any = a) -> str:  # a share of the time at the critical slope / beyond it
            at, past = (100 * getattr(x, name) if x is not None else math.nan for x in (a.limits, a.beyond))
            return f"{at:.1f}%" + (f" / {past:.1f}%" if math.isfinite(past) else "")

        rows.append(
            [
                o.config.name,
                a.key,
                fmt_g(ref),
                shown,
                f"{crit / ref:.2g}x" if math.isfinite(crit) and ref > 0 else "-",
                fmt(a.e_rms_pct),
                fmt_g(b.beyond * 1e3),
                pair("clamped_fraction"),
                pair("slew_fraction"),
                pair("reaching_share"),
                f"{fmt_g(lim.slew_demanded_kv_per_s)} / {fmt_g(lim.slew_limit_kv_per_s)}",
                " / ".join(fmt_g(1e3 * v) for v in (lim.reaching_time_s, lim.reached_s, lim.half_period_s)),
                a.limited_by,
            ]
        )
        pairs = ", ".join(f"{fmt_g(s * 1e3)}: {fmt(e)}" for s, e in sorted(b.tried))
        tried.append(f"- {o.config.name} {a.key}, e_rms (%) at each slope tried (mm/s): {pairs}")
    head = ["case", "axis", "paper's slope (mm/s)", "critical slope (mm/s)", "critical / paper", "e_rms (%)"]
    head += ["beyond (mm/s)", "U^2 clamped", "at slew limit", "reaching / half-period", "ramp slew / amp (kV/s)"]
    head += ["T_R / reached / half-period (ms)"]
    return [*md_table([*head, "limited by"], rows), "", *tried]
