"""The scripts under examples/ run end to end (each as its own process, seeded) and save their figures."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: script -> (lines its output must contain, files it must write into DEA_EXAMPLES_OUT)
EXAMPLES = {
    "identify_from_arrays.py": (
        [
            "record 000_sin_x_0.1Hz: 20 s, u up to 5.00 kV",
            "48 complete trials",
            "parameter    identified         true  unit",
            "tau4",
            "000_sin_x_0.1Hz: e_m = ",
            "002_sin_x_5Hz: e_m = ",
        ],
        ["identify_fit.png"],
    ),
    "closed_loop.py": (
        [
            "reference: 12.0 s",
            "tracking error: e_m = ",
            "clamped commands: 0 of 12000 samples (0.00 %)",
            "run file closed_loop.h5: status complete, 12000 samples, same x: True",
        ],
        ["closed_loop_0.png", "closed_loop.h5"],
    ),
    "hardware_backend.py": (
        [
            "daq run complete: 10000 samples, u up to 5.00 kV",
            "asked 7.5 kV: sent 5 kV (limit 5 kV), clamped: 1",
            "SafetyStop: non-finite voltage command [nan]",
            "DAQ outputs now [0.0] V",
        ],
        ["hardware_backend_0.png"],
    ),
}


def _run_example(name: str, out: Path) -> str:
    env = {**os.environ, "DEA_EXAMPLES_OUT": str(out), "MPLBACKEND": "Agg"}
    proc = subprocess.run(
        [sys.executable, str(ROOT / "examples" / name)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, f"{name} exited {proc.returncode}\n{proc.stdout}\n{proc.stderr}"
    return proc.stdout


@pytest.mark.slow
@pytest.mark.parametrize("name", list(EXAMPLES))
def test_example_runs(name: str, tmp_path: Path) -> None:
    lines, files = EXAMPLES[name]
    stdout = _run_example(name, tmp_path)
    for line in lines:
        assert line in stdout, f"{name}: {line!r} not in its output:\n{stdout}"
    for f in files:
        assert (tmp_path / f).is_file() and (tmp_path / f).stat().st_size > 0, f"{name} did not write {f}"
    if name == "identify_from_arrays.py":  # the identified model reproduces every record within 1 % (eq. 35)
        e_m = [float(v) for v in re.findall(r"e_m = ([0-9.]+) %", stdout)]
        assert len(e_m) == 3 and max(e_m) < 1.0, stdout
    if name == "closed_loop.py":
        e_m = float(re.search(r"tracking error: e_m = ([0-9.]+) %", stdout).group(1))
        assert e_m < 1.0, stdout
