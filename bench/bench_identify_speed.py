"""Where `dea identify` spends its time (target: `dea identify configs/conical.yaml` under 8 s end to end on
2 cores, with the same or better held-out error).

Run: python bench/bench_identify_speed.py [--case conical] [--repeats 3]
Prints, in one process and on the same records:
- the stages now (recording in buffered blocks, search stopped at its plateau, coarse-to-fine refinement racing its
  starts, intervals) beside the baseline of before (one rig call per sample, every trial, both starts refined on
  every sample until the loss stops changing by 1e-10), with the held-out e_rms of each and the ratios;
- the wall time of the command itself (`dea identify CONFIG`, a fresh process with its imports and figures),
  the median of ``--repeats`` runs.
"""

from __future__ import annotations

import argparse
import contextlib
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from dea_cli.backends.sim import SimRig
from dea_cli.config import load_case
from dea_cli.identify.fitting import Record, predictions, refine
from dea_cli.identify.search import SearchOptions, identify_records
from dea_cli.io.sources import experiments_from_run
from dea_cli.rig.base import Rig
from dea_cli.signals.metrics import prediction_errors
from dea_cli.workflows.identify import identify_plans, parameter_space
from dea_cli.workflows.recording import record

ROOT = Path(__file__).resolve().parent.parent
TARGET_S = 8.0


@contextlib.contextmanager
def per_sample_rig() -> Iterator[None]:
    """The sim backend without its buffered block: one Python make_step per sample, as before the buffered block."""
    block = SimRig.play_block
    SimRig.play_block = Rig.play_block  # type: ignore[method-assign]
    try:
        yield
    finally:
        SimRig.play_block = block  # type: ignore[method-assign]


def held_out(space, records: list[Record], values: np.ndarray) -> list[float]:  # type: ignore[no-untyped-def]
    val = [r for r in records if r.role != "fit"]
    return [prediction_errors(r.x, p[0])[1] for r, p in zip(val, predictions(space, val, values[None]))]


def timed(fn):  # type: ignore[no-untyped-def]
    t = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t


def in_process(case_name: str) -> None:
    case = load_case(case=case_name)
    plans = identify_plans(case)
    record(case, "identify", plans[:1])  # compiled kernels loaded once, for both
    with per_sample_rig():
        _, rec_before = timed(lambda: record(case, "identify", plans))
    run, rec_now = timed(lambda: record(case, "identify", plans))
    exps = experiments_from_run(run, case)
    ident = case.identify
    rows = []
    for i, a in enumerate(case.axes):
        space, recs = parameter_space(case, i), exps[a.name]
        fit_exps = [r for r in recs if r.role == "fit"]
        common = {"trials": ident.trials, "batch": ident.batch, "seed": ident.seed + i}
        # before: every trial, then both starts refined on every sample to 1e-10
        base = identify_records(space, recs, SearchOptions(**common, refine_starts=0))
        t = time.perf_counter()
        fits = [refine(space, fit_exps, s, ident.refine_max_nfev) for s in base.trial_params[: ident.refine_starts]]
        best = min(fits, key=lambda f: f.loss)
        before = {"search": base.stage_seconds["search"], "refinement": time.perf_counter() - t}
        before_err = held_out(space, recs, best.free_values)
        opts = SearchOptions(
            **common,
            patience=ident.patience,
            refine_starts=ident.refine_starts,
            refine_max_nfev=ident.refine_max_nfev,
        )
        now = identify_records(space, recs, opts)
        now_err = held_out(space, recs, now.free_values)
        rows.append((a.name, before, now.stage_seconds, best, now, before_err, now_err, len(base.trial_losses)))
    samples = sum(len(r.u) for r in exps[case.axes[0].name])
    print(f"{case_name}: in one process, on the same records ({samples} samples)")
    print(f"  {'stage':<12} {'before (s)':>11} {'now (s)':>9} {'ratio':>7}")
    print(f"  {'recording':<12} {rec_before:>11.2f} {rec_now:>9.2f} {rec_before / rec_now:>7.1f}")
    for axis, before, now_s, best, now, be, ne, trials in rows:
        for k in ("search", "refinement"):
            print(f"  {k + ' ' + axis:<12} {before[k]:>11.2f} {now_s[k]:>9.2f} {before[k] / max(now_s[k], 1e-9):>7.1f}")
        print(f"  {'intervals':<12} {'':>11} {now_s['intervals']:>9.2f}")
        print(
            f"  axis {axis}: trials {trials} -> {len(now.trial_losses)}; refined loss {best.loss:.4g} -> "
            f"{now.fit.loss if now.fit else float('nan'):.4g} ({best.nfev} -> {now.fit.nfev if now.fit else 0} "
            "evaluations)"
        )
        print(
            "  held-out e_rms (%), before -> now: "
            + ", ".join(f"{r.name.split('/')[-1]} {b:.3f} -> {n:.3f}" for r, b, n in zip(
                [r for r in exps[axis] if r.role != "fit"], be, ne))
        )  # fmt: skip
        total_b = rec_before + before["search"] + before["refinement"]
        total_n = rec_now + sum(now_s.values())
        print(f"  recording + identification: {total_b:.2f} s -> {total_n:.2f} s ({total_b / total_n:.1f}x)")


DEA = shutil.which("dea") or str(Path(sys.executable).with_name("dea"))
"""The console script: on the PATH, or beside this interpreter (a venv not activated)."""


def end_to_end(case_name: str, repeats: int) -> None:
    config = ROOT / "configs" / f"{case_name}.yaml"
    times = []
    with tempfile.TemporaryDirectory() as out:
        for _ in range(repeats):
            t = time.perf_counter()
            subprocess.run([DEA, "identify", str(config), "--out", out], check=True, capture_output=True)
            times.append(time.perf_counter() - t)
    med = statistics.median(times)
    verdict = "PASS" if med < TARGET_S else "FAIL"
    print(
        f"dea identify configs/{case_name}.yaml, end to end (fresh process, imports, recording, identification, run "
        f"file, figures): median {med:.2f} s of {', '.join(f'{t:.2f}' for t in times)}; target < {TARGET_S:g} s: "
        f"{verdict}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--case", default="conical")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    in_process(args.case)
    end_to_end(args.case, args.repeats)
    sys.stdout.flush()


if __name__ == "__main__":
    main()
