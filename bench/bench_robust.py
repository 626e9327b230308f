"""Do the controllers track an actuator that is not their model?

Run: python bench/bench_robust.py [--plants 20] [--cases planar,conical,mes,2dof] [--controllers all] [--jobs 2]
     python bench/bench_robust.py --profile paper --within 1.0   # the paper profile's actuators, perturbed

With ``--profile paper`` the plants are the case's `paper` profile (eq. (4) of Table I plus the effects under
``plant.paper``), each with p and c times U(0.8, 1.2), the sensor lag and the hysteresis stiffness times
log-U(0.5, 2) (seeded), and the packaged paper-profile actuator itself; the controllers stay on the stock model.
The feasibility check uses the plant's eq. (4) part only.

Per case, every controller is built on the case's stock (Table I) model and its observer, and tracks eq. (34) at the
Table IV / V frequencies on simulated plants that are not that model:
- ``--plants`` plants with every eq. (4) parameter multiplied by exp(0.2 N(0,1)) (all at once, seeded);
- p alone x0.8 and x1.2, c alone x0.8 and x1.2;
- a drifting actuator: the stock plant whose actuation force rises and whose stiffness p falls with use
  (``plant.lab.<axis>.drift``: gain +0.2, stiffness_gain -0.2, time constant 10 s, driven by the open loop's RMS
  voltage), tracked for 60 s per frequency from rest (drift level 0): the worst e_rms over its 10 s windows
  (a cycle at 0.1 Hz) against the paper's value (target: within it throughout for the adaptive variant), and the
  drift reached over the last window;
- the twin (the plant is the model), where no variant should be worse than the paper's law by more than 10%.
References are built as a lab builds them: from the actuator's own 0.1 Hz open-loop range (a short open-loop run on
the plant first), centred there, 80% of it, shrunk per frequency until the controller's model needs at most 90% of
the voltage limit; one the plant itself cannot follow within [0, U_max] (checked with its own inverse) is counted as
infeasible, not as a failure of the controllers. Printed per case and axis, the paper's law first: the fraction of
perturbed plants where e_rms at every frequency is at most half the paper's Table IV/V value (target: 90% for the
best variant), the worst e_rms, the worst steady offset (mean error over the last cycle, % of the reference span;
target below 0.2%), then the single-parameter, drifting and twin plants per frequency.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

import numpy as np
from scipy.signal import lfilter

from dea_cli.config import CASES, CaseConfig, load_case
from dea_cli.control.controllers import CONTROLLERS
from dea_cli.io.paper import paper_values
from dea_cli.model import required_voltage
from dea_cli.signals import excitation as signals
from dea_cli.signals.metrics import prediction_errors
from dea_cli.workflows.recording import SegmentPlan, record
from dea_cli.workflows.references import after_first_cycle, tracking_reference
from dea_cli.workflows.tune import _loop, perturbed_plants

SPREAD, HALF, OFFSET_PCT, TWIN_SLACK = 0.2, 0.5, 0.2, 1.10
DRIFTING, DRIFT_GAIN, DRIFT_TAU_S, DRIFT_RECORD_S, DRIFT_WINDOW_S = "drifting p -20%, c +20%", 0.2, 10.0, 60.0, 10.0


@dataclass
class Cell:
    """One controller at one frequency on one plant: e_rms and offset in % of the reference span (NaN: infeasible)."""

    e_rms: float
    offset: float
    drift: float = field(default=math.nan)  # drifting plant: the drift level reached over the last window


def paper_e_rms(case: CaseConfig, axis: int) -> list[float]:
    """Table IV / V e_rms of the EERLSMC for this axis (the paper's values, for comparison)."""
    key = case.axis_key(case.axes[axis])
    pv = paper_values()
    table = pv["table_V_2dof_errors"] if key.startswith("2dof") else pv["table_IV_tracking_errors"]
    return list(table[key]["eerlsmc"]["e_rms"])


def scenarios(stock: CaseConfig, plants: int, seed: int) -> list[tuple[str, CaseConfig]]:
    """(label, plant) for every plant of the benchmark: perturbed, one parameter off, drifting, the twin."""
    out = [(f"perturbed {j}", p) for j, p in enumerate(perturbed_plants(stock, plants + 1, SPREAD, seed, lag=False))]
    twin = out.pop(0)[1]
    for key in ("p", "c"):
        for factor in (0.8, 1.2):
            d = twin.model_dump(mode="json")
            for ax in d["axes"]:
                ax["model"][key] *= factor
            out.append((f"{key} x{factor:g}", CaseConfig.model_validate(d)))
    out.append((DRIFTING, drifting_plant(twin)))
    out.append(("twin", twin))
    return out


def paper_scenarios(stock: CaseConfig, plants: int, seed: int) -> list[tuple[str, CaseConfig]]:
    """(label, plant): ``plants`` paper-profile actuators with p, c x U(0.8, 1.2) and the sensor lag, the hysteresis
    stiffness x log-U(0.5, 2), then the packaged paper-profile actuator."""
    rng = np.random.default_rng(seed)
    out = []
    for j in range(plants + 1):
        d = stock.model_dump(mode="json")
        d["plant"].update(profile="paper", seed=int(stock.plant.seed) + j)
        if j < plants:
            f_p, f_c = rng.uniform(0.8, 1.2, 2)
            f_lag, f_hyst = np.exp(rng.uniform(math.log(0.5), math.log(2.0), 2))
            for ax in d["axes"]:
                ax["model"]["p"] *= float(f_p)
                ax["model"]["c"] *= float(f_c)
            for e in d["plant"]["paper"].values():
                e["sensor_lag_s"] = float(e.get("sensor_lag_s", 0.0)) * float(f_lag)
                if e.get("hysteresis"):
                    e["hysteresis"]["stiffness"] *= float(f_hyst)
        out.append((f"perturbed {j}" if j < plants else "paper profile", CaseConfig.model_validate(d)))
    return out


def drifting_plant(twin: CaseConfig) -> CaseConfig:
    """The twin whose c rises and p falls by DRIFT_GAIN at the drift level d = 1, which the open loop's RMS
    voltage (eq. (32) at B1, B2) drives it to when held."""
    si = twin.experiments.sinusoid
    u_d = math.sqrt(si.B1**2 + si.B2**2 / 2)
    drift = {"gain": DRIFT_GAIN, "stiffness_gain": -DRIFT_GAIN, "time_constant_s": DRIFT_TAU_S, "voltage_kv": u_d}
    d = twin.model_dump(mode="json")
    d["plant"].update(profile="lab", lab={a["name"]: {"drift": drift} for a in d["axes"]})
    return CaseConfig.model_validate(d)


def _fresh(plant: CaseConfig) -> CaseConfig:
    """The drifting actuator as measured before it drifted (its range is measured fresh, then it drifts)."""
    d = plant.model_dump(mode="json")
    d["plant"]["profile"] = "twin"
    return CaseConfig.model_validate(d)


def drift_level(plant: CaseConfig, axis: int, u: np.ndarray) -> np.ndarray:
    """The drift level d over a record of voltages (the plant's first-order law, from d = 0), for the report."""
    e = plant.plant.lab[plant.axes[axis].name].drift
    alpha = 1.0 - math.exp(-plant.rig.Ts / e.time_constant_s)
    return lfilter([alpha], [1.0, alpha - 1.0], (u / e.voltage_kv) ** 2)


def open_loop_range(plant: CaseConfig, axis: int) -> tuple[float, float]:
    """The plant's own 0.1 Hz open-loop range (eq. (32) at B1, B2), after the first cycle, as a lab measures it."""
    si, Ts = plant.experiments.sinusoid, plant.rig.Ts
    t = signals.sample_times(20.0, Ts)
    u = np.zeros((len(t), len(plant.axes)))
    u[:, axis] = signals.sinusoid_voltage(t, si.B1, si.B2, 0.1)
    run = record(plant, "open_loop", [SegmentPlan("open_0.1Hz", u)], seed=1)
    x = run.segments[0]["x"][after_first_cycle(len(t), 0.1, Ts), axis]
    return float(x.min()), float(x.max())


def run_plant(job: tuple[str, str, CaseConfig, Sequence[str]]) -> dict[tuple[int, str], list[Cell]]:
    """Every controller on one plant: per (axis, controller) one Cell per frequency."""
    case_name, label, plant, controllers = job
    stock = load_case(case=case_name)
    freqs = stock.control.frequencies_hz
    out: dict[tuple[int, str], list[Cell]] = {}
    for i in range(len(plant.axes)):
        rng_m = open_loop_range(_fresh(plant) if label == DRIFTING else plant, i)
        for f in freqs:
            duration = DRIFT_RECORD_S if label == DRIFTING else max(2.0 / f, 3.0)
            try:
                ref, C1, _, _ = tracking_reference(stock, i, f, duration, rng_m)
            except Exception:  # no reference within the model's voltage limit at all
                ref = None
            feasible = ref is not None and _feasible(plant, i, ref, f)
            for name in controllers:
                if not feasible:
                    out.setdefault((i, name), []).append(Cell(math.nan, math.nan))
                    continue
                r = _loop(plant, stock, name, ref)
                keep = after_first_cycle(len(ref.x), f, stock.rig.Ts)
                if r.completed < len(ref.x):  # a safety stop (the stroke left the sensor's range)
                    out.setdefault((i, name), []).append(Cell(math.inf, math.inf))
                    continue
                if label == DRIFTING:
                    out.setdefault((i, name), []).append(_drift_cell(plant, i, ref.x[:, i], r, f, C1))
                    continue
                xr, x = ref.x[keep, i], r.x[keep, i]
                _, e_rms = prediction_errors(xr, x)
                last = slice(len(ref.x) - int(round(1 / (f * stock.rig.Ts))), len(ref.x))
                offset = 100 * float(np.mean(r.x[last, i] - ref.x[last, i])) / (2 * C1)
                out.setdefault((i, name), []).append(Cell(e_rms, offset))
    return out


def _drift_cell(plant: CaseConfig, axis: int, xr: np.ndarray, r: object, f: float, C1: float) -> Cell:
    """The worst window of a drifting record after the first (e_rms, offset), and the drift level of the last."""
    Ts = plant.rig.Ts
    n = int(round(max(DRIFT_WINDOW_S, 1.0 / f) / Ts))
    x = r.x[:, axis]  # type: ignore[attr-defined]
    worst = Cell(0.0, 0.0)
    for start in range(n, len(xr) - n + 1, n):
        w = slice(start, start + n)
        worst.e_rms = max(worst.e_rms, prediction_errors(xr[w], x[w])[1])
        worst.offset = max(worst.offset, abs(100 * float(np.mean(x[w] - xr[w])) / (2 * C1)))
    worst.drift = float(np.mean(drift_level(plant, axis, r.u[:, axis])[-n:]))  # type: ignore[attr-defined]
    return worst


def _feasible(plant: CaseConfig, axis: int, ref: object, f: float) -> bool:
    """Whether the plant itself can follow the reference within [0, U_max] (its own inverse, after the first cycle)."""
    a, Ts = plant.axes[axis], plant.rig.Ts
    x, v, acc = ref.x[:, axis], ref.v[:, axis], ref.a[:, axis]  # type: ignore[attr-defined]
    u2 = required_voltage(a.model.parameters(), x, v, acc, Ts)[after_first_cycle(len(x), f, Ts)]
    return bool(u2.min() >= 0 and u2.max() <= a.voltage_limit_kv**2)


def report(
    case_name: str, labels: list[str], results: list[dict], controllers: Sequence[str], within: float = HALF
) -> list[bool]:
    stock = load_case(case=case_name)
    freqs = stock.control.frequencies_hz
    ok = []
    for i, a in enumerate(stock.axes):
        half = [within * e for e in paper_e_rms(stock, i)]
        key = stock.axis_key(a)
        print(f"\n{key}: e_rms (%) on plants that are not the model; {within:g}x the paper's: {half}")
        perturbed = [r for lab, r in zip(labels, results) if lab.startswith("perturbed")]
        best = 0.0
        for name in controllers:
            cells = [r[(i, name)] for r in perturbed]
            feas = [c for c in cells if all(math.isfinite(x.e_rms) or math.isinf(x.e_rms) for x in c)]
            ins = [all(x.e_rms <= h for x, h in zip(c, half)) for c in feas]
            worst = max((x.e_rms for c in feas for x in c), default=math.nan)
            offset = max((abs(x.offset) for c in feas for x in c), default=math.nan)
            infeasible = len(cells) - len(feas)
            frac = float(np.mean(ins)) if ins else math.nan
            best = max(best, frac if math.isfinite(frac) else 0.0)
            print(
                f"  {name:14s} within {within:g}x the paper on {sum(ins)}/{len(feas)} perturbed plants ({frac:.0%})"
                f"{f', {infeasible} infeasible' if infeasible else ''}; worst e_rms {worst:.3g}%, "
                f"worst |offset| {offset:.3g}% of the span"
            )
        ok.append(best >= 0.9)
        print(f"  best variant: {best:.0%} of the perturbed plants ({'PASS' if best >= 0.9 else 'FAIL'}, target 90%)")
        for lab, r in zip(labels, results):
            if lab.startswith("perturbed"):
                continue
            print(f"  {lab}:")
            base = r[(i, controllers[0])]
            for name in controllers:
                cells = r[(i, name)]
                row = " ".join(f"{f:g} Hz {c.e_rms:6.3g}" for f, c in zip(freqs, cells))
                flag = ""
                if lab == "twin" and name != controllers[0]:
                    worse = [c.e_rms > TWIN_SLACK * b.e_rms for c, b in zip(cells, base)]
                    flag = "  (worse than the paper's law by > 10%)" if any(worse) else ""
                elif lab == DRIFTING:
                    full = paper_e_rms(stock, i)
                    flag = "  (within the paper throughout)" if all(c.e_rms <= e for c, e in zip(cells, full)) else ""
                    d = [c.drift for c in cells if math.isfinite(c.drift)]
                    flag += (
                        f"  drift reached: c x{1 + DRIFT_GAIN * min(d):.3f}-{1 + DRIFT_GAIN * max(d):.3f}, p x"
                        f"{1 - DRIFT_GAIN * min(d):.3f}-{1 - DRIFT_GAIN * max(d):.3f}"
                        if d
                        else ""
                    )
                elif lab != "twin":
                    flag = f"  (within {within:g}x the paper)" if all(c.e_rms <= h for c, h in zip(cells, half)) else ""
                print(f"    {name:14s} {row}{flag}")
    return ok


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--plants", type=int, default=20)
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--controllers", default="all", help="comma-separated, or all (the registry, the paper's first)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--profile", choices=("twin", "paper"), default="twin", help="paper: perturbed paper plants")
    ap.add_argument("--within", type=float, default=HALF, help="target: e_rms at most this times the paper's")
    args = ap.parse_args()
    names = list(CONTROLLERS.names()) if args.controllers == "all" else args.controllers.split(",")
    names = ["eerlsmc", *[n for n in names if n != "eerlsmc"]]
    ok = []
    for case_name in args.cases.split(","):
        stock = load_case(case=case_name)
        make = paper_scenarios if args.profile == "paper" else scenarios
        sc = make(stock, args.plants, args.seed)
        jobs = [(case_name, lab, plant, names) for lab, plant in sc]
        with ProcessPoolExecutor(args.jobs) as pool:
            results = list(pool.map(run_plant, jobs))
        ok += report(case_name, [lab for lab, _ in sc], results, names, args.within)
    print(f"\n{sum(ok)} of {len(ok)} axes reach the target")


if __name__ == "__main__":
    main()
