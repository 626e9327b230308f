"""Calibrate the `paper` plant profile: search the magnitudes of the effects eq. (4) lacks so that the
simulated actuators are as far from eq. (4) as the paper's real ones, then verify with `dea`'s own pipeline.

Per case an optuna study (TPE, seeded) searches relative magnitudes, shared by the axes of a case:
  hysteresis  Bouc-Wen spring of stiffness ``hk * p`` saturating over ``hy * stroke`` (rate-independent loops,
              e.g. Hau, Rizzello & Seelecke, Smart Mater. Struct. 2018; Gu et al., IEEE TMECH 2017)
  creep       one slow relaxation unit ``k = ck * p`` with ``tau`` s (viscoelastic creep over tens of seconds,
              e.g. Wissler & Mazza 2007; Jiang et al. 2019)
  cubic       stiffening ``cubic * p / stroke^2`` beyond q x^2 (strain stiffening of VHB, Gent's model)
  sensor lag  first-order lag of the laser sensor / its filter, s
  electrode RC  first-order lag from the amplifier's output to the film's voltage (the electrodes' and leads'
              resistance charging the film's capacitance), s
  power law   power-law (fractional) viscoelasticity: relaxation ``pl * p * (t / 1 s)^-pl_alpha`` over 2 ms - 300 s
              (a broad relaxation spectrum, which eq. (4)'s few Maxwell units only approximate)
  drift       the actuation force rising by ``drift`` over ``drift_tau`` s of use (heating, Mullins-like
              softening; e.g. Plante & Dubowsky 2006)
  conical only: the second mode near 3 Hz of Fig. 6B (frequency, damping, mass ratio).
stroke is eq. (4)'s static displacement at the sinusoid's peak voltage, p the axis's linear stiffness.

Every magnitude is searched within a physically stated range (RANGES: the range and where it comes from), written
beside the values in the configs.

Objective (a fast proxy of the identification): the records `dea identify` fits, recorded on the candidate
plant; eq. (4) refined by least squares from the config's model (the pipeline's own refinement); Table II
e_rms of that fit, the open loop of `dea control` and the paper's law (tuned on that refined model as the
full reproduction tunes it: gains and velocity estimate, checked on the candidate) in closed loop (Tables
IV / V; with the quick reproduction's tuning instead, the DEA-MES law came out at 1.0-1.2x where the full
reproduction measured 2.2-3.2x), as squared log-ratios to the paper's over their target band's half-width; for
the conical DEA also the sweep's resonances against Fig. 6B. The open and closed loop weigh more than Table II,
which also measures the authors' optimizer.

Verification (always, for the written or packaged magnitudes): the full `dea identify` (Bayesian search
and refinement, packaged settings), the paper's law tuned on that model as the full reproduction tunes it,
`dea control`'s open loop and the eq. (31) sweep, with the targets of
dea_cli.report.calibration printed.

Run:  python bench/calibrate_paper.py                    # verify the packaged `plant.paper` magnitudes
      python bench/calibrate_paper.py --search --trials 80 --write   # search, write into dea_cli/configs
      python bench/calibrate_paper.py --search --local --cases mes --trials 40 --write  # refine the packaged
      python bench/calibrate_paper.py --search --only rc --trials 6 --write  # one magnitude on a log grid, the
                                                                             # others as packaged
      python bench/calibrate_paper.py --search --only pl,pl_alpha --trials 4  # two of them on a 4 x 4 grid
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import math
import multiprocessing as mp
import re
import time
from pathlib import Path
from typing import Any

import numpy as np
import optuna
import yaml

from dea_cli.config import CaseConfig, load_case
from dea_cli.identify.fitting import predictions, refine
from dea_cli.io.sources import experiments_from_run
from dea_cli.model.equations import static_equilibrium
from dea_cli.report.batch import Plan, load_batches, merge_plan, packaged_batches
from dea_cli.report.calibration import (
    BANDS,
    CLOSED_LOOP,
    IDENTIFIED,
    IDENTIFIED_WIDE,
    CalibrationCell,
    calibration_cells,
    calibration_checks,
    identified_cells,
)
from dea_cli.report.reproduce import table_iii_only
from dea_cli.signals.metrics import prediction_errors
from dea_cli.workflows.characterize import run_sweep, sweep_plan, sweep_summary
from dea_cli.workflows.control import run_control
from dea_cli.workflows.identify import identify_plans, parameter_space, run_identify
from dea_cli.workflows.models import model_section
from dea_cli.workflows.recording import record
from dea_cli.workflows.tune import tune_case

CASES = ("planar", "conical", "mes", "2dof")
CONFIGS = Path(__file__).resolve().parent.parent / "dea_cli" / "configs"
BEGIN, END = "  # paper profile: begin", "  # paper profile: end"
ABOUT = (
    "  # effects eq. (4) lacks, sized so this actuator is as far from eq. (4) as the paper's real one (Tables II,\n"
    "  # IV/V, Fig. 6B); switched on by `--profile paper`; docs/guide/profiles.md: 'The paper profile'"
)
PROXY_SWEEP_T = 60.0  # s: the conical proxy's sweep (the packaged one is 150 s)
LOSS_BANDS = {**BANDS, IDENTIFIED: IDENTIFIED_WIDE}
"""The band each kind of cell is pulled into: Table II's wide band (it also measures the authors' optimizer)."""
WEIGHTS = {IDENTIFIED: 0.5, CLOSED_LOOP: 1.0}
"""Cell weights in the loss (others 1): where the targets pull against each other, the loops come first."""

RANGES: dict[str, tuple[float, float, bool, str]] = {
    # name: (low, high, log scale, where the range comes from)
    "hk": (0.05, 3.0, True, "hysteresis stiffness / p: a loop's initial slope up to a few times the linear spring"),
    "hy": (0.003, 0.3, True, "hysteresis yield / stroke: loops from a few um to a third of the stroke wide"),
    "ck": (0.02, 1.0, True, "creep unit k / p: up to the linear spring itself (VHB creeps by tens of %)"),
    "tau": (3.0, 100.0, True, "creep time constant, s: seconds to minutes (VHB creep, Wissler & Mazza 2007)"),
    "cubic": (0.0, 1.0, False, "cubic stiffening at full stroke / p: up to doubling the spring (Gent stiffening)"),
    "lag": (
        0.0,
        1.0e-3,
        False,
        "sensor lag, s: the LK-H085 averaging over at most one 1 kHz loop sample (half its window, 0.5 ms), "
        "plus the analog output's and the DAQ's filters",
    ),
    "rc": (
        2.0e-5,
        2.0e-3,
        True,
        "the electrodes' RC, s: a film of 0.1-2 nF (VHB or silicone pre-stretched to tens of um, a few cm^2 of "
        "electrode) charged through carbon grease and leads of 0.1-1 MOhm",
    ),
    "pl": (
        0.01,
        0.5,
        True,
        "power-law relaxation's stiffness at 1 s / p (spectrum 2 ms - 300 s; none when absent): up to half "
        "the linear spring (VHB relaxes by tens of % per decade of time)",
    ),
    "pl_alpha": (
        0.1,
        0.8,
        False,
        "its fractional order: between nearly elastic and nearly viscous (fractional Maxwell models of DEAs, "
        "e.g. Fractal Fract. 2022, 6, 720)",
    ),
    "drift": (0.0, 0.3, False, "actuation force drift with use: up to 30 % as a film warms (Plante & Dubowsky 2006)"),
    "drift_tau": (30.0, 600.0, True, "drift time constant, s: a film warming over minutes"),
    "f2": (1.5, 40.0, True, "second mode, Hz: the frame's or membrane's (conical: 2.5-3.5, Fig. 6B)"),
    "z2": (0.02, 0.3, True, "second mode damping ratio: lightly to well damped elastomer modes"),
    "m2": (0.02, 0.5, True, "second mode mass / m: up to half the end effector moving apart"),
}
CONICAL_F2 = (2.5, 3.5)
"""Hz: the conical DEA's second mode, near 3 Hz (Fig. 6B)."""


def _stroke(case: CaseConfig, i: int) -> float:
    si, a = case.experiments.sinusoid, case.axes[i]
    return static_equilibrium(a.model.parameters(), min(si.B1 + si.B2, a.voltage_limit_kv))


def effects(case: CaseConfig, th: dict[str, float]) -> dict[str, dict[str, Any]]:
    """The `plant.paper` section of ``case`` for the relative magnitudes ``th`` (4 significant digits)."""

    def g(v: float) -> float:
        return float(f"{v:.4g}")

    out: dict[str, dict[str, Any]] = {}
    si = case.experiments.sinusoid
    for i, a in enumerate(case.axes):
        p, s = a.model.p, _stroke(case, i)
        e: dict[str, Any] = {
            "hysteresis": {"stiffness": g(th["hk"] * p), "yield_m": g(th["hy"] * s)},
            "extra_units": [{"k": g(th["ck"] * p), "eta": g(th["ck"] * p * th["tau"])}],
            "cubic": g(th["cubic"] * p / s**2),
            "sensor_lag_s": g(th["lag"]),
            "electrode_rc_s": g(th["rc"]),
            "drift": {"gain": g(th["drift"]), "time_constant_s": g(th["drift_tau"]), "voltage_kv": si.B1 + si.B2},
        }
        if th["pl"] > 0:
            e["power_law"] = {"k": g(th["pl"] * p), "exponent": g(th["pl_alpha"])}
        if th["m2"] > 0:
            e["second_mode"] = {"frequency_hz": g(th["f2"]), "damping_ratio": g(th["z2"]), "mass_ratio": g(th["m2"])}
        out[a.name] = e
    return out


def packaged_theta(case: CaseConfig) -> dict[str, float] | None:
    """The relative magnitudes of the packaged `plant.paper` (first axis), to start a new search from."""
    e = case.plant.paper.get(case.axes[0].name)
    if e is None or not (e.hysteresis and e.drift and e.extra_units and e.second_mode):
        return None
    p, s, u = case.axes[0].model.p, _stroke(case, 0), e.extra_units[0]
    return {
        "hk": e.hysteresis.stiffness / p,
        "hy": e.hysteresis.yield_m / s,
        "ck": u.k / p,
        "tau": u.eta / u.k,
        "cubic": e.cubic * s**2 / p,
        "lag": e.sensor_lag_s,
        "rc": e.electrode_rc_s,
        "pl": e.power_law.k / p if e.power_law else 0.0,
        "pl_alpha": e.power_law.exponent if e.power_law else START["pl_alpha"],
        "drift": e.drift.gain,
        "drift_tau": e.drift.time_constant_s,
        "f2": e.second_mode.frequency_hz,
        "z2": e.second_mode.damping_ratio,
        "m2": e.second_mode.mass_ratio,
    }


def with_paper(case: CaseConfig, paper: dict[str, dict[str, Any]]) -> CaseConfig:
    data = case.model_dump(mode="json")
    data["plant"].update(profile="paper", paper=paper)
    return CaseConfig.model_validate(data)


@functools.cache
def _packaged_plans() -> dict[str, Plan]:
    """Each case's plan of the packaged batches (read once per process)."""
    return {p.case: p for p in merge_plan(load_batches(packaged_batches()))}


def tuned_law(case: CaseConfig, model: CaseConfig, quick: bool) -> CaseConfig:
    """``model`` with the paper's law tuned on it as `dea reproduce` tunes it (from Table III, the trials and
    ensemble of the packaged batches, ``quick``'s or the full run's, checked on the rig ``case``)."""
    n, ens = _packaged_plans()[case.name].tuning(quick)
    return tune_case(table_iii_only(model), trials=n, ensemble=ens, rig=case)[0]


def proxy(case: CaseConfig, sweep: bool) -> tuple[list[CalibrationCell], list[float] | None]:
    """Table II cells of eq. (4) refined from the config's model, open-loop and paper's-law cells (the EERLSMC
    tuned on that refined model as the full reproduction tunes it), and the sweep's resonances."""
    plans = [p for p in identify_plans(case) if p.attrs.get("role") == "fit"]
    exps = experiments_from_run(record(case, "identify", plans), case)
    cells: list[CalibrationCell] = []
    data = case.model_dump(mode="json")
    for i, a in enumerate(case.axes):
        recs = [r for r in exps[a.name] if r.role == "fit"]
        space = parameter_space(case, i)
        fit = refine(space, recs, space.free_values_of(a.model.parameters()), max_nfev=60)
        preds = predictions(space, recs, fit.free_values[None])
        t2 = {float(r.frequency_hz): prediction_errors(r.x, pr[0])[1] for r, pr in zip(recs, preds)}
        cells += identified_cells(case.axis_key(a), t2)
        data["axes"][i].update(model=model_section(space.model(fit.free_values)), beyond_eq4=None)
    refined = tuned_law(case, CaseConfig.model_validate(data), quick=False)
    cells += calibration_cells(None, run_control(case, controllers=["eerlsmc"], model=refined).rows)
    res = None
    if sweep:
        data = case.model_dump(mode="json")
        data["experiments"]["sweep"]["T"] = PROXY_SWEEP_T
        c = CaseConfig.model_validate(data)
        res = sweep_summary(record(c, "sweep", sweep_plan(c)))[0]["resonances_hz"]
    return cells, res


def loss(cells: list[CalibrationCell], resonances: list[float] | None, targets: list[float]) -> float:
    """Squared log-ratios over the band's half-width, and ten times that again outside the band."""
    total = 0.0
    for c in cells:
        lo, hi = LOSS_BANDS[c.kind]
        r = c.ratio if c.ratio > 0 and math.isfinite(c.ratio) else 1e3
        hw = 0.5 * math.log(hi / lo)
        outside = max(0.0, math.log(lo) - math.log(r), math.log(r) - math.log(hi))
        total += WEIGHTS.get(c.kind, 1.0) * ((math.log(r) / hw) ** 2 + 10 * (outside / hw) ** 2)
    if resonances is not None:
        for t in targets:
            near = min((abs(math.log(f / t)) for f in resonances), default=1.0)
            total += 4 * (near / math.log(1.15)) ** 2 + 40 * (max(0.0, near - math.log(1.12)) / math.log(1.15)) ** 2
    return total / len(cells)


def _range(name: str, conical: bool) -> tuple[float, float, bool]:
    lo, hi, log, _why = RANGES[name]
    return (*CONICAL_F2, log) if conical and name == "f2" else (lo, hi, log)


def _suggest(trial: optuna.Trial, conical: bool) -> dict[str, float]:
    out = {}
    for name in RANGES:
        lo, hi, log = _range(name, conical)
        out[name] = trial.suggest_float(name, lo, hi, log=log)
    return out


def _within_ranges(th: dict[str, float], conical: bool) -> dict[str, float]:
    """``th`` with each magnitude moved into its searched range (a start found with wider ranges)."""
    out = {}
    for k, v in th.items():
        lo, hi, _log = _range(k, conical)
        out[k] = v if k in SWITCHES and v == 0 else min(max(v, lo), hi)
    return out


SWITCHES = ("pl", "rc")
"""Magnitudes whose 0 (the effect absent) stays 0 when a start is moved into the ranges."""

START = {
    "hk": 0.9,
    "hy": 0.05,
    "ck": 0.2,
    "tau": 20.0,
    "cubic": 0.0,
    "lag": 5e-4,
    "rc": 2e-4,
    "pl": 0.05,
    "pl_alpha": 0.4,
    "drift": 0.05,
    "drift_tau": 120.0,
}
START_SECOND = {"f2": 15.0, "z2": 0.05, "m2": 0.1}
START_CONICAL = {"f2": 3.0, "z2": 0.05, "m2": 0.2}


def _grid(name: str, points: int, conical: bool) -> list[float]:
    """``points`` values spread over the range of magnitude ``name`` (evenly on its scale, ends included)."""
    lo, hi, log = _range(name, conical)
    if points == 1:
        return [math.sqrt(lo * hi) if log else 0.5 * (lo + hi)]
    ts = np.linspace(0.0, 1.0, points)
    return [float(lo * (hi / lo) ** t if log else lo + (hi - lo) * t) for t in ts]


# long: one study set up three ways (TPE, CMA-ES around the packaged, a grid of one magnitude)
def search(
    name: str, trials: int, seed: int, local: bool, only: tuple[str, ...] = ()
) -> tuple[str, dict[str, dict[str, Any]], float, int]:
    """Search one case's magnitudes (``local``: CMA-ES around the packaged ones; ``only``: those magnitudes alone on
    a grid of ``trials`` points each, the others as packaged; else TPE from a generic start); returns (case,
    plant.paper section, best loss, trials run)."""
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    base = load_case(case=name)
    conical = name == "conical"
    from dea_cli.io.paper import paper_values

    targets = paper_values()["text_figures"]["conical_resonances_hz"]

    def objective(trial: optuna.Trial) -> float:
        th = (
            _suggest(trial, conical)
            if not only
            else {**fixed, **{n: trial.suggest_float(n, *_range(n, conical)[:2]) for n in only}}
        )
        case = with_paper(base, effects(base, th))
        cells, res = proxy(case, sweep=conical)
        trial.set_user_attr("ratios", [round(c.ratio, 3) for c in cells])
        return loss(cells, res, targets)

    packaged = packaged_theta(base)
    packaged = _within_ranges(packaged, conical) if packaged is not None else None
    if (local or only) and packaged is None:
        raise SystemExit(f"{name}: --local and --only need packaged plant.paper magnitudes to start from")
    fixed = dict(packaged or {})
    runs = trials ** len(only) if only else trials
    if only:
        grid = {n: _grid(n, trials, conical) for n in only}
        sampler: optuna.samplers.BaseSampler = optuna.samplers.GridSampler(grid, seed=seed)
    elif local:  # sigma0 in the unit cube of the (log-)transformed space
        sampler = optuna.samplers.CmaEsSampler(x0=packaged, sigma0=0.08, seed=seed)
    else:
        sampler = optuna.samplers.TPESampler(seed=seed, multivariate=True, n_startup_trials=max(10, trials // 5))
    study = optuna.create_study(sampler=sampler)
    if not only:
        study.enqueue_trial(packaged if local else {**START, **(START_CONICAL if conical else START_SECOND)})
    if packaged is not None and not local and not only:  # a new search also tries what the configs hold
        study.enqueue_trial(packaged)
    t0 = time.perf_counter()

    def progress(study: optuna.Study, trial: optuna.trial.FrozenTrial) -> None:
        if (trial.number + 1) % 10 == 0:
            print(f"{name}: {trial.number + 1} trials, best loss {study.best_value:.3f}", flush=True)

    study.optimize(objective, n_trials=runs, catch=(Exception,), callbacks=[progress])
    best = study.best_trial
    print(
        f"{name}: best proxy loss {best.value:.3f} after {runs} trials ({time.perf_counter() - t0:.0f} s); "
        f"ratios {best.user_attrs['ratios']}",
        flush=True,
    )
    th = {**fixed, **best.params}
    for t in study.trials if only else []:
        at = ", ".join(f"{n} = {t.params[n]:.4g}" for n in only)
        print(f"{name}: {at}: loss {t.value:.3f}, ratios {t.user_attrs.get('ratios')}")
    return name, effects(base, th), float(best.value), runs


def _search(job: tuple[str, int, int, bool, tuple[str, ...]]) -> tuple[str, dict[str, dict[str, Any]], float, int]:
    return search(*job)


def _yaml_block(paper: dict[str, dict[str, Any]], note: str) -> str:
    """The `plant.paper` block, indented as a key of `plant`, between the marker comments."""
    body = yaml.safe_dump({"paper": paper}, default_flow_style=None, sort_keys=False)
    ranges = [f"  #   {k} {lo:g}-{hi:g}: {why}" for k, (lo, hi, _log, why) in RANGES.items()]
    lines = [
        BEGIN + f" (written by bench/calibrate_paper.py: {note})",
        ABOUT,
        "  # searched within (relative to p, the stroke and m as bench/calibrate_paper.py's effects() says):",
        *ranges,
        *("  " + ln for ln in body.splitlines()),
    ]
    return "\n".join([*lines, END])


def write_config(name: str, paper: dict[str, dict[str, Any]], note: str, after: bool = False) -> None:
    """Replace (or append to the plant section, which ends each packaged config) the `plant.paper` block; with
    ``after`` (one magnitude searched with the others kept), the note says how those others were found too."""
    path = CONFIGS / f"{name}.yaml"
    text = path.read_text()
    before = re.search(re.escape(BEGIN) + r" \(written by bench/calibrate_paper.py: (.*)\)\n", text)
    if after and before:
        note = f"{before.group(1)}; then {note}"
    block = _yaml_block(paper, note)
    pat = re.compile(re.escape(BEGIN) + r".*?" + re.escape(END), re.S)
    text = pat.sub(lambda _m: block, text) if pat.search(text) else text.rstrip("\n") + "\n" + block + "\n"
    path.write_text(text)
    load_case(path)  # the written file must load


def verify(name: str) -> tuple[str, list[CalibrationCell], list[float] | None, float]:
    """The packaged config on profile paper through `dea`'s own identification, open loop, the paper's law on the
    identified model, and sweep."""
    t0 = time.perf_counter()
    case = load_case(case=name, overrides=["plant.profile=paper"])
    report = run_identify(case)
    model = tuned_law(case, report.identified, quick=False)
    cells = calibration_cells(report, run_control(case, controllers=["eerlsmc"], model=model).rows)
    res_hz = sweep_summary(run_sweep(case))[0]["resonances_hz"] if name == "conical" else None
    return name, cells, res_hz, time.perf_counter() - t0


def report(cells: list[CalibrationCell], resonances: list[float] | None) -> bool:
    print(f"{'axis':8} {'kind':17} {'f (Hz)':>6} {'e_rms %':>8} {'paper %':>8} {'ratio':>6}  target")
    for c in cells:
        lo, hi = c.band
        print(
            f"{c.key:8} {c.kind:17} {c.frequency_hz:6g} {c.e_rms:8.2f} {c.paper_e_rms:8.2f} {c.ratio:6.2f}  "
            f"{lo:g}-{hi:g}x {'ok' if c.in_band else 'MISS'}"
        )
    ok = True
    for chk in calibration_checks(cells, resonances):
        ok &= chk.ok
        print(f"[{'pass' if chk.ok else 'FAIL'}] {chk.what}: {chk.detail}")
    return ok


def _names(text: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    unknown = [n for n in names if n not in RANGES]
    if unknown or not names:
        raise argparse.ArgumentTypeError(f"unknown magnitude {unknown or text!r}; choose from {', '.join(RANGES)}")
    return names


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", nargs="*", default=list(CASES), choices=CASES)
    ap.add_argument("--search", action="store_true", help="search the magnitudes (otherwise verify the packaged)")
    ap.add_argument("--trials", type=int, default=80)
    ap.add_argument("--local", action="store_true", help="search around the packaged magnitudes (CMA-ES)")
    ap.add_argument(
        "--only",
        type=_names,
        default=(),
        help=f"search these magnitudes alone (comma-separated, of {', '.join(RANGES)}) on a grid of --trials "
        "points each",
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (1: all in this one)")
    ap.add_argument("--write", action="store_true", help="write the searched magnitudes into dea_cli/configs")
    args = ap.parse_args()
    t0 = time.perf_counter()
    with contextlib.ExitStack() as stack:  # --jobs 1: in this process, no pool
        pool = stack.enter_context(mp.get_context("spawn").Pool(args.jobs)) if args.jobs > 1 else None
        imap = pool.imap_unordered if pool is not None else map
        if args.search:
            method = "CMA-ES around the packaged magnitudes" if args.local else "TPE"
            method = f"{' and '.join(args.only)} alone on a grid" if args.only else method
            jobs = [(n, args.trials, args.seed, args.local, args.only) for n in args.cases]
            for name, paper, best, n in imap(_search, jobs):  # each case written as it ends
                print(f"{name}: plant.paper = {paper}", flush=True)
                if args.write:
                    note = f"optuna {method}, {n} trials, seed {args.seed}, proxy loss {best:.3f}"
                    write_config(name, paper, note, after=bool(args.only))
            if not args.write:
                return
        verified = list(imap(verify, args.cases))
    cells: list[CalibrationCell] = []
    resonances = None
    for name, c, res, secs in verified:
        print(f"{name}: verified in {secs:.0f} s")
        cells += c
        resonances = res if res is not None else resonances
    print()
    ok = report(cells, resonances)
    print(f"\n{'all targets hold' if ok else 'some targets miss'}; {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
