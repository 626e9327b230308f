"""Control benchmark: cost of one controller + observer step, closed-loop speed against real time, and the
Tables IV / V runs of every case beside the paper's values and the targets.

Run: python bench/bench_control.py [--cases planar,conical,mes,2dof] [--profile twin|lab] [--tune TRIALS]
     python bench/bench_control.py --profile lab --framework 300 --tune 60   # the framework as a user runs it
"""

from __future__ import annotations

import argparse
import time

from dea_cli.config import load_case
from dea_cli.control.controllers import ControlInput
from dea_cli.control.observer import RheologicalObserver, make_velocity
from dea_cli.io.paper import paper_tracking
from dea_cli.workflows.control import result_controller, run_control
from dea_cli.workflows.controllers import make_controller


def step_cost() -> None:
    case = load_case(case="conical")
    mp = case.axes[0].model.parameters()
    ctl = make_controller(case, 0, "eerlsmc")
    obs = RheologicalObserver(mp, case.rig.Ts, make_velocity("alpha_beta", case.rig.Ts))
    obs.reset(0.0)
    n = 20000
    t0 = time.perf_counter()
    for _ in range(n):
        obs.make_step(1e-3)
        ctl.make_step(ControlInput(obs.x, obs.v, obs.viscoelastic_force, 1.1e-3))
    us = (time.perf_counter() - t0) / n * 1e6
    print(f"one EERLSMC + observer step from Python: {us:.1f} us (target <= 20 us)")


def loop_speed() -> None:
    """The compiled closed loop (tuning, benchmarks) against real time and against the HAL loop."""
    import numpy as np

    from dea_cli import signals
    from dea_cli.backends import open_rig
    from dea_cli.backends.sim import SimRig
    from dea_cli.control.loop import run_closed_loop
    from dea_cli.signals.reference import Reference
    from dea_cli.sim.fastloop import fast_closed_loop
    from dea_cli.workflows.references import reference_amplitude

    case = load_case(case="2dof")
    c, Ts = case.control, case.rig.Ts
    assert c is not None
    C1, C2, _ = reference_amplitude(case, 0, 1.0)
    t = signals.sample_times(20.0, Ts)
    xr = np.full((len(t), 2), c.hold_m)
    xr[:, 0] = signals.sinusoid_reference(t, C1, C2, 1.0)
    ref = Reference.from_samples(xr, Ts)

    def parts() -> tuple[list, list]:  # type: ignore[type-arg]
        return (
            [make_controller(case, i, "eerlsmc") for i in range(2)],
            [RheologicalObserver(a.model.parameters(), Ts, make_velocity(c.velocity, Ts)) for a in case.axes],
        )

    fast_closed_loop(SimRig(case), *parts(), ref)  # compile
    t0 = time.perf_counter()
    fast_closed_loop(SimRig(case), *parts(), ref)
    t_fast = time.perf_counter() - t0
    with open_rig(case) as rig:  # in memory: no run file in the way
        t0 = time.perf_counter()
        run_closed_loop(rig, *parts(), ref)
        t_hal = time.perf_counter() - t0
    print(
        f"2-DOF EERLSMC closed loop, 20 s: compiled {t_fast * 1e3:.1f} ms = {20 / t_fast:.0f}x real time "
        f"(target >= 1000x); through the HAL {t_hal:.2f} s = {20 / t_hal:.0f}x; ratio {t_hal / t_fast:.0f}x"
    )


def tables(cases: list[str], profile: str, tune: int, framework: int) -> None:
    """Tables IV / V per case. ``framework``: identify on the rig first (that many trials per axis) and build the
    controllers on the identified model; ``tune``: tune the gains first (on the identified model if any)."""
    from dea_cli.workflows.identify import run_identify
    from dea_cli.workflows.tune import tune_case

    ok = True
    for name in cases:
        case = load_case(case=name, overrides=[f"plant.profile={profile}"])
        t0 = time.perf_counter()
        mc = run_identify(case, trials=framework).identified if framework else case
        if framework:
            print(f"\n{name} ({profile}): identified in {time.perf_counter() - t0:.1f} s, {framework} trials per axis")
        if tune:
            t0 = time.perf_counter()
            mc, results = tune_case(mc, trials=tune)
            for r in results:
                print(
                    f"{name} axis {r.axis}: tuned {r.gains} (Table III {r.table_iii}); objective "
                    f"{r.objective_table_iii:.3g} -> {r.objective:.3g} in {time.perf_counter() - t0:.0f} s"
                )
        t0 = time.perf_counter()
        rows = run_control(case, model=mc).rows
        wall = time.perf_counter() - t0
        c = case.control
        assert c is not None
        simulated = sum(max(c.cycles / r.frequency_hz, c.min_duration_s, 2.0 / r.frequency_hz) for r in rows)
        print(
            f"\n{name} ({profile}{', identified model' if framework else ''}): closed and open loop simulated "
            f"{simulated:.0f} s in {wall:.1f} s ({simulated / wall:.0f}x real time through the HAL)"
        )
        print(
            f"{'axis':4} {'f':>5} {'ctl':>17} {'e_m':>7} {'e_rms':>7} {'paper':>7} {'C_m um':>7} {'paper':>6}  target"
        )
        by = {(r.axis, r.frequency_hz, r.controller): r for r in rows}
        for r in rows:
            ref = paper_tracking(r.key).get(r.frequency_hz, {})
            col = "open_loop" if r.controller == "open loop" else "eerlsmc"
            verdict = ""
            if r.controller.startswith("eerlsmc"):
                p = ref.get("eerlsmc_e_rms", float("nan"))
                # twin: <= paper, <= paper / 5 up to 1 Hz, C halved; framework (identified model): <= paper
                good = r.e_rms <= p and (framework or r.frequency_hz > 1.0 or r.e_rms <= p / 5)
                if r.c_m == r.c_m:
                    ol = by[(r.axis, r.frequency_hz, "open loop")]
                    good = good and r.c_m < ol.c_m / 2 and r.c_rms < ol.c_rms / 2
                verdict = "PASS" if good else "FAIL"
                ok = ok and (good or r.controller != result_controller(rows))
            cm = f"{r.c_m * 1e6:7.1f}" if r.c_m == r.c_m else f"{'-':>7}"
            pcm = ref.get(f"{col}_C_m", float("nan")) * 1e6
            print(
                f"{r.axis:4} {r.frequency_hz:5g} {r.controller:>17} {r.e_m:7.2f} {r.e_rms:7.2f} "
                f"{ref.get(f'{col}_e_rms', float('nan')):7.2f} {cm} {pcm:6.0f}  {verdict}"
            )
    print(
        "\ntargets of the selected gain set (twin: e_rms <= paper, <= paper/5 up to 1 Hz, C_m and C_rms halved; "
        "framework: e_rms <= paper):",
        "all PASS" if ok else "some FAIL",
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", default="planar,conical,mes,2dof")
    ap.add_argument("--profile", default="twin", choices=["twin", "lab"])
    ap.add_argument("--tune", type=int, default=0, help="tune the gains first, with this many trials per axis")
    ap.add_argument(
        "--framework", type=int, default=0, help="identify first (this many trials per axis); control on that model"
    )
    a = ap.parse_args()
    step_cost()
    loop_speed()
    tables(a.cases.split(","), a.profile, a.tune, a.framework)


if __name__ == "__main__":
    main()
