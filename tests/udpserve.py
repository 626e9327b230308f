"""A `dea rig-serve` on 127.0.0.1 for a test: started on a free port, bounded by --seconds, killed at the end."""

from __future__ import annotations

import re
import socket
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager

from dea_cli.rig import udp_protocol as P

DEA = [sys.executable, "-m", "dea_cli.cli"]


@contextmanager
def serving(*args: str, seconds: float = 30) -> Iterator[tuple[int, subprocess.Popen[str]]]:
    """`dea rig-serve` on 127.0.0.1 (any free port) for at most ``seconds``; yields (port, process)."""
    proc = subprocess.Popen(
        [*DEA, "rig-serve", "--case", "conical", "--port", "0", "--seconds", str(seconds), *args],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    try:
        line = proc.stdout.readline() if proc.stdout else ""
        m = re.search(r"udp://127\.0\.0\.1:(\d+)", line)
        assert m, f"rig-serve did not start: {line}"
        yield int(m.group(1)), proc
    finally:
        proc.kill()
        proc.wait(timeout=10)


def stats(port: int) -> dict:  # type: ignore[type-arg]
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.settimeout(1.0)
        s.sendto(P.pack(P.STATS, 1), ("127.0.0.1", port))
        p = P.parse(s.recv(65536))
    assert p.type == P.STATS_REPLY and p.stats is not None
    return p.stats
