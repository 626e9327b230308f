"""EERLSMC gain sets: Table III and retuned ones in the config, the robust `--tune` ensemble, and the
`dea control --tune` round trip (the saved gains load back as the config's retuned set)."""

from __future__ import annotations

import shlex
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from dea_cli.cli import app
from dea_cli.config import load_case
from dea_cli.errors import DeaError
from dea_cli.workflows.controllers import default_controllers, make_controller
from dea_cli.workflows.tune import (
    BANDWIDTH,
    BANDWIDTH_CEILING,
    PERTURBED,
    SPAN,
    TUNED,
    perturbed_plants,
    tune_axis,
    with_retuned,
)

RETUNED = {"lam": 5.0, "K1": 0.8, "K2": 0.3, "omega": 3e-4}


def _flat(case, axis: int = 0) -> np.ndarray:  # type: ignore[no-untyped-def]
    m = case.axes[axis].model
    return np.concatenate([np.atleast_1d(np.asarray(getattr(m, k), dtype=float)) for k in PERTURBED])


def test_ensemble_is_the_twin_plus_seeded_perturbations() -> None:
    case = load_case(case="conical", overrides=["plant.profile=lab"])
    plants = perturbed_plants(case, 40, 0.05, seed=3)
    assert plants[0].plant.profile == "twin"  # no unmodeled effect: not the lab profile's (unknown to a user)
    lags = []
    for p in plants[1:]:  # each with a sensor lag drawn from control.tune_sensor_lag_s, and nothing else
        assert p.plant.profile == "lab"
        lags += [u.sensor_lag_s for u in p.plant.lab.values()]
        assert all(not u.extra_units and u.cubic == 0 and u.second_mode is None for u in p.plant.lab.values())
    assert 0 <= min(lags) < 0.2e-3 and 0.8e-3 < max(lags) <= 1e-3 and len(set(lags)) == 39  # 0-1 ms by default
    wide = perturbed_plants(
        load_case(case="conical", overrides=["control.tune_sensor_lag_s=[0.002, 0.004]"]), 4, 0.05, 3
    )
    assert all(0.002 <= u.sensor_lag_s <= 0.004 for p in wide[1:] for u in p.plant.lab.values())
    assert np.array_equal(_flat(wide[1]), _flat(perturbed_plants(case, 4, 0.05, 3)[1]))  # same parameter draws
    assert np.array_equal(_flat(plants[0]), _flat(case))  # member 0 is the model's exact twin
    logs = np.concatenate([np.log(_flat(p)[_flat(case) != 0] / _flat(case)[_flat(case) != 0]) for p in plants[1:]])
    assert 0.04 < logs.std() < 0.06 and abs(logs.mean()) < 0.01
    assert len({p.plant.seed for p in plants}) == 40  # each member has its own sensor noise
    again = perturbed_plants(case, 40, 0.05, seed=3)
    assert all(np.array_equal(_flat(a), _flat(b)) for a, b in zip(plants, again))


def test_retuned_gains_are_selected_and_reported_beside_table_iii() -> None:
    case = with_retuned(load_case(case="conical"), {"x": RETUNED}, "by hand")
    assert case.control is not None and case.control.gains == "retuned"
    assert make_controller(case, 0, "eerlsmc").lam == RETUNED["lam"]  # type: ignore[attr-defined]
    assert make_controller(case, 0, "eerlsmc:table_iii").lam == 2.0  # type: ignore[attr-defined]
    assert RETUNED["K1"] == make_controller(case, 0, "eerlsmc:retuned").law.K1  # type: ignore[attr-defined]
    assert default_controllers(case) == ["eerlsmc:table_iii", "eerlsmc:retuned"]
    assert default_controllers(load_case(case="conical", overrides=["control.retuned={}"])) == ["eerlsmc"]
    partial = load_case(
        case="2dof",
        overrides=["control.gains=table_iii", "control.retuned={x: {lam: 5, K1: 1, K2: 0.3, omega: 0.001}}"],
    )
    assert default_controllers(partial) == ["eerlsmc"]  # a set missing an axis is not run by default
    for bad in ("eerlsmc:bogus", "eerlsmc:", "pid:retuned"):
        with pytest.raises(DeaError, match="gain set"):
            make_controller(case, 0, bad)


def test_selecting_retuned_gains_that_are_not_there_is_a_config_error(tmp_path: Path) -> None:
    res = CliRunner().invoke(
        app,
        [
            *shlex.split("control --case conical --set control.retuned={} --set control.gains=retuned --out"),
            str(tmp_path),
        ],
    )
    assert res.exit_code == 2
    flat = "".join(res.output.split())
    assert "control.gains" in flat and "control.retunedforaxisx" in flat
    assert not list(tmp_path.iterdir())


def test_robust_tuning_starts_from_table_iii_and_never_does_worse() -> None:
    over = ["control.frequencies_hz=[1.0]", "control.retuned={}", "control.gains=table_iii"]
    case = load_case(case="planar", overrides=over)
    r = tune_axis(case, 0, trials=24, seed=1, ensemble=3)
    assert set(r.gains) == {*TUNED, BANDWIDTH} and (r.ensemble, r.spread, r.trials) == (3, 0.05, 24)
    assert r.objective <= r.objective_table_iii + 1e-9  # Table III is the first trial; every rig is seeded
    assert r.objective < 0.5 * r.objective_table_iii and not r.from_start  # planar: the search finds better
    for k in TUNED:
        assert r.table_iii[k] * SPAN[0] <= r.gains[k] <= r.table_iii[k] * SPAN[1]
    # the velocity estimator's bandwidth is searched with the gains, from the configured 40 Hz up to 250 Hz
    assert r.table_iii[BANDWIDTH] == 40.0 and r.gains[BANDWIDTH] != 40.0
    assert 40.0 <= r.gains[BANDWIDTH] <= BANDWIDTH_CEILING / case.rig.Ts == 250.0
    tuned = with_retuned(case, {"x": r.gains})
    assert tuned.control is not None and tuned.control.velocity_bandwidth_hz == r.gains[BANDWIDTH]
    assert tuned.control.gain_set("x").lam == r.gains["lam"]
    # not for a backward difference (no bandwidth), nor on a second axis (the first axis's search sets it)
    backward = load_case(case="planar", overrides=[*over, "control.velocity=backward"])
    assert set(tune_axis(backward, 0, trials=2, ensemble=1).gains) == set(TUNED)
    two = load_case(case="2dof", overrides=["control.frequencies_hz=[1.0]", "control.cycles=1"])
    assert set(tune_axis(two, 1, trials=1, ensemble=1).gains) == set(TUNED)


def test_a_tuned_set_is_used_only_if_it_does_as_well_on_the_rig() -> None:
    from dea_cli.workflows.tune import TuneResult, _checked_on_rig, _references, _selected

    over = ["control.frequencies_hz=[1.0]", "control.retuned={}", "control.gains=table_iii"]
    case = load_case(case="planar", overrides=over)
    rig = load_case(case="planar", overrides=[*over, "plant.profile=paper"])  # the actuator, harder than its model
    r = tune_axis(case, 0, trials=3, seed=1, ensemble=1, rig=rig)
    assert np.isfinite(r.rig_objective) and np.isfinite(r.rig_objective_start)
    assert r.gains == r.table_iii if r.kept_start else r.rig_objective <= r.rig_objective_start
    assert np.isnan(tune_axis(case, 0, trials=1, ensemble=1).rig_objective)  # no rig: not checked
    model = _selected(case)
    refs, base = _references(model, [1.0]), r.table_iii
    weak = {k: v * (SPAN[1] if k == "omega" else SPAN[0]) for k, v in base.items()}  # a boundary layer 30x wider
    # the search's finalists with their ensemble objective: the best on the rig is used, or a start that beats them
    for finalists, starts, kept in (
        ([(weak, 0.0)], [(base, 1.0)], True),
        ([(weak, 0.0), (base, 0.5)], [(weak, 1.0)], False),
    ):
        res = TuneResult("x", dict(finalists[0][0]), base, 0.0, 1.0, 1, 1, 0.05, from_start=True)
        res = _checked_on_rig(res, rig, model, starts, finalists, refs, (0.02, 10.0))
        assert res.kept_start == kept and res.gains == base
        assert res.from_start == kept  # a finalist used is a search trial: the report must not say a start is kept
        assert res.objective == (1.0 if kept else 0.5)  # the used set's own objective on the ensemble
        assert (res.rig_objective > res.rig_objective_start) == kept


@pytest.mark.slow
def test_cli_tune_saves_gains_that_load_back_as_the_retuned_set(tmp_path: Path) -> None:
    res = CliRunner().invoke(
        app,
        [
            *shlex.split(
                "control --case conical --freq 1 --set control.cycles=2 --set "
                "control.retuned={} --tune --tune-trials 2 --tune-ensemble 2 --out"
            ),
            str(tmp_path),
        ],
    )
    assert res.exit_code == 0, res.output
    assert "eerlsmc:table_iii" in res.output and "eerlsmc:retuned" in res.output
    saved = yaml.safe_load(next(tmp_path.glob("*.gains.yaml")).read_text())["control"]
    assert saved["gains"] == "retuned" and set(saved["retuned"]["x"]) == {*TUNED, "source"}
    assert "(2 trials, ensemble 2, spread 0.05)" in saved["retuned"]["x"]["source"]
    assert saved[BANDWIDTH] > 0  # tuned with the gains: saved with them
    data = load_case(case="conical").model_dump(mode="json")
    data["control"].update(saved)
    cfg = tmp_path / "tuned.yaml"
    cfg.write_text(yaml.safe_dump(data))
    tuned = load_case(cfg)
    assert tuned.control is not None and tuned.control.gain_set("x").lam == pytest.approx(saved["retuned"]["x"]["lam"])
    assert tuned.control.velocity_bandwidth_hz == pytest.approx(saved[BANDWIDTH])


PLUGIN = '''
"""A PD controller on U^2, as a user would add one: its class, its gains and its registry entry."""
from dea_cli.control.controllers.base import ControlInput, Controller, ControllerSpec
from dea_cli.validated import Strict


class PdGains(Strict):
    kp: float
    kd: float


class PD(Controller):
    name = "pd"

    def __init__(self, model, g, u_max_kv, Ts):
        super().__init__(u_max_kv, Ts)
        self.model, self.g = model, g

    def u_squared(self, s: ControlInput) -> float:
        e = s.x_r - s.x
        self.last_delta = e
        return (self.model.p * s.x_r + self.g.kp * e + self.g.kd * (s.v_r - s.v)) / self.model.c


SPEC = ControllerSpec("pd", "PD on U^2 (a plugin)", PD, PdGains, tunable=("kp", "kd"))
'''


@pytest.mark.slow
def test_a_new_controller_is_one_file_and_an_entry_point_and_can_be_tuned(tmp_path: Path) -> None:
    """A controller from another package: configs validate its gains, --controller runs it, --tune tunes it."""
    import os
    import subprocess
    import sys

    (tmp_path / "dea_pd.py").write_text(PLUGIN)
    dist = tmp_path / "dea_pd-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: dea-pd\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[dea_cli.controllers]\npd = dea_pd:SPEC\n")
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    args = [sys.executable, "-m", "dea_cli.cli", "control", "--case", "conical", "--freq", "1", "--controller", "pd"]
    args += ["--set", "control.pd={x: {kp: 3000, kd: 30}}", "--set", "control.cycles=2", "--no-plot"]
    args += ["--tune", "--tune-trials", "3", "--tune-ensemble", "1", "--out", str(tmp_path / "o")]
    res = subprocess.run(args, env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "pd gains: configured and tuned here" in res.stdout and " pd " in res.stdout
    gains = yaml.safe_load(next((tmp_path / "o").glob("*.pd.gains.yaml")).read_text())
    assert set(gains["control"]["pd"]["x"]) == {"kp", "kd"}
    bad = subprocess.run([*args[:10], "--set", "control.pd={x: {kp: 1}}"], env=env, capture_output=True, text=True)
    assert bad.returncode == 2 and "control.pd.x.kd" in bad.stderr
