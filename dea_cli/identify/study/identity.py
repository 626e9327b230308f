"""Who a worker is: ``"MACHINE PID"``, written on the trials it evaluates and the locks it holds, and whether such a
process has ended (only a process of this machine can be judged; another machine's shows only in its heartbeat)."""

from __future__ import annotations

import contextlib
import os
import socket
from functools import lru_cache

__all__ = ["worker_dead", "worker_id"]


@lru_cache(maxsize=1)
def _machine() -> str:
    """This machine: its host name and (on Linux) its PID namespace, in which a PID means one process."""
    with contextlib.suppress(OSError):
        return f"{socket.gethostname()}/{os.readlink('/proc/self/ns/pid')}"
    return socket.gethostname()


def worker_id() -> str:
    """This process, as ``"MACHINE PID"``: the owner written on locks and trials."""
    return f"{_machine()} {os.getpid()}"


def worker_dead(owner: str) -> bool:
    """True if ``owner`` (a ``worker_id``) is a process of this machine that has ended (or is a zombie)."""
    machine, _, pid = owner.rpartition(" ")
    if machine != _machine() or not pid.isdigit() or int(pid) <= 0:
        return False  # another machine (or not ours): only its heartbeat tells
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return True
    except OSError:  # alive, another user's
        return False
    with contextlib.suppress(OSError, IndexError), open(f"/proc/{pid}/stat") as f:
        return f.read().rsplit(")", 1)[1].split()[0] == "Z"
    return False
