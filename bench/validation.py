"""Regenerate the docs site's Validation page (docs/validation.md) from what the benchmarks print.

Run: python bench/validation.py [NAME ...] [--list] [--page docs/validation.md]
Runs the named measurements (by default those marked default below; ``all`` for every one), each as a fresh
process, and writes its output verbatim into its section of the page with the command, the machine, the load
average before it started, when it ran and how long it took. Sections not rerun keep their last output, so a long
measurement need not be repeated to refresh a short one. Nothing on the page is typed in by hand.
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PAGE = ROOT / "docs" / "validation.md"
PY = sys.executable
DEA = shutil.which("dea") or str(Path(PY).with_name("dea"))


@dataclass(frozen=True)
class Measurement:
    """One section of the page: what it measures, the command (``{tmp}``: a fresh temporary directory), whether a
    plain run includes it, and how many of its last output lines the page keeps (0: all)."""

    name: str
    title: str
    what: str
    argv: tuple[str, ...]
    default: bool = True
    tail: int = 0


MEASUREMENTS = (
    Measurement(
        "quickstart",
        "The Quick start: `dea reproduce --quick`",
        "The README's main job, timed as a user runs it (the whole framework on the simulated rig, the four DEAs).",
        (DEA, "reproduce", "--quick", "--out", "{tmp}"),
        tail=25,
    ),
    Measurement(
        "identify_speed",
        "`dea identify configs/conical.yaml`",
        "Where identification spends its time, against the baseline of a plain implementation in the same process, "
        "and the command end to end (fresh processes, median of 5).",
        (PY, "bench/bench_identify_speed.py", "--repeats", "5"),
    ),
    Measurement(
        "startup",
        "Start-up of the command line",
        "How fast `dea --help` and a mistyped option answer, against `python -c pass` in the same run.",
        (PY, "bench/bench_startup.py", "--repeats", "9"),
    ),
    Measurement(
        "simulate",
        "Simulation speed",
        "Samples per second of the model's and the plant's integrators against a plain Python RK4 loop.",
        (PY, "bench/bench_simulate.py"),
    ),
    Measurement(
        "accuracy",
        "Integrator accuracy",
        "Both integrators against solve_ivp (Radau, rtol 1e-9) for every axis and frequency.",
        (PY, "bench/bench_accuracy.py"),
    ),
    Measurement(
        "runfile",
        "Run files",
        "Size and write cost of a recorded run, uncompressed against the shipped filter.",
        (PY, "bench/bench_runfile.py"),
    ),
    Measurement(
        "export_c",
        "The exported C controller",
        "Step cost of each exportable controller compiled with the system C compiler, against its Python step.",
        (PY, "bench/bench_export_c.py"),
    ),
    Measurement(
        "identify",
        "Identification beside Table II",
        "e_m / e_rms of the identified model per case and frequency on the simulated rig, beside the paper's.",
        (PY, "bench/bench_identify.py", "--quick"),
        default=False,
    ),
    Measurement(
        "control",
        "Control beside Tables IV and V",
        "Controller step cost, loop speed, and the Tables IV / V runs of every case beside the paper's values.",
        (PY, "bench/bench_control.py"),
        default=False,
    ),
    Measurement(
        "robust",
        "Controllers on plants that are not their model",
        "Every controller on 20 perturbed plants per case.",
        (PY, "bench/bench_robust.py"),
        default=False,
    ),
    Measurement(
        "intervals",
        "Coverage of the identification's intervals",
        "How often the 95% intervals hold the true parameters on the twin, 20 seeds per case.",
        (PY, "bench/bench_intervals.py"),
        default=False,
    ),
    Measurement(
        "realtime",
        "Pacing in real time",
        "`--realtime` lateness over 60 s at 1 kHz.",
        (PY, "bench/bench_realtime.py"),
        default=False,
    ),
    Measurement(
        "live",
        "Pacing with a live page open",
        "`--realtime` lateness without a live view, with one whose stream a client process reads, and with its page "
        "open in headless Chromium, in one process (the normal scheduler).",
        (PY, "bench/bench_live.py", "--seconds", "20", "--rounds", "2"),
        default=False,
    ),
    Measurement(
        "live_fifo",
        "Pacing with a live page open, under SCHED_FIFO",
        "The same runs with the paced records under SCHED_FIFO (`rig.realtime.priority = 50`, as root).",
        (PY, "bench/bench_live.py", "--seconds", "20", "--rounds", "2", "--priority", "50"),
        default=False,
    ),
    Measurement(
        "live_pinned",
        "Pacing with a live page open, the browser on another CPU",
        "The same runs under the normal scheduler with the paced loop pinned to CPU 1 (`rig.realtime.cpu = 1`) and "
        "the browser started on CPU 0: a machine with a core to spare for the loop.",
        (PY, "bench/bench_live.py", "--seconds", "20", "--rounds", "2", "--cpu", "1", "--browser-cpus", "0"),
        default=False,
    ),
    Measurement(
        "udp",
        "The udp backend on the loopback",
        "Lost, late and watchdog counts of a 1 kHz round trip to `dea rig-serve` for one minute.",
        (PY, "bench/bench_udp.py", "--minutes", "1"),
        default=False,
    ),
    Measurement(
        "tests",
        "The test suite",
        "The README's test command in a clean clone set up with the README's install command, run twice: from the "
        "clean checkout (no numba cache) and again.",
        (PY, "bench/bench_suite.py"),
        default=False,
    ),
    Measurement(
        "tests_fast",
        "The fast lane of the test suite",
        'The same with `-m "not slow"`.',
        (PY, "bench/bench_suite.py", "--fast"),
        default=False,
    ),
)
BY_NAME = {m.name: m for m in MEASUREMENTS}
_SECTION = re.compile(r"<!-- validation:(\w+) -->\n(.*?)<!-- /validation:\1 -->\n", re.S)


def machine() -> str:
    """The machine a measurement ran on: OS, CPU model and cores, Python and the numerical libraries' versions."""
    cpu = platform.processor() or platform.machine()
    with open("/proc/cpuinfo") if Path("/proc/cpuinfo").exists() else open(os.devnull) as fh:
        cpu = next((ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")), cpu)
    libs = ", ".join(f"{p} {metadata.version(p)}" for p in ("numpy", "scipy", "numba", "optuna", "matplotlib"))
    py = platform.python_version()
    return f"{platform.system()} {platform.machine()}, {cpu}, {os.cpu_count()} cores; Python {py}, {libs}"


def run(m: Measurement) -> str:
    """Run ``m`` and return its section of the page (markdown, between its markers)."""
    load = os.getloadavg()[0]
    started = dt.datetime.now(dt.timezone.utc)
    with tempfile.TemporaryDirectory() as tmp:
        argv = [a.replace("{tmp}", str(Path(tmp) / "out")) for a in m.argv]
        t0 = time.perf_counter()
        p = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, check=False)
        seconds = time.perf_counter() - t0
    out = p.stdout.rstrip("\n").splitlines()
    kept = out[-m.tail :] if m.tail else out
    shown = " ".join(_shown(a) for a in m.argv)
    lines = [
        f"## {m.title}",
        "",
        m.what,
        "",
        f"- command: `{shown}`",
        f"- machine: {machine()}",
        f"- ran: {started:%Y-%m-%d %H:%M} UTC, {seconds:.0f} s wall, load average {load:.2f} before it started; "
        f"exit code {p.returncode}"
        + (f"; the last {m.tail} lines of its output" if m.tail and len(out) > m.tail else ""),
        "",
        "```text",
        *kept,
        "```",
        "",
    ]
    if p.returncode != 0:  # what it said before it failed
        lines += [
            "It failed; the last lines of its error output:",
            "",
            "```text",
            *p.stderr.splitlines()[-15:],
            "```",
            "",
        ]
    return "\n".join(lines)


def _shown(arg: str) -> str:
    """An argument as a user types it: the interpreter as python, the console script as dea."""
    if arg == PY:
        return "python"
    if arg == DEA:
        return "dea"
    return "DIR" if arg == "{tmp}" else arg


def page(sections: dict[str, str]) -> str:
    """The whole page: its introduction, then every measurement's section that has run, in the listed order."""
    head = [
        "# Validation",
        "",
        "Every number on this page was printed by a benchmark under `bench/` (or by a command a user runs, timed) "
        "and copied here by `python bench/validation.py`, which runs them and rewrites this page: nothing on it is "
        "typed in. Each section says the command, the machine, how loaded it was, when it ran and how long it took. "
        "`python bench/validation.py NAME ...` reruns some (`--list` shows them); the others keep their last output.",
        "",
    ]
    body = [
        f"<!-- validation:{m.name} -->\n{sections[m.name]}<!-- /validation:{m.name} -->\n"
        for m in MEASUREMENTS
        if m.name in sections
    ]
    return "\n".join(head) + "\n" + "\n".join(body)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("names", nargs="*", help="measurements to run (default: the default ones; all: every one)")
    ap.add_argument("--list", action="store_true", help="list the measurements and exit")
    ap.add_argument("--page", type=Path, default=PAGE)
    args = ap.parse_args()
    if args.list:
        for m in MEASUREMENTS:
            print(f"{m.name:15s} {'default' if m.default else 'on request':11s} {m.title}")
        return
    names = [m.name for m in MEASUREMENTS if m.default] if not args.names else args.names
    if names == ["all"]:
        names = list(BY_NAME)
    unknown = [n for n in names if n not in BY_NAME]
    if unknown:
        ap.error(f"unknown measurement(s) {', '.join(unknown)}; known: {', '.join(BY_NAME)}")
    sections = {k: v for k, v in _SECTION.findall(args.page.read_text())} if args.page.exists() else {}
    for n in names:
        print(f"running {n} ...", flush=True)
        sections[n] = run(BY_NAME[n])
        args.page.write_text(page(sections))  # after each: an interrupted regeneration keeps what it measured
    print(f"wrote {args.page}")


if __name__ == "__main__":
    main()
