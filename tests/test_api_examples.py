"""The Examples of the main API calls' docstrings (what the API reference shows) run as written and print what
they say (doctest)."""

from __future__ import annotations

import doctest

import matplotlib
import pytest

import dea_cli as dea

matplotlib.use("Agg")

MAIN_CALLS = (
    "load_case",
    "simulate",
    "open_rig",
    "trajectory",
    "identify_model",
    "closed_loop",
    "run_sweep",
    "run_sinusoid",
    "run_identify",
    "run_control",
    "run_track",
    "read_run",
)
SLOW_CALLS = ("closed_loop", "identify_model", "run_identify", "run_track")  # examples that run for seconds
CASES = [pytest.param(n, marks=pytest.mark.slow) if n in SLOW_CALLS else n for n in MAIN_CALLS]


@pytest.mark.parametrize("name", CASES)
def test_the_example_of_each_main_call_runs_as_written(name: str) -> None:
    fn = getattr(dea, name)
    tests = doctest.DocTestFinder(recurse=False).find(fn, name, globs={})
    examples = [t for t in tests if t.examples]
    assert examples, f"dea.{name} has no Examples section"
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for t in examples:
        runner.run(t)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"dea.{name}: {result.failed} of {result.attempted} examples failed (see above)"
