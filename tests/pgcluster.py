"""A throwaway PostgreSQL 15 cluster on a free 127.0.0.1 port, for the storage tests and bench/bench_workers.py:
initdb in a temporary folder (as the user postgres when run as root), started with fsync off, stopped and removed
on exit. Nothing outside 127.0.0.1 and the temporary folder is touched."""

from __future__ import annotations

import contextlib
import os
import shutil
import socket
import subprocess
import tempfile
from collections.abc import Iterator
from pathlib import Path

PG_BIN = Path("/usr/lib/postgresql/15/bin")


def why_not() -> str:
    """Why a cluster cannot be started here ("" if it can)."""
    if not (PG_BIN / "initdb").exists():
        return f"no PostgreSQL server binaries in {PG_BIN}"
    if os.geteuid() == 0 and not shutil.which("runuser"):
        return "initdb refuses root, and there is no runuser to start PostgreSQL as the user postgres"
    return ""


@contextlib.contextmanager
def throwaway_cluster() -> Iterator[str]:
    """Start a cluster; yield its URL ``postgresql://dea:pw@127.0.0.1:PORT/dea`` (trust authentication)."""
    root = Path(tempfile.mkdtemp(prefix="dea-pg-"))
    as_user = ["runuser", "-u", "postgres", "--"] if os.geteuid() == 0 else []
    if as_user:
        shutil.chown(root, "postgres")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    opts = f"-c listen_addresses=127.0.0.1 -p {port} -k {root} -c fsync=off"
    run = [*as_user, str(PG_BIN / "pg_ctl"), "-D", str(root / "db"), "-l", str(root / "log"), "-s"]
    try:
        subprocess.run([*as_user, str(PG_BIN / "initdb"), "-D", str(root / "db"), "-A", "trust", "-U", "dea", "-N"],
                       check=True, capture_output=True, timeout=60)  # fmt: skip
        subprocess.run([*run, "-o", opts, "-w", "-t", "30", "start"], check=True, capture_output=True, timeout=60)
        subprocess.run(
            [str(PG_BIN / "createdb"), "-h", "127.0.0.1", "-p", str(port), "-U", "dea", "dea"], check=True, timeout=30
        )
        yield f"postgresql://dea:pw@127.0.0.1:{port}/dea"
    finally:
        subprocess.run([*run, "-m", "immediate", "stop"], capture_output=True, timeout=60)
        shutil.rmtree(root, ignore_errors=True)
