"""Backend ``udp``: the `dea` host (observer, controller, safety layer) driving a real-time I/O target over
dea-udp v1 (``.udp_protocol``; the reference target is `dea rig-serve`, ``.udp_server``).

``make_step(u)`` sends a COMMAND with the next sequence number and waits (at most ``rig.udp.timeout_samples``
samples) for the READING that echoes it: the target applied it over the sample that reading ends. A reading that
does not come is counted as lost and the last one is returned again; ``rig.udp.max_lost`` in a row stop the run
safely. Readings that are malformed, fail their CRC or speak another version are rejected and counted; older ones
(late, or duplicated) are skipped. Recorded per sample: ``udp_lost`` (readings lost so far) and ``udp_sample``
(the target's sample counter, whose gaps show the samples the host missed).
"""

from __future__ import annotations

import socket
import time
from collections.abc import Mapping

import numpy as np

from ..config.case import CaseConfig
from ..errors import BackendError
from ..rig import udp_protocol as P
from ..rig.base import Channel, Reading, Rig
from ..rig.recent import RecentCount

__all__ = ["WINDOW", "UdpRig", "open_udp_rig"]

WINDOW = 1000
"""Commands over which ``rig.udp.max_lost_fraction`` is counted."""


class UdpRig(Rig):
    """The rig behind a dea-udp target at ``host:port``."""

    name = "udp"
    extra_units: Mapping[str, str] = {"udp_lost": "count", "udp_sample": "count"}
    channels: tuple[Channel, ...] = ()  # plain attributes implement the contract's abstract properties
    Ts: float = 0.0

    def __init__(
        self,
        case: CaseConfig,
        host: str,
        port: int,
        timeout_samples: float = 3.0,
        max_lost: int = 10,
        max_lost_fraction: float = 0.01,
        warn_lost_fraction: float = 0.001,
    ):
        self.channels = tuple(Channel(a.name, a.voltage_limit_kv) for a in case.axes)
        self.Ts = case.rig.Ts
        self.target = (host, port)
        self.timeout, self.max_lost = timeout_samples * self.Ts, max_lost
        self.max_lost_fraction, self.warn_lost_fraction = max_lost_fraction, warn_lost_fraction
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.connect(self.target)
        self.seq = 0
        self.commands = self.lost = self.late = self.consecutive = self.watchdog_trips = 0
        self.rejected: dict[str, int] = {}
        self._recent = RecentCount(WINDOW)  # readings lost among the last WINDOW commands
        self._got = 0  # the newest sequence number a reading echoed
        self._watchdog = False  # the last reading carried the WATCHDOG flag
        self._last: Reading | None = None

    def info(self) -> dict[str, str | float | int]:
        return {
            "udp_target": f"{self.target[0]}:{self.target[1]}",
            "udp_protocol_version": P.VERSION,
            "udp_warn_lost_fraction": self.warn_lost_fraction,
        }

    def health(self) -> dict[str, float | int]:
        """Commands sent, readings lost (none came in time) and late (came after that), the target's watchdog
        trips seen in its readings, and packets rejected."""
        return {
            "udp_commands": self.commands,
            "udp_lost": self.lost,
            "udp_late": self.late,
            "udp_watchdog_trips": self.watchdog_trips,
            **{f"udp_rejected_{k}": v for k, v in self.rejected.items()},
        }

    def _send(self, kind: int, values: np.ndarray | None = None) -> int:
        self.seq += 1
        try:
            self.sock.send(P.pack(kind, self.seq, values))
        except OSError as e:  # e.g. nothing listens there (ICMP port unreachable)
            raise BackendError(f"udp target {self.target[0]}:{self.target[1]}: {e.strerror or e}") from None
        return self.seq

    def _await(self, seq: int, timeout: float, arming: bool = False) -> P.Packet | None:
        """The READING that echoes ``seq``, waited for at most ``timeout`` s; when the time is up, what already
        sits in the socket is still read (a host descheduled while its reading arrived has not lost it)."""
        end = time.perf_counter() + timeout
        while True:
            left = end - time.perf_counter()
            self.sock.settimeout(max(left, 0.0))  # 0: only what is there already
            try:
                data = self.sock.recv(65536)
            except (TimeoutError, BlockingIOError):
                return None
            except ConnectionRefusedError:
                raise BackendError(f"udp target {self.target[0]}:{self.target[1]}: nothing listens there") from None
            p = self._take(data, seq, arming)
            if p is not None:
                return p

    def _take(self, data: bytes, seq: int, arming: bool) -> P.Packet | None:
        """One datagram: the READING that echoes ``seq``, else None (counted: rejected, late, a watchdog trip)."""
        try:
            p = P.parse(data)
        except P.ProtocolError as e:
            self.rejected[e.kind] = self.rejected.get(e.kind, 0) + 1
            return None
        if arming and p.type == P.REFUSED and p.seq == seq:
            why = p.stats or {}
            raise BackendError(
                f"udp target {self.target[0]}:{self.target[1]} refused to arm: {why.get('reason', '?')} with "
                f"{why.get('host', 'another host')}; wait for that run to end, or stop it"
            )
        if p.type == P.READING and p.flags & P.FLAG_REFUSED:
            raise BackendError(
                "the udp target refused a command (not finite, or outside its channel limits) and holds 0 kV "
                "until the next arm"
            )
        if p.type != P.READING or p.x is None or len(p.x) != len(self.channels):
            return None
        if not arming:  # a trip is the flag coming on in the readings of a run
            self.watchdog_trips += bool(p.flags & P.FLAG_WATCHDOG) and not self._watchdog
            self._watchdog = bool(p.flags & P.FLAG_WATCHDOG)
        if p.seq == seq:
            self._got = seq
            return p
        if self._got < p.seq < seq:  # the reading of a command already counted lost, come late
            self.late += 1
            self._got = p.seq
        return None

    def _reading(self, p: P.Packet) -> Reading:
        assert p.x is not None and p.in_range is not None
        extras = {"udp_lost": np.array(float(self.lost)), "udp_sample": np.array(float(p.sample))}
        return Reading(p.x, p.values, p.in_range, extras)

    def arm(self) -> Reading:
        for _ in range(5):
            p = self._await(self._send(P.ARM), 0.2, arming=True)
            if p is not None:
                self.consecutive = 0
                self._last = self._reading(p)
                return self._last
        where = f"{self.target[0]}:{self.target[1]}"
        raise BackendError(f"udp target {where} does not answer (is `dea rig-serve` running there?)")

    def make_step(self, u_kv: np.ndarray) -> Reading:
        p = self._await(self._send(P.COMMAND, np.asarray(u_kv, dtype=float)), self.timeout)
        self.commands += 1
        self._recent.add(p is None)
        if p is None:
            self.lost += 1
            self.consecutive += 1
            if self.consecutive >= self.max_lost:
                raise BackendError(f"{self.consecutive} readings in a row lost from the udp target (rig.udp.max_lost)")
            if self._recent.hits > self.max_lost_fraction * WINDOW:
                raise BackendError(
                    f"{self._recent.hits} of the last {len(self._recent)} readings lost from the udp target "
                    f"(rig.udp.max_lost_fraction = {self.max_lost_fraction:g} of {WINDOW})"
                )
            assert self._last is not None
            last = self._last
            return Reading(last.x, last.u, last.in_range, {**last.extras, "udp_lost": np.array(float(self.lost))})
        self.consecutive = 0
        self._last = self._reading(p)
        return self._last

    def safe_stop(self) -> None:
        for _ in range(3):  # best effort: the target's watchdog zeroes the outputs anyway
            try:
                self._send(P.STOP)
            except BackendError:
                return

    def close(self) -> None:
        self.safe_stop()
        self.sock.close()


def open_udp_rig(case: CaseConfig, seed: int | None = None) -> UdpRig:
    """Entry point of backend ``udp``: the target at ``rig.udp.host:port`` (``seed`` is the target's business)."""
    u = case.rig.udp
    return UdpRig(case, u.host, u.port, u.timeout_samples, u.max_lost, u.max_lost_fraction, u.warn_lost_fraction)
