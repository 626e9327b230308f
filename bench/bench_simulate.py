"""Speed of the open-loop simulation: compiled RK4 (dea_cli.simulate) against a plain Python RK4 loop.

Run: python bench/bench_simulate.py   (prints samples/s and the ratios; target: >= 50x the plain loop)
"""

from __future__ import annotations

import time

import numpy as np

from dea_cli import signals
from dea_cli.config import load_case
from dea_cli.model import ModelParameters
from dea_cli.simulate import PlantArrays, simulate, simulate_batch

TS = 1e-3


def python_rk4(mp: ModelParameters, u: list[float], h: float) -> list[float]:
    """The baseline: eq. (4) with RK4, one step per sample, in plain Python floats."""
    n = mp.rheological_units
    k, eta = list(mp.k), list(mp.eta)

    def f(s: list[float], uu: float) -> list[float]:
        x, v = s[0], s[1]
        force = uu * uu * (mp.a * x * x + mp.b * x + mp.c) - mp.eta0 * v - mp.p * x - mp.q * x * x
        dz = []
        for i in range(n):
            force -= k[i] * s[2 + i]
            dz.append(v - k[i] / eta[i] * s[2 + i])
        return [v, force / mp.m, *dz]

    s = [0.0] * (2 + n)
    out = [0.0]
    for uu in u:
        k1 = f(s, uu)
        k2 = f([a + 0.5 * h * b for a, b in zip(s, k1)], uu)
        k3 = f([a + 0.5 * h * b for a, b in zip(s, k2)], uu)
        k4 = f([a + h * b for a, b in zip(s, k3)], uu)
        s = [a + h / 6 * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(s, k1, k2, k3, k4)]
        out.append(s[0])
    return out


def best_of(fn, repeat: int = 3) -> float:  # type: ignore[no-untyped-def]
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
    simulate(plant, u_short, TS, substeps=1)  # compile / load the cache before timing

    t_py = best_of(lambda: python_rk4(mp, u_short.tolist(), TS), repeat=2)
    t_nb = best_of(lambda: simulate(plant, u_long, TS, substeps=1))
    ref = python_rk4(mp, u_short.tolist(), TS)
    same = np.max(np.abs(np.array(ref) - simulate(plant, u_short, TS, substeps=1)[:, 0, 0]))
    py_rate, nb_rate = len(u_short) / t_py, len(u_long) / t_nb
    print(f"plain Python RK4 loop     {py_rate / 1e6:8.3f} M samples/s  ({len(u_short)} samples)")
    print(f"dea_cli.simulate (numba)  {nb_rate / 1e6:8.3f} M samples/s  ({len(u_long)} samples)")
    print(f"speed-up                  {nb_rate / py_rate:8.1f} x   (target >= 50 x); max |difference| {same:.1e} m")

    sets = [
        ModelParameters(mp.m, mp.eta0, mp.p * s, mp.q, mp.a, mp.b, mp.c * s, mp.k, mp.eta)
        for s in np.linspace(0.7, 1.3, 64)
    ]
    u = u_long[:50000]
    simulate_batch(sets[:2], u[:100], TS, substeps=1)
    t_loop = best_of(lambda: [simulate(PlantArrays.from_models([m]), u, TS, substeps=1) for m in sets], repeat=2)
    packed = PlantArrays.from_models(sets)
    t_batch = best_of(lambda: simulate_batch(packed, u, TS, substeps=1))
    total = len(sets) * len(u)
    print(f"64 parameter sets x {len(u)} samples:")
    print(f"  one simulate() call per set  {total / t_loop / 1e6:8.2f} M samples/s")
    print(
        f"  simulate_batch (threads)     {total / t_batch / 1e6:8.2f} M samples/s  "
        f"({t_loop / t_batch:.2f} x the per-set loop)"
    )


if __name__ == "__main__":
    main()
