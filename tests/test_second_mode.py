"""A second mechanical mode beyond eq. (4) (`identify.bounds.second_mode`): the model's states integrated against an
independent solver, and identified from records of a plant that has one, with the held-out error it buys."""

from __future__ import annotations

import numpy as np
import pytest
from zoh import held_input_solution

from dea_cli.config import load_case
from dea_cli.io.sources import experiments_from_run
from dea_cli.model import ModelParameters
from dea_cli.model.integration import simulate_states
from dea_cli.workflows.identify import identify_axis, identify_plans
from dea_cli.workflows.recording import record

TS = 1e-3
MODE_BOUNDS = "identify.bounds.second_mode={frequency_hz: [1, 50], damping_ratio: [0.005, 0.5], mass_ratio: [0.01, 1]}"


@pytest.mark.slow
def test_the_second_mode_integrates_as_a_mass_on_a_spring_and_damper() -> None:
    """ETDRK4 with the mode's two states against LSODA on the equations written out: a 2.84 Hz mode (the conical
    DEA's) under a 2 Hz eq. (32) voltage, 3 s."""
    mp0 = load_case(case="conical").axes[0].model.parameters()
    m2, w = 0.1 * mp0.m, 2 * np.pi * 2.84
    mode = (m2, m2 * w * w, 2 * 0.05 * m2 * w)
    mp = ModelParameters(mp0.m, mp0.eta0, mp0.p, mp0.q, mp0.a, mp0.b, mp0.c, mp0.k, mp0.eta, mode)
    assert mp.n_states == 2 + mp.rheological_units + 2
    t = np.arange(3000) * TS
    u = 2.0 + 1.5 * np.sin(2 * np.pi * 2 * t)
    n, k, eta = mp.rheological_units, np.array(mp.k), np.array(mp.eta)

    def rhs(_t: float, y: np.ndarray, uk: float) -> list[float]:
        x, v, z, y2, w2 = y[0], y[1], y[2 : 2 + n], y[2 + n], y[3 + n]
        fs = mode[1] * (x - y2) + mode[2] * (v - w2)
        f = uk * uk * (mp.a * x * x + mp.b * x + mp.c) - mp.eta0 * v - mp.p * x - mp.q * x * x - k @ z - fs
        return [v, f / mp.m, *(v - k / eta * z), w2, fs / m2]

    got, ref_a = simulate_states(mp, u, TS), held_input_solution(rhs, np.zeros(mp.n_states), u, TS)
    assert np.max(np.abs(got[:, 0] - ref_a[:, 0])) < 1e-9 * np.ptp(ref_a[:, 0])
    assert np.max(np.abs(got[:, -2] - ref_a[:, -2])) < 1e-9 * np.ptp(ref_a[:, -2])


@pytest.mark.slow
def test_a_second_mode_is_identified_where_the_actuator_has_one() -> None:
    """The conical twin plus a 2.84 Hz mode (the lab profile's, nothing else): eq. (4) alone leaves percent errors
    held out at 2 Hz, near the mode; with `second_mode` bounds the mode is found within 3% and the held-out error
    falls below 0.2%. The identified config model stays eq. (4) (what controllers use)."""
    mode = "plant.lab.x={second_mode: {frequency_hz: 2.84, damping_ratio: 0.05, mass_ratio: 0.15}}"
    quick = ["plant.profile=lab", mode, "identify.trials=200", "identify.patience=40"]
    case = load_case(case="conical", overrides=quick)
    run = record(case, "identify", identify_plans(case), seed=3)
    recs = experiments_from_run(run, case)["x"]
    plain = identify_axis(case, 0, recs, seed=1)
    with_mode = identify_axis(load_case(case="conical", overrides=[*quick, MODE_BOUNDS]), 0, recs, seed=1)

    def held_out(res) -> float:  # type: ignore[no-untyped-def]
        return max(e["e_rms"] for e in res.errors if e["role"] != "fit" and "2Hz" in e["name"])

    assert held_out(plain) > 1.0 and held_out(with_mode) < 0.2
    m2, k2, _ = with_mode.model.second_mode
    assert np.sqrt(k2 / m2) / (2 * np.pi) == pytest.approx(2.84, rel=0.03)
    assert not plain.model.second_mode
