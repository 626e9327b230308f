"""The reference real-time I/O target of the `udp` backend (`dea rig-serve`): the simulated rig of a case served
over dea-udp v1, ticking on its own clock at Ts with a watchdog, and optional injected loss, delay and jitter.

Each tick (sample k): the newest valid COMMAND that arrived since the last tick is applied; when none has for
``watchdog_samples`` ticks in a row, the outputs go to 0 kV (FLAG_WATCHDOG) until a valid command arrives. The
plant advances one sample; a READING (sample counter k, the echoed sequence number of the command applied, x, u,
in-range bits, flags) goes to the host that armed it. A COMMAND with a value that is not finite or outside
[0, limit] is refused: the outputs go to 0 kV and stay there, every later COMMAND refused, until the next ARM
(FLAG_REFUSED). Packets that are malformed, fail their CRC, speak another version, or repeat an old sequence
number (replays) are rejected and counted; STATS returns the counters as JSON.
"""

from __future__ import annotations

import contextlib
import errno
import gc
import heapq
import math
import socket
import time
from collections import Counter
from typing import Any

import numpy as np

from ..config.case import CaseConfig
from ..errors import BackendError
from ..rig import udp_protocol as P
from ..rig.pacing import wait_until
from .sim import SimRig

__all__ = ["RigServer"]


def _bound(host: str, port: int) -> socket.socket:
    """A UDP socket listening on ``host:port``, or one ``BackendError`` naming the option to change."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind((host, port))
    except OSError as e:
        sock.close()
        if isinstance(e, socket.gaierror):
            why = f"--host {host}: no such host or address ({e.strerror}); give an address of this machine"
        elif e.errno == errno.EADDRINUSE:
            why = f"--port {port}: port {port} is in use on {host}; choose another --port (0: any free one)"
        elif e.errno == errno.EADDRNOTAVAIL:
            why = f"--host {host}: not an address of this machine (127.0.0.1: this machine only)"
        elif e.errno == errno.EACCES:
            why = f"--port {port}: not allowed for this user (ports below 1024 need privileges)"
        else:
            why = f"--host {host} --port {port}: cannot listen there ({e.strerror or e})"
        raise BackendError(why) from None
    return sock


SPIN_S = 0.0003
"""The target spins on the clock for this last stretch of each sample and sleeps before it (spinning the whole
sample took a core from the host's loop on a 2-core machine)."""
SESSION_IDLE_S = 1.0
"""A host heard from within this long (and not STOPped) holds the target: another host's ARM is refused."""


REMEMBERED_HOSTS = 256
"""Host addresses whose newest sequence number the target remembers (a host's socket numbers its packets up from 1
and never restarts, so any packet at or below it is a replay or a late duplicate, ARM included)."""


class RigServer:
    """``serve()`` the simulated rig of ``case`` on ``host:port`` (port 0: any free one, see ``port``)."""

    def __init__(
        self,
        case: CaseConfig,
        host: str = "127.0.0.1",
        port: int = 0,
        *,
        watchdog_samples: int = 20,
        loss: float = 0.0,
        delay_s: float = 0.0,
        jitter_s: float = 0.0,
        seed: int | None = None,
    ) -> None:
        if watchdog_samples < 1 or not 0 <= loss < 1 or delay_s < 0 or jitter_s < 0:
            raise ValueError("watchdog_samples >= 1, 0 <= loss < 1, delay and jitter >= 0")
        self.rig = SimRig(case, seed)
        self.Ts = case.rig.Ts
        self.limits = np.array([a.voltage_limit_kv for a in case.axes])
        self.watchdog, self.loss, self.delay, self.jitter = watchdog_samples, loss, delay_s, jitter_s
        self.rng = np.random.default_rng(0 if seed is None else seed)
        self.sock = _bound(host, port)
        self.sock.setblocking(False)
        self.stats: Counter[str] = Counter()
        self.peer: Any = None
        self.armed = False
        self.sample = 0
        self.newest: dict[Any, int] = {}  # per host address, the newest seq accepted (a replay: one at or below)
        self.applied_seq = 0
        self.cmd = np.zeros(len(self.limits))
        self.pending: np.ndarray | None = None
        self.misses = 0
        self.refused = False  # a command was refused: 0 kV until the next ARM
        self.heard = -math.inf  # when the peer's last packet came (its session is open while recent)
        self.released = True  # the peer sent STOP (or none armed yet): another host may ARM
        self._out: list[tuple[float, int, bytes]] = []  # delayed packets: (due, order, data)

    @property
    def port(self) -> int:
        return int(self.sock.getsockname()[1])

    def _send(self, data: bytes, now: float) -> None:
        if self.peer is None:
            return
        if self.loss and self.rng.random() < self.loss:
            self.stats["dropped_injected"] += 1
            return
        due = now + self.delay + (self.rng.uniform(0, self.jitter) if self.jitter else 0.0)
        heapq.heappush(self._out, (due, self.stats["sent"] + len(self._out), data))
        self._flush(now)

    def _flush(self, now: float) -> None:
        while self._out and self._out[0][0] <= now:
            _, _, data = heapq.heappop(self._out)
            try:
                self.sock.sendto(data, self.peer)
                self.stats["sent"] += 1
            except OSError:
                self.stats["send_errors"] += 1

    def _receive(self, now: float) -> None:
        while True:
            try:
                data, addr = self.sock.recvfrom(65536)
            except (BlockingIOError, InterruptedError):
                return
            self.handle(data, addr, now)

    def handle(self, data: bytes, addr: Any, now: float) -> None:
        """One datagram from ``addr``: rejected and counted, or accepted (a command then waits for the next tick)."""
        try:
            p = P.parse(data)
        except P.ProtocolError as e:
            self.stats[f"rejected_{e.kind}"] += 1
            return
        if p.type == P.STATS:
            with contextlib.suppress(OSError):
                self.sock.sendto(P.pack(P.STATS_REPLY, p.seq, stats=self.counters()), addr)
            return
        if p.type not in (P.ARM, P.COMMAND, P.STOP) or (p.type == P.COMMAND and len(p.values) != len(self.limits)):
            self.stats["rejected_malformed"] += 1
            return
        if self.loss and self.rng.random() < self.loss:
            self.stats["dropped_injected"] += 1
            return
        if addr != self.peer and self._in_session(now):  # another host: never displaces the one in session
            self.stats["rejected_other_host"] += 1
            if p.type == P.ARM:
                reason = {"reason": "in session", "host": f"{self.peer[0]}:{self.peer[1]}"}
                with contextlib.suppress(OSError):
                    self.sock.sendto(P.pack(P.REFUSED, p.seq, stats=reason), addr)
            return
        if p.seq <= self.newest.get(addr, 0):  # ARM too: a late duplicate ARM must not open a session again
            self.stats["rejected_replay"] += 1
            return
        if p.type == P.COMMAND and (addr != self.peer or self.released):  # only in the session an ARM opened
            self.stats["rejected_not_armed"] += 1
            return
        if p.type == P.COMMAND and self.refused:
            self.stats["rejected_after_refusal"] += 1
            return
        if p.type == P.COMMAND and not self._within_limits(p.values):
            self.stats["rejected_command"] += 1  # as the host's safety layer: 0 kV, and no command until ARM
            self.cmd[:], self.pending, self.refused = 0.0, None, True
            return
        self._accept(p, addr, now)

    def _in_session(self, now: float) -> bool:
        """A host armed and has not sent STOP, and was heard within ``SESSION_IDLE_S``."""
        return self.peer is not None and not self.released and now - self.heard < SESSION_IDLE_S

    def _within_limits(self, u_kv: np.ndarray) -> bool:
        """Every value finite and within [0, limit] of its channel."""
        return bool(np.all(np.isfinite(u_kv)) and np.all((u_kv >= 0.0) & (u_kv <= self.limits)))

    def _accept(self, p: P.Packet, addr: Any, now: float) -> None:
        self.stats["received"] += 1
        self.applied_seq, self.peer, self.heard = p.seq, addr, now
        self.newest.pop(addr, None)
        self.newest[addr] = p.seq  # the newest last: the hosts heard longest ago are forgotten first
        while len(self.newest) > REMEMBERED_HOSTS:
            del self.newest[next(iter(self.newest))]
        if p.type == P.ARM:
            r = self.rig.arm()
            self.armed, self.cmd[:], self.pending, self.misses, self.refused = True, 0.0, None, 0, False
            self.released = False
            self._send(P.pack_reading(p.seq, self.sample, r.x, r.u, r.in_range), now)
        elif p.type == P.STOP:
            self.cmd[:], self.pending, self.released = 0.0, None, True
        else:
            self.pending = p.values

    def tick(self, now: float) -> None:
        """One sample: apply the newest command (or hold it; the watchdog), advance the plant, send the reading."""
        self._receive(now)
        self._flush(now)
        if not self.armed:
            return
        flags = 0
        if self.refused:
            flags |= P.FLAG_REFUSED
        elif self.pending is not None:  # finite and within [0, limit]: checked as it arrived
            self.cmd[:] = self.pending
            self.pending, self.misses = None, 0
            self.stats["applied"] += 1
        else:
            self.misses += 1
            self.stats["missed"] += 1
            if self.misses >= self.watchdog:
                if self.misses == self.watchdog:
                    self.stats["watchdog_trips"] += 1
                    self.stats["watchdog_sample"] = self.sample + 1  # the first sample at 0 kV
                    self.stats["last_command_sample"] = self.sample + 1 - self.watchdog
                self.cmd[:] = 0.0
                flags |= P.FLAG_WATCHDOG
        r = self.rig.make_step(self.cmd)
        self.sample += 1
        self._send(P.pack_reading(self.applied_seq, self.sample, r.x, r.u, r.in_range, flags), now)

    def counters(self) -> dict[str, Any]:
        """What the target counted, and the voltage it applies now (kV)."""
        return {**self.stats, "sample": self.sample, "misses": self.misses, "u_kv": self.cmd.tolist()}

    def serve(self, seconds: float | None = None, spin_s: float = SPIN_S) -> dict[str, Any]:
        """Tick at Ts on the monotonic clock (sleep, then spin the last ``spin_s``) for ``seconds`` (None: until
        Ctrl-C), with the garbage collector off (what is alive now frozen out of it); returns the counters."""
        t0 = time.perf_counter_ns()
        k = 0
        gc.collect()
        gc.freeze()
        was_on = gc.isenabled()
        gc.disable()
        try:
            while seconds is None or k * self.Ts < seconds:
                k += 1
                self.tick(wait_until(t0 + round(k * self.Ts * 1e9), round(spin_s * 1e9)) * 1e-9)
        except KeyboardInterrupt:
            pass
        finally:
            self.cmd[:] = 0.0
            self.rig.safe_stop()
            gc.unfreeze()
            if was_on:
                gc.enable()
        return self.counters()

    def close(self) -> None:
        self.sock.close()
