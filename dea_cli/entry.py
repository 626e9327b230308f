"""The console script `dea`: a Ctrl-C from its first instruction, while the command line is still being imported,
reads "interrupted" and exits 130, without a traceback (a running command reports its own stops).

A finished command leaves without the interpreter's teardown (freeing every module's objects one by one: 0.4 s
after an identification, numba's, scipy's and matplotlib's). Everything a command writes is closed by then
(run files, figures, tables); the exit handlers still run and the terminal's streams are flushed.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import sys
import threading


def main() -> None:
    """Entry point of the console script ``dea``."""
    try:
        from .cli import app

        app()
        code: object = 0
    except KeyboardInterrupt:  # before a command's own handling took over (imports, argument parsing)
        sys.stderr.write("interrupted\n")
        code = 130
    except SystemExit as e:
        code = e.code
        if _unreported_interrupt(e):
            sys.stderr.write("interrupted\n")
    leave(code)


def _unreported_interrupt(e: SystemExit) -> bool:
    """Whether ``e`` is Typer's exit 130 for a Ctrl-C while it parsed the command line (before a command ran, so
    no command reported it): Typer raises its ``Exit(130)`` from the ``KeyboardInterrupt`` and says nothing. A
    command reports its own stops and exits with its exception chain cut (``from None``)."""
    inner = e.__context__
    return inner is not None and isinstance(inner.__cause__, KeyboardInterrupt)


def leave(code: object) -> None:
    """Exit with ``code`` as ``SystemExit`` would (None 0, a message 1 after printing it); without the teardown
    unless a thread of the command is still running (then Python's own exit waits for it)."""
    if code is not None and not isinstance(code, int):
        sys.stderr.write(f"{code}\n")
        code = 1
    if any(t.is_alive() and not t.daemon for t in threading.enumerate() if t is not threading.main_thread()):
        raise SystemExit(code)
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):  # a closed pipe (dea ... | head): nothing more to say
            stream.flush()
    os._exit(code or 0)
