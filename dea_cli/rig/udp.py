"""Backend ``udp``: the `dea` host (observer, controller, safety layer) driving a real-time I/O target over
dea-udp v1 (:mod:`.udp_protocol`; the reference target is `dea rig-serve`, :mod:`.udp_server`).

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
from typing import Any, ClassVar

import numpy as np

from ..config.case import CaseConfig
from ..errors import BackendError
from . import udp_protocol as P
from .base import Channel, Reading, Rig

__all__ = ["UdpRig", "open_udp_rig"]


class UdpRig(Rig):
    """The rig behind a dea-udp target at ``host:port``."""

    name = "udp"
    extra_units: ClassVar[dict[str, str]] = {"udp_lost": "count", "udp_sample": "count"}
    channels: tuple[Channel, ...] = ()  # plain attributes implement the contract's abstract properties
    Ts: float = 0.0

    def __init__(self, case: CaseConfig, host: str, port: int, timeout_samples: float = 3.0, max_lost: int = 10):
        self.channels = tuple(Channel(a.name, a.voltage_limit_kv) for a in case.axes)
        self.Ts = case.rig.Ts
        self.target = (host, port)
        self.timeout, self.max_lost = timeout_samples * self.Ts, max_lost
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.connect(self.target)
        self.seq = 0
        self.lost = self.consecutive = 0
        self.rejected: dict[str, int] = {}
        self._last: Reading | None = None

    def info(self) -> dict[str, str | float | int]:
        return {"udp_target": f"{self.target[0]}:{self.target[1]}", "udp_protocol_version": P.VERSION}

    def _send(self, kind: int, values: np.ndarray | None = None) -> int:
        self.seq += 1
        try:
            self.sock.send(P.pack(kind, self.seq, values))
        except OSError as e:  # e.g. nothing listens there (ICMP port unreachable)
            raise BackendError(f"udp target {self.target[0]}:{self.target[1]}: {e.strerror or e}") from None
        return self.seq

    def _await(self, seq: int, timeout: float, arming: bool = False) -> P.Packet | None:
        end = time.perf_counter() + timeout
        while (left := end - time.perf_counter()) > 0:
            self.sock.settimeout(left)
            try:
                data = self.sock.recv(65536)
            except TimeoutError:
                return None
            except ConnectionRefusedError:
                raise BackendError(f"udp target {self.target[0]}:{self.target[1]}: nothing listens there") from None
            try:
                p = P.parse(data)
            except P.ProtocolError as e:
                self.rejected[e.kind] = self.rejected.get(e.kind, 0) + 1
                continue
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
            if p.type == P.READING and p.seq == seq and p.x is not None and len(p.x) == len(self.channels):
                return p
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
        if p is None:
            self.lost += 1
            self.consecutive += 1
            if self.consecutive >= self.max_lost:
                raise BackendError(f"{self.consecutive} readings in a row lost from the udp target (rig.udp.max_lost)")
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

    def counters(self) -> dict[str, Any]:
        return {"lost": self.lost, **{f"rejected_{k}": v for k, v in self.rejected.items()}}


def open_udp_rig(case: CaseConfig, seed: int | None = None) -> UdpRig:
    """Entry point of backend ``udp``: the target at ``rig.udp.host:port`` (``seed`` is the target's business)."""
    u = case.rig.udp
    return UdpRig(case, u.host, u.port, u.timeout_samples, u.max_lost)
