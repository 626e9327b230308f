"""A live view of a run in the browser: a subscriber of the run (``LiveFeed``) whose news a thread of the run's
process hands, every 50 ms, to the page's server in a process of its own (``python -m dea_cli.live``), on
127.0.0.1; its Stop button takes the path of Ctrl-C.

The button makes the server tell this process, whose handing thread sends it a SIGINT, to the main thread.
While a rig plays, the recording holds it (``rig.interrupts.HeldSignals``): the loop stops at its next sample,
sets 0 kV and records the row, then the signal reaches the handler this view installed, which raises
``StoppedFromPage`` (a KeyboardInterrupt) so the run is closed as ``aborted`` with "stopped from the live page"
as its reason. A Ctrl-C typed in the terminal still reads as a Ctrl-C (the server, in a session of its own,
never sees it).
"""

from __future__ import annotations

import secrets
import signal
import socket
import subprocess
import sys
import threading
from multiprocessing.connection import Connection
from types import FrameType, TracebackType
from typing import TYPE_CHECKING, Any

from ..errors import DeaError, StoppedFromPage
from .feed import LiveFeed
from .server import HOST

if TYPE_CHECKING:
    from ..results import Run

__all__ = ["LiveView", "view_run"]

HAND_OVER_S = 0.05
"""How often the run's news (new rows, segments, the search's progress) are handed to the page's server."""

LINGER_S = 1.0
"""After the run, how long a page that was following it is given to receive the final status before the server
closes."""

STARTUP_S = 30.0
"""How long the server process may take to start (an interpreter and numpy) before the view gives up."""


class LiveView(LiveFeed):
    """A page on 127.0.0.1 following a run, with a Stop button: a subscriber of the run (``subscribers=[view]``,
    and for an identification ``trials_progress=view.trials_progress``, ``stage_progress=view.stage_progress``);
    use as a context manager around the run.

    Parameters
    ----------
    port : int
        The port to serve on (0: any free one); ``url`` says where, with the token.
    stoppable : bool
        Show a Stop button (it needs the main thread: a view entered elsewhere has none).

    Examples
    --------
    >>> import dea_cli as dea
    >>> case = dea.load_case(case="conical")
    >>> with dea.LiveView() as view:                       # doctest: +SKIP
    ...     print(view.url)                                # open it while the run records
    ...     run = dea.run_sweep(case, subscribers=[view])
    """

    def __init__(self, port: int = 0, stoppable: bool = True) -> None:
        super().__init__()
        self.port = port
        self.token = secrets.token_urlsafe(18)
        self.refreshes = 0  # the states the server sent the page (known after the view closed)
        self._stoppable = stoppable
        self._asked = False
        self._previous: Any = None
        self._installed = False
        self._conn: Connection | None = None
        self._proc: subprocess.Popen[bytes] | None = None
        self._closing = threading.Event()
        self._thread = threading.Thread(target=self._hand_over, name="dea-live", daemon=True)

    @property
    def url(self) -> str:
        """The page's address, with its token (anyone with it can read and stop the run)."""
        return f"http://{HOST}:{self.port}/?token={self.token}"

    @property
    def stop_requested(self) -> bool:
        """The page's Stop button was pressed (the run was told to stop)."""
        return self._asked

    # -- the stop path
    def _request_stop(self) -> None:
        """The Stop button: a SIGINT to the main thread (once), told apart from a Ctrl-C by the handler."""
        if not self._asked:
            self._asked = True
            signal.pthread_kill(threading.main_thread().ident or 0, signal.SIGINT)

    def _on_sigint(self, signum: int, frame: FrameType | None) -> None:
        if self._asked:
            raise StoppedFromPage
        previous = self._previous
        if callable(previous):
            previous(signum, frame)
        elif previous != signal.SIG_IGN:
            raise KeyboardInterrupt

    # -- the server process
    def _start_server(self) -> None:
        ours, theirs = socket.socketpair()
        with theirs:
            self._proc = subprocess.Popen(
                [sys.executable, "-m", "dea_cli.live", str(theirs.fileno())],
                pass_fds=(theirs.fileno(),),
                stdin=subprocess.DEVNULL,
                start_new_session=True,  # a Ctrl-C typed in the terminal is the run's alone
            )
        self._conn = conn = Connection(ours.detach())
        try:
            conn.send(("config", self.port, self.token, self._stoppable))  # the token never on a command line
            reply = conn.recv() if conn.poll(STARTUP_S) else ("error", "the live page's server did not start")
            if reply[0] != "ready":
                raise DeaError(str(reply[1]))
        except BaseException:  # it could not serve, a Ctrl-C while it started, or it died
            self._end_server(0.0)
            raise
        self.port = int(reply[1])

    def _hand_over(self) -> None:
        """The handing thread: the run's news to the server every ``HAND_OVER_S``, its Stop button to the run.
        A server that is slow or gone holds up this thread only."""
        conn = self._conn
        assert conn is not None
        try:
            while not self._closing.is_set():
                batch = self.drain()
                if batch:
                    conn.send(batch)
                if conn.poll(HAND_OVER_S) and conn.recv()[0] == "stop":
                    self._request_stop()
        except (EOFError, OSError):  # the server is gone: the run goes on without a page
            self._closing.set()

    def _end_server(self, linger: float) -> None:
        """The last news and ``close`` to the server, which answers with its count of page refreshes; a server
        that does not end within ``linger`` and a few seconds is killed."""
        conn, proc = self._conn, self._proc
        try:
            if conn is not None:
                conn.send([*self.drain(), ("close", linger)])
                while conn.poll(linger + 5.0):
                    reply = conn.recv()
                    if reply[0] == "closed":
                        self.refreshes = int(reply[1])
                        break
        except (EOFError, OSError):
            pass
        if proc is not None:
            try:
                proc.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        if conn is not None:
            conn.close()
        self._conn = self._proc = None

    def __enter__(self) -> LiveView:
        if not (self._stoppable and threading.current_thread() is threading.main_thread()):
            self._stoppable = False
        self._start_server()
        if self._stoppable:
            self._previous = signal.signal(signal.SIGINT, self._on_sigint)
            self._installed = True
        self._thread.start()
        return self

    def __exit__(self, et: type[BaseException] | None, ev: BaseException | None, tb: TracebackType | None) -> None:
        self.close()

    def close(self) -> None:
        """Restore Ctrl-C, hand the server the run's end, give a page that was following the run a moment to
        fetch it, stop serving."""
        if self._installed:
            signal.signal(signal.SIGINT, self._previous)
            self._installed = False
        self._closing.set()
        if self._thread.is_alive():
            self._thread.join()
        self._end_server(LINGER_S)


def view_run(run: Run, port: int = 0) -> LiveView:
    """The read-only page of a finished run, or one cut short (``dea view RUN.h5``): enter it to serve.

    Parameters
    ----------
    run : Run
        The run to show (``dea.read_run(path)``): its segments, status and any identification's search.
    port : int
        The port to serve on (0: any free one).

    Returns
    -------
    LiveView
        A view without a Stop button; ``with view_run(run) as view: print(view.url)`` serves it until the block
        ends.
    """
    view = LiveView(port, stoppable=False)
    view.load(run)
    return view
