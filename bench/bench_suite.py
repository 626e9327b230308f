"""How long the README's test command takes from a clean checkout, and when run again.

Run: python bench/bench_suite.py [--fast] [--keep DIR]
Clones this repository's HEAD into a temporary directory, sets it up with the README's install command (a fresh
virtual environment, ``pip install -e ".[dev]"``) and runs the README's test command there twice: the first run
from the clean checkout (no numba cache, no bytecode), the second with what the first left. ``--fast`` runs the
fast lane (``-m "not slow"``) instead. Printed: each run's wall time and pytest's summary line. The install is timed
apart, and not counted in the runs.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def readme_commands() -> tuple[str, str]:
    """The README's install command (the part before ``&& .venv/bin/dea``) and its test command."""
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"^```sh\n(.*?)^```", text, re.S | re.M)
    install = next(b for b in blocks if "pip install" in b).strip().split(" && .venv/bin/dea")[0]
    test = next(b for b in blocks if "pytest" in b).strip()
    return install, test


FAILURE_LINES = 80
"""Lines of pytest's report of the failures printed when a run fails (the end of it: the assertion and its values)."""


def timed(cmd: str, cwd: Path) -> tuple[float, str, int]:
    """Run ``cmd`` in bash in ``cwd``: its wall time, its last output line (after pytest's lines of the tests that
    failed or were skipped, and, when one failed, the end of pytest's report of why), its exit code."""
    t0 = time.monotonic()
    p = subprocess.run(["bash", "-c", cmd], cwd=cwd, capture_output=True, text=True)
    lines = (p.stdout + p.stderr).strip().splitlines()
    said = [ln for ln in lines if ln.startswith(("FAILED", "ERROR", "SKIPPED"))]
    starts = [i for i, ln in enumerate(lines) if re.match(r"^=+ (FAILURES|ERRORS) =+$", ln)]
    ends = [i for i, ln in enumerate(lines) if re.match(r"^=+ short test summary info =+$", ln)]
    if starts:
        report = lines[starts[0] : ends[0] if ends else len(lines)]
        said += ["", *report[-FAILURE_LINES:], ""]
    return time.monotonic() - t0, "\n  ".join([*said, lines[-1]] if lines else said), p.returncode


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--fast", action="store_true", help='the fast lane: -m "not slow"')
    ap.add_argument("--keep", type=Path, default=None, help="clone into DIR and keep it (default: a temporary one)")
    args = ap.parse_args()
    install, test = readme_commands()
    if args.fast:
        test += ' -m "not slow"'
    base = args.keep or Path(tempfile.mkdtemp(prefix="dea-suite-"))
    where = base / "dea"
    try:
        subprocess.run(["git", "clone", "-q", str(ROOT), str(where)], check=True)
        print(f"a clean clone of this repository's HEAD, {os.cpu_count()} CPUs")
        took, _, rc = timed(install, where)
        print(f"install ({install}): {took:.0f} s, exit code {rc}")
        if rc != 0:
            return rc
        worst = 0
        for label in ("from the clean checkout", "run again"):
            took, last, rc = timed(test, where)
            print(f"{test}, {label}: {took:.0f} s ({took / 60:.1f} min), exit code {rc}: {last}")
            worst = worst or rc
        return worst
    finally:
        if args.keep is None:
            shutil.rmtree(base, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
