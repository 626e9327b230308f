"""The exported C controller's step cost, against the Python controller's in this process.

Run: python bench/bench_export_c.py [--case conical] [--steps 2000000]
For each exportable controller: the C step compiled with the system compiler (-O2 -std=c99), timed over ``--steps``
steps of a 1 Hz reference with a measured x near it (clock_gettime, CLOCK_MONOTONIC), in ns per step; beside it the
Python observer + controller step (``make_step`` of both) on the same inputs, and the ratio.
"""

from __future__ import annotations

import argparse
import math
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

from dea_cli.config import CaseConfig, load_case
from dea_cli.control.controllers import ControlInput
from dea_cli.interop.c_export import EXPORTABLE, controller_sources
from dea_cli.workflows.controllers import make_controller, make_observers

TIMER = r"""
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "dea_controller.h"
int main(int argc, char **argv) {
    long n, k;
    if (argc < 5) return 2;
    n = atol(argv[1]);
    double ts = atof(argv[2]), c = atof(argv[3]), h = atof(argv[4]), acc = 0.0, w = 2 * 3.141592653589793;
    struct timespec t0, t1;
    dea_ctl_state s;
    dea_ctl_init(&s, 0);
    dea_ctl_reset(&s, c);
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (k = 0; k < n; k++) {
        double t = k * ts, xr = c + h * sin(w * t);
        acc += dea_ctl_step(&s, xr + 1e-6 * cos(3 * w * t), xr, h * w * cos(w * t), -h * w * w * sin(w * t));
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    printf("%.3f %g\n", ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / n, acc);
    return 0;
}
"""


def bench_case(case_name: str, controller: str) -> CaseConfig:
    """The case; for a controller that compensates hysteresis, with the hysteresis term of the `paper` profile's
    actuator as its axes' identified term (what such a controller is built from)."""
    case = load_case(case=case_name)
    if "hyst" not in controller:
        return case
    terms = [case.plant.paper[a.name].hysteresis for a in case.axes]
    sets = [
        f"axes.{i}.beyond_eq4={{hysteresis: {{stiffness: {h.stiffness}, yield_m: {h.yield_m}}}}}"
        for i, h in enumerate(terms)
        if h
    ]
    return load_case(case=case_name, overrides=sets)


def c_step_ns(case_name: str, controller: str, steps: int, where: Path) -> float:
    case = bench_case(case_name, controller)
    for name, text in controller_sources(case, controller).items():
        (where / name).write_text(text)
    (where / "timer.c").write_text(TIMER)
    cc = shutil.which("cc") or "gcc"
    flags = ["-O2", "-std=c99", "-Wall", "-Wextra", "-Werror"]
    subprocess.run([cc, *flags, "timer.c", "dea_controller.c", "-lm", "-o", "timer"], cwd=where, check=True)
    c, h = _centre_half(case_name)
    out = subprocess.run([str(where / "timer"), str(steps), str(case.rig.Ts), str(c), str(h)], capture_output=True,
                         text=True, check=True)  # fmt: skip
    return float(out.stdout.split()[0])


def _centre_half(case_name: str) -> tuple[float, float]:
    from dea_cli.workflows.references import reference_amplitude

    C1, C2, _ = reference_amplitude(load_case(case=case_name), 0, 1.0)
    return C2, C1


def python_step_ns(case_name: str, controller: str, steps: int) -> float:
    case = bench_case(case_name, controller)
    ctl, obs = make_controller(case, 0, controller), make_observers(case)[0]
    c, h = _centre_half(case_name)
    w, ts = 2 * math.pi, case.rig.Ts
    obs.reset(c)
    t0 = time.perf_counter()
    for k in range(steps):
        t = k * ts
        xr = c + h * math.sin(w * t)
        obs.make_step(xr + 1e-6 * math.cos(3 * w * t))
        v_r, a_r = h * w * math.cos(w * t), -h * w * w * math.sin(w * t)
        ctl.make_step(ControlInput(obs.x, obs.v, obs.viscoelastic_force, xr, v_r, a_r))
    return (time.perf_counter() - t0) / steps * 1e9


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--case", default="conical")
    ap.add_argument("--steps", type=int, default=2_000_000)
    args = ap.parse_args()
    print(f"{args.case}: one controller step (observer + control law + clamp), ns")
    with tempfile.TemporaryDirectory() as d:
        for name in EXPORTABLE:
            c_ns = c_step_ns(args.case, name, args.steps, Path(d))
            py_ns = python_step_ns(args.case, name, 20_000)
            print(f"  {name:17s} C {c_ns:8.1f} ns   Python {py_ns / 1e3:8.1f} us   ({py_ns / c_ns:.0f}x)")


if __name__ == "__main__":
    main()
