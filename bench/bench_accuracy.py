"""Accuracy of both integrators (model ETDRK4, plant RK4) against solve_ivp(Radau, rtol 1e-9), all five axes.

Run: python bench/bench_accuracy.py   (prints max |x - x_ref| / stroke; target < 1e-4)
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from dea_cli import signals
from dea_cli.config import load_case
from dea_cli.model import rhs
from dea_cli.model.integration import simulate_states
from dea_cli.sim.plant import PlantArrays, simulate_plant, substeps_for

TS = 1e-3
AXES = [("planar", 0), ("conical", 0), ("mes", 0), ("2dof", 0), ("2dof", 1)]


def main() -> None:
    worst = 0.0
    print(
        f"{'axis':8} {'f (Hz)':>7} {'record (s)':>10} {'stroke (mm)':>12} {'ETDRK4 err/stroke':>18} "
        f"{'RK4 err/stroke':>15} RK4 substeps"
    )
    for case, i in AXES:
        c = load_case(case=case)
        mp = c.axes[i].model.parameters()
        plant = PlantArrays.from_models([mp])
        si = c.experiments.sinusoid
        for f in (0.1, 0.5, 1.0, 2.0, 5.0, 10.0):
            dur = min(max(1.0 / f, 1.0), 5.0)
            u = signals.sinusoid_voltage(signals.sample_times(dur, TS), si.B1, si.B2, f)
            x_model = simulate_states(mp, u, TS)[:, 0]
            x_plant = simulate_plant(plant, u, TS)[:, 0, 0]
            y = np.zeros(2 + mp.rheological_units)
            ref = [0.0]
            for uk in u:
                y = solve_ivp(
                    lambda t, s, uu=uk, mp=mp: rhs(mp, s, uu), (0, TS), y, method="Radau", rtol=1e-9, atol=1e-13
                ).y[:, -1]
                ref.append(y[0])
            ref_a = np.array(ref)
            stroke = ref_a.max() - ref_a.min()
            err = np.max(np.abs(x_model - ref_a)) / stroke
            err_rk4 = np.max(np.abs(x_plant - ref_a)) / stroke
            worst = max(worst, err, err_rk4)
            key = c.axis_key(c.axes[i])
            print(
                f"{key:8} {f:7g} {dur:10g} {stroke * 1e3:12.3f} {err:18.2e} {err_rk4:15.2e} {substeps_for(plant, TS)}"
            )
    print(f"worst max error / stroke: {worst:.2e} (target < 1e-4)")


if __name__ == "__main__":
    main()
