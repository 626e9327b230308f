"""Summary tables for the terminal (rich): experiments, identification, tracking, and what a run file holds.
Displacements are shown in mm or µm."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import yaml
from rich.table import Table

from ..identify.race import FLOOR_SLACK
from ..io.runfile import run_state
from ..results import Run
from .console import console

__all__ = [
    "control_table",
    "identify_tables",
    "print_results",
    "print_run",
    "runs_table",
    "sinusoid_table",
    "sweep_table",
    "track_table",
]


def _f(v: float, scale: float = 1.0, digits: int = 3) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v * scale:.{digits}f}"


def sinusoid_table(rows: list[dict[str, Any]], title: str) -> Table:
    t = Table(title=title)
    for h in (
        "axis",
        "f (Hz)",
        "stroke (mm)",
        "creep drift (mm)",
        "loop area (kV mm)",
        "coupling peak (µm)",
        "U max (kV)",
        "complete",
    ):
        t.add_column(h, justify="right")
    for r in rows:
        t.add_row(
            r["axis"],
            f"{r['frequency_hz']:g}",
            _f(r["stroke_m"], 1e3),
            _f(r["creep_m"], 1e3),
            _f(r["loop_area_kv_m"], 1e3),
            _f(r["coupling_peak_m"], 1e6, 1),
            _f(r["u_max_kv"], 1, 2),
            "yes" if r["complete"] else "no",
        )
    return t


def sweep_table(rows: list[dict[str, Any]], title: str) -> Table:
    t = Table(title=title)
    for h in (
        "axis",
        "f range (Hz)",
        "peak amplitude (mm)",
        "at (Hz)",
        "resonances (Hz)",
        "coupling peak (µm)",
        "complete",
    ):
        t.add_column(h, justify="right")
    for r in rows:
        lo, hi = r["f_range_hz"]
        res = ", ".join(f"{f:.2f}" for f in r["resonances_hz"]) or "none"
        t.add_row(
            r["axis"],
            f"{lo:.3g}-{hi:.3g}",
            _f(r["peak_amplitude_m"], 1e3),
            _f(r["peak_freq_hz"], 1, 2),
            res,
            _f(r["coupling_peak_m"], 1e6, 1),
            "yes" if r["complete"] else "no",
        )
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
    for k in (
        "kind",
        "case",
        "command",
        "backend",
        "seed",
        "channels",
        "Ts",
        "created_utc",
        "finished_utc",
        "dea_version",
        "clamped_samples",
    ):
        if k in a:
            console.print(f"  {k:<10} {_short(a[k])}")
    extra = {k: v for k, v in a.items() if k.startswith("backend_")}
    if extra:
        console.print("  " + ", ".join(f"{k.removeprefix('backend_')}={_short(v)}" for k, v in extra.items()))
    t = Table(title="segments")
    for h in ("segment", "describes", "samples", "duration (s)", "datasets"):
        t.add_column(h)
    for s in run.segments:
        desc = ", ".join(
            f"{k}={_short(v)}"
            for k, v in s.attrs.items()
            if k not in {"index", "n_samples", "complete", "planned_samples", "Ts"}
        )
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


def identify_tables(report: Any) -> list[Table]:
    """Table II form (e_m / e_rms per record beside the paper's values) and the parameters, per axis."""
    from ..io.paper import paper_table_ii

    tables = []
    for res in report.results:
        paper = paper_table_ii(res.key)
        t = Table(title=f"{report.case.name} axis {res.axis}: prediction errors, eq. (35), % of the measured range")
        for h in (
            "record",
            "role",
            "f (Hz)",
            "e_m",
            "e_rms",
            "search only e_m",
            "search only e_rms",
            "paper e_m",
            "paper e_rms",
        ):
            t.add_column(h, justify="right")
        for ex, err in zip(report.experiments[res.axis], res.errors):
            ref = paper.get(ex.frequency_hz) if ex.frequency_hz is not None and ex.role == "fit" else None
            t.add_row(
                ex.name.split("/", 1)[-1],
                ex.role,
                f"{ex.frequency_hz:g}" if ex.frequency_hz is not None else ex.kind,
                f"{err['e_m']:.3f}",
                f"{err['e_rms']:.3f}",
                f"{err['search_e_m']:.2f}",
                f"{err['search_e_rms']:.2f}",
                *(f"{v:.2f}" for v in ref) if ref else ("-", "-"),
            )
        t.caption = "paper: Table II, the identified model on the authors' real rig (reference values)"
        tables.append(t)
        p = _parameter_table(report, res)
        tables.append(p)
    return tables


def _parameter_table(report: Any, res: Any) -> Table:
    """The identified parameters of one axis: intervals where the records determine them, notes, combinations."""
    how = f", {res.unc.method}" if res.unc is not None else ""
    p = Table(title=f"axis {res.axis}: identified parameters (95% CI{how}, where these records determine them)")
    for h in ("parameter", "identified", "95% CI low", "95% CI high", "config model", "note"):
        p.add_column(h, justify="right")
    cfg = (
        res.space.free_values_of(
            report.case.axes[[a.name for a in report.case.axes].index(res.axis)].prediction_parameters()
        )
        if len(report.case.axes[0].model.k) == res.space.n_units
        else [float("nan")] * len(res.space.free)
    )
    u = res.unc
    for j, name in enumerate(res.space.free):
        lo, hi, notes = "-", "-", []
        if u is not None and u.determined[j]:
            lo, hi = f"{u.low95[j]:.4g}", f"{u.high95[j]:.4g}"
        elif u is not None:
            notes.append("not determined by these records")
        if u is not None and u.near_bound[j]:
            notes.append("on a bound" if u.at_bound[j] else "near a bound")
        ref = f"{cfg[j]:.5g}" if np.isfinite(cfg[j]) else "-"
        p.add_row(name, f"{res.free_values[j]:.5g}", lo, hi, ref, "; ".join(notes))
    for c in u.combinations if u is not None else []:
        p.add_row(c.name, f"{c.value:.5g}", f"{c.low95:.4g}", f"{c.high95:.4g}", "-", "determined combination")
    for name, v in res.space.fixed.items():
        p.add_row(name, f"{v:.5g}", "-", "-", f"{v:.5g}", "fixed (scale of eq. 4)" if name == "m" else "fixed")
    p.caption = "tau_i = eta_i / k_i. " + (
        "CIs include model error when the plant is not the model." if res.unc else "no refinement: no CIs"
    )
    return p


def control_table(rows: list[Any], case_name: str) -> Table:
    """Tables IV / V form: e_m / e_rms (and C_m / C_rms for several axes) beside the paper's values."""
    from ..io.paper import paper_tracking

    multi = any(r.c_m == r.c_m for r in rows)  # not NaN
    t = Table(title=f"{case_name}: tracking, eq. (34); e_m / e_rms in %" + (", C_m / C_rms in µm" if multi else ""))
    heads = ["axis", "f (Hz)", "controller", "e_m", "e_rms", "paper e_m", "paper e_rms"]
    if multi:
        heads += ["C_m", "C_rms", "paper C_m", "paper C_rms"]
    heads += ["U^2 clamped", "chattering (V)"]
    for h in heads:
        t.add_column(h, justify="right")
    for r in rows:
        ref = paper_tracking(r.key).get(r.frequency_hz, {})
        col = "open_loop" if r.controller == "open loop" else "eerlsmc" if r.controller.startswith("eerlsmc") else ""
        cells = [
            r.axis,
            f"{r.frequency_hz:g}",
            r.controller,
            f"{r.e_m:.2f}",
            f"{r.e_rms:.2f}",
            _f(ref.get(f"{col}_e_m", float("nan")), 1, 2),
            _f(ref.get(f"{col}_e_rms", float("nan")), 1, 2),
        ]
        if multi:
            cells += [
                _f(r.c_m, 1e6, 1),
                _f(r.c_rms, 1e6, 1),
                _f(ref.get(f"{col}_C_m", float("nan")), 1e6, 0),
                _f(ref.get(f"{col}_C_rms", float("nan")), 1e6, 0),
            ]
        cells.append("-" if r.saturation != r.saturation else f"{100 * r.saturation:.1f}%")
        cells.append(_f(r.chattering_v, 1, 2))
        t.add_row(*cells)
    t.caption = (
        "paper: Tables IV/V on the authors' rig (reference values). Metrics leave out the first cycle; "
        "open loop normalized as the paper's 'No controller'."
    )
    return t


def track_table(run: Run) -> Table:
    """A `dea track` run's errors per axis after the lead-in (e_m, e_rms of eq. (35)), chattering, clamping."""
    from ..io.paper import paper_values

    seg = next(run.of_kind("tracking"), None) if run.segments else None
    lead = float(seg.attrs.get("lead_in_samples", 0)) * float(run.attrs.get("Ts", 0.0)) if seg is not None else 0.0
    traj, ctl = run.attrs.get("trajectory", "?"), seg.attrs.get("controller", "?") if seg is not None else "?"
    t = Table(title=f"{run.attrs.get('case', '')}: {ctl} tracking {traj} (after a {lead:g} s lead-in from rest)")
    heads = ("axis", "e_m (%)", "e_rms (%)", "max |e| (µm)", "RMS e (µm)", "RMS e (% sensor)", "chattering (V)")
    for h in (*heads, "U^2 clamped"):
        t.add_column(h, justify="right")
    n = seg.n if seg is not None else 0
    for r in yaml.safe_load(str(run.attrs.get("errors_yaml", "[]"))) or []:
        clamped = f"{100 * r['clamped'] / n:.1f}%" if n else "-"
        errors = (_f(r["e_m"], 1, 2), _f(r["e_rms"], 1, 2), _f(r.get("max_abs_m", math.nan), 1e6, 1))
        errors += (_f(r.get("rms_abs_m", math.nan), 1e6, 1), _f(r.get("rms_sensor_pct", math.nan), 1, 3))
        t.add_row(r["axis"], *errors, f"{r['chattering_v']:.2f}", clamped)
    if traj == "triangle":
        b = paper_values()["text_figures"]["triangle_tracking_bound_pct"]
        t.caption = (
            f"paper (Fig. 12A, planar/conical/DEA-MES): e_m <= {b['e_m']} %, e_rms <= {b['e_rms']} % (reference values)"
        )
    return t


def _identified_table(run: Run, axis: str) -> Table:
    """The parameters identified for one axis, with their 95% intervals where the records determine them."""
    g = run.groups.get(f"identify/{axis}")
    t = Table(title=f"axis {axis}: identified parameters (95% CI where these records determine them)")
    for h in ("parameter", "identified", "95% CI low", "95% CI high", "note"):
        t.add_column(h, justify="right")
    if g is None:
        return t
    names = list(g.attrs.get("param_names", []))
    poor = set(g.attrs.get("poorly_constrained", []))
    lo, hi, near = g.data.get("ci95_low"), g.data.get("ci95_high"), g.data.get("near_bound")
    for j, name in enumerate(names):
        ok = lo is not None and hi is not None and np.isfinite(lo[j]) and name not in poor
        ci = (f"{lo[j]:.4g}", f"{hi[j]:.4g}") if ok else ("-", "-")  # type: ignore[index]
        notes = ["not determined by these records"] if name in poor else []
        notes += ["near a bound"] if near is not None and near[j] else []
        t.add_row(name, f"{g.data['values'][j]:.5g}", *ci, "; ".join(notes))
    for c in g.attrs.get("determined_combinations", []):
        if c != "(none)":
            t.add_row(c.split(" = ")[0], c.split(" = ")[1], "", "", "determined combination (value [95% CI])")
    for name, v in (yaml.safe_load(str(g.attrs.get("fixed_yaml", "{}"))) or {}).items():
        t.add_row(name, f"{v:.5g}", "-", "-", "fixed")
    search, refined = (float(g.attrs.get(k, float("nan"))) for k in ("search_loss", "refined_loss"))
    t.caption = f"study {g.attrs.get('study_name', '?')}: loss {search:.3g} after the search, {refined:.3g} refined"
    floor = float(g.attrs.get("noise_floor", float("nan")))
    if floor > 0 and np.isfinite(refined):
        t.caption += f"; {floor_line(refined / floor)}"
    return t


def floor_line(ratio: float) -> str:
    """The refined loss against the sensor noise, said plainly."""
    if ratio <= FLOOR_SLACK:
        return f"loss {ratio:.3g}x the sensor-noise floor: the model explains the records down to the noise"
    return (
        f"loss {ratio:.3g}x the sensor-noise floor: the records hold something the fit does not explain (a model "
        "structure beyond eq. (4), or a local optimum: more trials or refine_starts)"
    )


def _record_errors_table(run: Run) -> Table:
    t = Table(title="prediction errors of the identified model, eq. (35), % of the measured range")
    for h in ("record", "axis", "role", "f (Hz)", "e_m", "e_rms"):
        t.add_column(h, justify="right")
    for s in run.segments:
        if "e_rms" in s.attrs:
            f = s.attrs.get("frequency_hz")
            row = (s.name, str(s.attrs.get("axis", "")), str(s.attrs.get("role", "")), f"{f:g}" if f else "-")
            t.add_row(*row, f"{s.attrs['e_m']:.3f}", f"{s.attrs['e_rms']:.3f}")
    return t


def print_results(run: Run) -> None:
    """What a run found, by its kind: sweep resonances, sinusoid creep and hysteresis, identified parameters
    with their intervals and errors, Tables IV / V rows, tracking errors."""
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
