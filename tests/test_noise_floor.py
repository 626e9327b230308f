"""The noise floor identification is judged against (dea_cli.identify.race): the sensor noise estimated from the
records alone, the truth's loss on the twin at that floor, and the race refining a second start in full only
when the best one stays above it."""

from __future__ import annotations

import numpy as np
import pytest

from dea_cli.config import load_case
from dea_cli.identify.fitting import Record, loss
from dea_cli.identify.race import FLOOR_SLACK, noise_floor, refine_from_starts
from dea_cli.io.sources import experiments_from_run
from dea_cli.workflows import characterize as E
from dea_cli.workflows.identify import parameter_space


def test_the_noise_floor_is_the_noise_variance_over_the_range_squared() -> None:
    """A 5 Hz, 1 mm sine (the fastest eq. (32) record) and 0.5 um of white noise: sigma^2 / range^2 within 3%."""
    t = np.arange(20000) * 1e-3
    rng = np.random.default_rng(3)
    x = 0.5e-3 * (1 - np.cos(2 * np.pi * 5 * t)) + rng.normal(0, 0.5e-6, t.size)
    rec = Record("r", np.zeros_like(t), x, 1e-3, "fit", "sinusoid", 5.0)
    assert noise_floor([rec, rec]) == pytest.approx(2 * (0.5e-6 / rec.span) ** 2, rel=0.03)


def _records(profile: str) -> list[Record]:
    case = load_case(case="planar", overrides=[f"plant.profile={profile}"])
    run = E.record(case, "sinusoid", E.sinusoid_plan(case, [1.0, 3.0]), seed=5)
    return [r for r in experiments_from_run(run, case)["x"] if r.role == "fit"]


def test_the_truth_sits_at_the_floor_and_only_a_fit_above_it_refines_another_start() -> None:
    case = load_case(case="planar")
    space = parameter_space(case, 0)
    truth = space.free_values_of(case.axes[0].model.parameters())
    twin = _records("twin")
    floor = noise_floor(twin)
    assert 0.97 < loss(space, twin, truth[None])[0] / floor < 1.03  # the truth explains the records to the noise
    near = truth * np.exp(np.random.default_rng(0).normal(0, 0.05, truth.size))
    far = truth * np.exp(np.random.default_rng(1).normal(0, 0.5, truth.size))
    starts = np.clip(np.stack([near, far]), space.lower, space.upper)
    at_floor = refine_from_starts(space, twin, starts, 600)
    assert at_floor.floor_ratio <= FLOOR_SLACK and at_floor.starts_refined == 1
    lab = _records("lab")  # effects eq. (4) does not have: no start reaches the floor, so both are refined
    above = refine_from_starts(space, lab, starts, 600)
    assert above.floor_ratio > FLOOR_SLACK and above.starts_refined == 2
