"""The noise floor identification is judged against (dea_cli.identify.race): the sensor noise estimated from the
records alone, the truth's loss on the twin at that floor, and the race refining a second start in full only
when the best one stays above it."""

from __future__ import annotations

import numpy as np
import pytest

from dea_cli.config import load_case
from dea_cli.identify.compare import merged_units
from dea_cli.identify.fitting import Fit, Record, _jacobian, coarse_then_fine, loss, residuals
from dea_cli.identify.race import FAR_ABOVE, FAST_UNIT, FLOOR_SLACK, noise_floor, rearranged, refine_from_starts
from dea_cli.identify.rearrange import damping_to_fast_unit
from dea_cli.io.sources import experiments_from_run
from dea_cli.workflows.characterize import sinusoid_plan
from dea_cli.workflows.identify import identify_plans, parameter_space
from dea_cli.workflows.recording import record


def test_the_noise_floor_is_the_noise_variance_over_the_range_squared() -> None:
    """A 5 Hz, 1 mm sine (the fastest eq. (32) record) and 0.5 um of white noise: sigma^2 / range^2 within 3%."""
    t = np.arange(20000) * 1e-3
    rng = np.random.default_rng(3)
    x = 0.5e-3 * (1 - np.cos(2 * np.pi * 5 * t)) + rng.normal(0, 0.5e-6, t.size)
    rec = Record("r", np.zeros_like(t), x, 1e-3, "fit", "sinusoid", 5.0)
    assert noise_floor([rec, rec]) == pytest.approx(2 * (0.5e-6 / rec.span) ** 2, rel=0.03)


def _records(profile: str) -> list[Record]:
    case = load_case(case="planar", overrides=[f"plant.profile={profile}"])
    run = record(case, "sinusoid", sinusoid_plan(case, [1.0, 3.0]), seed=5)
    return [r for r in experiments_from_run(run, case)["x"] if r.role == "fit"]


@pytest.mark.slow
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
    # far above the floor, spare starts race too, but one whose race does not beat the fit is not refined in full
    spared = refine_from_starts(space, lab, starts, 600, spare=starts[:1])
    assert spared.floor_ratio > FAR_ABOVE and spared.starts_refined == 2
    assert spared.fit is not None and above.fit is not None and spared.fit.loss <= above.fit.loss


@pytest.mark.slow
def test_a_fit_with_its_units_in_the_wrong_bands_is_rearranged_to_the_floor() -> None:
    """The 2-DOF X twin started with its units one band too high (a weak unit in band 1, the true units 1-3 in
    bands 2-4, the last held at band 4's lower bound of 10 s against its true 9.74 s): refined from there alone it
    stays well above the floor; the race then rearranges the units and ends at the floor."""
    case = load_case(case="2dof")
    space = parameter_space(case, 0)
    d = space.values(space.free_values_of(case.axes[0].model.parameters()))
    units = [(3.96, 0.037)] + [(d[f"k{i}"], d[f"tau{i}"]) for i in (1, 2, 3)]
    for i, (k, t) in enumerate(units):
        d[f"k{i + 1}"], d[f"tau{i + 1}"] = k, max(t, 10.0) if i == 3 else t
    trap = np.array([d[n] for n in space.free])
    run = record(case, "sinusoid", sinusoid_plan(case, [0.1, 1.0]), seed=5)
    recs = [r for r in experiments_from_run(run, case)["x"] if r.role == "fit"]
    floor = noise_floor(recs)
    stuck = coarse_then_fine(space, recs, trap, 600)
    assert stuck.loss > 1.2 * floor
    out = refine_from_starts(space, recs, trap[None], 600)
    assert out.rearranged >= 1 and out.floor_ratio < FLOOR_SLACK
    assert out.fit is not None
    found = merged_units(space.model(out.fit.free_values))  # the true unit 3 freed (found as one or two units)
    assert any(abs(k / 35.19 - 1) < 0.05 and abs(t / 9.74 - 1) < 0.05 for k, t in found)


@pytest.mark.slow
def test_a_fit_at_the_floor_without_the_fast_unit_is_offered_one_for_eta0s_damping() -> None:
    """A conical fit a whole identification ended with on the twin (seed 5 of bench_intervals, these records):
    the true 3.5 ms unit gone into eta0 (0.443 against 0.041), the true unit 2 split in two (0.027 / 0.032 s),
    within 1% of the floor but many noise variances above the truth's loss. Offered a fast unit for eta0's damping
    (the race does so at the floor when two units act as one), it ends below the truth's loss, the fast unit found;
    a fit without such a pair is offered nothing."""
    case = load_case(case="conical")
    space = parameter_space(case, 0)
    trap = {"eta0": 0.44300586559910693, "p": 232.13815854260295, "q": 5e-08, "a": 1e-09, "b": 0.0010043347423527099}
    trap |= {"c": 0.03211084261471159, "k1": 100.81662014404078, "k2": 142.5017438534226, "k3": 15.453648660483825}
    trap |= {"k4": 95.25898716689528, "tau1": 0.0272767596555078, "tau2": 0.03212484972838097}
    trap |= {"tau3": 0.8709363414955601, "tau4": 39852.88731437837}  # the fit itself, to all its digits
    start = np.array([trap[n] for n in space.free])
    run = record(case, "identify", identify_plans(case), seed=1005)
    recs = [r for r in experiments_from_run(run, case)["x"] if r.role == "fit"]
    floor = noise_floor(recs)
    true_values = space.free_values_of(case.axes[0].model.parameters())
    at_truth = float(loss(space, recs, true_values[None])[0])
    r = residuals(space, recs, start[None])[0]
    fit = Fit(start, float(r @ r), float(r @ r), _jacobian(space, recs, space.to_theta(start)), r, 0)
    s2 = at_truth / (len(r) - len(space.free))
    assert fit.loss < FLOOR_SLACK * floor and fit.loss > at_truth + 20 * s2
    offered = damping_to_fast_unit(space, start)
    assert len(offered) == 1 and len(damping_to_fast_unit(space, true_values)) == 0
    better, raced = rearranged(space, recs, fit, floor, 600, None, offered, np.inf, FAST_UNIT)
    assert raced == 1 and better.loss < at_truth
    found = merged_units(space.model(better.free_values))
    assert any(abs(k / 129.67 - 1) < 0.3 and abs(t / 3.547e-3 - 1) < 0.3 for k, t in found)
