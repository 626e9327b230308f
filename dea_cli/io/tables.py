"""Plain tabular I/O at the edge: CSV export of run segments and CSV trajectories."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import DataError
from ..results import Run, Segment
from .columns import TIME_NAMES, UNITS, split_unit, unit_scale
from .labfiles import read_delimited

__all__ = ["check_finite", "check_increasing", "export_csv", "read_trajectory_csv", "segment_columns"]


def segment_columns(seg: Segment, channels: list[str]) -> tuple[list[str], np.ndarray]:
    """Flatten a segment's datasets into named columns ``name[_axis][_index]_unit`` (``t_s`` first)."""
    names: list[str] = []
    cols: list[np.ndarray] = []
    multi = len(channels) > 1
    for key, arr in seg.data.items():
        unit = seg.units.get(key, "")
        per_axis = [f"_{c}" for c in channels] if multi and arr.ndim > 1 and arr.shape[1] > 1 else [""]
        per_unit = [f"_{j + 1}" for j in range(arr.shape[2])] if arr.ndim > 2 else [""]
        labels = [f"{key}{a}{u}" for a in per_axis for u in per_unit]
        names += [f"{lab}_{unit}" if unit else lab for lab in labels]
        cols.append(arr.reshape(len(arr), -1))
    data = np.hstack(cols) if cols else np.empty((0, 0))
    order = sorted(range(len(names)), key=lambda i: names[i] != "t_s")
    return [names[i] for i in order], data[:, order] if data.size else data


def export_csv(run: Run, out_dir: Path) -> list[Path]:
    """One CSV per segment in ``out_dir``: ``<run stem>_<segment>.csv`` (``:`` of a gain set's name written
    ``-``) with a header row of names and units. Never over a file: a name already there is refused before
    anything is written, and a write that fails takes back the files written before it."""
    if out_dir.exists() and not out_dir.is_dir():
        raise DataError(f"--csv {out_dir}: is a file; give a directory")
    if not run.segments:
        raise DataError(f"{run.path or 'the run'}: has no segments; nothing to export")
    stem = run.path.stem if run.path is not None else str(run.attrs.get("kind", "run"))
    paths = [out_dir / f"{stem}_{seg.name.replace(':', '-')}.csv" for seg in run.segments]
    there = [p for p in paths if p.exists() or p.is_symlink()]
    if there:
        raise DataError(
            f"--csv {out_dir}: already holds {there[0].name}; nothing is overwritten (choose another directory)"
        )
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise DataError(f"--csv {out_dir}: cannot create the directory ({e.strerror or e})") from None
    written: list[Path] = []
    try:
        for seg, path in zip(run.segments, paths):
            names, data = segment_columns(seg, run.channels)
            with open(path, "x") as fh:
                written.append(path)
                np.savetxt(fh, data, delimiter=",", header=",".join(names), comments="", fmt="%.9g")
    except OSError as e:
        for p in written:
            p.unlink(missing_ok=True)
        raise DataError(f"--csv {out_dir}: cannot write {path.name} ({e.strerror or e}); nothing was kept") from None
    return written


def check_finite(where: str, name: str, v: np.ndarray) -> None:
    """Refuse a column with NaN or infinite values, naming the first row."""
    bad = ~np.isfinite(v)
    if bad.any():
        raise DataError(
            f"{where}: {name} has {int(bad.sum())} NaN or infinite values (first at row {int(np.argmax(bad)) + 1}); "
            "remove or repair them"
        )


def check_increasing(where: str, t: np.ndarray) -> None:
    """Refuse sample times that do not increase, naming the first row (data rows counted from 1)."""
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.argmax(dt <= 0))
        how = "decreases" if dt[i] < 0 else "repeats"
        raise DataError(f"{where}: t {how} at row {i + 2} ({t[i]:.9g} s, then {t[i + 1]:.9g} s); t must increase")


def read_trajectory_csv(
    path: Path, *, x_unit: str = "m", Ts: float | None = None
) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Read a reference from a delimited text file as a lab's software writes it (``,`` ``;`` or tab, a decimal
    comma, a byte-order mark: ``.labfiles.read_delimited``): a header naming a time column (``t``, ``time``, with
    its unit or not: ``t_ms``, ``Time (s)``) and one or more displacement columns, each in the unit its name gives
    (``x (mm)``, ``y_um``) or else ``x_unit``.

    Returns ``(t, values (N, columns), names)`` with t in s and values in m. With ``Ts``, a time column without a
    unit that steps by 1000 Ts (milliseconds given as seconds) is refused.
    """
    if x_unit not in UNITS["x"]:
        raise DataError(f"x unit {x_unit!r}: allowed are {', '.join(UNITS['x'])}")
    lab = read_delimited(path)
    quantities = [split_unit(n)[0].lower() for n in lab.names]
    ti = next((i for i, q in enumerate(quantities) if q in TIME_NAMES), None)
    if not lab.header or ti is None or len(lab.names) < 2:
        raise DataError(
            f"{path}: the header must name a time column ('t', 'time', 't_ms', 'Time (s)') and at least one "
            f"displacement column; it has {lab.listing()}"
        )
    others = [j for j in range(len(lab.names)) if j != ti]
    columns = lab.load([ti, *others])
    if len(columns[0]) < 2:
        raise DataError(f"{path}: needs at least 2 data rows")
    for c, j in zip(columns, [ti, *others]):
        check_finite(str(path), repr(lab.names[j]), c)
    t = columns[0] * unit_scale(lab, "t", ti)
    check_increasing(str(path), t)
    step = float(np.median(np.diff(t)))
    if Ts is not None and split_unit(lab.names[ti])[1] is None and abs(step / Ts - 1000) < 1:
        raise DataError(
            f"{path}: t steps by {step:g} s, 1000 samples of Ts = {Ts:g} s: t looks like milliseconds; name the "
            "column t_ms if it is (or t_s if it is seconds after all)"
        )
    values = np.column_stack([c * unit_scale(lab, "x", j, x_unit) for c, j in zip(columns[1:], others)])
    return t, values, [lab.names[j] for j in others]
