"""Where identification data come from: recorded run files (any backend) or plain CSV files.

Each source yields :class:`~dea_cli.fitting.Record` records per axis: the voltage the actuator saw
(``u``, kV, held over each sample) and the measured displacement (``x``, m), both at the sample time of
the config. A file that cannot serve gets one :class:`DataError` naming it and what is wrong.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..config.case import CaseConfig
from ..errors import DataError
from ..identify.fitting import Record
from ..results import Run
from .runfile import read_run
from .tables import TIME_UNITS, check_increasing, read_csv_columns, read_csv_header, unit_column

__all__ = ["experiments_from_csv", "experiments_from_files", "experiments_from_run"]

X_UNITS = {"m": 1.0, "mm": 1e-3}
U_UNITS = {"kV": 1.0, "V": 1e-3}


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


def _check_record(where: str, t: np.ndarray | None, u: np.ndarray, x: np.ndarray, Ts: float) -> None:
    if len(u) != len(x) or len(u) < 10:
        raise DataError(f"{where}: needs at least 10 samples of u and x of equal length, got {len(u)} and {len(x)}")
    for name, v in (("u", u), ("x", x)):
        bad = ~np.isfinite(v)
        if bad.any():
            raise DataError(
                f"{where}: {name} has {int(bad.sum())} NaN or infinite values (first at row "
                f"{int(np.argmax(bad))}); remove or repair them"
            )
    if t is not None:
        check_increasing(where, t)
        dt = np.diff(t)
        if np.any(np.abs(dt - Ts) > 1e-6 * Ts + 1e-9):
            hint = " (t looks like milliseconds: give t in seconds)" if abs(np.median(dt) / Ts - 1000) < 1 else ""
            raise DataError(
                f"{where}: sample times are not uniform at the config's Ts = {Ts:g} s "
                f"(steps from {dt.min():.6g} to {dt.max():.6g} s){hint}; resample the data first"
            )


def experiments_from_run(run: Run, case: CaseConfig, role: str | None = None) -> dict[str, list[Record]]:
    """Records of a run per axis: sinusoid segments are fitted, sweep segments held out (``role`` forces one
    role for all); a record is named ``<run file stem>/<segment>``."""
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
        if kind not in ("sinusoid", "sweep", "csv") or axis not in names or s.n == 0:
            continue
        where = f"{source}, segment {s.name}"
        for key in ("u", "x", "t"):
            if key not in s:
                raise DataError(f"{where}: has no dataset {key!r} (needs t, u and x)")
        seg_ts = float(s.attrs.get("Ts", run.attrs.get("Ts", Ts)))
        if abs(seg_ts - Ts) > 1e-9 * Ts:
            raise DataError(f"{where}: sampled at {seg_ts:g} s, the config's Ts is {Ts:g} s")
        j = channels.index(axis)
        u, x = s.column("u", j), s.column("x", j)
        _check_record(where, s["t"], u, x, Ts)
        a = case.axes[names.index(axis)]
        _check_plausible(where, u, x, a.voltage_limit_kv, case.rig.sensor.range_m)
        r = role or s.attrs.get("role") or ("fit" if kind == "sinusoid" else "validation")
        f = s.attrs.get("frequency_hz")
        out[axis].append(
            Record(f"{stem}/{s.name}", np.array(u), np.array(x), Ts, str(r), str(kind), None if f is None else float(f))
        )
    return out


def experiments_from_csv(
    path: Path, case: CaseConfig, x_unit: str, role: str = "fit", u_unit: str = "kV"
) -> dict[str, list[Record]]:
    """A CSV with a header: ``t`` (s) and, for one axis, ``u`` and ``x``; for several axes ``u_<axis>`` and
    ``x_<axis>`` per axis. ``x_unit`` (m or mm) and ``u_unit`` (kV or V) say how x and u are given, unless a
    column names its unit (``t_s``, ``t_ms``, ``u_kV``, ``u_V``, ``x_m``, ``x_mm``, as `dea export` writes)."""
    if x_unit not in X_UNITS:
        raise DataError(f"--x-unit {x_unit!r}: allowed are {', '.join(X_UNITS)}")
    if u_unit not in U_UNITS:
        raise DataError(f"--u-unit {u_unit!r}: allowed are {', '.join(U_UNITS)}")
    names = [a.name for a in case.axes]
    cols = {n: ("u", "x") if len(names) == 1 else (f"u_{n}", f"x_{n}") for n in names}
    need = ["t", *(c for pair in cols.values() for c in pair)]
    header = read_csv_header(path)
    units = {"t": TIME_UNITS, **{c: U_UNITS if c.startswith("u") else X_UNITS for c in need[1:]}}
    given = {"t": 1.0, **{c: (U_UNITS[u_unit] if c.startswith("u") else X_UNITS[x_unit]) for c in need[1:]}}
    found = {c: unit_column(header, c, units[c]) for c in need}
    absent = [c for c, f in found.items() if f is None]
    if absent:
        raise DataError(
            f"{path}: missing column(s) {', '.join(absent)}; needs {', '.join(need)} (t in s, u in kV, x in "
            "--x-unit; or with the unit in the name, as dea export writes them: t_s, u_kV, x_m, x_mm, u_V)"
        )
    header, data = read_csv_columns(path, [found[c][0] for c in need])  # type: ignore[index]
    data = data * np.array([f[1] if f[1] is not None else given[c] for c, f in found.items()])  # type: ignore[union-attr]
    t = data[:, 0]
    out: dict[str, list[Record]] = {}
    for i, n in enumerate(names):
        u, x = data[:, 1 + 2 * i], data[:, 2 + 2 * i]
        _check_record(str(path), t, u, x, case.rig.Ts)
        _check_plausible(f"{path} (axis {n})", u, x, case.axes[i].voltage_limit_kv, case.rig.sensor.range_m)
        out[n] = [Record(f"{path.stem}", u, x, case.rig.Ts, role, "csv")]
    return out


def experiments_from_files(
    paths: Sequence[Path], case: CaseConfig, x_unit: str, role: str | None = None, u_unit: str = "kV"
) -> dict[str, list[Record]]:
    """Records of many run files (.h5) and CSV files, per axis."""
    out: dict[str, list[Record]] = {a.name: [] for a in case.axes}
    for p in paths:
        if p.is_dir():
            raise DataError(f"{p}: is a directory; give the run files (.h5) or CSV files in it (--data each)")
        if p.suffix.lower() == ".csv":
            got = experiments_from_csv(p, case, x_unit, role or "fit", u_unit)
        else:
            got = experiments_from_run(read_run(p), case, role)
        for axis, exps in got.items():
            out[axis].extend(exps)
    return out
