"""Runs in memory: what a rig recorded (segments of samples) and what was computed from it, with subscribers.

A ``Run`` is the result every experiment returns: root attributes, a list of ``Segment`` (one per
frequency, sweep or tracking record) and result groups (e.g. ``identify/x``). Arrays are always
``(N, axes)`` (``(N, axes, n)`` for per-unit states); ``t`` is ``(N,)``.

Writers, progress bars and live tables *subscribe* to a run (as Bluesky's RunEngine feeds its callbacks):
the run calls ``Subscriber.start``, then per segment ``segment_start``, ``rows`` every ``chunk``
samples, ``segment_end``, ``update`` for results added later, and ``stop`` with the final status. Nothing
reads a run back from its file to compute a result: the in-memory run is the result.
"""

from __future__ import annotations

import os
import socket
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import interruption
from .subscriber import Subscriber

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = ["CHUNK", "BetweenSegments", "Group", "Run", "Segment", "utc_now"]

CHUNK = 1000
"""Samples between two ``rows`` notifications (the run file writes them at least every half second)."""

Columns = Mapping[str, tuple[tuple[int, ...], str]]  # dataset name -> (per-sample shape, units)


def utc_now() -> str:
    """The current UTC time, ISO 8601 to the second."""
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


class BetweenSegments(Subscriber):
    """``inner`` told of a segment's rows when the segment ends (or the run stops), not while it runs: a paced
    real-time loop is not held up by a file write (the HDF5 writer takes milliseconds per 1000 rows). A run cut
    short by Ctrl-C, a signal or a safety stop still gets every row to ``inner``; a process killed outright loses
    the segment it was in."""

    def __init__(self, inner: Subscriber) -> None:
        self.inner = inner
        self._pending: list[tuple[Segment, int, int]] = []

    def _flush(self, run: Run) -> None:
        pending, self._pending = self._pending, []
        for seg, lo, hi in pending:
            self.inner.rows(run, seg, lo, hi)

    def start(self, run: Run) -> None:
        self.inner.start(run)

    def segment_start(self, run: Run, seg: Segment) -> None:
        self._flush(run)
        self.inner.segment_start(run, seg)

    def rows(self, run: Run, seg: Segment, lo: int, hi: int) -> None:
        self._pending.append((seg, lo, hi))

    def segment_end(self, run: Run, seg: Segment) -> None:
        self._flush(run)
        self.inner.segment_end(run, seg)

    def update(self, run: Run, path: str, attrs: Mapping[str, Any], data: Mapping[str, tuple[np.ndarray, str]]) -> None:
        self._flush(run)
        self.inner.update(run, path, attrs, data)

    def stop(self, run: Run) -> None:
        self._flush(run)
        self.inner.stop(run)


@dataclass
class Group:
    """Results stored beside the segments (e.g. the identification of one axis): attributes and arrays."""

    attrs: dict[str, Any]
    data: dict[str, np.ndarray] = field(default_factory=dict)


class Segment:
    """One record of a run: named arrays of ``planned`` samples, filled row by row or given whole.

    ``data[key]`` is the array of the rows recorded so far; ``attrs`` describe the segment (kind, axis,
    frequency, ...); ``units[key]`` the unit of each dataset.
    """

    def __init__(
        self, run: Run | None, name: str, attrs: Mapping[str, Any], columns: Columns, planned: int = 0
    ) -> None:
        self.run = run
        self.name = name
        self.attrs: dict[str, Any] = dict(attrs)
        self.columns = dict(columns)
        self.units = {k: u for k, (_, u) in self.columns.items()}
        self._arrays = {k: np.zeros((max(planned, 1), *shape)) for k, (shape, _) in self.columns.items()}
        self.n = 0
        self._emitted = 0
        self.complete = False
        self.closed = False

    @classmethod
    def whole(cls, name: str, attrs: Mapping[str, Any], data: Mapping[str, tuple[np.ndarray, str]]) -> Segment:
        """A finished segment made of whole arrays (``data``: name -> (array, units))."""
        arrays = {k: np.asarray(a, dtype=float) for k, (a, _) in data.items()}
        seg = cls(None, name, attrs, {k: (arrays[k].shape[1:], u) for k, (_, u) in data.items()})
        seg._arrays = arrays
        seg.n = seg._emitted = len(next(iter(arrays.values()))) if arrays else 0
        seg.complete = seg.closed = bool(attrs.get("complete", True))
        return seg

    @property
    def data(self) -> dict[str, np.ndarray]:
        """Every dataset, the rows recorded so far."""
        return {k: a[: self.n] for k, a in self._arrays.items()}

    @property
    def n_samples(self) -> int:
        return self.n

    def __getitem__(self, key: str) -> np.ndarray:
        return self._arrays[key][: self.n]

    def __contains__(self, key: str) -> bool:
        return key in self._arrays

    def snapshot(self) -> tuple[int, Mapping[str, np.ndarray]]:
        """The number of rows recorded so far and the arrays holding them, for a reader on another thread (a
        live page): rows below that number are final, whatever the recording thread does meanwhile (the arrays
        may be longer; a grown array is a new one, its rows copied first)."""
        n = self.n
        return n, self._arrays

    def column(self, key: str, axis: int) -> np.ndarray:
        """Dataset ``key`` of one axis, (N,): column ``axis`` of an (N, axes) dataset, or the only column of
        a one-axis dataset (a record of the segment's own axis, e.g. ``x_pred``)."""
        a = self[key]
        return a[:, axis if a.shape[1] > 1 else 0]

    def append(self, **row: ArrayLike) -> None:
        """Record one sample; subscribers hear of it every ``CHUNK`` rows."""
        self._room(1)
        n = self.n
        for k, a in self._arrays.items():
            a[n] = row[k]
        self._added(1)

    def extend(self, **rows: np.ndarray) -> None:
        """Record several samples at once (each dataset's rows along the first axis)."""
        k = len(next(iter(rows.values())))
        self._room(k)
        n = self.n
        for key, a in self._arrays.items():
            a[n : n + k] = rows[key]
        self._added(k)

    def _room(self, k: int) -> None:
        """Grow the arrays (at least doubling them) so that ``k`` more rows fit."""
        size = len(next(iter(self._arrays.values())))
        if self.n + k > size:
            grow = max(self.n + k, 2 * size) - size
            self._arrays = {key: np.concatenate([a, np.zeros((grow, *a.shape[1:]))]) for key, a in self._arrays.items()}

    def _added(self, k: int) -> None:
        self.n += k
        if self.n - self._emitted >= (self.run.chunk if self.run is not None else CHUNK):
            self.flush()

    def flush(self) -> None:
        """Tell the subscribers of the rows not yet announced."""
        if self.n > self._emitted and self.run is not None:
            lo, self._emitted = self._emitted, self.n
            self.run._emit("rows", self, lo, self.n)

    def close(self, complete: bool = True) -> None:
        """End the segment (``complete=False``: it was cut short)."""
        self.flush()
        self.complete, self.closed = complete, True
        self.attrs["complete"] = complete
        self.attrs["n_samples"] = self.n
        if self.run is not None:
            self.run._emit("segment_end", self)

    def add(self, attrs: Mapping[str, Any], data: Mapping[str, tuple[np.ndarray, str]]) -> None:
        """Add attributes and whole datasets (e.g. a model's prediction) to this segment."""
        self.attrs.update(attrs)
        for k, (arr, units) in data.items():
            self._arrays[k] = np.asarray(arr, dtype=float)
            self.units[k] = units
        if self.run is not None:
            self.run._emit("update", f"segments/{self.name}", dict(attrs), dict(data))


class Run:
    """A run in memory: ``attrs``, ``segments`` and result ``groups``; use as a context manager.

    Leaving the ``with`` block normally marks the run ``complete``; an exception marks it ``aborted``
    with the reason (KeyboardInterrupt: 'interrupted by user (Ctrl-C)') and is re-raised.

    Parameters
    ----------
    attrs : mapping
        What the run is (``kind``, ``case``, ``channels``, ``Ts`` in s, ``config_yaml``, ...).
    subscribers : sequence of Subscriber
        Followers of the run as it is recorded (the run-file writer, a progress bar).
    chunk : int
        Samples between two ``rows`` notifications.
    """

    def __init__(self, attrs: Mapping[str, Any], subscribers: Sequence[Subscriber] = (), chunk: int = CHUNK) -> None:
        from . import __version__

        self.attrs: dict[str, Any] = {
            "dea_version": __version__,
            "created_utc": utc_now(),
            "status": "running",
            "abort_reason": "",
            "finished_utc": "",
            "pid": os.getpid(),
            "host": socket.gethostname(),
            **attrs,
        }
        self.segments: list[Segment] = []
        self.groups: dict[str, Group] = {}
        self.subscribers = list(subscribers)
        self.chunk = chunk
        self.path: Path | None = None  # where a subscriber stores it (set by the run-file writer)
        self._open: Segment | None = None
        self._emit("start")

    @classmethod
    def stored(
        cls,
        attrs: Mapping[str, Any],
        segments: Sequence[Segment],
        groups: Mapping[str, Group],
        path: Path | None = None,
    ) -> Run:
        """A run read back from storage (no subscribers; its status is what was stored)."""
        run = cls.__new__(cls)
        run.attrs, run.segments, run.groups = dict(attrs), list(segments), dict(groups)
        run.subscribers, run._open, run.path, run.chunk = [], None, path, CHUNK
        for s in run.segments:
            s.run = run
        return run

    # -- description
    @property
    def channels(self) -> list[str]:
        """The axes recorded, in column order."""
        return list(self.attrs.get("channels", []))

    @property
    def status(self) -> str:
        return str(self.attrs.get("status", "?"))

    @property
    def abort_reason(self) -> str:
        return str(self.attrs.get("abort_reason", ""))

    def of_kind(self, kind: str, axis: str | None = None) -> Iterator[Segment]:
        """The segments of one kind (sweep, sinusoid, open_loop, tracking, ...) that hold data."""
        for s in self.segments:
            if s.attrs.get("kind") == kind and s.n and (axis is None or s.attrs.get("axis") == axis):
                yield s

    def segment(self, name: str) -> Segment:
        """A segment by its full name (``000_sin_x_1Hz``) or by the part after the index (``sin_x_1Hz``)."""
        for s in self.segments:
            if name in (s.name, s.name.split("_", 1)[-1]):
                return s
        raise KeyError(f"no segment {name!r}; segments: {[s.name for s in self.segments]}")

    # -- recording
    def begin_segment(self, name: str, attrs: Mapping[str, Any], columns: Columns, planned: int = 0) -> Segment:
        """Start segment ``NNN_name`` (the previous one, if open, is closed)."""
        self._close_open()
        seg = Segment(
            self, f"{len(self.segments):03d}_{name}", {**attrs, "index": len(self.segments)}, columns, planned
        )
        self.segments.append(seg)
        self._open = seg
        self._emit("segment_start", seg)
        return seg

    def add_segment(self, name: str, attrs: Mapping[str, Any], data: Mapping[str, tuple[np.ndarray, str]]) -> Segment:
        """Add a whole, finished segment (e.g. a record read from a data file)."""
        self._close_open()
        full = f"{len(self.segments):03d}_{name}"
        seg = Segment.whole(full, {**attrs, "index": len(self.segments), "complete": True}, data)
        seg.run = self
        self.segments.append(seg)
        self._emit("segment_start", seg)
        self._emit("rows", seg, 0, seg.n)
        seg.close(True)
        return seg

    def add_group(self, path: str, attrs: Mapping[str, Any], data: Mapping[str, np.ndarray]) -> Group:
        """Results beside the segments (``identify/x``: the trial history, values, intervals)."""
        g = self.groups[path] = Group(dict(attrs), {k: np.asarray(v) for k, v in data.items()})
        self._emit("update", path, g.attrs, {k: (v, "") for k, v in g.data.items()})
        return g

    def set_attrs(self, **attrs: Any) -> None:
        """Add or change root attributes."""
        self.attrs.update(attrs)
        self._emit("update", "", attrs, {})

    def finish(self, status: str = "complete", reason: str = "") -> None:
        """Close the open segment and end the run with ``status`` (idempotent)."""
        if self.attrs["status"] != "running":
            return
        if self._open is not None and not self._open.closed:
            self._open.close(complete=status == "complete")
        self._open = None
        self.attrs.update(status=status, abort_reason=reason, finished_utc=utc_now())
        self._emit("stop")

    def _close_open(self) -> None:
        """A segment left open when the next one starts was cut short (its loop raised)."""
        if self._open is not None and not self._open.closed:
            self._open.close(complete=False)
        self._open = None

    def _emit(self, what: str, *args: Any) -> None:
        for s in self.subscribers:
            getattr(s, what)(self, *args)

    def __enter__(self) -> Run:
        return self

    def __exit__(self, et: type[BaseException] | None, ev: BaseException | None, tb: TracebackType | None) -> None:
        if et is None:
            self.finish("complete")
        elif isinstance(ev, KeyboardInterrupt):
            self.finish("aborted", f"{interruption(ev)} (the voltage was set to 0 kV)")
        else:
            self.finish("aborted", f"{et.__name__}: {ev}" if not str(ev).startswith(et.__name__) else str(ev))

    # -- presentation
    def plot(self) -> list[Any]:
        """The figures of this run (by its kind: Figs. 6-13) as matplotlib Figures."""
        from .report.figures import run_figures

        return run_figures(self)

    def to_dataframe(self) -> Any:
        """Every segment's samples as a pandas DataFrame indexed by (segment, t in s), a column per dataset and
        axis (``x_x``, ``u_x``, ...); units in ``attrs["units"]`` (needs the ``frames`` extra)."""
        from .interop.frames import run_frame

        return run_frame(self)

    def to_xarray(self) -> Any:
        """The run as an xarray DataTree: a node per segment with its attributes, variables over (t, channel)
        with their units (needs the ``frames`` extra)."""
        from .interop.frames import run_tree

        return run_tree(self)
