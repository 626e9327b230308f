"""Speed of the open-loop simulation of one axis, one step per sample, against a plain Python RK4 loop.

Run: python bench/bench_simulate.py
Prints samples/s of each integrator and its ratio to the plain Python loop measured in the same run
(target: the model integrator >= 50 x), and the throughput of batched simulation of many parameter sets.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from dea_cli import signals
from dea_cli.config import load_case
from dea_cli.model import ModelParameters
from dea_cli.model.integration import batch_coefficients, simulate_batch, simulate_records, simulate_states
from dea_cli.sim.plant import PlantArrays, simulate_plant

TS = 1e-3


def python_rk4(mp: ModelParameters, u: list[float], h: float) -> list[float]:
    """The baseline: eq. (4) with classical RK4, one step per sample, in plain Python written for speed
    (scalar locals, the paper's four rheological units unrolled, no containers in the loop)."""
    if mp.rheological_units != 4:
        raise ValueError("the baseline is written out for four rheological units")
    m, eta0, p, q, a, b, c = mp.m, mp.eta0, mp.p, mp.q, mp.a, mp.b, mp.c
    k1, k2, k3, k4 = mp.k
    r1, r2, r3, r4 = (ki / ei for ki, ei in zip(mp.k, mp.eta))
    x = v = z1 = z2 = z3 = z4 = 0.0
    h2, h6 = 0.5 * h, h / 6.0
    out = [0.0]
    for uu in u:
        u2 = uu * uu
        ax = (u2 * (a * x * x + b * x + c) - eta0 * v - p * x - q * x * x - k1 * z1 - k2 * z2 - k3 * z3 - k4 * z4) / m
        d1, d2, d3, d4 = v - r1 * z1, v - r2 * z2, v - r3 * z3, v - r4 * z4
        xb, vb = x + h2 * v, v + h2 * ax
        y1, y2, y3, y4 = z1 + h2 * d1, z2 + h2 * d2, z3 + h2 * d3, z4 + h2 * d4
        bx = (
            u2 * (a * xb * xb + b * xb + c) - eta0 * vb - p * xb - q * xb * xb - k1 * y1 - k2 * y2 - k3 * y3 - k4 * y4
        ) / m
        e1, e2, e3, e4 = vb - r1 * y1, vb - r2 * y2, vb - r3 * y3, vb - r4 * y4
        xc, vc = x + h2 * vb, v + h2 * bx
        y1, y2, y3, y4 = z1 + h2 * e1, z2 + h2 * e2, z3 + h2 * e3, z4 + h2 * e4
        cx = (
            u2 * (a * xc * xc + b * xc + c) - eta0 * vc - p * xc - q * xc * xc - k1 * y1 - k2 * y2 - k3 * y3 - k4 * y4
        ) / m
        f1, f2, f3, f4 = vc - r1 * y1, vc - r2 * y2, vc - r3 * y3, vc - r4 * y4
        xd, vd = x + h * vc, v + h * cx
        y1, y2, y3, y4 = z1 + h * f1, z2 + h * f2, z3 + h * f3, z4 + h * f4
        dx = (
            u2 * (a * xd * xd + b * xd + c) - eta0 * vd - p * xd - q * xd * xd - k1 * y1 - k2 * y2 - k3 * y3 - k4 * y4
        ) / m
        g1, g2, g3, g4 = vd - r1 * y1, vd - r2 * y2, vd - r3 * y3, vd - r4 * y4
        x += h6 * (v + 2 * vb + 2 * vc + vd)
        v += h6 * (ax + 2 * bx + 2 * cx + dx)
        z1 += h6 * (d1 + 2 * e1 + 2 * f1 + g1)
        z2 += h6 * (d2 + 2 * e2 + 2 * f2 + g2)
        z3 += h6 * (d3 + 2 * e3 + 2 * f3 + g3)
        z4 += h6 * (d4 + 2 * e4 + 2 * f4 + g4)
        out.append(x)
    return out


def best_of(fn: Callable[[], object], repeat: int = 3) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    mp = load_case(case="conical").axes[0].model.parameters()
    plant = PlantArrays.from_models([mp])
    u_long = signals.sinusoid_voltage(signals.sample_times(2000.0, TS), 2, 3, 1.0)  # 2e6 samples
    u_short = u_long[:20000]
    simulate_states(mp, u_short, TS)  # compile or load the numba cache before timing
    simulate_records(batch_coefficients([mp], TS), [u_short], mp.n_states)
    simulate_plant(plant, u_short, TS, substeps=1)

    t_py = best_of(lambda: python_rk4(mp, u_short.tolist(), TS), repeat=2)
    py_rate = len(u_short) / t_py
    ref = np.array(python_rk4(mp, u_short.tolist(), TS))[:-1]
    print(f"{'integrator':44} {'M samples/s':>12} {'x plain Python':>15} {'max |x - x_python| (m)':>24}")
    print(f"{'plain Python RK4 loop (baseline)':44} {py_rate / 1e6:12.3f} {1.0:15.1f} {0.0:24.1e}")
    co = batch_coefficients([mp], TS)
    for name, fn in (
        ("dea_cli.simulate: model x, ETDRK4 (numba)", lambda u: simulate_records(co, [u], mp.n_states)[0][0]),
        ("dea_cli.simulate: model states, ETDRK4", lambda u: simulate_states(mp, u, TS)[:-1, 0]),
        ("dea_cli.plant: simulated rig, RK4 (numba)", lambda u: simulate_plant(plant, u, TS, substeps=1)[:-1, 0, 0]),
    ):
        rate = len(u_long) / best_of(lambda fn=fn: fn(u_long))
        diff = np.max(np.abs(fn(u_short) - ref))
        print(f"{name:44} {rate / 1e6:12.3f} {rate / py_rate:15.1f} {diff:24.1e}")
    print("target: the model integrator >= 50 x the plain Python loop")

    sets = [
        ModelParameters(mp.m, mp.eta0, mp.p * s, mp.q, mp.a, mp.b, mp.c * s, mp.k, mp.eta)
        for s in np.linspace(0.7, 1.3, 64)
    ]
    u = u_long[:50000]
    simulate_batch(sets[:2], u[:100], TS)
    t_loop = best_of(lambda: [simulate_states(m, u, TS) for m in sets], repeat=2)
    t_batch = best_of(lambda: simulate_batch(sets, u, TS))
    total = len(sets) * len(u)
    print(f"\n{len(sets)} parameter sets x {len(u)} samples (identification):")
    print(f"  one simulate_states() per set {total / t_loop / 1e6:8.2f} M samples/s")
    print(f"  simulate_batch (threads)      {total / t_batch / 1e6:8.2f} M samples/s  ({t_loop / t_batch:.2f} x)")


if __name__ == "__main__":
    main()
