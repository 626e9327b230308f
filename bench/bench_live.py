"""Does a live page slow a `--realtime` run? Late samples without a view and with one, in one process.

Run: python bench/bench_live.py [--seconds 20] [--rounds 2] [--case conical] [--priority 50] [--spin S]
     [--views none,client,chromium] [--cpu 1 --browser-cpus 0]
`dea track --realtime` as the API runs it (the 0.1 Hz open-loop record, then the EERLSMC tracking a sine for
``--seconds``, the run file written), ``--rounds`` times each of: no live view; a live view whose stream of
states (12.5 a second) a client process reads (what the view itself costs the run: its handing thread and its
server process); a live view whose page is open in headless Chromium (from Debian's packages, through
selenium), drawing as a user's would. Printed per run: the lateness of the tracking record's samples (p50 / p99
/ max, the samples later than Ts / 2) and of the open-loop record, the page's refreshes per second, and the CPU
the browser took.
``--priority`` runs the paced records under SCHED_FIFO (``rig.realtime.priority``; needs CAP_SYS_NICE).
``--cpu`` pins the paced loop (``rig.realtime.cpu``) and ``--browser-cpus`` starts the browser on other CPUs: a
machine with a core to spare for the loop.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from contextlib import ExitStack
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from chromium import CHROMIUM, DRIVER, MISSING, headless_chromium

from dea_cli.config import load_case
from dea_cli.live import LiveView
from dea_cli.rig.pacing import lateness_summary
from dea_cli.workflows.track import run_track

LISTENER = """
import sys, urllib.request
url = sys.argv[1].replace("/?", "/events?")
try:
    with urllib.request.urlopen(url, timeout=30) as stream:  # the page's stream of states, read as a page would
        for line in stream:
            pass
except OSError:
    pass
"""


def browser_cpu_s() -> float:
    """CPU seconds used so far by the Chromium processes on this machine (from /proc)."""
    total = 0
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            stat = Path(f"/proc/{pid}/stat").read_text()
        except OSError:
            continue
        if "chrom" in stat[stat.index("(") + 1 : stat.rindex(")")]:
            fields = stat[stat.rindex(")") + 2 :].split()
            total += int(fields[11]) + int(fields[12])  # utime, stime
    return total / os.sysconf("SC_CLK_TCK")


def timing(seg: Any, Ts: float) -> str:
    t = lateness_summary(np.ravel(seg["lateness_s"][1:]), Ts)
    return (
        f"p50 {t['p50_s'] * 1e6:5.1f} us, p99 {t['p99_s'] * 1e6:6.1f} us, max {t['max_s'] * 1e3:6.3f} ms, "
        f"{t['late_samples']:3d} of {t['samples']} later than Ts/2"
    )


def one_run(case: Any, how: str, d: Path, k: int, browser_cpus: set[int] | None = None) -> None:
    """One `dea track --realtime` run: ``how`` is "none", "client" or "chromium" (started on ``browser_cpus``)."""
    with ExitStack() as stack:
        view = stack.enter_context(LiveView()) if how != "none" else None
        said = "no live view"
        if view is not None and how == "chromium":
            if CHROMIUM is None or DRIVER is None:
                print(f"({MISSING}: the browser runs are skipped)")
                return
            mine = os.sched_getaffinity(0)
            if browser_cpus is not None:  # the browser's processes inherit it
                os.sched_setaffinity(0, browser_cpus)
            try:
                driver = headless_chromium(d / f"profile{k}")
            finally:
                os.sched_setaffinity(0, mine)
            stack.callback(driver.quit)
            driver.get(view.url)
            said = "live view, page open in headless Chromium"
        elif view is not None:
            listener = subprocess.Popen([sys.executable, "-c", LISTENER, view.url])
            stack.callback(listener.kill)
            said = "live view, its stream read by a client process"
        cpu0, t0 = browser_cpu_s(), time.monotonic()
        res = run_track(case, "sine", realtime=True, path=d / f"t{k}.h5", subscribers=[view] if view else [])
        took = time.monotonic() - t0
        cpu = (browser_cpu_s() - cpu0) / took
    if view is not None:  # the server counts the states it sent, told when the view closes
        said += f": {view.refreshes / took:.1f} page refreshes/s"
    if how == "chromium":
        said += f", the browser took {cpu:.2f} CPU cores"
    Ts = case.rig.Ts
    print(said)
    print(f"  tracking record:  {timing(res.segment, Ts)}")
    print(f"  open-loop record: {timing(res.run.segments[0], Ts)}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--case", default="conical")
    ap.add_argument("--priority", type=int, default=None, help="SCHED_FIFO priority of the paced records")
    ap.add_argument("--spin", type=float, default=None, help="rig.realtime.spin_s (s; 0.0003 under --priority)")
    ap.add_argument("--views", default="none,client,chromium", help="the runs of each round, in order")
    ap.add_argument("--cpu", type=int, default=None, help="rig.realtime.cpu: the CPU the paced loop is pinned to")
    ap.add_argument("--browser-cpus", default=None, help="the CPUs the browser may use, e.g. 0 (default: all)")
    args = ap.parse_args()
    overrides = [f"control.track_period_s={args.seconds / 2:g}", "rig.realtime.max_late_fraction=1"]  # measure
    if args.priority is not None:  # a SCHED_FIFO task must sleep part of each sample
        overrides += [f"rig.realtime.priority={args.priority}", "rig.realtime.spin_s=0.0003"]
    if args.spin is not None:
        overrides.append(f"rig.realtime.spin_s={args.spin:g}")
    if args.cpu is not None:
        overrides.append(f"rig.realtime.cpu={args.cpu}")
    browser_cpus = {int(c) for c in args.browser_cpus.split(",")} if args.browser_cpus else None
    views = args.views.split(",")
    case = load_case(case=args.case, overrides=overrides)
    sched = f"SCHED_FIFO {args.priority}" if args.priority is not None else "the normal scheduler"
    print(
        f"{args.case}: `dea track --realtime` (0.1 Hz open loop, then {args.seconds:g} s of tracking at "
        f"{1 / case.rig.Ts:g} Hz), {sched}, spin {case.rig.realtime.spin_s * 1e3:g} ms, {os.cpu_count()} CPUs"
    )
    with tempfile.TemporaryDirectory() as d:
        for r in range(args.rounds):
            print(f"-- round {r + 1}")
            for k, how in enumerate(views):
                one_run(case, how, Path(d), len(views) * r + k, browser_cpus)


if __name__ == "__main__":
    main()
