"""Run-file size and write speed: the same recorded run written without compression and with the shipped filter.

The run (the 2-DOF eq. (31) sweep of the packaged config, 150 s per axis at 1 kHz, both axes) is recorded once
in memory; then it is replayed into run-file writers and timed, so both files hold exactly the same data.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from dea_cli import load_case
from dea_cli.io.runfile import COMPRESSION, read_run
from dea_cli.io.runwriter import RunFileWriter
from dea_cli.results import Run
from dea_cli.workflows.characterize import run_sweep


def replay(run: Run, writer: RunFileWriter) -> float:
    """Write ``run`` through ``writer`` as the recording did (segments in chunks); returns the seconds taken."""
    t0 = time.perf_counter()
    copy = Run({k: v for k, v in run.attrs.items() if k not in ("status", "finished_utc")}, [writer])
    for seg in run.segments:
        new = copy.begin_segment(seg.name.split("_", 1)[1], seg.attrs, seg.columns, seg.n)
        for k in range(seg.n):
            new.append(**{key: seg[key][k] for key in seg.columns})
        new.close()
    copy.finish()
    return time.perf_counter() - t0


def main() -> None:
    case = load_case(case="2dof")
    t0 = time.perf_counter()
    run = run_sweep(case)
    n = sum(s.n for s in run.segments)
    print(f"recorded the 2-DOF sweep in memory: {n} samples in {time.perf_counter() - t0:.1f} s")
    rows = []
    with tempfile.TemporaryDirectory() as d:
        for label, filt in (("uncompressed", None), (f"gzip {COMPRESSION}", COMPRESSION)):
            path = Path(d) / f"{len(rows)}.h5"
            seconds = replay(run, RunFileWriter(path, compression=filt))
            back = read_run(path)
            same = all((back.segments[i][k] == s[k]).all() for i, s in enumerate(run.segments) for k in s.columns)
            rows.append((label, path.stat().st_size, seconds, same))
    base_size, base_s = rows[0][1], rows[0][2]
    extra_us = (rows[1][2] - base_s) / n * 1e6
    print(f"compression costs {extra_us:.1f} us per sample ({extra_us / 10:.2f}% of a 1 ms sample at real-time pace)")
    for label, size, seconds, same in rows:
        print(
            f"{label:60s} {size / 1e6:7.1f} MB ({size / base_size:.2f}x)  write {seconds:5.2f} s "
            f"({seconds / base_s:.2f}x, recording loop included)  read back identical: {same}"
        )


if __name__ == "__main__":
    main()
