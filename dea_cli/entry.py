"""The console script `dea`: a Ctrl-C from its first instruction, while the command line is still being imported,
reads "interrupted" and exits 130, without a traceback (a running command reports its own stops)."""

from __future__ import annotations

import sys


def main() -> None:
    """Entry point of the console script ``dea``."""
    try:
        from .cli import app

        app()
    except KeyboardInterrupt:  # before a command's own handling took over (imports, argument parsing)
        sys.stderr.write("interrupted\n")
        raise SystemExit(130) from None
