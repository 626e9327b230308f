"""Soak the `udp` backend on the loopback: `dea rig-serve` (the reference target, its own process) and the host's
round trip at 1 kHz for ``--minutes`` (default 10), commands an eq. (32) sinusoid; prints the host's lost, late
and watchdog counts and fractions, the round-trip wait, and the target's own counters.

Run:  python bench/bench_udp.py                 # 10 minutes
      python bench/bench_udp.py --minutes 1     # a quick look
"""

from __future__ import annotations

import argparse
import json
import re
import socket
import subprocess
import sys
import time

import numpy as np

from dea_cli.backends.udp import UdpRig
from dea_cli.config import load_case
from dea_cli.rig import udp_protocol as P
from dea_cli.signals import excitation


def _target_stats(port: int) -> dict[str, object]:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.settimeout(1.0)
        s.sendto(P.pack(P.STATS, 1), ("127.0.0.1", port))
        p = P.parse(s.recv(65536))
    return dict(p.stats or {})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--case", default="conical")
    args = ap.parse_args()
    case = load_case(case=args.case)
    seconds = 60 * args.minutes
    cmd = [sys.executable, "-m", "dea_cli.cli", "rig-serve", "--case", args.case, "--port", "0"]
    target = subprocess.Popen([*cmd, "--seconds", str(seconds + 30)], stdout=subprocess.PIPE, text=True)
    try:
        line = target.stdout.readline() if target.stdout else ""
        m = re.search(r"udp://127\.0\.0\.1:(\d+)", line)
        if not m:
            raise SystemExit(f"rig-serve did not start: {line}")
        port = int(m.group(1))
        si = case.experiments.sinusoid
        n = int(seconds / case.rig.Ts)
        u = excitation.sinusoid_voltage(np.arange(n) * case.rig.Ts, si.B1, si.B2, 1.0)
        rig = UdpRig(case, "127.0.0.1", port, max_lost=10**9, max_lost_fraction=1.0)
        waits = np.empty(n)
        rig.arm()
        t0 = time.perf_counter()
        for k in range(n):
            t = time.perf_counter()
            rig.make_step(np.array([u[k]] * len(case.axes)))
            waits[k] = time.perf_counter() - t
        wall = time.perf_counter() - t0
        rig.safe_stop()
        served = _target_stats(port)
        rig.close()
    finally:
        target.kill()
        target.wait(timeout=10)
    h = rig.health()
    print(f"udp soak, loopback, {args.case}: {n} commands in {wall:.1f} s ({n / wall:.1f} per s)")
    for key in ("udp_lost", "udp_late", "udp_watchdog_trips"):
        print(f"  {key[4:]:15} {h[key]:8d}   {100 * h[key] / n:.4f}% of the commands")
    w = 1e3 * waits
    print(f"  round trip, ms: p50 {np.median(w):.3f}  p99 {np.percentile(w, 99):.3f}  max {w.max():.3f}")
    print("  target:", json.dumps({k: v for k, v in served.items() if k != "u_kv"}))


if __name__ == "__main__":
    main()
