"""Summary tables for the terminal (rich): experiments, identification, tracking, and what a run file holds.
Displacements are shown in mm or µm. A result table is a :class:`Grid`: drawn to fit the terminal (80 columns
too) without wrapping its cells."""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import yaml
from rich import box
from rich.console import Console, ConsoleOptions, Group, RenderableType, RenderResult
from rich.measure import Measurement
from rich.table import Table

from ..identify.race import FLOOR_SLACK
from ..io.runfile import run_state
from ..model.parameters import parameter_unit
from ..results import Run
from .console import console

__all__ = [
    "control_table",
    "identify_tables",
    "print_results",
    "print_run",
    "runs_table",
    "sinusoid_table",
    "slope_table",
    "slopes_tried_table",
    "sweep_table",
    "track_table",
]

_ROLES = {"validation": "held out"}
_HEADS = ("parameter", "unit", "identified", "95% CI low", "95% CI high")  # of a parameter table
_COMBINATION = re.compile(r"^(.*) = (\S+) \[(\S+), (\S+)\]$")  # a determined combination, as a run file has it


def _stacked(head: str) -> str:
    """A header one word a line, a unit in parentheses kept whole: ``f (Hz)`` -> ``f`` over ``(Hz)``."""
    return re.sub(r" (?![^(]*\))", "\n", head)


@dataclass
class Grid:
    """A table as its cells, drawn at the console's width in the first form that fits without wrapping a cell:
    boxed with one-line headers, boxed with headers one word a line, unboxed; else as ``narrow`` (a shorter form
    of it, e.g. its notes moved to a footnote), else unboxed and wrapped by rich."""

    title: str
    heads: Sequence[str]
    rows: list[Sequence[str]] = field(default_factory=list)
    caption: str | None = None
    narrow: RenderableType | None = None

    def table(self, form: int = 0) -> Table:
        """The table in one of its forms (0: boxed, 1: headers stacked, 2: unboxed, headers stacked)."""
        kw: dict[str, Any] = {}
        if form >= 2:
            kw = {"box": box.SIMPLE_HEAD, "show_edge": False, "pad_edge": False, "collapse_padding": True}
        t = Table(title=self.title, caption=self.caption, **kw)
        for h in self.heads:
            t.add_column(h if form == 0 else _stacked(h), justify="right")
        for r in self.rows:
            t.add_row(*r)
        return t

    def __rich_console__(self, console: Console, options: ConsoleOptions) -> RenderResult:
        unbounded = options.update_width(10_000)
        for form in range(3):
            t = self.table(form)
            if Measurement.get(console, unbounded, t).maximum <= options.max_width:
                yield t
                return
        yield self.narrow if self.narrow is not None else t


def _f(v: float, scale: float = 1.0, digits: int = 3) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v * scale:.{digits}f}"


def sinusoid_table(rows: list[dict[str, Any]], title: str) -> Grid:
    """Per sinusoid: stroke, creep, loop area, cross-coupling, the largest voltage."""
    heads = ("axis", "f (Hz)", "stroke (mm)", "creep drift (mm)", "loop area (kV mm)", "coupling peak (µm)")
    t = Grid(title, (*heads, "U max (kV)", "complete"))
    for r in rows:
        cells: tuple[str, ...] = (r["axis"], f"{r['frequency_hz']:g}", _f(r["stroke_m"], 1e3), _f(r["creep_m"], 1e3))
        cells += (_f(r["loop_area_kv_m"], 1e3), _f(r["coupling_peak_m"], 1e6, 1), _f(r["u_max_kv"], 1, 2))
        t.rows.append((*cells, "yes" if r["complete"] else "no"))
    return t


def sweep_table(rows: list[dict[str, Any]], title: str) -> Grid:
    """Per swept axis: the range, the peak, every resonance, cross-coupling."""
    heads = ("axis", "f range (Hz)", "peak amplitude (mm)", "at (Hz)", "resonances (Hz)", "coupling peak (µm)")
    t = Grid(title, (*heads, "complete"))
    for r in rows:
        lo, hi = r["f_range_hz"]
        res = ", ".join(f"{f:.2f}" for f in r["resonances_hz"]) or "none"
        cells = (r["axis"], f"{lo:.3g}-{hi:.3g}", _f(r["peak_amplitude_m"], 1e3), _f(r["peak_freq_hz"], 1, 2), res)
        t.rows.append((*cells, _f(r["coupling_peak_m"], 1e6, 1), "yes" if r["complete"] else "no"))
    return t


def _short(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, np.ndarray):
        return np.array2string(v, precision=4, separator=", ")
    s = str(v)
    return s if len(s) <= 60 else s[:57] + "..."


def print_run(run: Run) -> None:
    """What is in a run, at a glance."""
    a = run.attrs
    console.print(f"[bold]{run.path}[/bold]")
    console.print(f"  state      {run_state(a)}")
    keys = ("kind", "case", "command", "backend", "seed", "channels", "Ts", "created_utc", "finished_utc")
    for k in (*keys, "dea_version", "clamped_samples"):
        if k in a:
            console.print(f"  {k:<10} {_short(a[k])}")
    extra = {k: v for k, v in a.items() if k.startswith("backend_")}
    if extra:
        console.print("  " + ", ".join(f"{k.removeprefix('backend_')}={_short(v)}" for k, v in extra.items()))
    t = Table(title="segments")
    for h in ("segment", "describes", "samples", "duration (s)", "datasets"):
        t.add_column(h, no_wrap=h in ("segment", "samples"))  # names whole: the long lists wrap instead
    for s in run.segments:
        skip = {"index", "n_samples", "complete", "planned_samples", "Ts"}
        desc = ", ".join(f"{k}={_short(v)}" for k, v in s.attrs.items() if k not in skip)
        planned = s.attrs.get("planned_samples")
        n = s.n_samples
        samples = f"{n}" + (f" of {planned}" if planned and planned != n else "")
        if not s.attrs.get("complete", False):
            samples += " (cut short)"
        dur = n * float(s.attrs.get("Ts", a.get("Ts", 0.0)))
        ds = ", ".join(
            f"{k}{list(v.shape[2:]) if v.ndim > 2 else ''} [{s.units.get(k, '')}]" for k, v in s.data.items()
        )
        t.add_row(s.name, desc, samples, f"{dur:g}", ds)
    console.print(t)


def _record(kind: str, name: str) -> str:
    """A record in words: a rig's by its kind (its role and frequency beside it), a data file's by its name."""
    return kind if kind in ("sinusoid", "sweep") else name.split("/", 1)[-1]


def identify_tables(report: Any) -> list[Grid]:
    """Table II form (e_m / e_rms per record beside the paper's values) and the parameters, per axis."""
    from ..io.paper import paper_table_ii

    tables = []
    for res in report.results:
        paper = paper_table_ii(res.key)
        title = f"{report.case.name} axis {res.axis}: prediction errors, eq. (35), % of the measured range"
        heads = ("record", "role", "f (Hz)", "e_m", "e_rms", "search only e_m", "search only e_rms", "paper e_m")
        t = Grid(title, (*heads, "paper e_rms"))
        for ex, err in zip(report.experiments[res.axis], res.errors):
            ref = paper.get(ex.frequency_hz) if ex.frequency_hz is not None and ex.role == "fit" else None
            f = f"{ex.frequency_hz:g}" if ex.frequency_hz is not None else "-"
            cells: tuple[str, ...] = (_record(ex.kind, ex.name), _ROLES.get(ex.role, ex.role), f, f"{err['e_m']:.3f}")
            cells += (f"{err['e_rms']:.3f}", f"{err['search_e_m']:.2f}", f"{err['search_e_rms']:.2f}")
            t.rows.append((*cells, *((f"{v:.2f}" for v in ref) if ref else ("-", "-"))))
        t.caption = "paper: Table II, the identified model on the authors' real rig (reference values)"
        tables += [t, _parameter_table(report, res)]
    return tables


def _parameter_grid(title: str, rows: list[tuple[str, ...]], notes: list[list[str]], caption: str) -> Grid:
    """A parameter table (rows without their notes; the config model's value last when given); narrow, its
    notes move from their column to a footnote."""
    config = ("config model",) if rows and len(rows[0]) == len(_HEADS) else ()  # the unit is not in ``rows``
    cells: list[Sequence[str]] = [(r[0], parameter_unit(r[0]), *r[1:]) for r in rows]
    by_note: dict[str, list[str]] = {}
    for r, ns in zip(rows, notes):
        for n in ns:
            by_note.setdefault(n, []).append(r[0])
    foot = "; ".join(f"{n}: {', '.join(names)}" for n, names in by_note.items())
    narrow = Grid(title, (*_HEADS, *config), cells, f"notes: {foot}. {caption}" if foot else caption)
    wide = Grid(title, (*_HEADS, *config, "note"), [(*c, "; ".join(ns)) for c, ns in zip(cells, notes)], caption)
    wide.narrow = narrow
    return wide


def _parameter_table(report: Any, res: Any) -> Grid:
    """The identified parameters of one axis: intervals where the records determine them, notes, combinations."""
    how = f", {res.unc.method}" if res.unc is not None else ""
    title = f"axis {res.axis}: identified parameters (95% CI{how}, where these records determine them)"
    names = [a.name for a in report.case.axes]
    cfg = (
        res.space.free_values_of(report.case.axes[names.index(res.axis)].prediction_parameters())
        if len(report.case.axes[0].model.k) == res.space.n_units
        else [float("nan")] * len(res.space.free)
    )
    u = res.unc
    rows: list[tuple[str, ...]] = []
    notes: list[list[str]] = []
    for j, name in enumerate(res.space.free):
        lo, hi, ns = "-", "-", []
        if u is not None and u.determined[j]:
            lo, hi = f"{u.low95[j]:.4g}", f"{u.high95[j]:.4g}"
        elif u is not None:
            ns.append("not determined by these records")
        if u is not None and u.near_bound[j]:
            ns.append("on a bound" if u.at_bound[j] else "near a bound")
        ref = f"{cfg[j]:.5g}" if np.isfinite(cfg[j]) else "-"
        rows.append((name, f"{res.free_values[j]:.5g}", lo, hi, ref))
        notes.append(ns)
    for c in u.combinations if u is not None else []:
        rows.append((c.name, f"{c.value:.5g}", f"{c.low95:.4g}", f"{c.high95:.4g}", "-"))
        notes.append(["determined combination"])
    for name, v in res.space.fixed.items():
        rows.append((name, f"{v:.5g}", "-", "-", f"{v:.5g}"))
        notes.append(["fixed (scale of eq. 4)" if name == "m" else "fixed"])
    caption = "tau_i = eta_i / k_i. " + (
        "CIs include model error when the plant is not the model." if res.unc else "no refinement: no CIs"
    )
    return _parameter_grid(title, rows, notes, caption)


def control_table(rows: list[Any], case_name: str) -> Grid:
    """Tables IV / V form: e_m / e_rms (and C_m / C_rms for several axes) beside the paper's values; narrow, the
    C columns in a table of their own."""
    from ..io.paper import paper_tracking

    multi = any(r.c_m == r.c_m for r in rows)  # not NaN
    title = f"{case_name}: tracking, eq. (34); e_m / e_rms in %"
    keys, es = ("axis", "f (Hz)", "controller"), ("e_m", "e_rms", "paper e_m", "paper e_rms")
    cs, tail = ("C_m", "C_rms", "paper C_m", "paper C_rms"), ("U^2 clamped", "chattering (V)")
    cells: list[tuple[tuple[str, ...], ...]] = []
    for r in rows:
        ref = paper_tracking(r.key).get(r.frequency_hz, {})
        col = "open_loop" if r.controller == "open loop" else "eerlsmc" if r.controller.startswith("eerlsmc") else ""
        p = {k: ref.get(f"{col}_{k}", float("nan")) for k in ("e_m", "e_rms", "C_m", "C_rms")}
        e = (f"{r.e_m:.2f}", f"{r.e_rms:.2f}", _f(p["e_m"], 1, 2), _f(p["e_rms"], 1, 2))
        c = (_f(r.c_m, 1e6, 1), _f(r.c_rms, 1e6, 1), _f(p["C_m"], 1e6, 0), _f(p["C_rms"], 1e6, 0))
        clamped = "-" if r.saturation != r.saturation else f"{100 * r.saturation:.1f}%"
        cells.append(((r.axis, f"{r.frequency_hz:g}", r.controller), e, c, (clamped, _f(r.chattering_v, 1, 2))))
    caption = (
        "paper: Tables IV/V on the authors' rig (reference values). Metrics leave out the first cycle; "
        "open loop normalized as the paper's 'No controller'."
    )
    if not multi:
        return Grid(title, (*keys, *es, *tail), [(*k, *e, *t) for k, e, _c, t in cells], caption)
    wide = Grid(f"{title}, C_m / C_rms in µm", (*keys, *es, *cs, *tail), [(*k, *e, *c, *t) for k, e, c, t in cells])
    wide.caption = caption
    coupling = Grid(f"{case_name}: coupling, C_m / C_rms in µm", (*keys, *cs), [(*k, *c) for k, _e, c, _t in cells])
    coupling.caption = caption
    wide.narrow = Group(Grid(title, (*keys, *es, *tail), [(*k, *e, *t) for k, e, _c, t in cells]), coupling)
    return wide


def track_table(run: Run) -> Grid:
    """A `dea track` run's errors per axis after the lead-in (e_m, e_rms of eq. (35)), chattering, clamping."""
    from ..io.paper import paper_values

    seg = next(run.of_kind("tracking"), None) if run.segments else None
    lead = float(seg.attrs.get("lead_in_samples", 0)) * float(run.attrs.get("Ts", 0.0)) if seg is not None else 0.0
    traj, ctl = run.attrs.get("trajectory", "?"), seg.attrs.get("controller", "?") if seg is not None else "?"
    title = f"{run.attrs.get('case', '')}: {ctl} tracking {traj} (after a {lead:g} s lead-in from rest)"
    heads = ("axis", "e_m (%)", "e_rms (%)", "max |e| (µm)", "RMS e (µm)", "RMS e (% sensor)", "chattering (V)")
    t = Grid(title, (*heads, "U^2 clamped"))
    n = seg.n - int(seg.attrs.get("lead_in_samples", 0)) if seg is not None else 0  # the clamped count is after it
    for r in yaml.safe_load(str(run.attrs.get("errors_yaml", "[]"))) or []:
        clamped = f"{100 * r['clamped'] / n:.1f}%" if n else "-"
        errors: tuple[str, ...] = (_f(r["e_m"], 1, 2), _f(r["e_rms"], 1, 2), _f(r.get("max_abs_m", math.nan), 1e6, 1))
        errors += (_f(r.get("rms_abs_m", math.nan), 1e6, 1), _f(r.get("rms_sensor_pct", math.nan), 1, 3))
        t.rows.append((r["axis"], *errors, f"{r['chattering_v']:.2f}", clamped))
    if traj == "triangle":
        b = paper_values()["text_figures"]["triangle_tracking_bound_pct"]
        t.caption = (
            f"paper (Fig. 12A, planar/conical/DEA-MES): e_m <= {b['e_m']} %, e_rms <= {b['e_rms']} % (reference values)"
        )
    return t


def slope_table(run: Run) -> Grid:
    """A critical-slope run per axis: the critical slope beside the paper's restricted one (a reference value),
    e_rms there, the gentlest slope beyond the bound, and what limits the loop: the shares of the time clamped, at
    the amplifier's slew limit and reaching (at the critical slope / beyond it), the slew the ramps demand, T_R of
    eq. (27) and the reaching as run against the half-period; narrow, the limits in tables of their own."""
    from ..io.paper import paper_values

    paper = paper_values()["text_figures"]["triangle_max_slope_mm_per_s"]
    bound = float(run.attrs.get("bound_pct", math.nan))
    case = run.attrs.get("case", "")
    title = f"{case}: the critical triangle slope, e_rms (eq. (35)) within {bound:g}%"
    keys = ("axis", "critical (mm/s)", "paper (mm/s)", "e_rms (%)", "beyond (mm/s)")
    limits: tuple[str, ...] = ("U^2 clamped", "at slew limit", "reaching", "ramp slew (kV/s)")
    limits += ("T_R / reached / half-period (ms)", "limited by")
    cells: list[tuple[tuple[str, ...], tuple[str, ...]]] = []
    amp = set()
    for r in yaml.safe_load(str(run.attrs.get("slope_yaml", "[]"))) or []:
        crit, over = float(r["critical_m_per_s"]), float(r["beyond_m_per_s"])
        shown = _f(crit, 1e3, 3) if math.isfinite(crit) else f"< {float(r['slope']) * 1e3:.3g}"
        if math.isfinite(crit) and not math.isfinite(over):
            shown = f">= {shown}"
        ref = f"{paper[r['key']]:g}" if r["key"] in paper else "-"
        k = (str(r["axis"]), shown, ref, _f(r["e_rms_pct"], 1, 2), _f(over, 1e3, 3))

        def pair(name: str, r: dict[str, Any] = r) -> str:  # a share at the critical slope / beyond it
            def share(p: str) -> float:
                if name == "reaching":
                    return 100 * float(r[f"{p}reached_s"]) / float(r[f"{p}half_period_s"])
                return 100 * float(r[f"{p}{name}"])

            at, past = share(""), share("beyond_")
            return f"{at:.1f}%" + (f" / {past:.1f}%" if math.isfinite(past) else "")

        t_r = " / ".join(f"{1e3 * r[n]:.4g}" for n in ("reaching_time_s", "reached_s", "half_period_s"))
        shares = (pair("clamped_fraction"), pair("slew_fraction"), pair("reaching"))
        cells.append((k, (*shares, f"{r['slew_demanded_kv_per_s']:.3g}", t_r, str(r["limited_by"]))))
        amp.add(float(r["slew_limit_kv_per_s"]))
    caption = (
        "paper: the slopes its triangles were restricted to (Fig. 12A; reference values). Shares of the time after "
        "the lead-in, at the critical slope / at the gentlest beyond the bound (reaching: per half-period); ramp "
        "slew: the model inverse's largest along the ramps, of the amplifier's "
        f"{', '.join(f'{a:g}' for a in sorted(amp))} kV/s; T_R: eq. (27) after a corner, reached: delta back in the "
        "boundary layer after one, as run; limited by: the largest share where the bound breaks."
    )
    wide = Grid(title, (*keys, *limits), [(*k, *v) for k, v in cells], caption)
    narrow_keys = Grid(title, keys, [k for k, _v in cells])
    share_grid = Grid(f"{case}: what limits the critical slope", ("axis", *limits[:3], limits[-1]))
    share_grid.rows = [(k[0], *v[:3], v[-1]) for k, v in cells]
    times = Grid(f"{case}: slew and reaching at the critical slope", ("axis", *limits[3:5]))
    times.rows, times.caption = [(k[0], *v[3:5]) for k, v in cells], caption
    wide.narrow = Group(narrow_keys, share_grid, times)
    return wide


def slopes_tried_table(run: Run) -> Grid:
    """Every slope a critical-slope run tried per axis, by slope: e_rms and whether it is within the bound."""
    bound = float(run.attrs.get("bound_pct", math.nan))
    t = Grid(f"{run.attrs.get('case', '')}: e_rms at each slope tried", ("axis", "slope (mm/s)", "e_rms (%)", "within"))
    for axis in run.channels:
        g = run.groups.get(f"slope/{axis}")
        if g is None:
            continue
        pairs = sorted(zip(g.data["slope_m_per_s"].tolist(), g.data["e_rms_pct"].tolist()))
        for s, e in pairs:
            t.rows.append((axis, f"{s * 1e3:.4g}", _f(e, 1, 2), "yes" if e <= bound else "no"))
    return t


def _identified_table(run: Run, axis: str) -> Grid:
    """The parameters identified for one axis, with their 95% intervals where the records determine them."""
    g = run.groups.get(f"identify/{axis}")
    title = f"axis {axis}: identified parameters (95% CI where these records determine them)"
    if g is None:
        return Grid(title, (*_HEADS, "note"))
    names = list(g.attrs.get("param_names", []))
    poor = set(g.attrs.get("poorly_constrained", []))
    lo, hi, near = g.data.get("ci95_low"), g.data.get("ci95_high"), g.data.get("near_bound", [False] * len(names))
    rows: list[tuple[str, ...]] = []
    notes: list[list[str]] = []
    for j, name in enumerate(names):
        ok = lo is not None and hi is not None and np.isfinite(lo[j]) and name not in poor
        ci = (f"{lo[j]:.4g}", f"{hi[j]:.4g}") if ok else ("-", "-")  # type: ignore[index]
        rows.append((name, f"{g.data['values'][j]:.5g}", *ci))
        notes.append(["not determined by these records"] * (name in poor) + ["near a bound"] * bool(near[j]))
    for c in g.attrs.get("determined_combinations", []):
        m = _COMBINATION.match(c)  # "name = value [low, high]"
        if c != "(none)":
            rows.append(
                (m[1], f"{float(m[2]):.5g}", f"{float(m[3]):.4g}", f"{float(m[4]):.4g}") if m else (c, "", "", "")
            )
            notes.append(["determined combination"])
    for name, v in (yaml.safe_load(str(g.attrs.get("fixed_yaml", "{}"))) or {}).items():
        rows.append((name, f"{v:.5g}", "-", "-"))
        notes.append(["fixed"])
    search, refined = (float(g.attrs.get(k, float("nan"))) for k in ("search_loss", "refined_loss"))
    caption = f"study {g.attrs.get('study_name', '?')}: loss {search:.3g} after the search, {refined:.3g} refined"
    floor = float(g.attrs.get("noise_floor", float("nan")))
    if floor > 0 and np.isfinite(refined):
        caption += f"; {floor_line(refined / floor)}"
    return _parameter_grid(title, rows, notes, caption)


def floor_line(ratio: float) -> str:
    """The refined loss against the sensor noise, said plainly."""
    if ratio <= FLOOR_SLACK:
        return f"loss {ratio:.3g}x the sensor-noise floor: the model explains the records down to the noise"
    return (
        f"loss {ratio:.3g}x the sensor-noise floor: the records hold something the fit does not explain (a model "
        "structure beyond eq. (4), or a local optimum: more trials or refine_starts)"
    )


def _record_errors_table(run: Run) -> Grid:
    heads = ("record", "axis", "role", "f (Hz)", "e_m", "e_rms")
    t = Grid("prediction errors of the identified model, eq. (35), % of the measured range", heads)
    for s in run.segments:
        if "e_rms" in s.attrs:
            a, f = s.attrs, s.attrs.get("frequency_hz")
            rec = _record(str(a.get("kind", "")), str(a.get("source", s.name)))
            row = (rec, str(a.get("axis", "")), _ROLES.get(str(a.get("role", "")), str(a.get("role", ""))))
            t.rows.append((*row, f"{f:g}" if f else "-", f"{a['e_m']:.3f}", f"{a['e_rms']:.3f}"))
    return t


def print_results(run: Run) -> None:
    """What a run found, by its kind: sweep resonances, sinusoid creep and hysteresis, identified parameters
    with their intervals and errors, Tables IV / V rows, tracking errors, critical slopes."""
    kind = run.attrs.get("kind")
    if kind in ("sweep", "sinusoid") and any(s.n for s in run.segments):
        from ..workflows.characterize import sinusoid_summary, sweep_summary

        summary = sweep_summary(run) if kind == "sweep" else sinusoid_summary(run)
        console.print((sweep_table if kind == "sweep" else sinusoid_table)(summary, f"{run.attrs.get('case')}: {kind}"))
    elif kind == "identify":
        console.print(_record_errors_table(run))
        for axis in run.channels:
            console.print(_identified_table(run, axis))
    elif kind == "control" and run.attrs.get("rows_yaml"):
        from ..workflows.control import ControlRow

        rows = [ControlRow(**r) for r in yaml.safe_load(str(run.attrs["rows_yaml"]))]
        console.print(control_table(rows, str(run.attrs.get("case", ""))))
    elif kind == "track" and run.attrs.get("errors_yaml"):
        console.print(track_table(run))
    elif kind == "slope" and run.attrs.get("slope_yaml"):
        console.print(slope_table(run), slopes_tried_table(run), sep="\n")


def _headline(run: Run) -> str:
    """One line of what a run found (for the run listing)."""
    kind = run.attrs.get("kind")
    if kind == "identify":
        e = [float(s.attrs["e_rms"]) for s in run.segments if "e_rms" in s.attrs and s.attrs.get("role") == "fit"]
        return f"fitted e_rms {min(e):.2f}-{max(e):.2f}%" if e else "-"
    if kind == "control" and run.attrs.get("rows_yaml"):
        rows = yaml.safe_load(str(run.attrs["rows_yaml"]))
        e = [r["e_rms"] for r in rows if r["controller"] != "open loop"]
        return f"closed-loop e_rms {min(e):.2f}-{max(e):.2f}%" if e else "-"
    if kind == "track" and run.attrs.get("errors_yaml"):
        return ", ".join(f"{r['axis']} e_rms {r['e_rms']:.2f}%" for r in yaml.safe_load(str(run.attrs["errors_yaml"])))
    if kind == "slope" and run.attrs.get("slope_yaml"):
        rows = yaml.safe_load(str(run.attrs["slope_yaml"]))
        return ", ".join(f"{r['axis']} critical {1e3 * float(r['critical_m_per_s']):.3g} mm/s" for r in rows)
    return "-"


def runs_table(runs: list[Run]) -> Table:
    """One row per run: file, kind, case, state, segments, samples, created, what it found."""
    t = Table(title=f"{len(runs)} runs")
    for h in ("run", "kind", "case", "state", "segments", "samples", "created (UTC)", "result"):
        t.add_column(h)
    for r in runs:
        state = run_state(r.attrs).split(":")[0]
        samples = sum(s.n for s in r.segments)
        row = (r.path.name if r.path else "?", str(r.attrs.get("kind", "?")), str(r.attrs.get("case", "?")), state)
        t.add_row(*row, str(len(r.segments)), str(samples), str(r.attrs.get("created_utc", ""))[:19], _headline(r))
    return t
