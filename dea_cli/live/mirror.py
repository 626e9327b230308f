"""The page server's copy of a run: what the run's process tells it (``LiveFeed.drain``, as messages), and what
the page draws of it (``state``: the run's status, the stage, a segment's samples decimated, each search's best
loss per trial). It lives in the server's process: serving a page never takes the run's interpreter."""

from __future__ import annotations

import base64
import threading
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from .envelope import Envelope

__all__ = ["Message", "Mirror"]

Message = tuple[Any, ...]
"""One thing the run's process tells the server: ``(kind, ...)`` (see ``Mirror.apply``)."""


def _b64(a: np.ndarray) -> str:
    """An array as base64 of little-endian float32 (the page reads it as a Float32Array)."""
    return base64.b64encode(np.ascontiguousarray(a, dtype="<f4").tobytes()).decode("ascii")


class _Segment:
    """One segment as the server holds it: its description and its rows so far (t, x, u, the reference)."""

    def __init__(self, name: str, attrs: Mapping[str, Any], planned: int, ref: tuple[str, str] | None) -> None:
        self.name = name
        self.attrs = dict(attrs)
        self.planned = planned
        self.ref = ref  # (column, label) of the line drawn against x, or None
        self.complete = False
        self.closed = False
        self.n = 0
        self.columns: dict[str, np.ndarray] = {}

    def add(self, lo: int, rows: Mapping[str, np.ndarray]) -> None:
        """Rows lo.. of each column (rows already held are not sent again: ``lo`` is ``n``)."""
        k = len(rows["t"])
        hi = lo + k
        for key, r in rows.items():
            a = self.columns.get(key)
            if a is None or len(a) < hi:  # room doubled: a long record grows in few copies
                grown = np.empty((max(2 * hi, 1024), *r.shape[1:]))
                if a is not None:
                    grown[: self.n] = a[: self.n]
                a = self.columns[key] = grown
            a[lo:hi] = r
        self.n = hi

    def column(self, key: str, i: int, lo: int, hi: int) -> np.ndarray:
        """Column ``i`` of rows lo..hi of a dataset (its only column for a one-axis record)."""
        a = self.columns[key][lo:hi]
        return a[:, i if a.shape[1] > 1 else 0] if a.ndim > 1 else a


class Mirror:
    """A run as the page sees it, built from the run process's messages (``apply``) and read by the page's
    requests (``state``), each under one lock (the two come from different threads of the server)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._changed = threading.Condition(self._lock)  # told by apply, waited on by the page's stream
        self.finished = threading.Event()  # the run ended (its status is final)
        self.run: dict[str, Any] = {}
        self.segments: list[_Segment] = []
        self._stage = ""
        self._changes = 0
        self._trials: dict[str, tuple[list[float], list[float], int]] = {}  # axis -> trials, best loss, total
        self._axis_stage: dict[str, str] = {}
        self._envelopes: dict[tuple[int, str, int], Envelope] = {}

    def apply(self, messages: Iterable[Message]) -> None:
        """Take what the run's process said, in order:

        - ``("run", attrs)``: the run's description and status;
        - ``("segment", name, attrs, planned, ref)``: a segment began (ref: ``(column, label)`` or None);
        - ``("rows", index, lo, {column: rows})``: rows lo.. of segment ``index``;
        - ``("end", index, complete, closed, attrs)``: segment ``index`` ended;
        - ``("trial", axis, done, total, best)``: an axis's search after ``done`` trials of ``total``;
        - ``("stage", axis, text)``: a step after an axis's search;
        - ``("finished",)``: the run ended (its status, sent before, is final).
        """
        with self._lock:
            for m in messages:
                kind = m[0]
                if kind == "run":
                    self.run = dict(m[1])
                elif kind == "segment":
                    self.segments.append(_Segment(*m[1:]))
                    self._stage = f"recording {m[1]}"
                elif kind == "rows":
                    self.segments[m[1]].add(m[2], m[3])
                elif kind == "end":
                    seg = self.segments[m[1]]
                    seg.complete, seg.closed, seg.attrs = m[2], m[3], dict(m[4])
                elif kind == "trial":
                    axis, done, total, best = m[1:]
                    trials, bests, _ = self._trials.setdefault(axis, ([], [], total))
                    if not trials or done > trials[-1]:
                        trials.append(float(done))
                        bests.append(float(best))
                    self._trials[axis] = (trials, bests, total)
                    self._stage = f"search, axis {axis}: trial {done} of {total}, best loss {best:.4g}"
                elif kind == "stage":
                    self._axis_stage[m[1]] = m[2]
                    self._stage = f"axis {m[1]}: {m[2]}"
                elif kind == "finished":
                    self.finished.set()
                else:
                    raise ValueError(f"a live view cannot take the message {kind!r}")
                self._changes += 1
            self._changed.notify_all()

    def wait_for_change(self, seen: int, timeout: float) -> int:
        """The count of changes once it differs from ``seen`` (what an earlier call returned; -1 at first), or
        after ``timeout`` s as it is."""
        with self._changed:
            self._changed.wait_for(lambda: self._changes != seen, timeout)
            return self._changes

    def status(self) -> tuple[str, str]:
        """The run's status and, when it was cut short, why."""
        with self._lock:
            return str(self.run.get("status", "running")), str(self.run.get("abort_reason", ""))

    def state(self, segment: int = -1, since: str = "") -> dict[str, Any]:
        """What the page draws: the run's description and status, the stage, the segments, the samples of one
        (``segment``: its index; -1: the latest) as envelopes in µm and kV, and each search's best loss per
        trial. ``since``: the ``version`` the page holds; when nothing changed, only ``{"unchanged": True}``."""
        with self._lock:
            segments = self.segments
            index = segment + len(segments) if segment < 0 else segment  # -1: the latest
            shown = segments[index] if 0 <= index < len(segments) else None
            n_trials = sum(len(t) for t, _, _ in self._trials.values())
            version = f"{self._changes}:{len(segments)}:{segment}:{n_trials}"
            if since == version:
                return {"unchanged": True}
            run = self.run
            status = str(run.get("status", "running"))
            return {
                "version": version,
                "run": {
                    "kind": run.get("kind", ""),
                    "case": run.get("case", ""),
                    "command": run.get("command", ""),
                    "channels": list(run.get("channels", [])),
                    "status": status,
                    "reason": str(run.get("abort_reason", "")),
                    "backend": run.get("backend", ""),
                },
                "stage": self._stage if status == "running" else "",
                "segments": [
                    {"index": i, "name": s.name, "complete": s.complete, "closed": s.closed}
                    for i, s in enumerate(segments)
                ],
                "shown": None if shown is None else self._series(index, shown),
                "trials": {
                    a: {
                        "trial": _b64(np.array(t)),
                        "best": _b64(np.array(b)),
                        "total": tot,
                        "stage": self._axis_stage.get(a, ""),
                    }
                    for a, (t, b, tot) in self._trials.items()
                },
            }

    def _series(self, index: int, seg: _Segment) -> dict[str, Any]:
        """One segment's traces per axis (x, the reference or prediction, U, the error), decimated."""
        channels = list(self.run.get("channels", [])) or ["x"]
        ref = seg.ref
        own = seg.attrs.get("axis")  # a prediction is of the segment's own axis only
        with_ref = [ref is not None and (ref[0] == "x_r" or own in (None, c)) for c in channels]
        widths = [4 if r else 2 for r in with_ref]
        recorded = all(k in seg.columns for k in ("t", "x", "u"))

        def rows(lo: int, hi: int) -> tuple[np.ndarray, np.ndarray]:
            cols = []
            for i, r in enumerate(with_ref):
                x = 1e6 * seg.column("x", i, lo, hi)
                cols += [x, seg.column("u", i, lo, hi)]
                if r and ref is not None:
                    xr = 1e6 * seg.column(ref[0], i, lo, hi)
                    cols += [xr, xr - x]
            return seg.columns["t"][lo:hi], np.column_stack(cols)

        key = (index, ref[0] if ref else "", sum(widths))
        env = self._envelopes.get(key)
        if env is None:  # buckets as fine as the rows so far allow, coarsened as the record grows
            env = self._envelopes[key] = Envelope(sum(widths))
        t, v = env.points(rows, seg.n) if recorded and seg.n else (np.zeros(0), np.zeros((0, sum(widths))))
        traces, j = [], 0
        for c, r, w in zip(channels, with_ref, widths):
            traces.append(
                {
                    "axis": c,
                    "x": _b64(v[:, j]),
                    "u": _b64(v[:, j + 1]),
                    "ref": _b64(v[:, j + 2]) if r else None,
                    "error": _b64(v[:, j + 3]) if r else None,
                }
            )
            j += w
        return {
            "index": index,
            "name": seg.name,
            "attrs": seg.attrs,
            "rows": seg.n,
            "planned": seg.planned,
            "points": len(t),
            "t": _b64(t),
            "ref_label": ref[1] if ref else None,
            "axes": traces,
        }
