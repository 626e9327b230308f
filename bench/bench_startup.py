"""How long the `dea` command line takes to answer before any work: ``dea --help``, a command's help, and a
mistyped option, each a fresh process, beside ``python -c pass`` measured in the same run (the interpreter's own
start, the floor). Target: ``dea --help`` and a bad option in at most 0.5 s wall.

Run: python bench/bench_startup.py [--repeats 9]
Prints per command the median wall time of ``--repeats`` runs, its ratio to ``python -c pass``, and the heavy
libraries (numba, optuna, scipy, h5py, matplotlib, numpy, pydantic) the command line imported for it.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

HEAVY = ("numba", "optuna", "scipy", "h5py", "matplotlib", "numpy", "pydantic")
CASES = {
    "dea --help": ["--help"],
    "dea control --bogus (a bad option)": ["control", "--bogus"],
    "dea track --help (lists the registries)": ["track", "--help"],
}
PROBE = (
    "import atexit, sys; sys.argv = ['dea', *sys.argv[1:]]\n"
    f"atexit.register(lambda: print('LOADED', *[m for m in {HEAVY!r} if m in sys.modules], file=sys.stderr))\n"
    "from dea_cli.entry import main\n"
    "main()\n"
)
"""The console script's entry, telling the heavy libraries loaded from an exit handler (the entry runs them, then
leaves without the interpreter's teardown)."""


def wall(argv: list[str], repeats: int) -> float:
    """Median wall time of ``repeats`` fresh processes running ``argv``, s."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run(argv, capture_output=True, check=False)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def loaded(args: list[str]) -> list[str]:
    """The heavy libraries imported while the command line answers ``args``."""
    err = subprocess.run([sys.executable, "-c", PROBE, *args], capture_output=True, text=True, check=False).stderr
    line = next((ln for ln in err.splitlines() if ln.startswith("LOADED")), "LOADED")
    return line.split()[1:]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=9)
    args = ap.parse_args()
    dea = [sys.executable, "-m", "dea_cli.cli"]
    floor = wall([sys.executable, "-c", "pass"], args.repeats)
    print(f"{'command':42} {'wall s':>7} {'/ python -c pass':>17}  heavy libraries imported")
    print(f"{'python -c pass':42} {floor:7.3f} {1.0:17.1f}")
    for what, argv in CASES.items():
        t = wall(dea + argv, args.repeats)
        print(f"{what:42} {t:7.3f} {t / floor:17.1f}  {', '.join(loaded(argv)) or 'none'}")


if __name__ == "__main__":
    main()
