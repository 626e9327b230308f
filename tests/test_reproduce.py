"""`dea reproduce`: batch files (validation, merging), the report's checks, and a small batch end to end."""

from __future__ import annotations

import datetime as dt
import math
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from dea_cli.cli import app
from dea_cli.config import load_case
from dea_cli.errors import ConfigError
from dea_cli.report.batch import BatchFile, load_batches, merge_plan, packaged_batches
from dea_cli.report.markdown import checks
from dea_cli.report.reproduce import CaseOutcome, Reproduction
from dea_cli.workflows.control import ControlRow

TINY = {
    "name": "tiny",
    "title": "one case, few trials",
    "tables": ["I", "II", "III", "IV"],
    "figures": [8, 10],
    "cases": ["conical"],
    "identify_trials": 24,
    "control": {"tune": True, "tune_trials": 2, "tune_ensemble": 1},
    "track": {"conical": ["triangle"]},
    "quick": {"identify_trials": 24, "tune_trials": 2, "tune_ensemble": 1, "sinusoid_cycles": 1.0},
}


def _flat(text: str) -> str:
    return "".join(text.split())


def test_packaged_batches_cover_every_table_and_case() -> None:
    batches = load_batches(packaged_batches())
    assert {b.name for b in batches} == {"table_ii", "table_iv", "table_v", "figures"}
    assert {t for b in batches for t in b.tables} == {"I", "II", "III", "IV", "V"}
    plans = merge_plan(batches)
    assert [p.case for p in plans] == ["planar", "conical", "mes", "2dof"]  # each case once, every step merged
    conical = plans[1]
    assert conical.sweep and conical.control is not None and conical.control.tune and conical.track == ["triangle"]
    assert set(conical.tables) == {"I", "II", "III", "IV"} and 6 in conical.figures
    assert (Path(__file__).parents[1] / "experiments" / "table_iv.yaml").resolve() == next(
        p for p in packaged_batches() if p.stem == "table_iv"
    )


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"cases": ["conical", "hexapod"]}, "cases.1"),
        ({"track": {"conical": ["spiral"]}}, "track.conical"),
        ({"control": None}, "control"),  # tables III / IV need a control step
        ({"figures": [99]}, "figures.0"),
        ({"figures": [6]}, "sweep"),  # Fig. 6 is the sweep
        ({"track": {"conical": ["circle"]}}, "track.conical"),  # a drawing needs two axes
    ],
)
def test_bad_batch_file_names_the_file_and_field(tmp_path: Path, change: dict, field: str) -> None:  # type: ignore[type-arg]
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump({**TINY, **change}))
    res = CliRunner().invoke(app, ["reproduce", str(p), "--out", str(tmp_path / "out")])
    assert res.exit_code == 2
    assert "bad.yaml" in _flat(res.output) and field in _flat(res.output)
    assert not (tmp_path / "out").exists()
    with pytest.raises(ConfigError, match="no such batch file"):
        load_batches([tmp_path / "missing.yaml"])


def test_directory_of_batches_and_refused_outputs(tmp_path: Path) -> None:
    (tmp_path / "a.yaml").write_text(yaml.safe_dump(TINY))
    (tmp_path / "b.yaml").write_text("name: [unclosed\n")
    (tmp_path / "paper_values.yaml").write_text("table_I: {}\n")  # experiments/ also holds the paper's tables
    res = CliRunner().invoke(app, ["reproduce", str(tmp_path), "--out", str(tmp_path / "out")])
    assert res.exit_code == 2 and "b.yaml" in _flat(res.output) and "notvalidYAML" in _flat(res.output)
    (tmp_path / "b.yaml").unlink()
    (tmp_path / "out").write_text("a file")
    res = CliRunner().invoke(app, ["reproduce", str(tmp_path), "--out", str(tmp_path / "out")])
    assert res.exit_code == 2 and "isafile" in _flat(res.output)
    done = tmp_path / "done"
    (done / "runs").mkdir(parents=True)
    (done / "runs" / "identify-conical.h5").write_bytes(b"")
    res = CliRunner().invoke(app, ["reproduce", str(tmp_path), "--out", str(done)])
    assert res.exit_code == 2 and "alreadyholdsareproduction" in _flat(res.output)


def test_a_case_outside_the_batches_is_refused_before_anything_runs(tmp_path: Path) -> None:
    res = CliRunner().invoke(app, ["reproduce", "table_iv", "--case", "2dof", "--out", str(tmp_path / "out")])
    assert res.exit_code == 2 and "--case 2dof: not a case of these batches; allowed: planar, conical, mes" in " ".join(
        res.output.split()
    )
    assert not (tmp_path / "out").exists()


def test_merging_takes_the_larger_settings() -> None:
    a = BatchFile.model_validate({**TINY, "control": {"tune": False, "tune_trials": 5}, "track": {}})
    b = BatchFile.model_validate(
        {**TINY, "tables": ["V"], "control": {"tune": True, "tune_trials": 3, "tune_ensemble": 4}, "quick": {}}
    )
    (p,) = merge_plan([a, b])
    # the tuning size comes from the batch that tunes (a tune: false batch's defaults do not count)
    assert p.control is not None and (p.control.tune, p.control.tune_trials, p.control.tune_ensemble) == (True, 3, 4)
    assert p.quick.identify_trials == 48 and p.quick.tune_trials == 24  # field by field, the larger
    assert p.tables == ["I", "II", "III", "IV", "V"] and p.track == ["triangle"]


def _row(axis: str, f: float, ctl: str, e_rms: float, c: float = float("nan")) -> ControlRow:
    return ControlRow(axis, "2dof_" + axis, f, ctl, 2 * e_rms, e_rms, c_m=c, c_rms=c / 2)


def test_checks_flag_a_controller_worse_than_open_loop_and_missing_cells() -> None:
    case = load_case(case="2dof")
    plan = merge_plan([BatchFile.model_validate({**TINY, "cases": ["2dof"], "track": {}, "tables": ["V"]})])[0]
    o = CaseOutcome(plan, case)
    for f in (0.1, 0.5, 1.0):  # 2.0 Hz left out: a missing cell
        for axis in "xy":
            o.control_rows += [_row(axis, f, "open loop", 10.0, 40e-6), _row(axis, f, "eerlsmc:retuned", 1.0, 10e-6)]
    o.control_rows[-1] = _row("y", 1.0, "eerlsmc:retuned", 12.0, 30e-6)  # worse than open loop, coupling not halved
    failed = {c.what for c in checks(Reproduction([o], [], Path("."), None, True, None)) if not c.ok}
    assert "2dof y 1 Hz: EERLSMC better than open loop" in failed
    assert "2dof y 1 Hz: cross-coupling reduced by more than half" in failed
    assert {"2dof x 2 Hz: tracking cells present", "2dof y 2 Hz: tracking cells present"} <= failed
    assert "2dof: identified-model e_rms below 10%" in failed  # nothing was identified: NaN is not below 10
    assert not any("0.1 Hz" in w or "0.5 Hz" in w for w in failed)


@pytest.mark.slow
def test_reproduce_end_to_end_writes_report_runs_and_figures(tmp_path: Path) -> None:
    batch = tmp_path / "tiny.yaml"
    batch.write_text(yaml.safe_dump(TINY))
    out = tmp_path / "report"
    res = CliRunner().invoke(app, ["reproduce", str(batch), "--quick", "--out", str(out)])
    assert res.exit_code == 0, res.output  # conical: every check of the paper holds even with few trials
    text = (out / "report.md").read_text()
    for heading in ("## Checks", "## Table I:", "## Table II:", "## Table III:", "## Table IV:", "## Figures"):
        assert heading in text
    assert "Plant profile: twin" in text and "simulated* rig, not the authors' hardware" in text
    assert "| conical | 1 | 9.08 |" in text  # the paper's Table II e_m at 1 Hz, in its own column
    table_i = {
        r.split("|")[1].strip(): r.split("|")
        for r in text.split("## Table I:")[1].split("##")[0].splitlines()
        if r.startswith("| ")
    }
    assert table_i["eta0"][2:4] == [" 0.041 ", " 0.041 "]  # paper and the simulation's true value (twin)
    with_ci = [r for r in table_i.values() if r[5].strip().startswith("[")]
    open_ = [r for r in table_i.values() if r[5].strip() == "not determined"]
    assert len(with_ci) >= 5 and len(with_ci) + len(open_) >= 13  # every free parameter: an interval, or open
    for r in with_ci:  # each CI is its own row's parameter: it holds the identified value
        lo, hi = (float(v) for v in r[5].strip(" []").split(","))
        assert lo <= float(r[4]) <= hi, r
    assert any(k.startswith("tau, unit 1 by tau") for k in table_i)
    assert abs(float(table_i["p"][4]) / 325.64 - 1) < 0.1  # 24 trials: p within 10 % (it trades with the units)
    assert "tuned on the identified model" in text and "no trial beat Table III" in text  # 2 trials: kept
    runs = [
        out / line.removeprefix("- ") for line in text.split("## Runs (HDF5)")[1].split("\n") if line.startswith("- ")
    ]
    assert {p.name for p in runs} == {"identify-conical.h5", "control-conical.h5", "track-conical-triangle.h5"}
    assert all(p.is_file() for p in runs)
    figs = sorted(p.name for p in (out / "figures").iterdir())
    assert any(n.startswith("fig8-") for n in figs) and any(n.startswith("fig10-") for n in figs)
    assert any(n.startswith("fig12-conical-triangle") for n in figs)
    table_iv = text.split("## Table IV:")[1].split("##")[0]
    rows = [r.split("|") for r in table_iv.splitlines() if r.startswith("| conical |")]
    assert len(rows) == 4 * 3  # open loop, Table III and tuned gains at each Table IV frequency
    assert all(math.isfinite(float(r[7])) for r in rows)  # e_rms of every cell
    assert "FAIL" not in res.output and "checks: " in res.output


@pytest.mark.slow
def test_interrupted_reproduce_keeps_what_ran_and_says_so(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import dea_cli.workflows.control as C
    from dea_cli.io.runfile import read_run

    def ctrl_c(*_a: object, **_k: object) -> None:  # Ctrl-C once the open loop is recorded, in the closed loop
        raise KeyboardInterrupt

    monkeypatch.setattr(C, "run_closed_loop", ctrl_c)
    monkeypatch.chdir(tmp_path)
    earlier = tmp_path / "reports" / dt.date.today().isoformat()
    earlier.mkdir(parents=True)
    (earlier / "report.md").write_text("an earlier reproduction")
    batch = tmp_path / "tiny.yaml"
    batch.write_text(yaml.safe_dump({**TINY, "cases": ["conical", "mes"], "control": {"tune": False}, "track": {}}))
    res = CliRunner().invoke(app, ["reproduce", str(batch), "--quick"])  # default --out: never overwritten
    assert res.exit_code == 130
    assert "cut short" in res.output
    assert (earlier / "report.md").read_text() == "an earlier reproduction"
    out = earlier.with_name(earlier.name + "-2")
    text = (out / "report.md").read_text()
    assert "Cut short" in text and "never started: mes" in text and "## Table II:" in text
    assert "runs/control-conical.h5" in text  # the run cut short is listed, and kept as aborted
    run = read_run(out / "runs" / "control-conical.h5")
    assert run.attrs["status"] == "aborted" and any(s.attrs.get("kind") == "open_loop" for s in run.segments)


def test_a_variant_refused_before_arming_is_left_out_with_its_reason() -> None:
    """A tuned set on which a variant beyond the paper settles at no observer bandwidth: the variant is not run,
    the report says why, and the paper's law still runs (the reproduction does not stop)."""
    from dea_cli.report.reproduce import _buildable
    from dea_cli.report.tables import tracking

    case = load_case(case="planar", overrides=["plant.profile=paper", "control.retuned.x.omega=0.0002"])
    plan = merge_plan([BatchFile.model_validate({**TINY, "cases": ["planar"], "track": {}})])[0]
    o, said = CaseOutcome(plan, case), []
    assert _buildable(o, case, "pid", said.append)
    assert not _buildable(o, case, "eerlsmc_adaptive", said.append)
    assert list(o.not_run) == ["eerlsmc_adaptive"] and "no stable observer bandwidth" in o.not_run["eerlsmc_adaptive"]
    assert said == [f"planar: eerlsmc_adaptive not run: {o.not_run['eerlsmc_adaptive']}"]
    o.control_rows = [_row("x", 0.1, "open loop", 10.0, 0.0)]
    assert tracking(o)[-1] == f"- eerlsmc_adaptive not run: {o.not_run['eerlsmc_adaptive']}"
