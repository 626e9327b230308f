"""Where identification data come from: recorded run files (any backend) or a lab's own files (delimited text,
MATLAB .mat, LabVIEW .tdms; read into columns by ``.labfiles``, their roles and units by ``.columns``).

Each source yields ``Record`` records per axis: the voltage the actuator saw (``u``, kV, held
over each sample) and the measured displacement (``x``, m), at the record's own uniform sample time (the config's
Ts, or the rate a lab recorded at). A file that cannot serve gets one ``DataError`` naming it and what is wrong.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..config.case import CaseConfig
from ..errors import DataError
from ..identify.fitting import Record
from ..results import Run
from .columns import UNITS, case_roles, parse_columns, resolve_columns, unit_scale
from .labfiles import LAB_SUFFIXES, LabFile, open_lab_file
from .runfile import read_run
from .tables import check_finite, check_increasing

__all__ = [
    "LAB_SUFFIXES",
    "MAX_STEP_FACTOR",
    "UNIFORM_TOLERANCE",
    "experiments_from_files",
    "experiments_from_lab_file",
    "experiments_from_run",
    "sample_time",
]

UNIFORM_TOLERANCE = 1e-3
"""How far a step of t may be from the record's sample time, relative (printed times carry a few digits)."""
MAX_STEP_FACTOR = 10.0
"""A record sampled more than this many times slower than the config's Ts is refused (t in ms given as s, or too
coarse for the model's dynamics: ``--set rig.Ts=...`` fits it anyway)."""
_KINDS = ("sinusoid", "sweep", "csv", "mat", "tdms")


def _check_plausible(where: str, u: np.ndarray, x: np.ndarray, limit_kv: float, sensor_m: tuple[float, float]) -> None:
    """Refuse data whose units look wrong: u above the channel's limit or negative, x outside the sensor's
    range or without any range; each with the option that fixes the unit."""
    if np.max(u) > 1.05 * limit_kv:
        raise DataError(
            f"{where}: u reaches {np.max(u):.6g}, above the channel's limit of {limit_kv:g} kV; u must be the "
            "voltage the actuator saw, in kV (if it is in volts, give --u-unit V)"
        )
    if np.min(u) < -0.01 * limit_kv:
        raise DataError(f"{where}: u goes down to {np.min(u):.6g} kV; a DEA's voltage is never negative")
    lo, hi = sensor_m
    if np.min(x) < lo or np.max(x) > hi:
        raise DataError(
            f"{where}: x reaches {np.min(x):.6g} .. {np.max(x):.6g} m, outside the sensor's range "
            f"[{lo:g}, {hi:g}] m (if x is in mm, give --x-unit mm)"
        )
    if np.max(x) == np.min(x):
        raise DataError(f"{where}: x has no range (every value {x[0]:g} m): nothing to identify from")
    if not np.max(u) > 0:
        raise DataError(f"{where}: u is 0 kV throughout (nothing drove the actuator): nothing to identify from")


def _check_values(where: str, u: np.ndarray, x: np.ndarray) -> None:
    if len(u) != len(x) or len(u) < 10:
        raise DataError(f"{where}: needs at least 10 samples of u and x of equal length, got {len(u)} and {len(x)}")
    check_finite(where, "u", u)
    check_finite(where, "x", x)


def _check_uniform(where: str, t: np.ndarray, Ts: float, mean_step: float) -> None:
    """Refuse a t whose steps are not all ``Ts`` (within ``UNIFORM_TOLERANCE``), naming the first odd row."""
    check_finite(where, "t", t)
    check_increasing(where, t)
    dt = np.diff(t)
    bad = np.abs(dt - Ts) > UNIFORM_TOLERANCE * Ts
    if bad.any():
        i = int(np.argmax(bad))
        raise DataError(
            f"{where}: sample times are not uniform: t steps by {dt[i]:.6g} s at row {i + 2} ({t[i]:.9g} s, then "
            f"{t[i + 1]:.9g} s), the record's step is {mean_step:.6g} s; resample the data at one rate first"
        )


def sample_time(where: str, t: np.ndarray, Ts: float) -> float:
    """The sample time of a record's ``t`` (s): ``Ts`` (the config's) when t steps by it, else the record's own step
    (to 6 digits). Refused, naming the row, when t does not increase or its steps are not uniform; refused when the
    step is over ``MAX_STEP_FACTOR`` times ``Ts``."""
    n = len(t)
    step = float((t[-1] - t[0]) / (n - 1)) if n > 1 and np.isfinite(t[[0, -1]]).all() else float("nan")
    own = Ts if abs(step - Ts) <= 1e-6 * Ts else float(f"{step:.6g}")
    _check_uniform(where, t, own, step)
    _check_step(where, own, Ts)
    return own


def _check_step(where: str, step: float, Ts: float) -> None:
    """Refuse a record sampled over ``MAX_STEP_FACTOR`` times slower than the config's ``Ts``."""
    if step > MAX_STEP_FACTOR * Ts:
        hint = (
            "t looks like milliseconds: give t in seconds, or name its unit (t_ms, 'Time (ms)')"
            if abs(step / Ts - 1000) < 1
            else f"record faster, or give --set rig.Ts={step:g} to fit at this step anyway"
        )
        raise DataError(
            f"{where}: t steps by {step:g} s, {step / Ts:.4g} times the config's rig.Ts = {Ts:g} s (at most "
            f"{MAX_STEP_FACTOR:g} times); {hint}"
        )


def experiments_from_run(run: Run, case: CaseConfig, role: str | None = None) -> dict[str, list[Record]]:
    """Records of a run per axis, each at its segment's Ts: sinusoid segments are fitted, sweep segments held out
    (``role`` forces one role for all); a record is named ``<run file stem>/<segment>``."""
    names = [a.name for a in case.axes]
    channels = run.channels
    missing = [n for n in names if n not in channels]
    source = run.path if run.path is not None else "the run"
    if missing:
        raise DataError(f"{source}: recorded on axes {channels}, the config needs {names}")
    Ts = case.rig.Ts
    stem = run.path.stem if run.path is not None else str(run.attrs.get("kind", "run"))
    out: dict[str, list[Record]] = {n: [] for n in names}
    for s in run.segments:
        kind, axis = s.attrs.get("kind"), s.attrs.get("axis")
        if kind not in _KINDS or axis not in names or s.n == 0:
            continue
        where = f"{source}, segment {s.name}"
        for key in ("u", "x", "t"):
            if key not in s:
                raise DataError(f"{where}: has no dataset {key!r} (needs t, u and x)")
        seg_ts = float(s.attrs.get("Ts", run.attrs.get("Ts", Ts)))
        j = channels.index(axis)
        u, x = s.column("u", j), s.column("x", j)
        _check_values(where, u, x)
        _check_uniform(where, np.asarray(s["t"], dtype=float), seg_ts, seg_ts)
        _check_step(where, seg_ts, Ts)
        a = case.axes[names.index(axis)]
        _check_plausible(where, u, x, a.voltage_limit_kv, case.rig.sensor.range_m)
        r = role or s.attrs.get("role") or ("fit" if kind == "sinusoid" else "validation")
        f = s.attrs.get("frequency_hz")
        out[axis].append(
            Record(
                f"{stem}/{s.name}", np.array(u), np.array(x), seg_ts, str(r), str(kind), None if f is None else float(f)
            )
        )
    return out


def _lab_records(
    lab: LabFile, case: CaseConfig, units: tuple[str, str], role: str, given: dict[str, str | int]
) -> dict[str, list[Record]]:
    """The records of a lab file per axis, each at its own sample time (``sample_time``)."""
    names = [a.name for a in case.axes]
    roles = case_roles(names)
    t_idx, found = resolve_columns(lab, roles, given)
    idx = [*([] if t_idx is None else [t_idx]), *found.values()]
    columns = dict(zip(idx, lab.load(idx)))
    t = None if t_idx is None else columns[t_idx] * unit_scale(lab, "t", t_idx)
    out: dict[str, list[Record]] = {}
    for i, n in enumerate(names):
        ru, rx = roles[1 + 2 * i], roles[2 + 2 * i]
        iu, ix = found[ru], found[rx]
        u = columns[iu] * unit_scale(lab, ru, iu, units[1])
        x = columns[ix] * unit_scale(lab, rx, ix, units[0])
        where = str(lab.path) if len(names) == 1 else f"{lab.path} (axis {n})"
        ti = t if t is not None else lab.times[iu]
        if t is None and not np.array_equal(ti, lab.times[ix]):
            raise DataError(f"{where}: {lab.names[iu]!r} and {lab.names[ix]!r} have different time bases")
        _check_values(where, u, x)
        if len(ti) != len(u):
            raise DataError(f"{where}: t has {len(ti)} samples, u and x {len(u)}; they must be of one length")
        Ts = sample_time(where, ti, case.rig.Ts)
        _check_plausible(where, u, x, case.axes[i].voltage_limit_kv, case.rig.sensor.range_m)
        out[n] = [Record(lab.path.stem, u, x, Ts, role, _kind(lab.path))]
    return out


def _kind(path: Path) -> str:
    return {".mat": "mat", ".tdms": "tdms"}.get(path.suffix.lower(), "csv")


def experiments_from_lab_file(
    path: Path,
    case: CaseConfig,
    x_unit: str = "m",
    role: str = "fit",
    u_unit: str = "kV",
    columns: str | None = None,
) -> dict[str, list[Record]]:
    """The records of a lab file (delimited text, MATLAB .mat, LabVIEW .tdms) per axis: ``t`` and, for one axis,
    ``u`` and ``x``; for several axes ``u_<axis>`` and ``x_<axis>``, found by name or mapped by ``columns``
    (``--columns t=0,u=2,x=Laser (mm)``). A column's unit is the file's or its name's (``t_ms``, ``Time (ms)``,
    ``u_V``, ``x [mm]``), else ``x_unit`` (m, mm, um) and ``u_unit`` (kV, V); t is in s."""
    if x_unit not in UNITS["x"]:
        raise DataError(f"--x-unit {x_unit!r}: allowed are {', '.join(UNITS['x'])}")
    if u_unit not in UNITS["u"]:
        raise DataError(f"--u-unit {u_unit!r}: allowed are {', '.join(UNITS['u'])}")
    given = parse_columns(columns, case_roles([a.name for a in case.axes]))
    return _lab_records(open_lab_file(path), case, (x_unit, u_unit), role, given)


def experiments_from_files(
    paths: Sequence[Path],
    case: CaseConfig,
    x_unit: str,
    role: str | None = None,
    u_unit: str = "kV",
    columns: str | None = None,
) -> dict[str, list[Record]]:
    """Records of many run files (.h5) and lab files (``LAB_SUFFIXES``, ``columns`` mapping their roles), per
    axis."""
    out: dict[str, list[Record]] = {a.name: [] for a in case.axes}
    parse_columns(columns, case_roles(list(out)))  # a bad mapping is refused even when no lab file needs it
    for p in paths:
        if p.is_dir():
            raise DataError(
                f"{p}: is a directory; give the run files (.h5) or CSV files in it (or .mat, .tdms; --data each)"
            )
        if p.suffix.lower() in LAB_SUFFIXES:
            got = experiments_from_lab_file(p, case, x_unit, role or "fit", u_unit, columns)
        else:
            got = experiments_from_run(read_run(p), case, role)
        for axis, exps in got.items():
            out[axis].extend(exps)
    return out
