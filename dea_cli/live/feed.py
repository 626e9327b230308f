"""A run as a live page follows it, told from the run's process: a subscriber of the run that notes its segments,
its end and the search's progress, and hands them with the new samples over as messages (``drain``) to the page's
server, a process of its own (``Mirror`` there holds them).

The recording thread only appends to a list under a lock; the samples are read by ``drain`` on another thread,
straight from the segments' arrays (``Segment.snapshot``), so a page that is slow, closed or never opened costs
the run nothing.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from ..subscriber import Subscriber
from .mirror import Message

if TYPE_CHECKING:
    from ..results import Run, Segment

__all__ = ["LiveFeed"]

SENT_COLUMNS = ("t", "x", "u", "x_r", "x_pred")
"""The datasets of a segment a page draws (x against the reference, or against the model's prediction)."""

RUN_ATTRS = ("kind", "case", "command", "channels", "status", "abort_reason", "backend")
SHOWN_ATTRS = ("kind", "axis", "frequency_hz", "controller", "trajectory", "complete", "amplitude_kv")


def _reference(seg: Segment) -> tuple[str, str] | None:
    """The line drawn against x in a segment, and its label: the reference (tracking) or the model's prediction."""
    if "x_r" in seg.columns:
        return "x_r", "x_r (reference)"
    if "x_pred" in seg.columns:
        return "x_pred", "model (identified)"
    return None


def _plain(v: Any) -> Any:
    """An attribute as JSON takes it."""
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    return v


def _shown(attrs: Mapping[str, Any], keys: tuple[str, ...]) -> dict[str, Any]:
    return {k: _plain(attrs[k]) for k in keys if k in attrs}


class LiveFeed(Subscriber):
    """A run as a live page shows it; subscribe it to a run (``subscribers=[feed]``), give an identification its
    ``trials_progress`` and ``stage_progress``, and ``drain()`` it from any thread for the page's server."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.run: Run | None = None
        self.segments: list[Segment] = []
        self._events: list[Message] = []  # what happened since the last drain, in order (the rows apart)
        self._sent: list[int] = []  # rows of each segment handed over
        self._run_sent: dict[str, Any] = {}

    def load(self, run: Run) -> None:
        """Show a finished run (read from its file): its segments, and each search's best loss per trial."""
        self.start(run)
        for seg in run.segments:
            if seg.n:
                self.segment_start(run, seg)
                self.segment_end(run, seg)
        for path, g in run.groups.items():
            losses = g.data.get("trial_loss")
            if path.startswith("identify/") and losses is not None and len(losses):
                tell = self.trials_progress(path.split("/", 1)[1])
                for i, best in enumerate(np.fmin.accumulate(np.asarray(losses, dtype=float)), start=1):
                    tell(i, len(losses), float(best))
        self.stop(run)

    # -- the run, as it is recorded (the recording thread)
    def start(self, run: Run) -> None:
        self.run = run

    def segment_start(self, run: Run, seg: Segment) -> None:
        planned = int(seg.attrs.get("planned_samples", 0) or 0)
        with self._lock:
            self.segments.append(seg)
            self._sent.append(0)
            self._events.append(("segment", seg.name, _shown(seg.attrs, SHOWN_ATTRS), planned, _reference(seg)))

    def segment_end(self, run: Run, seg: Segment) -> None:
        with self._lock:
            self._events.append(("end", self.segments.index(seg)))

    def stop(self, run: Run) -> None:
        with self._lock:
            self._events.append(("finished",))

    def trials_progress(self, axis: str) -> Callable[[int, int, float], None]:
        """The callback ``(done, total, best_loss)`` of an axis's search (``run_identify(trials_progress=...)``)."""

        def update(done: int, total: int, best: float) -> None:
            with self._lock:
                self._events.append(("trial", axis, int(done), int(total), float(best)))

        return update

    def stage_progress(self, axis: str) -> Callable[[str], None]:
        """The callback told of each step after an axis's search (``run_identify(stage_progress=...)``)."""

        def show(text: str) -> None:
            with self._lock:
                self._events.append(("stage", axis, str(text)))

        return show

    # -- what the page's server is told (any thread but the recording one)
    def drain(self) -> list[Message]:
        """What happened since the last call, as messages for ``Mirror.apply``: the segments begun and ended with
        the rows recorded since, the search's progress, the run's description and status when they changed, and
        its end (last)."""
        with self._lock:
            events, self._events = self._events, []
            segments = list(self.segments)
        out: list[Message] = []
        end: list[Message] = []
        for ev in events:
            if ev[0] == "end":
                seg = segments[ev[1]]
                out += self._rows(ev[1], seg)
                out.append(("end", ev[1], seg.complete, seg.closed, _shown(seg.attrs, SHOWN_ATTRS)))
            elif ev[0] == "finished":
                end = [ev]
            else:
                out.append(ev)
        for i, seg in enumerate(segments):
            out += self._rows(i, seg)
        attrs = _shown(self.run.attrs, RUN_ATTRS) if self.run is not None else {}
        if attrs != self._run_sent:  # before the rest: the page's title and channels come with the first rows
            self._run_sent = attrs
            out.insert(0, ("run", attrs))
        return out + end

    def _rows(self, index: int, seg: Segment) -> list[Message]:
        """The rows of a segment not yet handed over (copies: the recording goes on in its arrays)."""
        n, arrays = seg.snapshot()
        lo = self._sent[index]
        if n <= lo:
            return []
        self._sent[index] = n
        return [("rows", index, lo, {k: np.array(arrays[k][lo:n]) for k in SENT_COLUMNS if k in arrays})]
