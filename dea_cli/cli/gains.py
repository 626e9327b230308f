"""The gains a command uses, at the command line's edge: checked before arming (the sampled-loop check of every
controller, `--analyze`), and tuned on the model's simulated loop (`--tune`), printed and saved beside the run."""

from __future__ import annotations

from pathlib import Path

from rich.markup import escape

from ..config.case import CaseConfig
from .common import _command, write_new
from .console import console, err_console

__all__ = ["checked_gains", "tuned_gains"]


def tuned_gains(
    mc: CaseConfig, trials: int, ensemble: int, path: Path, controller: str = "eerlsmc", rig: CaseConfig | None = None
) -> CaseConfig:
    """Tune every axis's ``controller`` (dea control --tune), print the gains beside the configured ones, save
    them as ``<run>.gains.yaml``, return the config with them (for the EERLSMC selected as ``control.retuned``).
    ``rig``: the simulated rig's case, on which the tuned set is checked against the configured one first."""
    import yaml
    from rich.table import Table

    from ..workflows.controllers import controller_spec
    from ..workflows.tune import BANDWIDTH, tune_case
    from .console import TrialsBars

    section = controller_spec(controller).gains_section
    bars = TrialsBars(f"tune {controller}")
    source = f"{_command()} ({trials} trials, ensemble {ensemble}, spread 0.05)"
    try:
        mc, results = tune_case(
            mc,
            controller=controller,
            trials=trials,
            ensemble=ensemble,
            spread=0.05,
            source=source,
            progress=bars,
            rig=rig,
        )
    finally:
        bars.close()
    start = "Table III" if section == "eerlsmc" else "configured"
    t = Table(title=f"{controller} gains: {start} and tuned here")
    for h in ("axis", "gain", start, "tuned"):
        t.add_column(h, justify="right")
    for r in results:
        for k in r.gains:
            t.add_row(r.axis, k, f"{r.table_iii[k]:.4g}", f"{r.gains[k]:.4g}")
        t.add_row(r.axis, "objective", f"{r.objective_table_iii:.3g}", f"{r.objective:.3g}")
        if r.rig_objective == r.rig_objective:  # checked on the rig
            t.add_row(r.axis, "on the rig", f"{r.rig_objective_start:.3g}", f"{r.rig_objective:.3g}")
        if r.kept_start:
            t.add_row(r.axis, "used", f"{start} (the tuned set did worse on the rig)", "")
    r0 = results[0]
    t.caption = (
        f"objective: mean e_rms (%) (+ C_rms of held axes) over axes, frequencies and {r0.ensemble} plants (the "
        f"model's twin, {r0.ensemble - 1} with parameters scaled by exp({r0.spread:g} N(0,1)), each with a sensor "
        "lag from control.tune_sensor_lag_s) + chattering and clamp penalties; on the rig: the best of the search's "
        "finalists there"
    )
    console.print(t)
    gains_path = path.with_suffix(f".{controller}.gains.yaml" if section != "eerlsmc" else ".gains.yaml")
    searched = [k for k in (BANDWIDTH,) if k in results[0].gains]
    write_new(gains_path, yaml.safe_dump({"control": _tuned_section(mc, section, searched)}, sort_keys=False))
    console.print(f"tuned gains: {gains_path} (paste under the config's `control`)")
    return mc


def _tuned_section(mc: CaseConfig, section: str, shared: list[str]) -> dict[str, object]:
    """What a tuning saves under ``control``: the EERLSMC's retuned sets (selected) or the controller's section,
    and the ``shared`` control settings searched with them (the velocity estimator's bandwidth)."""
    assert mc.control is not None
    if section == "eerlsmc":
        out: dict[str, object] = {
            "gains": "retuned",
            "retuned": {n: g.model_dump() for n, g in mc.control.retuned.items()},
        }
    else:
        out = {section: {n: g.model_dump() for n, g in mc.control.section_gains(section).items()}}
    for k in shared:
        out[k] = getattr(mc.control, k)
    return out


def checked_gains(mc: CaseConfig, analyze: bool, controllers: list[str] | None = None) -> bool:
    """Warn where a controller's sampled loop or the EERLSMC's boundary layer rings on this loop; with ``analyze``
    print the sampled-loop check of every controller, the Section III-B checks and T_R of eq. (27) (and say the
    command is done)."""
    from ..workflows.controllers import analyze as analyze_case
    from ..workflows.controllers import gain_warnings, loop_checks

    for w in gain_warnings(mc, controllers):
        err_console.print(f"[yellow]warning[/yellow]: {escape(w)}", soft_wrap=True)
    if analyze:
        for r in loop_checks(mc):
            radius = r["radius"]
            what = r["note"] if radius is None else f"spectral radius {radius:.6g}, " + _margin(r["lag_margin_s"])
            eso = f"; observer bandwidth omega_o = {r['omega_o']:.4g} rad/s" if "omega_o" in r else ""
            console.print(f"{r['controller']}, axis {r['axis']}: {escape(what)}{eso}", soft_wrap=True)
        for r in analyze_case(mc):
            console.print(
                f"axis {r['axis']} ({r['form']} form): {r['conditions']}; g Ts = {r['gTs_printed']:.3g} "
                f"(printed), {r['gTs_delta_rate']:.3g} (delta_rate); reaching time bound T_R = "
                f"{r['T_R_s']:.3g} s for delta_0 = {r['delta0']:.3g} (eq. 27)"
            )
    return analyze


def _margin(lag_s: float) -> str:
    from ..control.stability import LAG_CHECKED_S

    if lag_s >= LAG_CHECKED_S:
        return f"settles with every sensor lag up to {1e3 * LAG_CHECKED_S:g} ms"
    return f"rings from a sensor lag of {1e3 * lag_s:.3g} ms" if lag_s > 0 else "rings with no sensor lag"
