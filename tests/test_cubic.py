"""Cubic stiffening beyond eq. (4) (`identify.bounds.cubic`): the model integrated against an independent solver,
and identified from records of a plant that has it, with the held-out error it buys."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from zoh import held_input_solution

from dea_cli.config import load_case
from dea_cli.io.sources import experiments_from_run
from dea_cli.model import rhs
from dea_cli.model.integration import simulate_states
from dea_cli.workflows.characterize import sinusoid_plan
from dea_cli.workflows.identify import identify_axis, identify_plans
from dea_cli.workflows.models import identified_case
from dea_cli.workflows.recording import record

TS = 1e-3
CUBIC_BOUNDS = "identify.bounds.cubic=[0, 1e8]"


@pytest.mark.slow
def test_cubic_stiffening_integrates_as_a_spring_force_cubic_x3() -> None:
    """ETDRK4 with the cubic term against LSODA on the force written out: the conical DEA with 3e7 N/m^3 (about
    11% of p x at its 1.1 mm stroke) under a 2 Hz eq. (32) voltage, 3 s; the model's rhs is that force."""
    mp = replace(load_case(case="conical").axes[0].model.parameters(), cubic=3e7)
    t = np.arange(3000) * TS
    u = 2.0 + 1.5 * np.sin(2 * np.pi * 2 * t)
    n, k, eta = mp.rheological_units, np.array(mp.k), np.array(mp.eta)

    def written_out(_t: float, y: np.ndarray, uk: float) -> list[float]:
        x, v, z = y[0], y[1], y[2 : 2 + n]
        f = uk * uk * (mp.a * x * x + mp.b * x + mp.c) - mp.eta0 * v - mp.p * x - mp.q * x * x - 3e7 * x**3 - k @ z
        return [v, f / mp.m, *(v - k / eta * z)]

    got, ref_a = simulate_states(mp, u, TS), held_input_solution(written_out, np.zeros(mp.n_states), u, TS)
    x = ref_a[:, 0]
    assert 3e7 * np.max(x) ** 3 > 0.1 * mp.p * np.max(x)
    assert np.max(np.abs(got[:, 0] - x)) < 1e-8 * np.ptp(x)
    s = ref_a[1500]
    assert np.allclose(rhs(mp, s, 2.5), written_out(0.0, s, 2.5), rtol=1e-12, atol=0.0)
    plain = simulate_states(replace(mp, cubic=0.0), u, TS)
    assert np.max(np.abs(plain[:, 0] - x)) > 0.05 * np.ptp(x)


@pytest.mark.slow
def test_cubic_stiffening_is_identified_where_the_actuator_has_it() -> None:
    """The conical twin plus cubic stiffening of 3e7 N/m^3 (nothing else): eq. (4) alone leaves a held-out error
    well above the noise; with `cubic` bounds it is found within 10% and the held-out error falls several times.
    The identified config model stays eq. (4) (what controllers use); the term goes to its `beyond_eq4`."""
    quick = ["plant.profile=lab", "plant.lab.x={cubic: 3.0e7}", "identify.trials=200", "identify.patience=40"]
    case = load_case(case="conical", overrides=quick)
    run = record(case, "identify", identify_plans(case), seed=3)
    recs = experiments_from_run(run, case)["x"]
    plain = identify_axis(case, 0, recs, seed=1)
    with_cubic = load_case(case="conical", overrides=[*quick, CUBIC_BOUNDS])
    cubic = identify_axis(with_cubic, 0, recs, seed=1)

    def held_out(res) -> float:  # type: ignore[no-untyped-def]
        return float(np.mean([e["e_rms"] for e in res.errors if e["role"] != "fit"]))

    print(held_out(plain), held_out(cubic), cubic.model.cubic)
    assert held_out(cubic) < held_out(plain) / 3
    assert cubic.model.cubic == pytest.approx(3e7, rel=0.1)
    assert plain.model.cubic == 0.0 and "cubic" in cubic.space.free and "cubic" not in plain.space.free
    written = identified_case(with_cubic, [cubic]).axes[0]  # --write-config: the term beside the eq. (4) model
    assert written.beyond_eq4 is not None and written.beyond_eq4.cubic == pytest.approx(cubic.model.cubic, rel=1e-5)
    assert written.model.parameters().cubic == 0.0 and identified_case(case, [plain]).axes[0].beyond_eq4 is None


@pytest.mark.slow
def test_a_richer_candidate_starts_from_the_one_it_contains() -> None:
    """Structure selection: the candidate with cubic stiffening gets the identified eq. (4) candidate of its units
    (cubic 0) as a start, and the search evaluates it: a trial with that fit's loss; a candidate
    of other units gives none, nor one for a second mode (it has no neutral value)."""
    from dea_cli.identify.fitting import loss, search_space
    from dea_cli.identify.search import SearchOptions, identify_records
    from dea_cli.identify.structure import nested_starts, unit_bounds

    case = load_case(case="conical", overrides=["identify.trials=16", "identify.refine_starts=0"])
    run = record(case, "sinusoid", sinusoid_plan(case, [1.0]), seed=2)
    recs = experiments_from_run(run, case)["x"]
    bounds = case.identify.bounds.model_dump()  # type: ignore[union-attr]
    eq4 = identify_records(search_space({"m": 0.3}, unit_bounds(bounds, 2)), recs, SearchOptions(trials=16))
    # a candidate of other units: nested_starts never reads its values, so its search is not refined
    one_unit = search_space({"m": 0.3}, unit_bounds(bounds, 1))
    other = identify_records(one_unit, recs, SearchOptions(trials=16, refine_starts=0))
    mode = {"frequency_hz": [1, 50], "damping_ratio": [0.005, 0.5], "mass_ratio": [0.01, 1]}
    richer = search_space({"m": 0.3}, unit_bounds({**bounds, "cubic": [0, 1e9]}, 2))
    (start,) = nested_starts(richer, [eq4, other])
    mode_space = search_space({"m": 0.3}, unit_bounds({**bounds, "second_mode": mode}, 2))
    assert nested_starts(richer, [replace(eq4, space=mode_space)]) == ()  # a mode the richer one lacks: no start
    assert start["cubic"] == 0.0 and [start[n] for n in eq4.space.free] == pytest.approx(list(eq4.free_values))
    assert nested_starts(mode_space, [eq4]) == ()  # a mode has no neutral value: its candidate searches alone
    res = identify_records(richer, recs, SearchOptions(trials=16, refine_starts=0, starts=(start,)))
    first = min(res.trial_params.tolist(), key=lambda p: abs(p[richer.free.index("cubic")]))
    assert first[richer.free.index("cubic")] == 0.0
    assert eq4.fit is not None
    assert float(loss(richer, [r for r in recs if r.role == "fit"], np.array([first]))[0]) == pytest.approx(
        eq4.fit.loss, rel=1e-9
    )
    assert res.search_loss <= eq4.fit.loss * (1 + 1e-9)
