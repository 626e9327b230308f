"""`--live` on the experiment commands, and `dea view`: a run in the browser (``dea_cli.live``)."""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.markup import escape

from .app import app
from .common import reports_errors
from .console import err_console

if TYPE_CHECKING:
    from ..live import LiveView

LiveOpt = Annotated[
    int | None,
    typer.Option(
        "--live",
        min=0,
        max=65535,
        metavar="[PORT]",
        help="follow the run in the browser: a page on 127.0.0.1 (at PORT, or any free port), its URL and token "
        "printed; its Stop button stops the run as Ctrl-C does",
        show_default=False,
    ),
]


@contextlib.contextmanager
def live_session(port: int | None) -> Iterator[LiveView | None]:
    """The live view of a command's run (``--live``), its URL said on stderr; None without ``--live``."""
    if port is None:
        yield None
        return
    from ..live import LiveView

    with LiveView(port) as view:
        err_console.print(
            f"live view: {escape(view.url)}\n  (its Stop button = Ctrl-C here; anyone with the token can read and "
            "stop this run)",
            highlight=False,
            soft_wrap=True,
        )
        yield view


def followers(view: LiveView | None) -> list[Any]:
    """The view as a subscriber of the run (none without ``--live``)."""
    return [] if view is None else [view]


def fan_out(*makers: Callable[[str], Callable[..., None]] | None) -> Callable[[str], Callable[..., None]]:
    """One per-axis progress callback maker (an identification's ``trials_progress``) telling each of ``makers``."""
    live = [m for m in makers if m is not None]

    def make(axis: str) -> Callable[..., None]:
        each = [m(axis) for m in live]

        def tell(*args: Any) -> None:
            for f in each:
                f(*args)

        return tell

    return make


@app.command(epilog="Example: dea view runs/sweep_conical_20261224-101500.h5   |   dea view runs/a.h5 --port 8050")
@reports_errors
def view(
    run_file: Annotated[Path, typer.Argument(help="a run file (.h5) written by dea", show_default=False)],
    port: Annotated[int, typer.Option("--port", min=0, max=65535, help="port on 127.0.0.1 (0: any free one)")] = 0,
) -> None:
    """Show a run file in the browser: the page of a live run, read-only, for a finished run or one cut short."""
    from ..io.runfile import read_run
    from ..live import view_run

    run = read_run(run_file)
    with view_run(run, port) as v:
        err_console.print(
            f"view of {escape(str(run_file))} ({run.status}): {escape(v.url)}\n  (read-only; Ctrl-C closes it)",
            highlight=False,
            soft_wrap=True,
        )
        with contextlib.suppress(KeyboardInterrupt):
            threading.Event().wait()
