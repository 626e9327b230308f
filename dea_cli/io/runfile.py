"""Run files (HDF5), their layout and how they are read: ``read_run`` reads one back as a
``Run``; ``dea_cli.io.runwriter.RunFileWriter`` writes one as the run is recorded.

Layout (readable with h5py alone)::

    /                    attrs: dea_version, command, config_yaml, backend, seed, created_utc,
                                finished_utc, status ('running' | 'complete' | 'aborted'), abort_reason,
                                kind, case, channels, Ts, pid, host (+ backend info)
    /segments/NNN_name   attrs: index, kind, axis, ... (what the segment is), n_samples, complete
        t      (N,)            s
        u_cmd  (N,) | (N, A)   kV   voltage asked for by the experiment or controller
        u_sent (N,) | (N, A)   kV   voltage that left the safety layer (u_cmd clamped to [0, limit])
        u      (N,) | (N, A)   kV   voltage applied over [t, t + Ts) (what the actuator saw)
        x      (N,) | (N, A)   m    measured displacement at t
        x_true, v_true, z_true ...  simulation only: the plant's true states at t
    /identify/<axis>     identification results (trial history, values, intervals)
    every dataset has a ``units`` attribute; shape (N,) for one axis, (N, axes) for several.

In memory every per-axis dataset is (N, axes) (a one-axis record (N, 1)); the file keeps the documented
shapes, squeezing the axis of one-axis data on the way out and restoring it on the way in. Sample data are
chunked, gzip-compressed (with byte shuffling) and written and flushed at least every ``WRITE_EVERY_S`` of wall
time (each ``CHUNK`` of a real-time run), so a run killed part way still opens and holds what was recorded; its
status stays ``running`` (a hard kill) or becomes ``aborted``.
"""

from __future__ import annotations

import os
import socket
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from ..errors import DataError
from ..results import Group, Run, Segment, utc_now
from .diskspace import check_writable

__all__ = ["COMPRESSION", "check_writable", "new_run_path", "read_run", "run_state"]

_ORDER = ["t", "u_cmd", "u_sent", "u", "x"]  # datasets first in a segment, the rest alphabetically
COMPRESSION: dict[str, Any] | None = {"compression": "gzip", "compression_opts": 1, "shuffle": True}
"""Filter of the sample datasets: gzip (every HDF5 reader has it) level 1 with shuffling; None for none."""


def _attr(v: Any) -> Any:
    if isinstance(v, (list, tuple)) and v and all(isinstance(s, str) for s in v):
        return np.array(v, dtype=h5py.string_dtype())
    return v


def _to_file(key: str, a: np.ndarray) -> np.ndarray:
    """The shape a dataset has on disk: the axis dimension of one-axis data squeezed."""
    if key != "t" and a.ndim >= 2 and a.shape[1] == 1:
        return a[:, 0]
    return a


def _from_file(key: str, a: np.ndarray, single: bool) -> np.ndarray:
    """The in-memory shape of a dataset read from disk: (N, axes, ...)."""
    if key == "t" or a.ndim == 0:
        return a
    if single or a.ndim == 1:
        return a[:, None]
    return a


def _py(v: Any) -> Any:
    if isinstance(v, bytes):
        return v.decode()
    if isinstance(v, np.ndarray):
        return [_py(x) for x in v.tolist()] if v.dtype.kind in "OSU" else v
    if isinstance(v, np.generic):
        return v.item()
    return v


def read_run(path: str | Path, *, with_data: bool = True) -> Run:
    """Read a run file (also one still being written or left behind by a killed process).

    Parameters
    ----------
    path : str or Path
        The run file (.h5).
    with_data : bool
        False: read only the attributes and the datasets' shapes (the arrays are zeros).

    Returns
    -------
    Run
        The run as recorded: attributes, segments with their datasets as (N, axes) arrays, result groups;
        ``.plot()`` draws its figures.

    Examples
    --------
    >>> import tempfile, pathlib, dea_cli as dea
    >>> with tempfile.TemporaryDirectory() as d:
    ...     path = pathlib.Path(d) / "sine.h5"
    ...     _ = dea.run_sinusoid(dea.load_case(case="conical"), [1.0], path=path)
    ...     run = dea.read_run(path)
    >>> run.attrs["kind"], run.segments[0]["x"].shape
    ('sinusoid', (10000, 1))

    See Also
    --------
    [`Run`][dea_cli.Run]: what it returns; the [run files guide](../guide/runfiles.md): the file's layout.
    """
    p = Path(path)
    if p.is_dir():
        raise DataError(f"{p}: is a directory; give a run file (.h5) in it, or several")
    if not p.is_file():
        raise DataError(f"{p}: no such run file")
    try:
        f = h5py.File(p, "r", locking=False)
    except OSError as e:
        raise DataError(f"{p}: not a readable HDF5 run file ({e})") from None
    with f:
        if "segments" not in f or "status" not in f.attrs:
            raise DataError(f"{p}: an HDF5 file, but not a dea run (no /segments or status attribute)")
        try:
            attrs = {k: _py(v) for k, v in f.attrs.items()}
            single = len(attrs.get("channels", [])) <= 1
            segments = _read_segments(f["segments"], with_data, single)
            groups = _read_groups(f)  # small: read always
        except (OSError, RuntimeError, KeyError) as e:  # caught mid-write by another process
            raise DataError(f"{p}: cannot read it consistently ({e}); if it is being written, try again") from None
    return Run.stored(attrs, segments, groups, path=p)


def _read_segments(root: h5py.Group, with_data: bool, single: bool) -> list[Segment]:
    segs = []
    for name in sorted(root, key=lambda n: int(root[n].attrs.get("index", 0))):
        g = root[name]
        keys = sorted(g, key=lambda k: (_ORDER.index(k) if k in _ORDER else len(_ORDER), k))
        data = {}
        for k in keys:
            a = g[k][()] if with_data else np.broadcast_to(np.float64(0), g[k].shape)
            data[k] = (_from_file(k, a, single), str(_py(g[k].attrs.get("units", ""))))
        segs.append(Segment.whole(name, {k: _py(v) for k, v in g.attrs.items()}, data))
    return segs


def _read_groups(f: h5py.File) -> dict[str, Group]:
    out: dict[str, Group] = {}

    def visit(name: str, obj: Any) -> None:
        if isinstance(obj, h5py.Group) and not name.startswith("segments") and obj.attrs:
            arrays = {k: obj[k][()] for k in obj if isinstance(obj[k], h5py.Dataset)}
            out[name] = Group({k: _py(v) for k, v in obj.attrs.items()}, arrays)

    f.visititems(visit)
    return out


def new_run_path(out: Path, kind: str, case: str) -> Path:
    """``out/<kind>-<case>-<UTC time>.h5``, or ``out`` itself when it ends in .h5; never an existing file."""
    if out.suffix == ".h5":
        return out
    stamp = utc_now().replace(":", "").replace("-", "").replace("+0000", "Z")
    path = out / f"{kind}-{case}-{stamp}.h5"
    n = 2
    while path.exists():
        path = out / f"{kind}-{case}-{stamp}-{n}.h5"
        n += 1
    return path


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def run_state(attrs: Mapping[str, Any]) -> str:
    """One line on how the run ended: complete, aborted (why), running, or incomplete."""
    status = attrs.get("status", "?")
    if status == "complete":
        return "complete"
    if status == "aborted":
        return f"aborted: {attrs.get('abort_reason') or 'no reason recorded'}"
    if status == "running":
        same_host = attrs.get("host") == socket.gethostname()
        if same_host and _alive(int(attrs.get("pid", -1))):
            return f"running (process {attrs.get('pid')} is still writing it)"
        return "INCOMPLETE: the process writing this run ended without closing it (killed or crashed)"
    return f"unknown status {status!r}"
