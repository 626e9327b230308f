"""`dea identify` against its targets: accuracy on the simulated rig, time per axis, and the speed of
one batched loss evaluation against a naive loop.

Run: python bench/bench_identify.py [--quick] [--profile twin|lab|paper|both] [--cases planar,conical,mes,2dof]
    [--structure auto]
Prints, per plant profile, the identified model's e_m / e_rms (eq. 35, % of the measured range) at each fitted
Table II frequency beside the paper's values (the authors' real rig), the held-out errors, the time per axis and
PASS/FAIL; then the search-only vs refined loss; then samples/s of the loss evaluation by three methods.
Targets: twin (plant = model, noise and quantization on): fit e_rms < 1 % at each frequency, validation < 1.5 %;
lab and paper (unmodeled effects on): fit e_rms <= the paper's Table II e_rms; every axis identified in <= 120 s
(not with ``--structure auto``: 1-6 units, then a second mode, cubic stiffening and hysteresis beside the best, each
and all together, chosen by the held-out error at 0.5 and 2 Hz, which it then reports: the target there is
below 1.5 % on `lab`, at or below Table II on `paper`).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_simulate import best_of, python_rk4

from dea_cli.config import CASES, load_case
from dea_cli.identify.fitting import Record, loss
from dea_cli.identify.search import Identification
from dea_cli.io.paper import paper_table_ii
from dea_cli.model import ModelParameters
from dea_cli.model.integration import batch_coefficients, simulate_records, simulate_states
from dea_cli.workflows.characterize import sinusoid_plan
from dea_cli.workflows.identify import parameter_space, run_identify

FREQS = (0.1, 1.0, 5.0, 10.0)
TWIN_FIT, TWIN_VAL, MAX_SECONDS = 1.0, 1.5, 120.0


def _errors(res: Identification, exps: list[Record]) -> tuple[dict[float, tuple[float, float]], dict[str, float]]:
    """Fit errors by frequency and validation e_rms by record ('2 Hz', 'sweep')."""
    fit, val = {}, {}
    for ex, err in zip(exps, res.errors):
        if ex.role == "fit" and ex.frequency_hz is not None:
            fit[ex.frequency_hz] = (err["e_m"], err["e_rms"])
        elif ex.role == "validation":
            val["sweep" if ex.kind == "sweep" else f"{ex.frequency_hz:g} Hz"] = err["e_rms"]
    return fit, val


def _checks(profile: str, res: Identification, exps: list[Record]) -> list[str]:
    """What failed against the targets (empty: PASS)."""
    fit, val = _errors(res, exps)
    paper = paper_table_ii(res.key)
    bad = []
    for f in FREQS:
        e = fit.get(f, (np.nan, np.nan))[1]
        limit = TWIN_FIT if profile == "twin" else paper.get(f, (np.nan, np.nan))[1]
        if not (e < limit if profile == "twin" else e <= limit):
            bad.append(f"fit {f:g} Hz e_rms {e:.3f} % (target {'<' if profile == 'twin' else '<='} {limit:g} %)")
    if profile == "twin":
        bad += [f"validation {k} e_rms {e:.3f} % (target < {TWIN_VAL:g} %)" for k, e in val.items() if not e < TWIN_VAL]
    if not res.seconds <= MAX_SECONDS and not res.structure:
        bad.append(f"time {res.seconds:.1f} s (target <= {MAX_SECONDS:g} s)")
    if res.fit is None or not res.fit.loss < res.search_loss:
        bad.append("refinement did not improve on the optuna search")
    return bad


AUTO = ["identify.structure=auto", "identify.validation.frequencies_hz=[0.5, 2.0]"]
"""``--structure auto``: the structure chosen by held-out error, with the configs' candidate terms beyond eq. (4)."""


def accuracy(profile: str, cases: list[str], trials: int | None, auto: bool = False) -> list[str]:
    """Identify every axis of the cases on the simulated rig with this plant profile; print the table."""
    rows, notes, failures = [], [], []
    for name in cases:
        case = load_case(case=name, overrides=[f"plant.profile={profile}", *(AUTO if auto else [])])
        t0 = time.perf_counter()
        report = run_identify(case, trials=trials, command="bench_identify")
        total = time.perf_counter() - t0
        notes.append(f"  {name}: run_identify {total:.1f} s in all (recording on the simulated rig included)")
        for res in report.results:
            exps = report.experiments[res.axis]
            fit, val = _errors(res, exps)
            paper = paper_table_ii(res.key)
            bad = _checks(profile, res, exps)
            failures += [f"{profile} {res.key}: {b}" for b in bad]
            cells = [f"{fit.get(f, (np.nan,) * 2)[0]:5.2f}/{fit.get(f, (np.nan,) * 2)[1]:4.2f}" for f in FREQS]
            refs = [f"{paper[f][0]:5.2f}/{paper[f][1]:4.2f}" if f in paper else "-" for f in FREQS]
            row = f"{res.key:8}" + "".join(f" | {c:>11} {r:>11}" for c, r in zip(cells, refs))
            held = ("0.5 Hz", "2 Hz") if auto else ("2 Hz", "sweep")
            row += f" | {val.get(held[0], np.nan):6.3f} {val.get(held[1], np.nan):6.3f} | {res.seconds:6.1f}"
            if res.structure:
                notes.append(f"  {res.key:8} structure chosen: {_structure(res)}")
            rows.append(row + f" | {'PASS' if not bad else 'FAIL'}")
            refined = res.fit.loss if res.fit is not None else np.nan
            u = res.unc
            at_bound = [n for n, b in zip(res.space.free, u.at_bound) if b] if u else []
            poor = u.not_determined if u else []
            notes.append(
                f"  {res.key:8} optuna best loss {res.search_loss:.4g} ({len(res.trial_losses)} trials) -> "
                f"refined {refined:.4g} ({res.search_loss / refined:.3g}x lower, "
                f"{res.fit.nfev if res.fit else 0} evaluations); at a bound: {', '.join(at_bound) or '-'}; "
                f"barely constrained: {', '.join(poor) or '-'}"
            )
    targets = (
        f"fit e_rms < {TWIN_FIT:g} % at each frequency, validation e_rms < {TWIN_VAL:g} %"
        if profile == "twin"
        else "fit e_rms <= paper's Table II e_rms at each frequency (validation reported, no target)"
    )
    print(f"\n=== profile {profile}: {targets}; identification <= {MAX_SECONDS:g} s per axis ===")
    print(f"trials per axis: {trials or 'config default'}; e_m/e_rms in % of the measured range, eq. (35)")
    head = f"{'axis':8}" + "".join(f" | {f'{f:g} Hz ident':>11} {'paper (real':>11}" for f in FREQS)
    print(head + f" | {'val e_rms':>13} | {'time':>6} |")
    held = ("0.5 Hz", "2 Hz") if auto else ("2 Hz", "sweep")
    print(f"{'':8}" + f" | {'e_m/e_rms':>11} {'rig)':>11}" * 4 + f" | {held[0]:>6} {held[1]:>6} | {'s':>6} |")
    print("-" * (len(head) + 32))
    print("\n".join(rows))
    print("search (optuna) alone vs after the least-squares refinement, loss eq. (33):")
    print("\n".join(notes))
    return failures


def _structure(res: Identification) -> str:
    """The chosen structure: units and terms beyond eq. (4)."""
    has = (("a second mode", res.model.second_mode), ("cubic", res.model.cubic), ("hysteresis", res.model.hysteresis))
    terms = [t for t, on in has if on]
    return f"{res.model.rheological_units} units" + "".join(f" + {t}" for t in terms)


def speed(repeat: int) -> None:
    """One batched loss evaluation: 16 parameter sets over the four fit records of the conical axis."""
    case = load_case(case="conical")
    ident = case.identify
    assert ident is not None
    Ts, mp = case.rig.Ts, case.axes[0].model.parameters()
    space = parameter_space(case, 0)
    rng = np.random.default_rng(0)
    v0 = space.free_values_of(mp)
    P = np.clip(v0 * np.exp(rng.normal(0.0, 0.15, (16, len(v0)))), space.lower, space.upper)
    models = [space.model(v) for v in P]
    records = [np.ascontiguousarray(p.u_cmd[:, 0]) for p in sinusoid_plan(case, ident.frequencies_hz)]
    n_samples = sum(len(r) for r in records)
    total = len(models) * n_samples
    x_true = simulate_records(batch_coefficients([mp], Ts), records, mp.n_states)
    exps = [Record(f"r{j}", r, x[0], Ts) for j, (r, x) in enumerate(zip(records, x_true))]

    def naive(u: np.ndarray, sets: list[ModelParameters]) -> list[list[float]]:
        return [python_rk4(m, u.tolist(), Ts) for m in sets]

    def compiled() -> list[np.ndarray]:
        return [simulate_states(m, r, Ts)[:-1, 0] for m in models for r in records]

    def batched() -> list[np.ndarray]:
        return simulate_records(batch_coefficients(models, Ts), records, mp.n_states)

    short = records[1][:4000]
    compiled(), batched(), loss(space, exps, P)  # compile or load the numba cache before timing
    methods = {
        "a": lambda: naive(short, models[:2]),
        "b": compiled,
        "c": batched,
        "loss": lambda: loss(space, exps, P),
    }
    best = dict.fromkeys(methods, np.inf)
    with threadpool_limits(1, "blas"):  # as identify_axis does: BLAS threads (expm) would fight numba's
        for _ in range(repeat):  # interleaved, best of each: the machine is shared
            for k, fn in methods.items():
                best[k] = min(best[k], best_of(fn, repeat=1))
    t_a, t_b, t_c, t_loss = best["a"] / (2 * len(short)) * total, best["b"], best["c"], best["loss"]
    stroke = float(np.ptp(batched()[1][0, : len(short)]))
    ref = np.array(naive(short, models[:1])[0][:-1])
    d_b = np.max(np.abs(simulate_states(models[0], short, Ts)[:-1, 0] - ref)) / stroke
    x_c = simulate_records(batch_coefficients(models[:1], Ts), [short], mp.n_states)[0][0]
    d_c = np.max(np.abs(x_c - ref)) / stroke
    print(
        f"\n=== speed: one loss evaluation, {len(models)} parameter sets x {len(records)} fit records "
        f"({n_samples} samples each set, {total} in all), conical axis, 4 units ==="
    )
    print(f"{'method':74} {'time (s)':>9} {'M samples/s':>12} {'x naive':>8}")
    for label, t in (
        ("(a) naive: plain-Python RK4 per set and record (extrapolated*)", t_a),
        ("(b) one compiled simulate_states() call per set per record (ETDRK4, numba)", t_b),
        ("(c) batched parallel simulate_records, all sets and records at once", t_c),
        ("(c') the full loss(), i.e. (c) plus residuals, as the optimizer calls it", t_loss),
    ):
        print(f"{label:74} {t:9.4f} {total / t / 1e6:12.3f} {t_a / t:8.1f}")
    print(f"speed-up (b)/(a) {t_a / t_b:.1f}x, (c)/(a) {t_a / t_c:.1f}x, (c)/(b) {t_b / t_c:.2f}x")
    print(
        f"* (a) timed on {len(short)} samples (1 Hz record) for 2 sets and extrapolated per sample to {total} samples"
    )
    print(f"  agreement with (a) on that record, max |dx| / stroke: (b) {d_b:.1e}, (c) {d_c:.1e} (RK4 vs ETDRK4)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="64 trials per axis instead of the config's default")
    ap.add_argument("--profile", choices=("twin", "lab", "paper", "both"), default="twin")
    ap.add_argument("--structure", choices=("config", "auto"), default="config", help="auto: see the docstring")
    ap.add_argument("--no-speed", action="store_true", help="skip the loss-evaluation speed comparison")
    ap.add_argument("--cases", default=",".join(CASES), help="comma-separated: planar,conical,mes,2dof")
    args = ap.parse_args()
    cases = [c.strip() for c in args.cases.split(",") if c.strip()]
    unknown = [c for c in cases if c not in CASES]
    if unknown:
        ap.error(f"--cases: unknown {unknown}; allowed are {', '.join(CASES)}")
    profiles = ("twin", "lab") if args.profile == "both" else (args.profile,)
    failures = []
    for profile in profiles:
        failures += accuracy(profile, cases, 64 if args.quick else None, args.structure == "auto")
    if not args.no_speed:
        speed(repeat=2 if args.quick else 5)
    print(f"\n=== targets: {'all PASS' if not failures else f'{len(failures)} FAILED'} ===")
    for f in failures:
        print(f"  FAIL {f}")


if __name__ == "__main__":
    main()
