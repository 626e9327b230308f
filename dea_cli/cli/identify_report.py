"""What `dea identify` prints: the Table II form and the parameters, per axis its study, stages, structure and the
parameters the records leave open; the identified model saved beside the run."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rich.markup import escape

from ..identify.structure import mode_summary
from .common import write_new
from .console import console, err_console
from .rig_lines import link_lines, realtime_line
from .tables import floor_line, identify_tables

__all__ = ["report_identify", "say_run_file"]


def _structure_name(c: dict[str, float]) -> str:
    """A candidate structure in words: its units and its terms beyond eq. (4)."""
    return (
        f"{int(c['units'])} units" + " + mode" * bool(c.get("second_mode")) + " + cubic" * bool(c.get("cubic"))
        + " + hysteresis" * bool(c.get("hysteresis"))
    )  # fmt: skip


def _structure_lines(r: Any) -> list[str]:
    """What structure selection chose for one axis, and the terms beyond eq. (4) it identified."""
    out = []
    if r.structure:
        cands = [
            f"{_structure_name(c)} {c['held_out_e_rms']:.3g}%" + " (chosen)" * bool(c["chosen"]) for c in r.structure
        ]
        out.append(f"structure auto, held-out e_rms: {', '.join(cands)}")
        chosen = next(c for c in r.structure if c["chosen"])
        others = sorted((c for c in r.structure if not c["chosen"]), key=lambda c: c["score"])
        if others:
            nxt = others[0]
            out.append(
                f"structure chosen: {_structure_name(chosen)}, held-out {chosen['held_out_e_rms']:.3g}% against "
                f"{nxt['held_out_e_rms']:.3g}% for the next best, {_structure_name(nxt)} (penalized score "
                f"{nxt['score'] / chosen['score']:.3g}x the chosen's)"
            )
    beyond = "(beyond eq. (4), for prediction; the model section below is eq. (4))"
    if r.model.second_mode:
        d = mode_summary(r.model)
        out.append(
            f"second mode {beyond}: {d['frequency_hz']:.4g} Hz, damping ratio {d['damping_ratio']:.3g}, "
            f"mass ratio {d['mass_ratio']:.3g}"
        )
    if r.model.cubic:
        out.append(f"cubic stiffening {beyond}: {r.model.cubic:.4g} N/m^3")
    if r.model.hysteresis:
        k, y = r.model.hysteresis
        out.append(f"hysteresis {beyond}: Bouc-Wen stiffness {k:.4g} N/m, yield {y * 1e3:.4g} mm")
    return out


def _rate_lines(report: Any) -> list[str]:
    """The sample rates each axis's records were identified at, when read from files (the model stepped at each)."""
    if report.run.attrs.get("backend") != "data":
        return []
    Ts = report.case.rig.Ts
    out = []
    for axis, records in report.experiments.items():
        rates = sorted({r.Ts for r in records})
        said = ", ".join(f"{1 / s:.6g} Hz (Ts = {s:g} s)" for s in rates)
        if rates == [Ts]:
            out.append(f"axis {axis}: records at {said}, the config's rig.Ts")
        elif rates:
            out.append(f"axis {axis}: records at {said}, the model simulated at that rate (rig.Ts is {Ts:g} s)")
    return out


def report_identify(report: Any, path: Path, write_config: Path | None) -> None:
    """Print what identification found (Table II form, parameters, studies, warnings) and save the models."""
    for t in identify_tables(report):
        console.print(t)
    for line in _rate_lines(report):
        console.print(line)
    fixed = ", ".join(f"{k} = {v:g}" for k, v in report.results[0].space.fixed.items()) if report.results else ""
    console.print(f"fixed: {fixed} (eq. 4 is invariant to scaling every force coefficient, so one is held)")
    for r in report.results:
        better = (
            ""
            if r.fit is None
            else f", refined {r.fit.loss:.3g} ({r.search_loss / max(r.fit.loss, 1e-300):.3g}x lower)"
        )
        console.print(
            f"axis {r.axis}: study {r.study_name!r}: {r.new_trials} trials run now, "
            f"{len(r.trial_losses)} complete in the study, "
            f"search loss {r.search_loss:.3g}{better}, {r.seconds:.1f} s ({_stages(r.stage_seconds)})"
        )
        if r.fit is not None and r.noise_floor > 0:
            console.print(f"axis {r.axis}: {floor_line(r.floor_ratio)}")
        for line in _structure_lines(r):
            console.print(f"axis {r.axis}: {line}")
        u = r.unc
        if u is not None and u.not_determined:
            combos = "; determined instead: " + ", ".join(c.name for c in u.combinations) if u.combinations else ""
            err_console.print(
                f"[yellow]note[/yellow]: axis {r.axis}: these records do not determine {', '.join(u.not_determined)} "
                f"(their 95% interval spans more than a factor e, or they sit near a bound){combos}",
                soft_wrap=True,
            )
    for line in coupling_lines(report):
        console.print(line, soft_wrap=True)
    model_path = path.with_suffix(".model.yaml")
    cut = (
        f"# from an identification cut short ({report.interrupted}): the best found by then, not a finished fit\n"
        if report.interrupted
        else ""
    )
    write_new(model_path, cut + report.model_yaml)
    console.print("identified model (drops into a config's axes):")
    console.print(report.model_yaml, markup=False, highlight=False)
    say_run_file(path, report.run, f"\nmodel:    {model_path}")
    if write_config is not None:
        write_new(write_config, report.identified.to_yaml())
        console.print(f"config:   {write_config}")


def coupling_lines(report: Any) -> list[str]:
    """The cross-coupling identified between the axes, one line per pair, with its 95 % interval."""
    names = [a.name for a in report.case.axes]
    out = []
    for f in getattr(report, "couplings", []):
        parts = []
        for j, n in enumerate(f.names):
            scale, unit = (100.0, " %") if n == "fraction" else (1.0, " N/m")
            parts.append(
                f"{n} {f.values[j] * scale:.4g}{unit} [{f.low95[j] * scale:.4g}, {f.high95[j] * scale:.4g}] (95%)"
            )
        tried = ", ".join(f"{k} {v * 1e6:.3g} µm" for k, v in f.scores.items())
        out.append(
            f"coupling {names[f.source]} -> {names[f.onto]}: {'; '.join(parts)}; undriven axis's prediction error "
            f"{f.fit_rms_m * 1e6:.3g} µm rms fitted, {f.held_out_rms_m * 1e6:.3g} µm held out (structures: {tried})"
        )
    return out


def _stages(seconds: dict[str, float]) -> str:
    return ", ".join(f"{k} {v:.1f} s" for k, v in seconds.items() if v >= 0.05) or "-"


def say_run_file(path: Path, run: Any, more: str = "") -> None:
    """Where the run was written (and what else), and its real-time pacing when it was paced."""
    console.print(f"run file: {path}{more}")
    if line := realtime_line(run):
        console.print(line)
    line, warning = link_lines(run)
    if line:
        console.print(line, soft_wrap=True)
    if warning:
        err_console.print(f"[yellow]warning[/yellow]: {escape(warning)}", soft_wrap=True)
