"""Termination signals held while a rig plays: the loop stops at its next sample, records the 0 kV it set,
then lets the signal through to the handler it would have reached (Ctrl-C, SIGTERM, SIGHUP). A signal whose
handler is the default one (terminate the process at once, e.g. SIGTERM in a script) arrives as an exception
instead (``Terminated``, a ``KeyboardInterrupt``), so the loop's cleanup still sets 0 kV and closes the run as
aborted before the process ends: a process killed mid-sample would leave a DAQ's outputs at their last voltage."""

from __future__ import annotations

import signal
import threading
from types import FrameType, TracebackType
from typing import Any

from ..errors import Terminated

__all__ = ["HELD_SIGNALS", "HeldSignals"]

HELD_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class HeldSignals:
    """While entered (in the main thread), SIGINT, SIGTERM and SIGHUP only set ``pending``; the loop checks
    it every sample (a paced ``Rig.play_block`` through ``stop=held.requested``), stops the rig and records
    the stop, and on leaving, the first signal goes to its own handler. A second signal goes through at once,
    so a loop that does not check can still be interrupted (as an exception where the handler is the default:
    see the module)."""

    def __init__(self) -> None:
        self._held: list[tuple[int, FrameType | None]] = []
        self._previous: dict[int, Any] = {}

    @property
    def pending(self) -> bool:
        """A signal arrived and waits to be delivered."""
        return bool(self._held)

    def requested(self) -> bool:
        """``pending`` as a call (the ``stop`` of ``Rig.play_block``)."""
        return self.pending

    def _hold(self, signum: int, frame: FrameType | None) -> None:
        if not self._held:
            self._held.append((signum, frame))
            return
        self._held.clear()  # asked twice: no more waiting
        self._deliver(signum, frame)

    def _deliver(self, signum: int, frame: FrameType | None) -> None:
        """The signal to the handler it would have reached; for the default one (ending the process without any
        cleanup) the exception Ctrl-C raises, ``KeyboardInterrupt`` (``Terminated`` for SIGTERM and SIGHUP)."""
        handler = self._previous.get(signum, signal.SIG_DFL)
        if callable(handler):
            handler(signum, frame)
        elif handler == signal.SIG_DFL:
            raise KeyboardInterrupt() if signum == signal.SIGINT else Terminated(signum)

    def _restore(self) -> None:
        for s, h in self._previous.items():
            signal.signal(s, h)

    def __enter__(self) -> HeldSignals:
        if threading.current_thread() is threading.main_thread():
            self._previous = {s: signal.signal(s, self._hold) for s in HELD_SIGNALS}
        return self

    def __exit__(self, et: type[BaseException] | None, ev: BaseException | None, tb: TracebackType | None) -> None:
        self._restore()
        held, self._held = self._held[:1], []
        for signum, frame in held:
            self._deliver(signum, frame)
