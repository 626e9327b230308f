"""Shared fixtures of the test suite: the expensive results several test modules use, built once per session from
the fast cases of fastcases.py (seeded, as every run of the simulated rig and every search is).

Tests marked ``slow`` (registered in pyproject.toml) are left out of the fast lane: ``pytest -m "not slow"``.
A shared fixture hands the same object to every test that asks for it: a test must not change it.

The suite runs on every core (``pytest -n auto``, pytest-xdist). A test marked ``realtime`` depends on the wall
clock (it paces samples, serves a real-time target or signals a process at a set time), so it runs alone: it
waits for the tests running on the other workers to end, and none starts until it has (``Machine``). The
realtime tests run first, on one worker, while the others wait."""

from __future__ import annotations

import fcntl
import os
import tempfile
import time
from collections.abc import Callable, Generator
from pathlib import Path
from typing import Any

import pytest

# The workers of `pytest -n auto` already keep every core busy: numba's parallel loops (simulate_batch) get one
# thread each, in the workers and in the commands they start. Two threads per worker spent half as much CPU again
# for the same results (they run one simulation per thread: no sum changes order).
if int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1")) > 1:
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")

from fastcases import FIGURES_QUICK

import dea_cli as dea


@pytest.fixture(scope="session")
def conical_identification() -> Any:
    """A short identification of the conical DEA (8 trials, one refined start): four fitted sinusoids, 2 Hz and
    the eq. (31) sweep held out (the figures and the tables of an identification, its DataFrames)."""
    case = dea.load_case(case="conical", overrides=[*FIGURES_QUICK, "identify.refine_starts=1"])
    return dea.run_identify(case, trials=8)  # an IdentifyReport


def _realtime(item: pytest.Item | None) -> bool:
    return item is not None and item.get_closest_marker("realtime") is not None


class Machine:
    """The machine shared among the workers of one pytest-xdist run, or had alone: a readers-writer lock on two
    files of the run (a gate every test passes and a room, shared by the tests, taken whole by one that runs
    alone; it holds the gate while it waits, so the others queue behind it instead of keeping the room busy).
    Without workers, nothing to share."""

    START_WAIT_S = 30.0  # how long a worker waits, at its first test, for the others (see enter)

    def __init__(self) -> None:
        run = os.environ.get("PYTEST_XDIST_TESTRUNUID")
        self.base = Path(tempfile.gettempdir()) / f"dea-tests-{run}" if run else None
        self.alone = False
        self.started = False  # this worker has run a test
        self.realtime_ahead = False  # the session has realtime tests (known once collected)
        self._held: list[int] = []  # the two files' descriptors while held (closing one lets go of its lock)

    def collected(self, items: list[pytest.Item]) -> None:
        """This worker has collected ``items`` (the session's, after deselection): said to the others."""
        self.realtime_ahead = any(map(_realtime, items))
        if self.base is not None:
            Path(f"{self.base}.collected.{os.environ.get('PYTEST_XDIST_WORKER', 'main')}").touch()

    def _wait(self, ready: Callable[[], bool]) -> None:
        """Until ``ready()``, polling, for at most ``START_WAIT_S``."""
        deadline = time.monotonic() + self.START_WAIT_S
        while not ready() and time.monotonic() < deadline:
            time.sleep(0.05)

    def enter(self, alone: bool) -> None:
        """Take the room (whole when ``alone``). The realtime tests come first, at the start of the run: they
        begin once every worker has collected (collecting takes a core), and a worker's first shared test lets them
        begin, since otherwise the worker that runs them waits for whatever long test the others began with."""
        if self.base is None or self._held:
            return
        base = self.base
        if not self.started and alone:
            workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
            self._wait(lambda: len(list(base.parent.glob(f"{base.name}.collected.*"))) >= workers)
        elif not self.started and self.realtime_ahead:
            self._wait(Path(f"{base}.begun").exists)
        self.started, self.alone = True, alone
        gate, room = (os.open(f"{base}.{name}", os.O_WRONLY | os.O_CREAT, 0o600) for name in ("gate", "room"))
        self._held = [room, gate]
        fcntl.flock(gate, fcntl.LOCK_EX)
        fcntl.flock(room, fcntl.LOCK_EX if alone else fcntl.LOCK_SH)
        if alone:
            Path(f"{base}.begun").touch()
        else:
            fcntl.flock(gate, fcntl.LOCK_UN)

    def leave(self) -> None:
        for fd in self._held:  # the room, then the gate
            os.close(fd)
        self._held, self.alone = [], False


MACHINE = Machine()


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """The realtime tests first and in one xdist group (one worker runs them, in a row: ``--dist loadgroup`` in
    pyproject), so the machine is had alone once, not once per test with a drain of the other workers each; the
    tests of the session's identification in another; the long tutorials before the rest."""
    alone = [i for i in items if _realtime(i)]
    shared = [i for i in items if not _realtime(i)]
    for i in alone:
        i.add_marker(pytest.mark.xdist_group("realtime"))
    for i in shared:  # the tests of the session's identification on one worker: it is made once
        if "conical_identification" in getattr(i, "fixturenames", ()):
            i.add_marker(pytest.mark.xdist_group("conical_identification"))
    # the tutorials (about 20 s each, nothing shared) next, so that the run does not end with one worker on one
    tutorials = [i for i in shared if i.path.name == "test_tutorials.py"]
    items[:] = alone + tutorials + [i for i in shared if i.path.name != "test_tutorials.py"]


def pytest_collection_finish(session: pytest.Session) -> None:
    MACHINE.collected(session.items)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item: pytest.Item, nextitem: pytest.Item | None) -> Generator[None, object, object]:
    """A realtime test has the machine alone, kept for the next test when that one is realtime too."""
    MACHINE.enter(_realtime(item))
    try:
        return (yield)
    finally:
        if not (MACHINE.alone and _realtime(nextitem)):
            MACHINE.leave()
