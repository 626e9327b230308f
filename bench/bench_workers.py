"""Several `dea identify` workers on one PostgreSQL study: the speed-up of 2 workers against 1.

Run: python bench/bench_workers.py [--case conical] [--trials 600]
Starts a throwaway PostgreSQL 15 cluster on 127.0.0.1 (tests/pgcluster.py), records the case's identification
data once, then times `dea identify --data ... --storage ... --trials N` (the study's N complete trials) run by
one worker and by two at once on a fresh study each; twice: with numba's default threads per worker and with
one thread each (NUMBA_NUM_THREADS=1: on 2 cores, one worker per core). Prints the wall times, the speed-up and
the best search loss each study reached. Every worker also refines; the times include that and the imports.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import optuna

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
from pgcluster import throwaway_cluster, why_not  # noqa: E402

from dea_cli.config import load_case  # noqa: E402
from dea_cli.identify.study.refined import REFINED_ATTR  # noqa: E402
from dea_cli.identify.study.storage import open_storage  # noqa: E402
from dea_cli.workflows.identify import identify_plans  # noqa: E402
from dea_cli.workflows.recording import record  # noqa: E402

DEA = str(Path(sys.executable).with_name("dea"))


def workers(n: int, data: Path, url: str, study: str, trials: int, case: str, out: Path, env: dict[str, str]) -> float:
    args = ["identify", "--case", case, "--data", str(data), "--storage", url, "--study-name", study]
    args += ["--trials", str(trials), "--no-plot"]
    t = time.perf_counter()
    procs = [
        subprocess.Popen([DEA, *args, "--sampler-seed", str(k), "--out", str(out / f"{study}-{k}")], env=env,
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        for k in range(n)
    ]  # fmt: skip
    for p in procs:
        _, err = p.communicate(timeout=1800)
        if p.returncode != 0:
            raise SystemExit(f"a worker failed: {err[-2000:]}")
    return time.perf_counter() - t


def best_search_loss(url: str, study: str) -> float:
    s = optuna.load_study(study_name=study, storage=open_storage(url))
    done = s.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))
    return min(t.value for t in done if not t.user_attrs.get(REFINED_ATTR))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--case", default="conical")
    ap.add_argument("--trials", type=int, default=600)
    args = ap.parse_args()
    if why_not():
        raise SystemExit(f"cannot start PostgreSQL here: {why_not()}")
    case = load_case(case=args.case)
    with tempfile.TemporaryDirectory() as d, throwaway_cluster() as url:
        out = Path(d)
        data = record(case, "identify", identify_plans(case), path=out / "data.h5").path
        for label, extra in (("default threads", {}), ("one thread per worker", {"NUMBA_NUM_THREADS": "1"})):
            env = {**os.environ, **extra}
            tag = "t1" if extra else "td"
            one = workers(1, data, url, f"one-{tag}", args.trials, args.case, out, env)
            two = workers(2, data, url, f"two-{tag}", args.trials, args.case, out, env)
            print(
                f"{args.case}, {args.trials} trials, {label}: 1 worker {one:.1f} s, 2 workers {two:.1f} s, "
                f"speed-up {one / two:.2f}x; best search loss {best_search_loss(url, f'one-{tag}'):.4g} (1) vs "
                f"{best_search_loss(url, f'two-{tag}'):.4g} (2)",
                flush=True,
            )


if __name__ == "__main__":
    main()
