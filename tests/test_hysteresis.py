"""Rate-independent hysteresis beyond eq. (4) (`identify.bounds.hysteresis`): the model's Bouc-Wen term integrated
against an independent solver, and identified from records of a plant that has it (the `paper` profile's kind)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from typer.testing import CliRunner
from zoh import held_input_solution

from dea_cli.cli import app
from dea_cli.config import load_case
from dea_cli.io.sources import experiments_from_run
from dea_cli.model.integration import batch_coefficients, simulate_records, simulate_states
from dea_cli.signals.metrics import prediction_errors
from dea_cli.workflows.identify import identify_axis, identify_plans
from dea_cli.workflows.models import identified_case
from dea_cli.workflows.recording import record

TS = 1e-3
HYSTERESIS = (181.9, 3.194e-4)  # N/m, m: a Bouc-Wen spring of the size of the conical DEA's `paper` profile
HYST_BOUNDS = "identify.bounds.hysteresis={stiffness: [1, 1e4], yield_m: [1e-5, 1e-2]}"


@pytest.mark.slow
@pytest.mark.parametrize(("f_hz", "tol"), [(2.0, 1e-4), (10.0, 5e-4)])
def test_hysteresis_integrates_as_a_bouc_wen_spring(f_hz: float, tol: float) -> None:
    """The conical model with the paper profile's Bouc-Wen spring under an eq. (32) voltage, against LSODA on the
    force and the hysteretic state written out (``h' = v - (|v| h + v |h|) / (2 yield)``, force ``k h``): within
    ``tol`` of the stroke (the term's force is held over each step at h of its middle), where the term itself moves
    x by 5-15% of the stroke; in a batch beside such a set, a set without it is eq. (4) (to rounding)."""
    mp = replace(load_case(case="conical").axes[0].model.parameters(), hysteresis=HYSTERESIS)
    t = np.arange(1500) * TS  # 3 cycles at 2 Hz, 15 at 10 Hz
    u = 2.5 + 2.5 * np.sin(2 * np.pi * f_hz * t - np.pi / 2)
    n, k, eta = mp.rheological_units, np.array(mp.k), np.array(mp.eta)
    hk, y_m = HYSTERESIS

    def written_out(_t: float, y: np.ndarray, uk: float) -> list[float]:
        x, v, z, h = y[0], y[1], y[2 : 2 + n], y[2 + n]
        f = uk * uk * (mp.a * x * x + mp.b * x + mp.c) - mp.eta0 * v - mp.p * x - mp.q * x * x - k @ z - hk * h
        return [v, f / mp.m, *(v - k / eta * z), v - (abs(v) * h + v * abs(h)) / (2 * y_m)]

    ref_a = held_input_solution(written_out, np.zeros(mp.n_states + 1), u, TS)
    x = ref_a[:, 0]
    assert np.max(np.abs(ref_a[:, -1])) == pytest.approx(y_m, rel=0.01)  # it saturates at the yield
    got = simulate_states(mp, u, TS)[:, 0]
    assert np.max(np.abs(got - x)) < tol * np.ptp(x)
    plain = replace(mp, hysteresis=())
    both = simulate_records(batch_coefficients([mp, plain], TS), [u], mp.n_states)[0]
    # the records kernel and simulate_states are compiled apart with fastmath: equal to rounding, not bit for bit
    # (one ulp apart on some CPUs)
    np.testing.assert_allclose(both[0], got[:-1], rtol=0, atol=1e-12 * np.ptp(x))
    np.testing.assert_allclose(both[1], simulate_states(plain, u, TS)[:-1, 0], rtol=0, atol=1e-12 * np.ptp(x))
    assert 0.05 * np.ptp(x) < np.max(np.abs(both[1] - x[:-1])) < 0.2 * np.ptp(x)


@pytest.mark.slow
def test_hysteresis_is_identified_where_the_actuator_has_it() -> None:
    """The conical twin plus the paper profile's hysteresis alone: the true eq. (4) model predicts the held-out
    records 3.6-6.4% off; identified with `hysteresis` bounds, the term is found within 2% and the held-out error is
    below 0.05%. The config written keeps eq. (4) in `model` and the term in `beyond_eq4`."""
    quick = ["plant.profile=lab", "identify.trials=200", "identify.patience=40"]
    quick.append(f"plant.lab.x={{hysteresis: {{stiffness: {HYSTERESIS[0]}, yield_m: {HYSTERESIS[1]}}}}}")
    case = load_case(case="conical", overrides=[*quick, HYST_BOUNDS])
    run = record(case, "identify", identify_plans(case), seed=3)
    recs = experiments_from_run(run, case)["x"]
    held = [r for r in recs if r.role != "fit"]
    mp = case.axes[0].model.parameters()
    eq4 = [simulate_records(batch_coefficients([mp], TS), [r.u], mp.n_states)[0][0] for r in held]
    eq4_e_rms = [prediction_errors(r.x, x)[1] for r, x in zip(held, eq4)]
    res = identify_axis(case, 0, recs, seed=1)
    held_out = [e["e_rms"] for e in res.errors if e["role"] != "fit"]
    assert all(3.0 < e < 8.0 for e in eq4_e_rms)
    assert res.model.hysteresis == pytest.approx(HYSTERESIS, rel=0.02)
    assert max(held_out) < 0.05
    written = identified_case(case, [res]).axes[0]
    assert written.beyond_eq4 is not None and written.beyond_eq4.hysteresis is not None
    assert written.beyond_eq4.hysteresis.stiffness == pytest.approx(res.model.hysteresis[0], rel=1e-5)
    assert written.model.parameters().hysteresis == ()


def test_bad_hysteresis_bounds_are_one_error_naming_the_field(tmp_path) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "runs"
    bad = "identify.bounds.hysteresis={stiffness: [0, 1e4], yield_m: [1e-5, 1e-2]}"
    res = CliRunner().invoke(app, ["identify", "--case", "conical", "--set", bad, "--out", str(out)])
    assert res.exit_code == 2, res.output
    assert "identify.bounds.hysteresis.stiffness" in res.output and "positive" in res.output
    assert not out.exists() or not any(out.iterdir())


HYST_TERM = "axes.0.beyond_eq4={hysteresis: {stiffness: 181.9, yield_m: 3.194e-4}}"


@pytest.mark.slow
def test_the_bouc_wen_state_advanced_per_sample_matches_radau_along_a_path() -> None:
    """The feedforward's Bouc-Wen state, advanced sample by sample on the path's increments (solved exactly per
    increment), against LSODA on ``h' = v - (|v| h + v |h|) / (2 yield)`` along the same piecewise-linear path:
    two sines, so h reverses, saturates and crosses zero."""
    from dea_cli.model.kernels import bouc_wen_advance

    y_m, dt = HYSTERESIS[1], 0.01  # increments of up to a fifth of the yield
    t = np.arange(301) * dt
    x = 1e-3 * np.sin(2 * np.pi * t) + 2e-4 * np.sin(2 * np.pi * 3.3 * t)
    v = np.diff(x) / dt  # the path between samples: constant velocity

    def rate(_t: float, h: np.ndarray, vk: float) -> list[float]:
        return [vk - (abs(vk) * h[0] + vk * abs(h[0])) / (2 * y_m)]

    ref, got = list(held_input_solution(rate, np.zeros(1), v, dt)[:, 0]), [0.0]
    for k in range(len(v)):
        got.append(bouc_wen_advance(got[-1], x[k + 1] - x[k], y_m))
    assert np.max(np.abs(ref)) > 0.9 * y_m and np.min(ref) < -0.5 * y_m  # it saturates and reverses
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-7 * y_m)


@pytest.mark.slow
def test_hysteresis_feedforward_cancels_the_identified_term_on_an_actuator_that_has_it() -> None:
    """`eerlsmc_hyst` on the conical DEA with the `paper` profile's Bouc-Wen spring in its model and its twin
    plant: at most half the paper's law's e_rms at 0.1 and 1 Hz (the same gains); without the term in the model it is
    refused, naming where the term comes from."""
    from dea_cli.errors import DeaError
    from dea_cli.workflows.control import run_control
    from dea_cli.workflows.controllers import make_controller

    case = load_case(case="conical", overrides=[HYST_TERM])
    rows = run_control(case, controllers=["eerlsmc", "eerlsmc_hyst"], frequencies=[0.1, 1.0], seed=1).rows
    e = {(r.controller, r.frequency_hz): r.e_rms for r in rows}
    for f in (0.1, 1.0):
        assert e["eerlsmc_hyst", f] <= 0.5 * e["eerlsmc", f], e
    with pytest.raises(DeaError, match=r"beyond_eq4\.hysteresis.*identify\.bounds\.hysteresis"):
        make_controller(load_case(case="conical"), 0, "eerlsmc_hyst")
