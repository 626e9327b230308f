"""The run-file writer: a subscriber that keeps a run's HDF5 file (layout: ``dea_cli.io.runfile``) up to date
as the run is recorded, with the disk space for it reserved ahead (``dea_cli.io.diskspace``), so a run stops
before it plays samples its file could not take."""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from ..errors import DataError
from ..results import CHUNK, Run, Segment
from ..subscriber import Subscriber
from .diskspace import check_writable, free_bytes, release, reserve
from .runfile import COMPRESSION, _attr, _to_file

__all__ = ["DISK_RESERVE", "RunFileWriter"]

DISK_RESERVE = 4 << 20
"""Bytes kept free on the run file's disk (closing an HDF5 file writes its metadata): a run stops before."""
CLOSE_BYTES = 1 << 20
"""Bytes a write must leave free where space cannot be reserved (closing the file writes its metadata)."""
WRITE_EVERY_S, WRITE_ROWS = 0.5, 20 * CHUNK
"""Rows reach the file once this much wall time has passed since the last write, or this many are waiting (a
simulated run records faster than real time: fewer, larger writes; a process killed outright loses at most that)."""
STOP_ATTRS = ("played_samples", "voltage_at_stop_kv", "clamped_samples")
"""The run's attributes of how its rig ended (``dea_cli.rig.SafeRig.tally``), written even after a failed write."""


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
        self.failed = ""  # why writing stopped (a write error, no room for rows played); the run is then stopped
        self.full = ""  # why there is no room for more samples (the run is stopped, its last rows still written)
        self.reserved: int | None = None  # bytes reserved on the disk from the file's start (None: not possible)
        self._fd = -1
        self._pending: tuple[Segment, int, int] | None = None  # rows recorded, not yet written
        self._written = 0.0  # time.monotonic() of the last write
        self.recorded = False  # a sample or a result came (a run stopped before either holds only its description)
        self._made: list[Path] = []  # the directories made for the file, deepest first

    def _refuse_existing(self) -> None:
        if self.path.exists() or self.path.is_symlink():
            raise DataError(f"{self.path}: exists already; a run never overwrites one (choose another --out)")

    def _create(self) -> h5py.File:
        try:
            self._made = [d for d in (self.path.parent, *self.path.parent.parents) if not d.exists()]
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

    def discard(self) -> None:
        """Remove the closed file of a run that recorded nothing, and the directories made for it."""
        self.path.unlink(missing_ok=True)
        for d in self._made:
            with contextlib.suppress(OSError):  # not empty: something else is there now
                d.rmdir()

    @property
    def created(self) -> bool:
        """Whether this writer created its file (a run that failed before recording created none)."""
        return self.file is not None

    def _h5(self) -> h5py.File:
        """The run's file: a run calls every other method only after ``start`` created it (a failed ``start``
        fails the run's creation)."""
        assert self.file is not None, "the run file is written to before start() created it"
        return self.file

    def _root_attrs(self, attrs: Mapping[str, Any]) -> None:
        for k, v in attrs.items():
            self._h5().attrs[k] = _attr(v)

    def _guarded(self, what: str, fn: Callable[[], None]) -> None:
        """Run one write; on any write error stop writing (the run is then stopped safely) and say why."""
        if self.failed:
            return
        try:
            fn()
        except (OSError, RuntimeError, ValueError, TypeError) as e:
            self.failed = f"cannot write the run file ({what}: {e})"
            raise DataError(f"{self.path}: {self.failed}; the run is stopped") from None

    def _room_for(self, needed: int, keep: int = DISK_RESERVE) -> str:
        """Keep the next ``needed`` bytes and ``keep`` more writable: grow the reservation (or, where reserving is
        not possible, check the free space); '' when they are, else why not."""
        if self.reserved is not None:
            want = os.fstat(self._fd).st_size + needed + keep
            if want <= self.reserved:
                return ""
            grown = reserve(self._fd, int(max(want, 1.5 * self.reserved)))
            if grown:
                self.reserved = int(max(want, 1.5 * self.reserved))
                return ""
            if grown is None:  # the file system stopped reserving: fall back to checking
                self.reserved = None
        free = free_bytes(self.path)
        if self.reserved is None and free >= needed + keep:
            return ""
        return f"the disk is nearly full ({free / 1e6:.1f} MB free)"

    def start(self, run: Run) -> None:
        planned = int(run.attrs.get("planned_samples") or 0)
        needed = int(planned * 8 * (1 + 18 * max(len(run.channels), 1)) * 0.7)  # compressed, with the sim's states
        free = free_bytes(self.path)
        total = needed + DISK_RESERVE
        if needed and free < total:
            raise DataError(
                f"{self.path}: the run needs about {_mb(total, free)} MB ({planned} samples and the "
                f"{DISK_RESERVE >> 20} MB kept free) but the disk has {_mb(free, total)} MB free; free some space or "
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
            g = self._h5()["segments"].create_group(seg.name)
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
        self.recorded = self.recorded or hi > lo
        if self.failed:
            return
        if self._pending is not None and self._pending[0] is not seg:
            self._write_pending()
        self._pending = (seg, self._pending[1] if self._pending else lo, hi)
        if hi - self._pending[1] >= WRITE_ROWS or time.monotonic() - self._written >= WRITE_EVERY_S:
            self._write_pending()

    def _write_pending(self) -> None:
        """Write (and flush) the rows recorded since the last write, then keep room for the next write; when
        there is none, the run is stopped before it plays samples the file could not take (the rows it still
        records, the stop's, come from the space kept for closing the file)."""
        if self._pending is None or self.failed:
            return
        (seg, lo, hi), self._pending = self._pending, None
        row_bytes = sum(seg[k][:1].nbytes for k in seg.columns)  # uncompressed: a bound of what a row takes
        if self.reserved is None and (why := self._room_for((hi - lo) * row_bytes, CLOSE_BYTES)):
            self.failed = why  # nowhere to put these rows: HDF5 must not meet a full disk
            raise DataError(f"{self.path}: {why}; the run is stopped with the voltage at 0 kV")

        def write() -> None:
            f = self._h5()
            g = f["segments"][seg.name]
            for k in seg.columns:
                ds = g[k]
                ds.resize(hi, axis=0)
                ds[lo:hi] = _to_file(k, seg[k][lo:hi])
            g.attrs["n_samples"] = hi
            f.flush()

        self._guarded(f"samples {lo}-{hi} of {seg.name}", write)
        self._written = time.monotonic()
        if not self.full and (why := self._room_for((WRITE_ROWS + CHUNK) * row_bytes)):
            self.full = why
            raise DataError(
                f"{self.path}: {why}; the run is stopped with the voltage at 0 kV and the file closed with every "
                "sample played"
            )

    def segment_end(self, run: Run, seg: Segment) -> None:
        self._write_pending()

        def end() -> None:
            f = self._h5()
            g = f["segments"][seg.name]
            for k, v in seg.attrs.items():  # also what was learned while it ran (e.g. its real-time summary)
                g.attrs[k] = _attr(v)
            g.attrs["complete"] = seg.complete
            f.flush()

        self._guarded(f"end of {seg.name}", end)

    def update(self, run: Run, path: str, attrs: Mapping[str, Any], data: Mapping[str, tuple[np.ndarray, str]]) -> None:
        self.recorded = self.recorded or bool(data)  # results (attributes alone describe the run)
        self._write_pending()

        def add() -> None:
            f = self._h5()
            g = f if not path else f.require_group(path)
            for k, v in attrs.items():
                g.attrs[k] = _attr(v)
            for k, (arr, units) in data.items():
                a = _to_file(k, np.asarray(arr)) if path.startswith("segments/") else np.asarray(arr)
                g.create_dataset(k, data=a)
                if units:
                    g[k].attrs["units"] = units
            f.flush()

        self._guarded(f"results {path or '/'}", add)

    def stop(self, run: Run) -> None:
        """Write the final status and close; after a failed write, say so in the status and close what can be."""
        if self.file is None or not self.file.id.valid:
            return
        with contextlib.suppress(DataError):  # a failed write is said in the status below
            self._write_pending()
        status = {k: run.attrs[k] for k in ("status", "abort_reason", "finished_utc")}
        why = self.failed or self.full
        if why:  # what the run did after writing stopped: how it ended, and that the voltage is at 0 kV
            status.update({k: run.attrs[k] for k in STOP_ATTRS if k in run.attrs})
            status["status"] = "aborted"
            reason = str(run.attrs.get("abort_reason", ""))
            status["abort_reason"] = reason if why in reason else "; ".join(r for r in (why, reason) if r)
        try:
            self._root_attrs(status)
        except (OSError, RuntimeError) as e:  # the disk refused even the status: what was flushed stays readable
            self.failed = self.failed or f"cannot write the status ({e})"
        finally:
            with contextlib.suppress(OSError, RuntimeError):
                self.file.close()
            release(self.path)


def _mb(a: float, b: float) -> str:
    """``a`` bytes in MB with the digits that tell it apart from ``b`` (13.1 against 12.9, not 13 against 13)."""
    for digits in range(4):
        if f"{a / 1e6:.{digits}f}" != f"{b / 1e6:.{digits}f}":
            break
    return f"{a / 1e6:.{digits}f}"
