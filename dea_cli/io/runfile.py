"""Run files (HDF5): the only module that imports h5py. A :class:`RunFileWriter` subscribes to a run and keeps
its file up to date; :func:`read_run` reads one back as a :class:`~dea_cli.results.Run`.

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

import contextlib
import os
import socket
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from ..errors import DataError
from ..results import CHUNK, Group, Run, Segment, Subscriber, utc_now
from .diskspace import check_writable, free_bytes, release, reserve

__all__ = ["COMPRESSION", "DISK_RESERVE", "RunFileWriter", "check_writable", "new_run_path", "read_run", "run_state"]

_ORDER = ["t", "u_cmd", "u_sent", "u", "x"]  # datasets first in a segment, the rest alphabetically
COMPRESSION: dict[str, Any] | None = {"compression": "gzip", "compression_opts": 1, "shuffle": True}
"""Filter of the sample datasets: gzip (every HDF5 reader has it) level 1 with shuffling; None for none."""
DISK_RESERVE = 4 << 20
"""Bytes kept free on the run file's disk (closing an HDF5 file writes its metadata): a run stops before."""
WRITE_EVERY_S, WRITE_ROWS = 0.5, 20 * CHUNK
"""Rows reach the file once this much wall time has passed since the last write, or this many are waiting (a
simulated run records faster than real time: fewer, larger writes; a process killed outright loses at most that)."""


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


class RunFileWriter(Subscriber):
    """Writes a run to an HDF5 file as it is recorded. The file is created when the run starts (so a command
    that fails before recording writes nothing) and never overwrites one."""

    def __init__(
        self, path: str | Path, compression: Mapping[str, Any] | None = COMPRESSION, *, unique: bool = False
    ) -> None:
        self.path = Path(path)
        self.unique = unique  # a default name: take the next free one (-2, -3, ...) if another run took it
        if not unique:
            self._refuse_existing()
        check_writable(self.path, "the run file")
        self.compression = dict(compression or {})
        self.file: h5py.File | None = None
        self.failed = ""  # why writing stopped (a full disk, a write error); the run is then stopped
        self.reserved: int | None = None  # bytes reserved on the disk from the file's start (None: not possible)
        self._fd = -1
        self._pending: tuple[Segment, int, int] | None = None  # rows recorded, not yet written
        self._written = 0.0  # time.monotonic() of the last write

    def _refuse_existing(self) -> None:
        if self.path.exists() or self.path.is_symlink():
            raise DataError(f"{self.path}: exists already; a run never overwrites one (choose another --out)")

    def _create(self) -> h5py.File:
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise DataError(f"{self.path.parent}: cannot create the output directory ({e.strerror or e})") from None
        stem, n = self.path.stem, 2
        while True:
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)  # exclusive: no race, no overwrite
                os.close(fd)
                break
            except FileExistsError:
                if not self.unique:
                    self._refuse_existing()
                self.path, n = self.path.with_name(f"{stem}-{n}.h5"), n + 1
            except OSError as e:
                raise DataError(f"{self.path}: cannot create the run file ({e.strerror or e})") from None
        try:
            return h5py.File(self.path, "w")  # the empty file this process just created
        except OSError as e:
            raise DataError(f"{self.path}: cannot create the run file ({e})") from None

    @property
    def created(self) -> bool:
        """Whether this writer created its file (a run that failed before recording created none)."""
        return self.file is not None

    def _root_attrs(self, attrs: Mapping[str, Any]) -> None:
        for k, v in attrs.items():
            self.file.attrs[k] = _attr(v)

    def _guarded(self, what: str, fn: Callable[[], None]) -> None:
        """Run one write; on any write error stop writing (the run is then stopped safely) and say why."""
        if self.failed:
            return
        try:
            fn()
        except (OSError, RuntimeError, ValueError, TypeError) as e:
            self.failed = f"cannot write the run file ({what}: {e})"
            raise DataError(f"{self.path}: {self.failed}; the run is stopped") from None

    def _check_space(self, needed: int) -> None:
        """Make sure the next ``needed`` bytes and what closing the file takes can be written: grow the
        reservation (or, where reserving is not possible, check the free space); else stop the run safely."""
        if self.reserved is not None:
            want = os.fstat(self._fd).st_size + needed + DISK_RESERVE
            if want <= self.reserved:
                return
            grown = reserve(self._fd, int(max(want, 1.5 * self.reserved)))
            if grown:
                self.reserved = int(max(want, 1.5 * self.reserved))
                return
            if grown is None:  # the file system stopped reserving: fall back to checking
                self.reserved = None
        free = free_bytes(self.path)
        if self.reserved is None and free >= needed + DISK_RESERVE:
            return
        self.failed = f"the disk is nearly full ({free / 1e6:.1f} MB free)"
        raise DataError(
            f"{self.path}: {self.failed}; the run is stopped with the voltage at 0 kV and the file closed with "
            "every sample recorded so far"
        )

    def start(self, run: Run) -> None:
        planned = int(run.attrs.get("planned_samples") or 0)
        needed = int(planned * 8 * (1 + 18 * max(len(run.channels), 1)) * 0.7)  # compressed, with the sim's states
        free = free_bytes(self.path)
        if needed and free < needed + DISK_RESERVE:
            raise DataError(
                f"{self.path}: the run needs about {needed / 1e6:.0f} MB ({planned} samples, and "
                f"{DISK_RESERVE >> 20} MB kept free) but the disk has {free / 1e6:.0f} MB free; free some space or "
                "choose another --out"
            )
        self.file = self._create()
        self._fd = self.file.id.get_vfd_handle()
        self.reserved = needed + DISK_RESERVE
        got = reserve(self._fd, self.reserved)
        if got is None:
            self.reserved = None  # not here: the free space is checked before every flush instead
        elif not got:
            self.file.close()
            self.file = None
            self.path.unlink(missing_ok=True)  # nothing half-written
            raise DataError(f"{self.path}: cannot reserve {self.reserved / 1e6:.0f} MB for the run on its disk")
        run.path = self.path
        try:
            self._root_attrs(run.attrs)
            self.file.require_group("segments")
            self.file.flush()
        except Exception as e:  # nothing recorded yet: leave no file that is not a run
            self.file.close()
            self.file = None
            self.path.unlink(missing_ok=True)
            if isinstance(e, OSError):
                raise DataError(f"{self.path}: cannot write the run file ({e}); nothing was kept") from None
            raise

    def segment_start(self, run: Run, seg: Segment) -> None:
        def create() -> None:
            g = self.file["segments"].create_group(seg.name)
            for k, v in seg.attrs.items():
                g.attrs[k] = _attr(v)
            for k, (shape, units) in seg.columns.items():
                shape = _to_file(k, np.zeros((1, *shape))).shape[1:]
                kw = {"maxshape": (None, *shape), "dtype": "f8", "chunks": (CHUNK, *shape), **self.compression}
                g.create_dataset(k, shape=(0, *shape), **kw).attrs["units"] = units
            g.attrs["n_samples"] = 0
            g.attrs["complete"] = False

        self._guarded(f"segment {seg.name}", create)

    def rows(self, run: Run, seg: Segment, lo: int, hi: int) -> None:
        if self.failed:
            return
        if self._pending is not None and self._pending[0] is not seg:
            self._write_pending()
        self._pending = (seg, self._pending[1] if self._pending else lo, hi)
        if hi - self._pending[1] >= WRITE_ROWS or time.monotonic() - self._written >= WRITE_EVERY_S:
            self._write_pending()

    def _write_pending(self) -> None:
        """Write (and flush) the rows recorded since the last write."""
        if self._pending is None or self.failed:
            return
        (seg, lo, hi), self._pending = self._pending, None
        self._check_space(2 * sum(seg[k][lo:hi].nbytes for k in seg.columns))

        def write() -> None:
            g = self.file["segments"][seg.name]
            for k in seg.columns:
                ds = g[k]
                ds.resize(hi, axis=0)
                ds[lo:hi] = _to_file(k, seg[k][lo:hi])
            g.attrs["n_samples"] = hi
            self.file.flush()

        self._guarded(f"samples {lo}-{hi} of {seg.name}", write)
        self._written = time.monotonic()

    def segment_end(self, run: Run, seg: Segment) -> None:
        self._write_pending()

        def end() -> None:
            g = self.file["segments"][seg.name]
            for k, v in seg.attrs.items():  # also what was learned while it ran (e.g. its real-time summary)
                g.attrs[k] = _attr(v)
            g.attrs["complete"] = seg.complete
            self.file.flush()

        self._guarded(f"end of {seg.name}", end)

    def update(self, run: Run, path: str, attrs: Mapping[str, Any], data: Mapping[str, tuple[np.ndarray, str]]) -> None:
        self._write_pending()

        def add() -> None:
            g = self.file if not path else self.file.require_group(path)
            for k, v in attrs.items():
                g.attrs[k] = _attr(v)
            for k, (arr, units) in data.items():
                a = _to_file(k, np.asarray(arr)) if path.startswith("segments/") else np.asarray(arr)
                g.create_dataset(k, data=a)
                if units:
                    g[k].attrs["units"] = units
            self.file.flush()

        self._guarded(f"results {path or '/'}", add)

    def stop(self, run: Run) -> None:
        """Write the final status and close; after a failed write, say so in the status and close what can be."""
        if self.file is None or not self.file.id.valid:
            return
        with contextlib.suppress(DataError):  # a failed write is said in the status below
            self._write_pending()
        status = {k: run.attrs[k] for k in ("status", "abort_reason", "finished_utc")}
        if self.failed:  # what the run did after writing stopped: how it ended, and that the voltage is at 0 kV
            status.update({k: run.attrs[k] for k in ("voltage_at_stop_kv", "clamped_samples") if k in run.attrs})
            status["status"] = "aborted"
            reason = str(run.attrs.get("abort_reason", ""))
            status["abort_reason"] = (
                reason if self.failed in reason else "; ".join(r for r in (self.failed, reason) if r)
            )
        try:
            self._root_attrs(status)
        except (OSError, RuntimeError) as e:  # the disk refused even the status: what was flushed stays readable
            self.failed = self.failed or f"cannot write the status ({e})"
        finally:
            with contextlib.suppress(OSError, RuntimeError):
                self.file.close()
            release(self.path)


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
    """
    p = Path(path)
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
