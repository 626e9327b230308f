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
from dea_cli.plant import PlantArrays, simulate_plant
from dea_cli.simulate import simulate, simulate_batch

TS = 1e-3


def python_rk4(mp: ModelParameters, u: list[float], h: float) -> list[float]:
    """The baseline: eq. (4) with classical RK4, one step per sample, plain Python floats and lists."""
    m, eta0, p, q, a, b, c = mp.m, mp.eta0, mp.p, mp.q, mp.a, mp.b, mp.c
    k = list(mp.k)
    rate = [ki / ei for ki, ei in zip(mp.k, mp.eta)]
    units = range(len(k))
    x = v = 0.0
    z = [0.0] * len(k)
    out = [0.0]
    for uu in u:
        u2 = uu * uu

        def f(x: float, v: float, z: list[float], u2: float = u2) -> tuple[float, float, list[float]]:
            force = u2 * (a * x * x + b * x + c) - eta0 * v - p * x - q * x * x
            for i in units:
                force -= k[i] * z[i]
            return v, force / m, [v - rate[i] * z[i] for i in units]

        dx1, dv1, dz1 = f(x, v, z)
        dx2, dv2, dz2 = f(x + 0.5 * h * dx1, v + 0.5 * h * dv1, [z[i] + 0.5 * h * dz1[i] for i in units])
        dx3, dv3, dz3 = f(x + 0.5 * h * dx2, v + 0.5 * h * dv2, [z[i] + 0.5 * h * dz2[i] for i in units])
        dx4, dv4, dz4 = f(x + h * dx3, v + h * dv3, [z[i] + h * dz3[i] for i in units])
        x += h / 6 * (dx1 + 2 * dx2 + 2 * dx3 + dx4)
        v += h / 6 * (dv1 + 2 * dv2 + 2 * dv3 + dv4)
        z = [z[i] + h / 6 * (dz1[i] + 2 * dz2[i] + 2 * dz3[i] + dz4[i]) for i in units]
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
    simulate(mp, u_short, TS)  # compile or load the numba cache before timing
    simulate_plant(plant, u_short, TS, substeps=1)

    t_py = best_of(lambda: python_rk4(mp, u_short.tolist(), TS), repeat=2)
    py_rate = len(u_short) / t_py
    ref = np.array(python_rk4(mp, u_short.tolist(), TS))
    print(f"{'integrator':44} {'M samples/s':>12} {'x plain Python':>15} {'max |x - x_python| (m)':>24}")
    print(f"{'plain Python RK4 loop (baseline)':44} {py_rate / 1e6:12.3f} {1.0:15.1f} {0.0:24.1e}")
    for name, fn in (
        ("dea_cli.simulate: model, ETDRK4 (numba)", lambda u: simulate(mp, u, TS)[:, 0]),
        ("dea_cli.plant: simulated rig, RK4 (numba)", lambda u: simulate_plant(plant, u, TS, substeps=1)[:, 0, 0]),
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
    t_loop = best_of(lambda: [simulate(m, u, TS) for m in sets], repeat=2)
    t_batch = best_of(lambda: simulate_batch(sets, u, TS))
    total = len(sets) * len(u)
    print(f"\n{len(sets)} parameter sets x {len(u)} samples (identification):")
    print(f"  one simulate() per set        {total / t_loop / 1e6:8.2f} M samples/s")
    print(f"  simulate_batch (threads)      {total / t_batch / 1e6:8.2f} M samples/s  ({t_loop / t_batch:.2f} x)")


if __name__ == "__main__":
    main()
