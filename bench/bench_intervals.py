"""Do `dea identify`'s intervals tell the truth? Coverage on the twin.

Run: python bench/bench_intervals.py [--seeds 20] [--cases planar,conical,mes,2dof] [--jobs 2] [--set KEY=VALUE]
     [--intervals bootstrap [--replicates 20] [--fixed-starts]]
Per case, ``--seeds`` identifications on the twin (the plant is eq. (4) with the config's parameters), each with
its own sensor-noise and sampler seed. The identified units are compared with the true ones after matching
(:func:`dea_cli.identify.compare.matched_values`: units within a factor 1.5 in tau merged, then paired by tau; a
claimed unit the truth does not have, or a split it cannot tell, counts as a miss); ``--by-rank`` compares unit i
with the true unit of the same rank in tau instead, as this bench did before. Printed per case and axis:
- coverage: of the intervals reported for parameters the records determine, the fraction that contain the true
  value (target: at least 85 %), and the same for the determined combinations (e.g. eta0 + eta1);
- for every parameter reported as not determined, how much it varies across the fits (max / min, or the range
  for parameters that may be 0): target, it really varies (more than 10 %);
- the parameters flagged near a bound, and the time per identification.
With ``--intervals bootstrap`` each fit's intervals come from a parametric bootstrap of ``--replicates`` replicates,
and the same replicates are judged as each kind of bootstrap interval (basic, percentile, normal), each printed as
above, so that the kind is chosen by coverage on the same fits.
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from dea_cli.config import CASES, load_case
from dea_cli.identify import bootstrap
from dea_cli.identify.bootstrap import Replicates, bootstrap_intervals
from dea_cli.identify.compare import matched_values
from dea_cli.identify.intervals import _catalogue, uncertainty
from dea_cli.io.sources import experiments_from_run
from dea_cli.model import ModelParameters
from dea_cli.workflows.identify import identify_axis, identify_plans
from dea_cli.workflows.recording import record

TARGET_COVERAGE, VARIES = 0.85, 1.10


def truth_by_rank(true: ModelParameters, ident: ModelParameters, names: tuple[str, ...]) -> dict[str, float]:
    """The true values under the identified model's names, its units matched to the true ones by rank of tau."""
    t_units = sorted(zip(true.k, np.divide(true.eta, true.k)), key=lambda u: u[1])
    rank = np.argsort(np.argsort(np.divide(ident.eta, ident.k)))
    d = {s: getattr(true, s) for s in ("m", "eta0", "p", "q", "a", "b", "c")}
    for i, r in enumerate(rank):
        d[f"k{i + 1}"], d[f"tau{i + 1}"] = t_units[r]
    return {n: d[n] for n in (*names, "m")}


def one_seed(job: tuple[str, int, list[str], bool, bool]) -> list[dict]:
    """One identification per axis on the twin recorded with noise seed ``1000 + s``: what the report needs."""
    name, s, overrides, by_rank, fixed_starts = job
    bootstrap.VARIED_STARTS = not fixed_starts
    case = load_case(case=name, overrides=overrides)
    run = record(case, "identify", identify_plans(case), seed=1000 + s)
    exps = experiments_from_run(run, case)
    out = []
    for i, a in enumerate(case.axes):
        t0 = time.perf_counter()
        res = identify_axis(case, i, exps[a.name], seed=s)
        u = res.unc
        if u is None:
            continue
        true = a.model.parameters()
        truth = truth_by_rank(true, res.model, u.names) if by_rank else matched_values(res.model, true)
        fns = {c: f for c, _, f in _catalogue(res.space)}
        kinds = {"": u}
        if u.samples is not None and res.fit is not None:
            n = len(u.samples)  # the kept ones
            reps = Replicates(u.samples, np.ones(n), 0.0, u.seconds, n)
            linear = uncertainty(res.space, [r for r in res.records if r.role == "fit"], res.fit)
            kinds = {"linearized: ": linear}
            kinds |= {f"bootstrap {k}: ": bootstrap_intervals(res.space, res.fit, linear, reps, k) for k in KINDS}
        for label, uk in kinds.items():
            combos = [(c.name, bool(c.low95 <= fns[c.name](truth) <= c.high95)) for c in uk.combinations]
            out.append(
                {"key": label + case.axis_key(a), "u": uk, "truth": truth, "combos": combos,
                 "seconds": time.perf_counter() - t0, "floor_ratio": res.floor_ratio}
            )  # fmt: skip
    return out


KINDS = ("basic", "percentile", "normal", "hull")


def run_case(
    name: str, seeds: int, jobs: int, overrides: list[str], by_rank: bool = False, fixed_starts: bool = False
) -> list[bool]:
    covered: dict[str, list[bool]] = defaultdict(list)
    missed: dict[str, dict[str, int]] = defaultdict(lambda: defaultdict(int))
    combo_cov: dict[str, list[bool]] = defaultdict(list)
    values: dict[str, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    open_: dict[str, set[str]] = defaultdict(set)
    near: dict[str, set[str]] = defaultdict(set)
    seconds, ratios = [], []
    with ProcessPoolExecutor(jobs) as pool:
        per_seed = list(pool.map(one_seed, [(name, s, overrides, by_rank, fixed_starts) for s in range(seeds)]))
    for r in (r for rs in per_seed for r in rs):
        u, key, truth = r["u"], r["key"], r["truth"]
        seconds.append(r["seconds"])
        ratios.append(r["floor_ratio"])
        for j, n in enumerate(u.names):
            values[key][n].append(float(u.value[j]))
            if u.determined[j]:
                covered[key].append(bool(u.low95[j] <= truth[n] <= u.high95[j]))
                missed[key][n] += not covered[key][-1]
            else:
                open_[key].add(n)
            if u.near_bound[j]:
                near[key].add(n)
        for c, hit in r["combos"]:
            combo_cov[f"{key}: {c}"].append(hit)
    print(f"{name}: refined loss over the noise floor {min(ratios):.4g} .. {max(ratios):.4g} ")
    ok = []
    for key in covered:
        cov = np.mean(covered[key])
        ok.append(cov >= TARGET_COVERAGE)
        print(
            f"{key}: determined intervals contain the truth in {cov:.0%} of {len(covered[key])} "
            f"({'PASS' if cov >= TARGET_COVERAGE else 'FAIL'}, target {TARGET_COVERAGE:.0%}); "
            f"{np.mean(seconds):.1f} s per identification"
        )
        if missed[key]:
            print("    missed: " + ", ".join(f"{n} {c}x" for n, c in sorted(missed[key].items()) if c))
        for n in sorted(open_[key]):
            v = np.array(values[key][n])
            spread = v.max() / v.min() if v.min() > 0 else float("inf") if v.max() > 0 else 1.0
            flag = "varies" if spread > VARIES else "DOES NOT VARY (determined after all?)"
            ok.append(spread > VARIES)
            print(f"    not determined: {n:6s} {v.min():.4g} .. {v.max():.4g} across the fits (x{spread:.3g}: {flag})")
        for c, hits in sorted(combo_cov.items()):
            if c.startswith(key + ":"):
                what = c.split(": ", 1)[1]
                print(f"    combination {what}: contains the truth in {np.mean(hits):.0%} of {len(hits)}")
        if near[key]:
            print(f"    near a bound in some fits: {', '.join(sorted(near[key]))}")
    return ok


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--set", action="append", default=[], help="a config override for every case (repeatable)")
    ap.add_argument("--by-rank", action="store_true", help="match units by rank of tau (no merging)")
    ap.add_argument("--intervals", default="linearized", choices=("linearized", "bootstrap"))
    ap.add_argument("--replicates", type=int, default=20, help="bootstrap replicates per fit")
    ap.add_argument("--fixed-starts", action="store_true", help="bootstrap replicates refined from the fit's starts")
    args = ap.parse_args()
    sets = [*args.set, f"identify.intervals={args.intervals}", f"identify.bootstrap_replicates={args.replicates}"]
    ok = []
    for name in args.cases.split(","):
        ok += run_case(name, args.seeds, args.jobs, sets, args.by_rank, args.fixed_starts)
    print(f"{sum(ok)} of {len(ok)} checks hold")


if __name__ == "__main__":
    main()
