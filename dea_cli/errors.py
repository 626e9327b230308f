"""Errors a user can cause. The CLI turns each into one message and exit code 2."""

from __future__ import annotations

from collections.abc import Iterable

__all__ = [
    "BackendError",
    "ConfigError",
    "DataError",
    "DeaError",
    "SafetyStop",
    "StoppedFromPage",
    "Terminated",
    "did_you_mean",
    "interruption",
]


class DeaError(Exception):
    """Base class: bad input or a refused operation, reported without a traceback."""

    exit_code = 2


class ConfigError(DeaError):
    """A config file (or a --set override) that does not validate."""


class DataError(DeaError):
    """A run file or data file that cannot be used."""


class BackendError(DeaError):
    """A rig backend that is unknown or fails to load."""


class SafetyStop(DeaError):
    """The hardware-abstraction layer stopped the run (voltage set to zero); the reason is the message."""


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP arrived: the run stops as on Ctrl-C (voltage to 0, the run closed as aborted)."""

    def __init__(self, signum: int) -> None:
        import signal

        self.signum = signum
        self.signal_name = signal.Signals(signum).name
        super().__init__(f"terminated by {self.signal_name}")


class StoppedFromPage(KeyboardInterrupt):
    """The Stop button of a live page was pressed: the run stops as on Ctrl-C (it arrives as a SIGINT)."""

    def __init__(self) -> None:
        super().__init__("stopped from the live page")


def interruption(e: BaseException) -> str:
    """Why a run was interrupted, in words: the signal's name, the reason it carries, or Ctrl-C."""
    return str(e) or "interrupted by user (Ctrl-C)"


def did_you_mean(word: str, choices: Iterable[str]) -> str:
    """``" (did you mean 'x'?)"`` for the choices closest to a mistyped ``word`` (difflib), else ``""``."""
    import difflib

    close = difflib.get_close_matches(word, list(choices), n=2, cutoff=0.6)
    return f" (did you mean {' or '.join(repr(c) for c in close)}?)" if close else ""
