"""The storages a study of identification can live in, opened and checked once per process.

A storage is opened (and so checked) once per process by ``open_storage``: a bad ``--storage`` is one
``DeaError`` before any work. Several processes can share one study:

- an SQLite file: its schema is created under an exclusive lock on ``FILE.lock`` beside it (optuna's own
  creation is not safe when two processes start on a new file together);
- any database: trials record optuna's heartbeat, and a worker fails (and queues again, once) the running
  trials whose heartbeat is older than ``GRACE_PERIOD_S`` (a worker killed on another machine);
- a journal file: ``PATH.lock`` is the same lock file as optuna's (plain optuna processes and these exclude
  each other); it holds its owner, so a lock left by a killed process of this machine is removed at once
  (optuna waits 30 s), and one of unknown owner after ``JOURNAL_LOCK_GRACE_S`` unchanged.

On any storage a trial's user attribute ``worker`` names the process evaluating it (``.workers.worker_id``): a
worker fails the running trials of a dead process of its machine at once (``.workers.worker_dead``).
"""

from __future__ import annotations

import contextlib
import os
import random
import re
import stat
import time
import uuid
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

from ...credentials import mask_credentials, mask_secrets_of
from ...errors import DeaError
from .identity import worker_dead, worker_id

if TYPE_CHECKING:
    from optuna.storages.journal._file import BaseJournalFileLock  # the lock type lock_obj takes (not exported)

__all__ = ["open_storage", "safe_url"]

HEARTBEAT_INTERVAL_S = 10
"""Seconds between two heartbeats of a running trial (database storages)."""
GRACE_PERIOD_S = 60
"""A running trial whose last heartbeat is older than this has lost its worker: it is failed and queued again."""
JOURNAL_LOCK_GRACE_S = 10.0
"""A journal lock of unknown owner (optuna's, another machine's) that stays unchanged this long is removed."""
SCHEMA_LOCK_TIMEOUT_S = 60.0
"""Longest wait for another process creating the schema of a new SQLite file."""
SCHEMA_ATTEMPTS = 6
"""Tries at creating the schema of a new database (a server's: two workers may start together)."""
SQLITE_BUSY_S = 30
"""How long an SQLite write waits for the other workers' (sqlite3's own default is 5 s)."""
CONNECT_TIMEOUT_S = 5
"""Seconds to reach a database server before ``--storage`` is refused."""
STORAGE_FORMS = (
    "give journal:PATH (a journal file), sqlite:///FILE.db, or a database URL "
    "(postgresql://USER:PASSWORD@HOST/DB, mysql://...)"
)
_CONNECT_TIMEOUT_ARG = dict.fromkeys(("psycopg", "psycopg2", "mysqldb", "pymysql"), "connect_timeout")
_CONNECT_TIMEOUT_ARG.update(pg8000="timeout", mysqlconnector="connection_timeout")
_DRIVER_HINT = {"psycopg": "psycopg[binary]", "psycopg2": "psycopg2-binary", "mysqldb": "mysqlclient"}
_JOURNAL_HEAD = b'{"op_code":'  # the first bytes of every line optuna's journal writes
_OPENED: dict[str, Any] = {}


"""Optuna samplers by name (``dea_cli.names.SAMPLER_NAMES``): factory(seed, n_startup_trials) -> sampler (optuna is
imported when one is made): multivariate TPE (the default), a Gaussian process (needs PyTorch), CMA-ES."""


def open_storage(url: str | None) -> Any:
    """The optuna storage of ``url``, opened and checked (once per process: later calls return the same object).

    Parameters
    ----------
    url : str or None
        None (in memory), ``journal:PATH`` (a journal file, safe for several processes on one file system),
        or a database URL (``sqlite:///runs/studies.db``, ``postgresql://...``, ``mysql://...``).

    Returns
    -------
    optuna.storages.BaseStorage or None
        A ``JournalStorage`` or an ``RDBStorage`` (with heartbeats), None for in memory.

    Raises
    ------
    DeaError
        The storage cannot be used: what is wrong, and what ``--storage`` accepts.
    """
    if url is None:
        return None
    if url not in _OPENED:
        if url.startswith("journal:"):
            _OPENED[url] = _open_journal(url)
        elif re.match(r"^[A-Za-z][A-Za-z0-9+.-]*://", url):
            _OPENED[url] = _open_database(url)
        else:
            raise DeaError(f"--storage {safe_url(url)!r}: not a storage; {STORAGE_FORMS}")
    return _OPENED[url]


def safe_url(url: str | None) -> str:
    """A storage URL without its credentials, for run files and messages."""
    return mask_credentials(url) if url else "in memory"


def _check_file(path: Path, where: str, example: str) -> None:
    """Refuse a directory; make the parent folder."""
    if path.is_dir():
        raise DeaError(f"{where}: {path} is a directory; give a file in it (e.g. {path / example})")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise DeaError(f"{where}: cannot make the folder {path.parent} ({e.strerror})") from None
    if not os.access(path if path.exists() else path.parent, os.R_OK | os.W_OK):
        raise DeaError(f"{where}: {path if path.exists() else path.parent} is not writable")


def _open_journal(url: str) -> Any:
    import optuna
    from optuna.storages.journal import JournalFileBackend

    where = f"--storage {safe_url(url)!r}"
    path = Path(url.removeprefix("journal:"))
    if not str(path) or str(path) == ".":
        raise DeaError(f"{where}: no file; {STORAGE_FORMS}")
    _check_file(path, where, "study.log")
    if path.exists():
        with path.open("rb") as f:
            head = f.read(len(_JOURNAL_HEAD))
        if head and not _JOURNAL_HEAD.startswith(head):
            raise DeaError(f"{where}: {path} exists and is not an optuna journal; give a new file or a journal")
    try:
        lock = cast("BaseJournalFileLock", _JournalLock(str(path)))  # its acquire and release, without the base
        return optuna.storages.JournalStorage(JournalFileBackend(str(path), lock_obj=lock))
    except Exception as e:  # any failure to replay the journal: it cannot be used
        raise DeaError(f"{where}: {path} is not a readable optuna journal ({type(e).__name__}: {e})") from None


def _open_database(url: str) -> Any:
    import sqlalchemy

    where = f"--storage {safe_url(url)!r}"
    try:
        u = sqlalchemy.engine.make_url(url)
        driver = u.get_dialect().driver
    except sqlalchemy.exc.NoSuchModuleError:
        scheme = url.split("://", 1)[0]
        hint = " (write postgresql://)" if scheme == "postgres" else ""
        raise DeaError(f"{where}: unknown database kind {scheme!r}{hint}; {STORAGE_FORMS}") from None
    except sqlalchemy.exc.ArgumentError as e:
        raise DeaError(f"{where}: not a database URL ({mask_secrets_of(str(e), url)}); {STORAGE_FORMS}") from None
    backend = u.get_backend_name()
    if backend == "sqlite":
        if u.query:  # SQLite takes no URL arguments without uri=true, and a study database must be written to
            raise DeaError(
                f"{where}: SQLite URL arguments ({', '.join(sorted(u.query))}) are not used for a study database, "
                "which is written to; give the file alone (sqlite:///PATH)"
            )
        return _open_sqlite(url, u.database, where)
    arg = _CONNECT_TIMEOUT_ARG.get(driver)
    connect = {arg: CONNECT_TIMEOUT_S} if arg and arg not in u.query else {}
    try:
        return _rdb_storage(url, {"connect_args": connect})
    except ImportError:
        hint = _DRIVER_HINT.get(driver, driver)
        raise DeaError(f"{where}: no Python driver for {backend} ({driver}); pip install {hint}") from None
    except Exception as e:  # sqlalchemy's and the driver's errors: refused, unknown host, bad password, ...
        raise DeaError(f"{where}: cannot open the database ({_reason(e, url)})") from None


def _reason(e: Exception, url: str) -> str:
    """The driver's words for a failed connection, on one line, without the password."""
    orig = getattr(e, "orig", None) or e
    lines = [ln.strip() for ln in str(orig).splitlines() if ln.strip() and not ln.startswith("(Background")]
    return mask_secrets_of("; ".join(lines[:3]) or type(orig).__name__, url)


def _open_sqlite(url: str, database: str | None, where: str) -> Any:
    """An SQLite file, checked and its schema created under an exclusive lock on ``FILE.lock``."""
    if not database or database == ":memory:":
        return _rdb_storage(url, {})
    path = Path(database)
    _check_file(path, where, "studies.db")
    _check_sqlite_file(path, where)  # first: no lock file beside a file that is refused
    with _file_lock(path.with_name(path.name + ".lock"), where):
        try:
            return _rdb_storage(url, {"connect_args": {"timeout": SQLITE_BUSY_S}})
        except Exception as e:  # a schema of another optuna version, a locked or damaged file, ...
            raise DeaError(f"{where}: cannot use {path} as an optuna study database ({_reason(e, url)})") from None


def _check_sqlite_file(path: Path, where: str) -> None:
    """Refuse a file that is not an SQLite database, or is one of another program."""
    import sqlite3

    if not path.exists() or path.stat().st_size == 0:
        return  # SQLite makes a new database of it
    with path.open("rb") as f:
        if f.read(16) != b"SQLite format 3\x00":
            raise DeaError(f"{where}: {path} exists and is not an SQLite database; give a new file or a study database")
    try:
        uri = f"{path.resolve().as_uri()}?mode=ro"
        with contextlib.closing(sqlite3.connect(uri, uri=True, timeout=SQLITE_BUSY_S)) as db:
            tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    except sqlite3.Error as e:
        raise DeaError(f"{where}: {path} is not a readable SQLite database ({e})") from None
    if tables and not tables & {"studies", "version_info", "alembic_version"}:  # (optuna may be making them)
        raise DeaError(f"{where}: {path} is an SQLite database of another program (no optuna tables); give a new file")


def _rdb_storage(url: str, engine_kwargs: dict[str, Any]) -> Any:
    """optuna's ``RDBStorage`` with heartbeats; its schema creation, which fails when another process creates
    the same tables at the same moment (a duplicate table, type or version row), is tried again."""
    import optuna
    import sqlalchemy

    for attempt in range(SCHEMA_ATTEMPTS):
        try:
            with warnings.catch_warnings():  # heartbeats and their retry callback are "experimental" in optuna
                warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
                return optuna.storages.RDBStorage(
                    url,
                    engine_kwargs=engine_kwargs,
                    heartbeat_interval=HEARTBEAT_INTERVAL_S,
                    grace_period=GRACE_PERIOD_S,
                    heartbeat_stale_trial_callback=optuna.storages.RetryHeartbeatStaleTrialCallback(max_retry=1),
                )
        except sqlalchemy.exc.DBAPIError as e:
            raced = isinstance(e, sqlalchemy.exc.IntegrityError) or "already exists" in str(e)
            if not raced or attempt == SCHEMA_ATTEMPTS - 1:
                raise
            time.sleep(0.1 * 2**attempt * (1 + random.random()))
    raise AssertionError("unreachable")


@contextlib.contextmanager
def _file_lock(path: Path, where: str) -> Iterator[None]:
    """Hold an exclusive ``flock`` on ``path`` (none where the file cannot be made, or without fcntl)."""
    try:
        import fcntl

        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except (ImportError, OSError):  # Windows (no fcntl), a read-only folder: no lock, as in optuna
        yield
        return
    try:
        deadline = time.monotonic() + SCHEMA_LOCK_TIMEOUT_S
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise DeaError(f"{where}: {path} stayed locked {SCHEMA_LOCK_TIMEOUT_S:.0f} s") from None
                time.sleep(0.02)
        yield
    finally:
        os.close(fd)  # releases the lock


class _JournalLock:
    """``JOURNAL.lock``, made with ``O_EXCL`` and holding its owner: a lock for optuna's ``JournalFileBackend``
    (its own locks use the same file, so both kinds exclude each other).

    Parameters
    ----------
    journal : str
        The journal file.
    grace_s : float
        A lock of unknown or living owner that stays unchanged this long is removed (a holder writes one
        line: milliseconds); one whose owner has ended on this machine is removed at once.
    """

    def __init__(self, journal: str, grace_s: float = JOURNAL_LOCK_GRACE_S) -> None:
        self._file = journal + ".lock"
        self._grace_s = grace_s

    def acquire(self) -> bool:
        """Take the lock, waiting for its holder or removing a stale one; returns True."""
        seen: tuple[int, int, int] | None = None
        since = time.monotonic()
        pause = 0.001
        while True:
            try:
                fd = os.open(self._file, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                state = _identity(self._file)
                if state is None:
                    continue  # released meanwhile
                if state != seen:
                    seen, since = state, time.monotonic()
                if self._owner_dead() or time.monotonic() - since > self._grace_s:
                    _remove_stale(self._file, state)
                    continue
                time.sleep(pause)
                pause = min(2 * pause, 0.05)
                continue
            try:
                os.write(fd, f"{worker_id()}\n".encode())
            finally:
                os.close(fd)
            return True

    def release(self) -> None:
        """Remove the lock (already gone if another process judged it stale)."""
        with contextlib.suppress(FileNotFoundError):
            os.unlink(self._file)

    def _owner_dead(self) -> bool:
        try:
            if stat.S_ISLNK(os.lstat(self._file).st_mode):
                return False  # optuna's own lock (a symbolic link): no owner written
            with open(self._file, "rb") as f:
                owner = f.read(512).decode("utf-8", "replace").strip()
        except OSError:
            return False
        return bool(owner) and worker_dead(owner)


def _identity(path: str) -> tuple[int, int, int] | None:
    """Which lock file is at ``path`` (device, inode, time written: a rename keeps them), None if none is."""
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return None
    return st.st_dev, st.st_ino, st.st_mtime_ns


def _remove_stale(path: str, state: tuple[int, int, int]) -> None:
    """Remove the lock ``state`` at ``path``; a newer lock taken meanwhile is put back."""
    aside = f"{path}.{uuid.uuid4().hex}.stale"
    try:
        os.rename(path, aside)
    except FileNotFoundError:
        return
    if _identity(aside) != state:  # another process replaced it between the look and the rename
        with contextlib.suppress(OSError):
            os.link(aside, path, follow_symlinks=False)
    with contextlib.suppress(OSError):
        os.unlink(aside)
