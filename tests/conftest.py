"""Shared fixtures of the test suite: the expensive results several test modules use, built once per session from
the fast cases of fastcases.py (seeded, as every run of the simulated rig and every search is).

Tests marked ``slow`` (registered in pyproject.toml) are left out of the fast lane: ``pytest -m "not slow"``.
A shared fixture hands the same object to every test that asks for it: a test must not change it.

The suite runs on every core (``pytest -n auto``, pytest-xdist). A test marked ``realtime`` depends on the wall
clock (it paces samples, serves a real-time target or signals a process at a set time), so it runs alone: it
waits for the tests running on the other workers to end, and none starts until it has (``machine``)."""

from __future__ import annotations

import fcntl
import os
import tempfile
from collections.abc import Generator, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest
from fastcases import FIGURES_QUICK

import dea_cli as dea


@pytest.fixture(scope="session")
def conical_identification() -> Any:
    """A short identification of the conical DEA (8 trials, one refined start): four fitted sinusoids, 2 Hz and
    the eq. (31) sweep held out (the figures and the tables of an identification, its DataFrames)."""
    case = dea.load_case(case="conical", overrides=[*FIGURES_QUICK, "identify.refine_starts=1"])
    return dea.run_identify(case, trials=8)  # an IdentifyReport


@contextmanager
def machine(alone: bool) -> Iterator[None]:
    """The machine shared among the workers of one pytest-xdist run, or had ``alone``: a readers-writer lock on two
    files of the run (a gate every test passes and a room, shared by the tests, taken whole by one that runs
    alone; it holds the gate while it waits, so the others queue behind it instead of keeping the room busy).
    Without workers, nothing to share."""
    run = os.environ.get("PYTEST_XDIST_TESTRUNUID")
    if run is None:
        yield
        return
    base = Path(tempfile.gettempdir()) / f"dea-tests-{run}"
    with open(f"{base}.gate", "a") as gate, open(f"{base}.room", "a") as room:
        fcntl.flock(gate, fcntl.LOCK_EX)
        fcntl.flock(room, fcntl.LOCK_EX if alone else fcntl.LOCK_SH)
        if not alone:
            fcntl.flock(gate, fcntl.LOCK_UN)
        try:
            yield
        finally:
            fcntl.flock(room, fcntl.LOCK_UN)
            fcntl.flock(gate, fcntl.LOCK_UN)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item: pytest.Item, nextitem: pytest.Item | None) -> Generator[None, object, object]:
    with machine(item.get_closest_marker("realtime") is not None):
        return (yield)
