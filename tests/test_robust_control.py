"""Control of an actuator that is not its model (issue 13): the extended-state observer against a known force
error, the DOB variants of the EERLSMC against the paper's law on a plant 20% off its model, and on the twin."""

from __future__ import annotations

import shlex
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from dea_cli.cli import app
from dea_cli.config import CaseConfig, load_case
from dea_cli.control.eso import ExtendedStateObserver
from dea_cli.signals.metrics import prediction_errors
from dea_cli.workflows.references import after_first_cycle, tracking_reference
from dea_cli.workflows.tune import _loop

TS = 1e-3


def test_the_extended_state_observer_finds_a_constant_force_the_model_misses() -> None:
    """A mass on a spring pushed by 0.3 N more than the model knows: the ESO's d converges to 0.3 N, x and v
    to the true ones (exact ZOH integration of the true plant, an independent solver of the ESO's model)."""
    from scipy.linalg import expm

    m, k, d_true = 0.05, 300.0, 0.3
    A = np.array([[0.0, 1.0], [-k / m, 0.0]])
    Phi = expm(A * TS)
    gam = np.linalg.solve(A, (Phi - np.eye(2)) @ np.array([0.0, 1.0 / m]))
    eso = ExtendedStateObserver(m, 600.0, TS)
    eso.reset(0.0)
    s = np.zeros(2)
    rng = np.random.default_rng(0)
    d_hat = []
    for n in range(2000):
        force = 0.5 * np.sin(2 * np.pi * 2 * n * TS)  # what the model applies
        x_meas = s[0] + rng.normal(0, 0.5e-6)
        eso.make_step(x_meas, force - k * x_meas)
        s = Phi @ s + gam * (force + d_true)
        d_hat.append(eso.d)
    assert np.mean(d_hat[1000:]) == pytest.approx(d_true, rel=0.02)  # the estimate's noise averaged out
    assert eso.x == pytest.approx(s[0], abs=1e-5)
    with pytest.raises(ValueError, match="omega_o Ts < 1"):
        ExtendedStateObserver(m, 1500.0, TS)


def _plant(case: CaseConfig, key: str, factor: float) -> CaseConfig:
    d = case.model_dump(mode="json")
    for ax in d["axes"]:
        ax["model"][key] *= factor
    return CaseConfig.model_validate(d)


def _e_rms(plant: CaseConfig, model: CaseConfig, controller: str, f: float) -> tuple[float, float]:
    """e_rms (%) after the first cycle, and the largest voltage applied (kV)."""
    ref = tracking_reference(model, 0, f, max(2.0 / f, 3.0))[0]
    r = _loop(plant, model, controller, ref)
    keep = after_first_cycle(len(ref.x), f, plant.rig.Ts)
    return prediction_errors(ref.x[keep, 0], r.x[keep, 0])[1], float(np.max(r.u))


@pytest.mark.parametrize("controller", ["eerlsmc_dob", "eerlsmc_dob_i"])
def test_a_dob_variant_tracks_a_plant_20_percent_softer_than_its_model(controller: str) -> None:
    """Planar DEA, plant p 20% below the model (Table I): the paper's law loses the reference (measured 203-246%
    e_rms, the command pinned at a limit), the DOB variants track within half the paper's Table IV; on the twin
    they are no worse than the paper's law by more than 10%."""
    case = load_case(case="planar")
    soft = _plant(case, "p", 0.8)
    paper, dob = _e_rms(soft, case, "eerlsmc", 1.0), _e_rms(soft, case, controller, 1.0)
    assert paper[0] > 50 and dob[0] < 0.5 * 4.03  # Table IV planar, 1 Hz: 4.03%
    assert 0 <= dob[1] <= case.axes[0].voltage_limit_kv
    twin_paper, twin_dob = _e_rms(case, case, "eerlsmc", 3.0)[0], _e_rms(case, case, controller, 3.0)[0]
    assert twin_dob <= 1.1 * twin_paper


def test_dob_variant_from_the_cli_and_its_stability_check(tmp_path: Path) -> None:
    runner = CliRunner()
    cmd = "control --case conical --freq 1 --controller eerlsmc_dob --set control.cycles=2 --no-plot --out"
    res = runner.invoke(app, [*shlex.split(cmd), str(tmp_path / "o")])
    assert res.exit_code == 0, res.output
    assert "eerlsmc_dob" in res.output
    gains = load_case(case="conical").control.eerlsmc["x"].model_dump()
    sets = [f"control.eerlsmc_dob.x.{k}={v}" for k, v in {**gains, "omega_o": 2000.0}.items()]
    res = runner.invoke(
        app,
        [*shlex.split("control --case conical --freq 1 --controller eerlsmc_dob --no-plot"), *_sets(sets), "--out",
         str(tmp_path / "bad")],
    )  # fmt: skip
    assert res.exit_code == 2 and "omega_o Ts < 1" in res.output and "control.eerlsmc_dob.x" in res.output
    assert not (tmp_path / "bad").exists()


def _sets(items: list[str]) -> list[str]:
    return [a for item in items for a in ("--set", item)]


def test_a_variant_is_tuned_into_its_own_section() -> None:
    """--tune on a variant: its trials vary its own gains (omega_o too), starting from the EERLSMC's it takes."""
    from dea_cli.workflows.tune import tune_case

    case = load_case(case="conical", overrides=["control.frequencies_hz=[1.0]"])
    tuned, (r,) = tune_case(case, controller="eerlsmc_dob", trials=3, ensemble=1)
    assert set(r.gains) == {"lam", "K1", "K2", "omega", "omega_o"} and r.trials == 3
    own = tuned.control.eerlsmc_dob["x"]
    assert own.omega_o == pytest.approx(r.gains["omega_o"]) and own.lam == pytest.approx(r.gains["lam"])
    assert tuned.control.eerlsmc["x"] == case.control.eerlsmc["x"]  # the paper's law keeps its gains
