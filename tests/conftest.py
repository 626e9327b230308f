"""Shared fixtures of the test suite: the expensive results several test modules use, built once per session from
the fast cases of fastcases.py (seeded, as every run of the simulated rig and every search is).

Tests marked ``slow`` (registered in pyproject.toml) are left out of the fast lane: ``pytest -m "not slow"``.
A shared fixture hands the same object to every test that asks for it: a test must not change it."""

from __future__ import annotations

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
