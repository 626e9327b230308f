"""Fast cases shared by the test modules: config overrides that cut records, searches and studies down to what a
test needs. A plain module (conftest.py is not imported by name), so a test module can use them at import time
(parametrize, module constants); conftest.py builds the shared expensive results from them."""

from __future__ import annotations

from collections.abc import Iterable

SINUSOID_1S = ("experiments.sinusoid.min_duration_s=1", "experiments.sinusoid.cycles=1")
"""eq. (32) records of one cycle and at least 1 s each."""

SINUSOID_05S = ("experiments.sinusoid.min_duration_s=0.5", "experiments.sinusoid.cycles=1")
"""eq. (32) records of one cycle and at least 0.5 s each (500 samples at 2 Hz)."""

NO_SWEEP = "identify.validation.sweep=false"
"""An identification without the 150 s eq. (31) sweep held out."""

IDENTIFY_QUICK = (
    "experiments.sinusoid.min_duration_s=4",
    "experiments.sinusoid.cycles=2",
    NO_SWEEP,
    "identify.refine_starts=1",
    "identify.refine_max_nfev=60",
    "identify.batch=16",
)
"""A short identification: two cycles of at least 4 s per record, one refined start."""

STUDY_FAST = (*SINUSOID_1S, NO_SWEEP, "identify.frequencies_hz=[1.0]", "identify.refine_starts=0", "identify.batch=8")
"""A study's workers at their cheapest: one 1 s record fitted, the search alone (no refinement)."""

CONTROL_QUICK = ("control.cycles=2", "control.min_duration_s=3")
"""Closed-loop records of two cycles and at least 3 s per frequency."""

FIGURES_QUICK = ("experiments.sinusoid.cycles=2", "experiments.sinusoid.min_duration_s=3", "control.track_period_s=5")
"""The quick reproduction's records (two cycles at 0.1 Hz) and 5 s trajectories: every figure, quickly."""


def set_options(overrides: Iterable[str]) -> list[str]:
    """The overrides as the command line's ``--set KEY=VALUE`` options."""
    return [a for s in overrides for a in ("--set", s)]


TRIANGLE_QUICK = ("control.track_period_s=2",)
"""Triangles over two 2 s periods (4 s after the lead-in): the critical slope's closed-loop runs, quickly."""
