"""Identification: metrics and loss against hand computations, recovery of an unknown plant, resumable
studies, the CLI end to end and its error paths."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml
from fastcases import IDENTIFY_QUICK, set_options
from typer.testing import CliRunner

from dea_cli.cli import app
from dea_cli.config import CaseConfig, load_case
from dea_cli.errors import ConfigError
from dea_cli.identify.fitting import Record, coarsened, loss
from dea_cli.identify.structure import judged_error
from dea_cli.io.runfile import read_run
from dea_cli.io.sources import experiments_from_run
from dea_cli.model.integration import simulate_states
from dea_cli.signals.metrics import cross_coupling_errors, prediction_errors
from dea_cli.workflows.characterize import sinusoid_plan
from dea_cli.workflows.identify import identify_axis, identify_plans, parameter_space
from dea_cli.workflows.recording import record

TS = 1e-3
QUICK = IDENTIFY_QUICK
runner = CliRunner()


@pytest.fixture(scope="module")
def planar_1_3hz(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The planar DEA's QUICK records at 1 and 3 Hz, in a run file (the search and study tests; read only)."""
    case = load_case(case="planar", overrides=QUICK)
    path = tmp_path_factory.mktemp("planar_1_3hz") / "d.h5"
    return record(case, "sinusoid", sinusoid_plan(case, [1.0, 3.0]), path=path).path


@pytest.fixture(scope="module")
def planar_data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The planar DEA's QUICK records at 0.5, 2 and 5 Hz, in a run file (the `--data` tests; read only)."""
    case = load_case(case="planar", overrides=QUICK)
    path = tmp_path_factory.mktemp("planar_data") / "data.h5"
    return record(case, "sinusoid", sinusoid_plan(case, [0.5, 2.0, 5.0]), path=path).path


def test_eq35_and_eq36_by_hand() -> None:
    y_e = np.array([0.0, 1.0, 2.0, 4.0])
    y_p = np.array([0.5, 1.0, 1.0, 4.0])
    e_m, e_rms = prediction_errors(y_e, y_p)
    assert e_m == pytest.approx(100 * 1.0 / 4.0)
    assert e_rms == pytest.approx(100 * np.sqrt((0.25 + 0 + 1 + 0) / 4) / 4.0)
    c_m, c_rms = cross_coupling_errors(np.array([1.0e-3, 1.02e-3, 0.97e-3]), 1e-3)
    assert c_m == pytest.approx(3e-5) and c_rms == pytest.approx(np.sqrt((0 + 4e-10 + 9e-10) / 3))
    with pytest.raises(ValueError, match="no range"):
        prediction_errors(np.ones(3), np.ones(3))


def test_loss_is_eq33_normalized_per_record() -> None:
    case = load_case(case="conical")
    space = parameter_space(case, 0)
    truth = case.axes[0].model.parameters()
    rng = np.random.default_rng(0)
    exps = []
    for f, n in ((0.5, 4000), (3.0, 1500)):
        u = 3 + 2 * np.sin(2 * np.pi * f * np.arange(n) * TS)
        exps.append(Record(f"{f}", u, simulate_states(truth, u, TS)[:-1, 0] + rng.normal(0, 2e-6, n), TS))
    trial = space.free_values_of(truth) * 1.05
    by_hand = 0.0
    for ex in exps:
        pred = simulate_states(space.model(trial), ex.u, TS)[:-1, 0]  # the model from rest, row k before u[k]
        by_hand += np.mean((ex.x - pred) ** 2) / (ex.x.max() - ex.x.min()) ** 2
    got = loss(space, exps, np.vstack([trial, space.free_values_of(truth)]))
    assert got[0] == pytest.approx(by_hand, rel=1e-9)
    assert got[1] < got[0] / 100  # the truth fits down to the noise


def _perturbed(tmp_path: Path) -> tuple[CaseConfig, Path]:
    """A conical plant whose parameters differ from Table I by tens of percent, and its recorded data."""
    data = yaml.safe_load((Path(__file__).parents[1] / "configs" / "conical.yaml").read_text())
    m = data["axes"][0]["model"]
    m["p"] *= 1.3
    m["c"] *= 0.8
    m["eta0"] *= 1.5
    m["k"] = [v * s for v, s in zip(m["k"], (0.7, 1.4, 1.25, 1.0))]
    m["eta"] = [v * s for v, s in zip(m["eta"], (1.0, 0.75, 1.6, 1.0))]
    path = tmp_path / "plant.yaml"
    path.write_text(yaml.safe_dump(data))
    case = load_case(
        path,
        overrides=[
            *QUICK,
            "identify.frequencies_hz=[0.2, 1.0, 4.0]",
            "identify.validation.frequencies_hz=[2.0]",
            "identify.trials=64",
        ],
    )
    return case, path


def test_recovers_a_plant_that_differs_from_table_i(tmp_path: Path) -> None:
    from dea_cli.workflows.identify import run_identify

    case, _ = _perturbed(tmp_path)
    report = run_identify(case, path=tmp_path / "id.h5")
    res = report.results[0]
    truth = case.axes[0].model.parameters()  # the simulated plant; the search saw only the bounds
    got = dict(zip(res.space.free, res.free_values))
    want = dict(zip(res.space.free, res.space.free_values_of(truth)))
    for name in ("p", "c", "k2", "k3", "tau2", "tau3"):  # the parameters these data determine
        assert got[name] == pytest.approx(want[name], rel=0.05), name
    assert all(e["e_rms"] < 1.0 for e in res.errors)
    assert res.fit is not None and res.fit.loss < res.search_loss / 10  # refinement beats optuna alone
    with h5py.File(tmp_path / "id.h5") as f:
        assert f.attrs["status"] == "complete"
        g = f["identify/x"]
        assert g["trial_loss"].shape == (64,) and g["trial_params"].shape == (64, len(res.space.free))
        seg = f["segments"][sorted(f["segments"])[0]]
        assert seg.attrs["role"] == "fit" and "x_pred" in seg and seg["x_pred"].attrs["units"] == "m"


def test_coarsened_records_keep_the_force_and_the_sample_instants() -> None:
    u = np.random.default_rng(0).uniform(0, 5, 1003)
    x = np.arange(1003) * 1e-6
    c = coarsened(Record("r", u, x, 1e-3, "fit", "sinusoid", 2.0), 4)
    assert len(c.u) == len(c.x) == 250 and c.Ts == pytest.approx(4e-3) and c.frequency_hz == 2.0
    np.testing.assert_allclose(c.u**2, (u[:1000] ** 2).reshape(250, 4).mean(axis=1))  # eq. (3) goes with U^2
    np.testing.assert_array_equal(c.x, x[:1000:4])  # x at the start of each held interval


@pytest.mark.slow
def test_the_search_stops_at_its_plateau_and_the_refinement_reports_its_stages(planar_1_3hz: Path) -> None:
    """With `patience`, the search ends when its best stops improving (before its 400 trials; the check starts at
    half of them); every step after it is announced to `stage`, and each stage's time is reported."""
    case = load_case(case="planar", overrides=[*QUICK, "identify.patience=32", "identify.refine_starts=2"])
    exps = experiments_from_run(read_run(planar_1_3hz), case)["x"]
    ident = case.identify.model_copy(update={"trials": 400})
    case = case.model_copy(update={"identify": ident})
    stages: list[str] = []
    res = identify_axis(case, 0, exps, stage=stages.append)
    assert 200 <= len(res.trial_losses) < 400 and not res.interrupted
    assert stages[:2] == ["refining start 1 of 2", "refining start 2 of 2"]
    assert stages[-3:-1] == ["refining on every sample", "intervals"] and stages[-1].startswith("refined loss")
    first = stages.index("refining on every sample")
    assert stages[2:first] in ([], ["refining the best start (1)"], ["refining the best start (2)"])
    if first < len(stages) - 3:  # the best start stayed above the noise floor: the other one refined too
        assert stages[first + 1].startswith("refining start ") and "above the noise floor" in stages[first + 1]
    assert set(res.stage_seconds) == {"search", "refinement", "intervals"} and res.fit is not None
    # trials asked for explicitly: all of them, no plateau stop (the search's trials, counted before any
    # refinement: this one refines nothing)
    searched = case.model_copy(update={"identify": ident.model_copy(update={"refine_starts": 0})})
    every = identify_axis(searched, 0, exps, trials=150)
    assert len(every.trial_losses) >= 140


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["journal", "sqlite"])
def test_study_resumes_after_an_interruption(tmp_path: Path, planar_1_3hz: Path, kind: str) -> None:
    case = load_case(case="planar", overrides=[*QUICK, "identify.batch=8", "identify.refine_max_nfev=10"])
    exps = experiments_from_run(read_run(planar_1_3hz), case)["x"]
    storage = f"journal:{tmp_path / 'study.log'}" if kind == "journal" else f"sqlite:///{tmp_path / 'study.db'}"
    seen: list[int] = []

    def stop_at_16(done: int, total: int, best: float) -> None:
        seen.append(done)
        if done >= 16:
            raise KeyboardInterrupt

    first = identify_axis(case, 0, exps, trials=32, storage=storage, study_name="s", progress=stop_at_16)
    n1 = len(first.trial_losses)  # complete trials (a diverging parameter set is a failed trial)
    assert first.interrupted and first.fit is None and 16 <= n1 < 32
    second = identify_axis(case, 0, exps, trials=32, storage=storage, study_name="s")
    assert not second.interrupted and len(second.trial_losses) == 32
    assert 32 - n1 <= second.new_trials < 32  # it continued the study instead of starting again
    assert second.search_loss <= first.search_loss and second.fit is not None


@pytest.mark.slow
def test_cli_identify_from_recorded_data(tmp_path: Path, planar_data: Path) -> None:
    data = planar_data
    out = tmp_path / "out"
    new = tmp_path / "identified.yaml"
    res = runner.invoke(
        app,
        [
            "identify",
            "--case",
            "planar",
            "--data",
            str(data),
            "--trials",
            "24",
            "--out",
            str(out),
            "--write-config",
            str(new),
            "--sampler",
            "cmaes",
            *set_options(QUICK),
        ],
    )
    assert res.exit_code == 0, res.output
    assert "paper e_rms" in res.output and "m = 0.0164" in res.output and "do not determine" in res.output
    identified = load_case(new)
    model = yaml.safe_load(next(out.glob("*.model.yaml")).read_text())["axes"][0]["model"]
    assert identified.axes[0].model.p == model["p"] and identified.axes[0].model.m == 0.0164
    assert len(list(out.glob("*_fit_x.png"))) == 1 and len(list(out.glob("*_forces_x.png"))) == 1
    run = read_run(next(out.glob("*.h5")))
    assert run.attrs["kind"] == "identify" and run.attrs["backend"] == "data" and len(run.segments) == 3
    assert all("x_pred" in s.data and s.attrs["e_rms"] < 1.0 for s in run.segments)


def _csv(path: Path, rows: list[str]) -> Path:
    path.write_text("t,u,x\n" + "\n".join(rows) + "\n")
    return path


@pytest.mark.parametrize(
    ("rows", "why"),
    [
        (
            [f"{k * 0.001 + (k == 20) * 0.0005},3,0.001" for k in range(50)],
            "not uniform: t steps by 0.0015 s at row 21",
        ),
        ([f"{k * 0.001},3,{'nan' if k == 7 else 0.001}" for k in range(50)], "x has 1 NaN"),
    ],
)
def test_cli_rejects_bad_csv_data(tmp_path: Path, rows: list[str], why: str) -> None:
    out = tmp_path / "out"
    res = runner.invoke(
        app, ["identify", "--case", "planar", "--data", str(_csv(tmp_path / "d.csv", rows)), "--out", str(out)]
    )
    assert res.exit_code == 2 and why in res.output.replace("\n", " ") and str(tmp_path / "d.csv") in res.output
    assert not out.exists()


def test_cli_rejects_data_without_columns_or_datasets(tmp_path: Path) -> None:
    out = tmp_path / "out"
    p = tmp_path / "d.csv"
    p.write_text("t,u\n0,1\n0.001,1\n")
    res = runner.invoke(app, ["identify", "--case", "planar", "--data", str(p), "--out", str(out)])
    assert res.exit_code == 2 and "missing column(s) x" in res.output
    bad = tmp_path / "bad.h5"
    with h5py.File(bad, "w") as f:
        f.attrs["status"] = "complete"
        f.attrs["channels"] = ["x"]
        g = f.create_group("segments/000_s")
        g.attrs["kind"], g.attrs["axis"], g.attrs["n_samples"] = "sinusoid", "x", 20
        g.create_dataset("t", data=np.arange(20) * TS)
        g.create_dataset("x", data=np.zeros(20))
    res = runner.invoke(app, ["identify", "--case", "planar", "--data", str(bad), "--out", str(out)])
    assert res.exit_code == 2 and "has no dataset 'u'" in res.output
    assert not out.exists()


def test_cli_refuses_to_overwrite_and_needs_bounds(tmp_path: Path) -> None:
    existing = tmp_path / "mine.yaml"
    existing.write_text("keep me")
    res = runner.invoke(
        app, ["identify", "--case", "planar", "--write-config", str(existing), "--out", str(tmp_path / "out")]
    )
    assert res.exit_code == 2 and "exists already" in res.output and existing.read_text() == "keep me"
    with pytest.raises(ConfigError, match=r"identify\.bounds\.p: missing: a free parameter needs \[low, high\]"):
        load_case(case="planar", overrides=["identify.bounds.p=null"])
    with pytest.raises(ConfigError, match="invariant to scaling"):
        load_case(case="planar", overrides=["identify.fixed=[]", "identify.bounds.m=[0.001, 1.0]"])
    res = runner.invoke(app, ["identify", "--case", "planar", "--sampler", "nope", "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and "unknown sampler; choose one of tpe, gp, cmaes" in res.output


@pytest.mark.slow
def test_two_processes_share_one_study(tmp_path: Path, planar_data: Path) -> None:
    import subprocess
    import sys

    import optuna

    data = planar_data
    dea = str(Path(sys.executable).with_name("dea"))
    storage = f"journal:{tmp_path / 'shared.log'}"
    sets = set_options(QUICK)
    procs = [
        subprocess.Popen(
            [
                dea,
                "identify",
                "--case",
                "planar",
                "--data",
                str(data),
                "--trials",
                "48",
                "--storage",
                storage,
                "--study-name",
                "shared",
                "--sampler-seed",
                str(k),
                "--no-plot",
                "--out",
                str(tmp_path / f"out{k}"),
                *sets,
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for k in (1, 2)
    ]
    outs = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outs
    study = optuna.load_study(
        study_name="shared",
        storage=optuna.storages.JournalStorage(
            optuna.storages.journal.JournalFileBackend(str(tmp_path / "shared.log"))
        ),
    )
    complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    assert 48 <= len(complete) < 48 + 2 * 16  # the two workers shared the target (each stops when it is met)
    with (
        h5py.File(next((tmp_path / "out1").glob("*.h5"))) as f1,
        h5py.File(next((tmp_path / "out2").glob("*.h5"))) as f2,
    ):
        assert f1["identify/x"].attrs["new_trials"] + f2["identify/x"].attrs["new_trials"] >= 48


def test_ctrl_c_during_the_search_keeps_the_best_result(tmp_path: Path, planar_data: Path) -> None:
    from dea_cli.workflows.identify import run_identify

    case = load_case(case="planar", overrides=[*QUICK, "identify.trials=64"])
    data = planar_data

    def progress(axis: str) -> Callable[[int, int, float], None]:
        def update(done: int, total: int, best: float) -> None:
            if done >= 32:
                raise KeyboardInterrupt

        return update

    report = run_identify(case, path=tmp_path / "id.h5", data=[data], trials_progress=progress)
    assert report.interrupted and report.results[0].interrupted
    run = read_run(tmp_path / "id.h5")
    assert run.attrs["status"] == "aborted" and "best result found so far is kept" in run.attrs["abort_reason"]
    assert "p:" in run.attrs["identified_models_yaml"]
    with h5py.File(tmp_path / "id.h5") as f:
        assert 32 <= f["identify/x/trial_loss"].shape[0] < 64
        assert np.isfinite(f["identify/x"].attrs["search_loss"])


def test_structure_is_judged_on_the_held_out_records_within_the_fitted_time_span() -> None:
    """A held-out record longer than the longest fitted one (the 150 s sweep beside 30 s sinusoids) is not part of
    the score: it also measures creep the fitted records leave open; with only such records, they are all it has."""

    def rec(role: str, seconds: float) -> Record:
        n = int(seconds / 1e-3)
        return Record(f"{role}{seconds}", np.zeros(n), np.zeros(n), 1e-3, role)

    records = [
        rec("fit", 30.0),
        rec("fit", 10.0),
        rec("validation", 10.0),
        rec("validation", 30.0),
        rec("validation", 150.0),
    ]
    errors = [{"role": r.role, "e_rms": e} for r, e in zip(records, [0.1, 0.1, 1.0, 2.0, 30.0])]
    assert judged_error(records, errors) == pytest.approx(1.5)
    assert judged_error(records[:2] + records[4:], errors[:2] + errors[4:]) == pytest.approx(30.0)


@pytest.mark.slow
def test_structure_auto_tries_1_to_6_units_and_keeps_the_best_held_out(tmp_path: Path) -> None:
    """A plant with two rheological units: `identify.structure: auto` identifies 1 to 6 units, scores each by its
    held-out error, and keeps the lowest score; fewer than two units predict the held-out record worse."""
    case = load_case(
        case="planar",
        overrides=[
            *QUICK,
            "axes.0.model.k=[93.2, 29.75]",
            "axes.0.model.eta=[0.684, 5.68]",
            "identify.structure=auto",
            "identify.candidates=null",  # units only here (the candidate terms: the CLI test below)
            "identify.trials=48",
            "identify.frequencies_hz=[0.2, 1.0, 5.0]",
            "identify.validation.frequencies_hz=[2.0]",
        ],
    )
    run = record(case, "identify", identify_plans(case))
    res = identify_axis(case, 0, experiments_from_run(run, case)["x"])
    units = [int(c["units"]) for c in res.structure]
    assert units == [1, 2, 3, 4, 5, 6] and sum(c["chosen"] for c in res.structure) == 1
    chosen = next(c for c in res.structure if c["chosen"])
    assert chosen["score"] == min(c["score"] for c in res.structure) and res.space.n_units == chosen["units"]
    assert chosen["units"] >= 2 and res.structure[0]["held_out_e_rms"] > chosen["held_out_e_rms"]


@pytest.mark.slow
def test_cli_structure_auto_tries_the_configs_candidates_and_says_what_won_by_how_much(tmp_path: Path) -> None:
    """`dea identify --structure auto`: 1 to 6 units, then the config's candidate terms beyond eq. (4) beside the
    best (here cubic stiffening alone), and a line naming the chosen structure against the next best."""
    sets = [
        *QUICK,
        "identify.trials=16",
        "identify.frequencies_hz=[0.2, 1.0, 5.0]",
        "identify.candidates.cubic=[0, 1e8]",
    ]
    argv = ["identify", "--case", "planar", "--structure", "auto", "--no-plot", "--out", str(tmp_path / "r.h5")]
    res = runner.invoke(app, argv + set_options(sets))
    assert res.exit_code == 0, res.output
    text = " ".join(res.output.split())
    assert "structure auto, held-out e_rms: 1 units" in text and "6 units" in text and "+ cubic" in text
    assert "structure chosen:" in text and "for the next best" in text


def test_bad_candidate_bounds_name_the_field(tmp_path: Path) -> None:
    res = runner.invoke(app, ["identify", "--case", "planar", "--set", "identify.candidates.cubic=[5, 1]"])
    assert res.exit_code == 2 and "identify.candidates.cubic" in " ".join(res.output.split())
