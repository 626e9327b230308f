"""The live page's HTTP server: Python's own threading HTTP server on 127.0.0.1, serving the page, the uPlot
library shipped inside the package (nothing from the internet), the run's state as a stream of server-sent events
(and once, as JSON), and the Stop button. Every request about the run needs the random token printed with the URL.

The page listens to one stream rather than polling: a browser spends about as much CPU on a request as on
drawing what it brought (measured in headless Chromium: 0.1 of a core for 12.5 requests a second, whatever their
size, against 0.01-0.02 for as many events on one stream), and on a 2-core machine that CPU is the paced loop's.

It runs in a process of its own (``python -m dea_cli.live FD``, started by ``LiveView``), told of the run
over a socket: parsing requests and encoding JSON take an interpreter, and the run's own would make the
recording thread wait for it (Python runs one thread at a time), late by up to a switch interval (5 ms) and,
under SCHED_FIFO, behind a server thread the browser keeps from a CPU.
"""

from __future__ import annotations

import contextlib
import json
import secrets
import signal
import sys
import threading
import time
from collections.abc import Callable
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from multiprocessing.connection import Connection
from typing import Any
from urllib.parse import parse_qs, urlsplit

from ..errors import DeaError
from .mirror import Mirror

__all__ = ["LiveServer", "serve"]

HOST = "127.0.0.1"
PUSH_S = 0.08  # a change is sent when it comes, but at most this often (12.5 refreshes a second)
KEEPALIVE_S = 5.0  # a quiet stream sends a comment this often, so a page that went away ends its thread


# the page's library, served without a token (it is the same for every run): path -> (body, content type)
STATIC = {"/uPlot.iife.min.js": "text/javascript", "/uPlot.min.css": "text/css"}


def static_files() -> dict[str, tuple[bytes, str]]:
    """The page and its library as the package installs them, read once."""
    here = resources.files("dea_cli.live")
    files = {path: (here.joinpath("static", path[1:]).read_bytes(), kind) for path, kind in STATIC.items()}
    files["/"] = (here.joinpath("page.html").read_bytes(), "text/html; charset=utf-8")
    return files


class _Server(ThreadingHTTPServer):
    """Python's threading HTTP server, quiet about a page that went away mid-answer (a closed tab, a reload)."""

    daemon_threads = True

    def handle_error(self, request: Any, client_address: Any) -> None:
        if not isinstance(sys.exc_info()[1], ConnectionError):
            super().handle_error(request, client_address)


class LiveServer:
    """Serves ``mirror`` at ``url`` (with its token) until ``close()``; ``on_stop`` (None: a read-only view) is
    called by the Stop button, whose request then waits for the run to end and answers with its status."""

    def __init__(
        self, mirror: Mirror, port: int = 0, on_stop: Callable[[], None] | None = None, token: str | None = None
    ) -> None:
        self.mirror = mirror
        self.on_stop = on_stop
        self.token = token or secrets.token_urlsafe(18)
        self.last_seen = 0.0  # monotonic time a page last asked for the state or was sent it
        self.refreshes = 0  # states sent (a page refreshing 12.5 times a second is sent 12.5 a second)
        self.final_served = threading.Event()  # a page was sent the run's final status
        self.closing = threading.Event()  # the server is closing: streams end
        self._files = static_files()
        try:
            self._httpd = _Server((HOST, port), _handler(self))
        except OSError as e:
            raise DeaError(
                f"--live {port}: cannot serve on {HOST}:{port} ({e.strerror or e}); give another port, "
                "or none for any free one"
            ) from None
        self.port = int(self._httpd.server_address[1])
        self._thread = threading.Thread(target=self._httpd.serve_forever, name="dea-live", daemon=True)

    @property
    def url(self) -> str:
        """The page's address, with the token."""
        return f"http://{HOST}:{self.port}/?token={self.token}"

    def start(self) -> LiveServer:
        self._thread.start()
        return self

    def close(self) -> None:
        self.closing.set()
        self._httpd.shutdown()
        self._httpd.server_close()

    def allowed(self, token: str) -> bool:
        return secrets.compare_digest(token.encode(), self.token.encode())


def _handler(server: LiveServer) -> type[BaseHTTPRequestHandler]:
    class Handler(BaseHTTPRequestHandler):
        protocol_version = "HTTP/1.1"

        def log_message(self, format: str, *args: Any) -> None:  # the terminal is the run's
            return

        def _send(self, status: int, body: bytes, kind: str, cache: bool = False) -> None:
            self.send_response(status)
            self.send_header("Content-Type", kind)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "max-age=86400" if cache else "no-store")
            self.end_headers()
            self.wfile.write(body)

        def _json(self, status: int, obj: Any) -> None:
            self._send(status, json.dumps(obj, separators=(",", ":")).encode(), "application/json")

        def _token_ok(self, query: dict[str, list[str]]) -> bool:
            given = self.headers.get("X-Dea-Token") or query.get("token", [""])[0]
            if server.allowed(given):
                return True
            self._json(HTTPStatus.FORBIDDEN, {"error": "wrong or missing token: open the URL the command printed"})
            return False

        def do_GET(self) -> None:
            url = urlsplit(self.path)
            query = parse_qs(url.query)
            if url.path in STATIC:  # the library, not the run: no token
                self._send(HTTPStatus.OK, *server._files[url.path], cache=True)
            elif url.path == "/":
                if self._token_ok(query):
                    self._send(HTTPStatus.OK, *server._files["/"])
            elif url.path == "/state":
                if self._token_ok(query):
                    final = server.mirror.finished.is_set()
                    state = self._state(_segment(query), query.get("v", [""])[0])
                    self._json(HTTPStatus.OK, state)
                    if final:
                        server.final_served.set()
            elif url.path == "/events":
                if self._token_ok(query):
                    self._stream(_segment(query))
            else:
                self._json(HTTPStatus.NOT_FOUND, {"error": f"no {url.path} here"})

        def _state(self, segment: int, since: str) -> dict[str, Any]:
            server.last_seen = time.monotonic()
            state = server.mirror.state(segment, since)
            if "unchanged" not in state:
                state["stoppable"] = server.on_stop is not None
                server.refreshes += 1
            return state

        def _stream(self, segment: int) -> None:
            """The state of the run and of ``segment`` as server-sent events: each change as it comes, at most one
            every PUSH_S, until the page goes away or the server closes."""
            self.send_response(HTTPStatus.OK)
            self.send_header("Content-Type", "text/event-stream")
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.close_connection = True
            mirror, version, seen = server.mirror, "", -1
            sent = said = time.monotonic() - PUSH_S
            while not server.closing.is_set():
                seen = mirror.wait_for_change(seen, 0.25)  # woken by a change, or to see the server closing
                server.closing.wait(max(0.0, PUSH_S - (time.monotonic() - sent)))
                final = mirror.finished.is_set()
                state = self._state(segment, version)
                now = time.monotonic()
                if "unchanged" not in state:
                    version, sent, said = state["version"], now, now
                    self.wfile.write(b"data: " + json.dumps(state, separators=(",", ":")).encode() + b"\n\n")
                elif now - said > KEEPALIVE_S:
                    self.wfile.write(b": still here\n\n")
                    said = now
                self.wfile.flush()  # a page that went away: ConnectionError, which ends this thread quietly
                if final:  # the page holds the state as it was after the run ended
                    server.final_served.set()

        def do_POST(self) -> None:
            url = urlsplit(self.path)
            length = int(self.headers.get("Content-Length") or 0)
            if length:
                self.rfile.read(min(length, 1 << 16))
            if url.path != "/stop":
                self._json(HTTPStatus.NOT_FOUND, {"error": f"no {url.path} here"})
                return
            if not self._token_ok(parse_qs(url.query)):
                return
            if server.on_stop is None:
                self._json(HTTPStatus.METHOD_NOT_ALLOWED, {"error": "this view of a run file is read-only"})
                return
            mirror = server.mirror
            if not mirror.finished.is_set():
                server.on_stop()
                mirror.finished.wait(10.0)
            status, reason = mirror.status()
            self._json(HTTPStatus.OK, {"status": status, "reason": reason})
            if mirror.finished.is_set():
                server.final_served.set()

    return Handler


def _segment(query: dict[str, list[str]]) -> int:
    """The segment a page asks for: its index, or -1 for the latest."""
    seg = query.get("segment", ["-1"])[0]
    return int(seg) if seg.lstrip("-").isdigit() else -1


def serve(conn: Connection) -> int:
    """The server process: told its port, token and whether the run can be stopped (``("config", port, token,
    stoppable)``), it answers ``("ready", port)`` or ``("error", text)``, then applies each batch of messages to
    its ``Mirror`` and tells ``("stop",)`` when the Stop button is pressed, until ``[("close", linger_s)]``
    (it answers ``("closed", refreshes)``) or the run's process is gone."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a Ctrl-C in the terminal is the run's to take
    _, port, token, stoppable = conn.recv()
    lock = threading.Lock()

    def tell(message: tuple[Any, ...]) -> None:
        with lock:
            conn.send(message)

    mirror = Mirror()
    try:
        server = LiveServer(mirror, port, on_stop=(lambda: tell(("stop",))) if stoppable else None, token=token)
    except DeaError as e:
        tell(("error", str(e)))
        return 1
    server.start()
    tell(("ready", server.port))
    linger = 0.0
    try:
        while True:
            batch = conn.recv()
            if batch and batch[-1][0] == "close":
                mirror.apply(batch[:-1])
                linger = float(batch[-1][1])
                break
            mirror.apply(batch)
    except (EOFError, OSError):  # the run's process has gone: nothing more to show
        pass
    # a page that was following the run is given a moment to fetch its end
    if linger and mirror.finished.is_set() and time.monotonic() - server.last_seen < 2 * linger:
        server.final_served.wait(linger)
    server.close()
    with contextlib.suppress(OSError):
        tell(("closed", server.refreshes))
    return 0
