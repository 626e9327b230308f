"""Do the identified terms beyond eq. (4) serve the tuning ensembles?

Run: python bench/bench_tune_beyond.py [--cases conical,planar] [--trials 40] [--ensemble 6] [--seeds 0,1]

On the `lab` profile (an actuator with a second mode, cubic stiffening, extra units and sensor lag that eq. (4)
lacks), per case:
1. the identification plan recorded on the lab plant and identified once with a second mode and cubic stiffening
   beside eq. (4)'s units (`identify.bounds.second_mode`, `identify.bounds.cubic`: a fixed structure);
2. the EERLSMC gains tuned (`tune_case`, as `dea control --model RUN --tune` does) on ensembles around that
   identified model, once with its terms beyond eq. (4) (`axes[].beyond_eq4`, which `--write-config` and `--model`
   now carry into every ensemble plant) and once with eq. (4) alone (as before), for each tuning seed;
3. each gain set tracking eq. (34) at the control frequencies on the lab plant itself, the controller and observer
   built on the identified eq. (4) model either way, beside Table III's gains.
Prints e_rms (%) per frequency and their mean per gain set, and the ratio of the means (richer / eq. (4) alone).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from dea_cli.config import CaseConfig, load_case
from dea_cli.io.sources import experiments_from_run
from dea_cli.workflows.control import run_control
from dea_cli.workflows.identify import identified_case, identify_axis, identify_plans
from dea_cli.workflows.recording import record
from dea_cli.workflows.tune import tune_case

TERMS = [
    "identify.bounds.second_mode={frequency_hz: [1, 50], damping_ratio: [0.005, 0.5], mass_ratio: [0.01, 1]}",
    "identify.bounds.cubic=[0, 1e9]",
]


def identified(case: CaseConfig, seed: int) -> CaseConfig:
    """The lab plant's records identified with the terms beyond eq. (4); the config with the identified models."""
    run = record(case, "identify", identify_plans(case), seed=seed)
    exps = experiments_from_run(run, case)
    results = [identify_axis(case, i, exps[a.name], seed=seed) for i, a in enumerate(case.axes)]
    for r in results:
        extra = f"cubic {r.model.cubic:.3g} N/m^3" + (", a second mode" if r.model.second_mode else "")
        print(f"  axis {r.axis}: held-out e_rms {held_out(r):.3f}%, {extra}")
    return identified_case(case, results)


def held_out(res) -> float:  # type: ignore[no-untyped-def]
    return float(np.mean([e["e_rms"] for e in res.errors if e["role"] != "fit"]))


def without_terms(case: CaseConfig) -> CaseConfig:
    data = case.model_dump(mode="json")
    for a in data["axes"]:
        a["beyond_eq4"] = None
    return CaseConfig.model_validate(data)


def tracking(plant: CaseConfig, model: CaseConfig, controller: str) -> dict[float, float]:
    """e_rms (%) per frequency (mean over the axes) of ``controller`` built on ``model``, on ``plant``."""
    rows = run_control(plant, controllers=[controller], model=model).rows
    out: dict[float, list[float]] = {}
    for r in rows:
        if r.controller == controller:
            out.setdefault(r.frequency_hz, []).append(r.e_rms)
    return {f: float(np.mean(v)) for f, v in out.items()}


def bench_case(name: str, trials: int, ensemble: int, seeds: list[int]) -> float:
    plant = load_case(case=name, overrides=["plant.profile=lab", *TERMS])
    t0 = time.perf_counter()
    rich = identified(plant, seed=1)
    print(f"  identified in {time.perf_counter() - t0:.0f} s")
    plain = without_terms(rich)
    table_iii = tracking(plant, plain, "eerlsmc:table_iii")
    rows = {"Table III": table_iii}
    for seed in seeds:
        for label, model in (("eq. (4) alone", plain), ("with beyond_eq4", rich)):
            t0 = time.perf_counter()
            tuned, res = tune_case(model, trials=trials, ensemble=ensemble, seed=seed)
            objective = np.mean([r.objective for r in res])
            rows[f"{label}, seed {seed}"] = tracking(plant, without_terms(tuned), "eerlsmc:retuned")
            kept = " (no trial beat the starting gains)" * all(r.from_start for r in res)
            took = time.perf_counter() - t0
            print(f"  tuned on {label} (seed {seed}): objective {objective:.3f}{kept}, {took:.0f} s")
    freqs = sorted(table_iii)
    print(f"  {'gains':<28}" + "".join(f"{f:>9g} Hz" for f in freqs) + "      mean")
    for label, e in rows.items():
        print(f"  {label:<28}" + "".join(f"{e[f]:>12.3f}" for f in freqs) + f"{np.mean(list(e.values())):>10.3f}")

    def mean_of(label: str) -> float:
        return float(np.mean([np.mean(list(e.values())) for k, e in rows.items() if k.startswith(label)]))

    ratio = mean_of("with beyond_eq4") / mean_of("eq. (4) alone")
    print(f"  mean e_rms on the lab plant, tuned with the terms / without: {ratio:.3f}")
    return ratio


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="conical,planar")
    ap.add_argument("--trials", type=int, default=40)
    ap.add_argument("--ensemble", type=int, default=6)
    ap.add_argument("--seeds", default="0,1")
    a = ap.parse_args()
    seeds = [int(s) for s in a.seeds.split(",")]
    for name in a.cases.split(","):
        print(f"{name} (lab profile):")
        bench_case(name, a.trials, a.ensemble, seeds)


if __name__ == "__main__":
    main()
