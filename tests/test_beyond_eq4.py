"""Terms beyond eq. (4) in a config (`axes[].beyond_eq4`: cubic stiffening, a second mode, hysteresis): what the
`twin` plant simulates, what an identification writes and reads back, what the tuning ensembles carry, and the
errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from dea_cli.cli import app
from dea_cli.config import load_case
from dea_cli.model import ModelParameters
from dea_cli.model.integration import simulate_states
from dea_cli.workflows.characterize import sinusoid_plan
from dea_cli.workflows.models import beyond_section, case_with_models
from dea_cli.workflows.recording import record
from dea_cli.workflows.tune import perturbed_plants

MODE = "{frequency_hz: 3.0, damping_ratio: 0.05, mass_ratio: 0.2}"
TERMS = f"cubic: 3.0e7, second_mode: {MODE}, hysteresis: {{stiffness: 181.9, yield_m: 3.194e-4}}"
BEYOND = f"axes.0.beyond_eq4={{{TERMS}}}"


def _x_true(overrides: list[str]) -> tuple[np.ndarray, np.ndarray]:
    case = load_case(case="conical", overrides=overrides)
    seg = record(case, "sinusoid", sinusoid_plan(case, [2.0]), seed=1).segments[0]
    return seg["x_true"][:, 0], seg["u"][:, 0]


def test_the_twin_simulates_the_axis_terms_beyond_eq4() -> None:
    """Under `twin` the plant is the model with its beyond_eq4 terms: sample for sample the `lab` plant with the
    same effects, the model's own simulation of them (ETDRK4, the rig's applied voltage held per sample) to 1e-4
    of the stroke, and far from eq. (4) alone."""
    x, u = _x_true([BEYOND])
    lab, _ = _x_true(["plant.profile=lab", f"plant.lab.x={{{TERMS}}}"])
    plain, _ = _x_true([])
    np.testing.assert_array_equal(x, lab)
    mp = load_case(case="conical", overrides=[BEYOND]).axes[0].prediction_parameters()
    assert (
        mp.cubic == 3e7
        and mp.hysteresis == (181.9, 3.194e-4)
        and mp.second_mode == pytest.approx((0.06, 0.06 * (6 * np.pi) ** 2, 2 * 0.05 * 0.06 * 6 * np.pi))
    )
    predicted = simulate_states(mp, u, 1e-3)[:-1, 0]  # x_true: the state as the sample starts
    assert np.max(np.abs(predicted - x)) < 1e-4 * np.ptp(x)
    assert np.max(np.abs(plain - x)) > 0.05 * np.ptp(x)


def test_an_identified_models_terms_go_to_the_config_and_come_back(tmp_path: Path) -> None:
    """`beyond_section` writes a model's cubic term, second mode (frequency, damping ratio, mass ratio) and
    hysteresis as a config section; `--model FILE` reads them back beside the eq. (4) model: the same m2, k2, c2
    to 6 digits."""
    base = load_case(case="conical").axes[0].model.parameters()
    mp = ModelParameters(*[getattr(base, f) for f in ("m", "eta0", "p", "q", "a", "b", "c")], base.k, base.eta,
                         second_mode=(0.05, 40.0, 0.2), cubic=2.5e6, hysteresis=(120.0, 2e-4))  # fmt: skip
    extra = beyond_section(mp)
    assert extra is not None and extra["cubic"] == 2.5e6 and set(extra["second_mode"]) == {
        "frequency_hz", "damping_ratio", "mass_ratio"}  # fmt: skip
    assert beyond_section(load_case(case="conical").axes[0].model.parameters()) is None
    src = tmp_path / "ident.model.yaml"
    model = load_case(case="conical").axes[0].model.model_dump()
    src.write_text(yaml.safe_dump({"axes": [{"name": "x", "model": model, "beyond_eq4": extra}]}))
    back = case_with_models(load_case(case="conical"), src).axes[0]
    assert back.model.model_dump() == model
    np.testing.assert_allclose(back.prediction_parameters().second_mode, mp.second_mode, rtol=1e-5)
    assert back.prediction_parameters().cubic == 2.5e6 and back.model.parameters().cubic == 0.0
    assert back.prediction_parameters().hysteresis == (120.0, 2e-4) and back.model.parameters().hysteresis == ()
    src.write_text(yaml.safe_dump({"axes": [{"name": "x", "model": model}]}))  # none: the terms are dropped
    assert case_with_models(load_case(case="conical", overrides=[BEYOND]), src).axes[0].beyond_eq4 is None


def test_tuning_ensembles_carry_the_terms_and_the_controller_model_does_not() -> None:
    """Every plant of a tuning ensemble has the axis's terms beyond eq. (4) (the perturbed ones with their cubic,
    mode frequency and hysteresis stiffness perturbed too, beside a sensor lag drawn for each); the
    ensemble's first member, whose model the controllers are built on, keeps eq. (4) in `model`; without the terms
    the draws of the eq. (4) parameters are those of before."""
    case = load_case(case="conical", overrides=[BEYOND])
    plants = perturbed_plants(case, 5, 0.05, seed=0)
    first = plants[0]
    assert first.plant.profile == "twin" and first.axes[0].beyond_eq4 == case.axes[0].beyond_eq4
    assert first.axes[0].model == case.axes[0].model and first.axes[0].model.parameters().cubic == 0.0
    for p in plants[1:]:
        e = p.effects(p.axes[0])
        assert p.plant.profile == "lab" and p.axes[0].beyond_eq4 is None
        assert e.cubic != 3e7 and abs(np.log(e.cubic / 3e7)) < 4 * 0.05
        assert e.second_mode is not None and abs(np.log(e.second_mode.frequency_hz / 3.0)) < 4 * 0.05
        assert e.second_mode.frequency_hz != 3.0 and e.second_mode.mass_ratio == 0.2
        assert e.hysteresis is not None and abs(np.log(e.hysteresis.stiffness / 181.9)) < 4 * 0.05
        assert e.hysteresis.stiffness != 181.9 and e.hysteresis.yield_m == 3.194e-4
        assert 0 <= e.sensor_lag_s <= 1e-3  # drawn from control.tune_sensor_lag_s
    plain = perturbed_plants(load_case(case="conical"), 3, 0.05, seed=0)
    assert plain[1].axes[0].model == plants[1].axes[0].model  # the first perturbed plant: same eq. (4) draws
    assert plain[1].effects(plain[1].axes[0]).cubic == 0.0


runner = CliRunner()


@pytest.mark.parametrize(
    ("value", "field"),
    [
        ("{cubic: 0.0, second_mode: {frequency_hz: -3, damping_ratio: 0.05, mass_ratio: 0.2}}", "frequency_hz"),
        ("{cubic: 1.0, stiffening: 2.0}", "stiffening"),
        ("{second_mode: {frequency_hz: 5.0e5, damping_ratio: 0.05, mass_ratio: 0.2}}", "frequency_hz"),
    ],
)
def test_a_bad_beyond_eq4_section_is_one_error_naming_its_field(tmp_path: Path, value: str, field: str) -> None:
    """A negative mode frequency, an unknown term, a mode too fast for the simulated plant: exit 2, the field named
    under `axes.0.beyond_eq4`, nothing written."""
    out = tmp_path / "runs"
    res = runner.invoke(
        app, ["sinusoid", "--case", "conical", "--set", f"axes.0.beyond_eq4={value}", "--out", str(out)]
    )
    assert res.exit_code == 2, res.output
    assert "axes.0.beyond_eq4" in res.output and field in res.output
    assert not out.exists() or not any(out.iterdir())
