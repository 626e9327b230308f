"""What every optuna study of dea shares (identification's and gain tuning's)."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

__all__ = ["quiet_optuna"]


@contextlib.contextmanager
def quiet_optuna() -> Iterator[None]:
    """optuna's log level at WARNING for the span of a search (its INFO line per trial is noise at hundreds of
    trials), the caller's level restored after."""
    import optuna

    before = optuna.logging.get_verbosity()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    try:
        yield
    finally:
        optuna.logging.set_verbosity(before)
