"""The `paper` plant profile: its packaged magnitudes, the rig it builds, the calibration targets the
report and the calibration script share, and the open-loop normalization of Tables IV / V."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from dea_cli.backends.sim import plant_arrays
from dea_cli.cli import app
from dea_cli.config import CASES, load_case
from dea_cli.report.batch import BatchFile, merge_plan
from dea_cli.report.calibration import (
    CLOSED_LOOP,
    IDENTIFIED,
    OPEN_LOOP,
    CalibrationCell,
    calibration_cells,
    calibration_checks,
    closed_loop_cells,
    identified_cells,
    open_loop_cells,
    resonance_check,
)
from dea_cli.report.markdown import checks
from dea_cli.report.reproduce import CaseOutcome, Reproduction
from dea_cli.workflows.control import ControlRow, run_control
from dea_cli.workflows.references import after_first_cycle

CONFIGS = Path(__file__).parents[1] / "dea_cli" / "configs"


@pytest.mark.parametrize("name", CASES)
def test_every_packaged_case_has_a_calibrated_paper_profile(name: str) -> None:
    text = (CONFIGS / f"{name}.yaml").read_text()
    assert "# paper profile: begin (written by bench/calibrate_paper.py" in text  # how the magnitudes were obtained
    case = load_case(case=name, overrides=["plant.profile=paper"])
    for a in case.axes:
        e = case.plant.paper[a.name]
        assert e.hysteresis and e.drift and e.extra_units and e.second_mode and e.sensor_lag_s > 0
    plant = plant_arrays(case)
    twin = plant_arrays(load_case(case=name))
    assert plant.n_units > twin.n_units and np.all(plant.scal[:, 11] > 0)  # BW_K: the hysteresis is switched on
    np.testing.assert_array_equal(twin.scal[:, 11:], 0.0)  # twin stays eq. (4) exactly


def test_profile_paper_runs_from_the_cli_and_is_recorded(tmp_path: Path) -> None:
    res = CliRunner().invoke(
        app, ["sinusoid", "--case", "conical", "--freq", "2", "--profile", "paper", "--no-plot", "--out", str(tmp_path)]
    )
    assert res.exit_code == 0, res.output
    (path,) = tmp_path.glob("*.h5")
    with h5py.File(path) as f:
        assert "profile: paper" in f.attrs["config_yaml"]
        x = f["segments"][next(iter(f["segments"]))]["x"][:]
    twin = tmp_path / "twin"
    res = CliRunner().invoke(app, ["sinusoid", "--case", "conical", "--freq", "2", "--no-plot", "--out", str(twin)])
    assert res.exit_code == 0, res.output
    (tpath,) = twin.glob("*.h5")
    with h5py.File(tpath) as f:
        xt = f["segments"][next(iter(f["segments"]))]["x"][:]
    assert np.max(np.abs(x - xt)) > 0.05 * np.ptp(xt)  # the effects are not negligible


def _cells(ratios: list[float], kind: str = IDENTIFIED) -> list[CalibrationCell]:
    return [CalibrationCell("planar", kind, float(i), r, 1.0) for i, r in enumerate(ratios)]


def test_calibration_targets_count_cells_in_their_bands() -> None:
    ok = _cells([1.0] * 16 + [0.6, 1.9, 0.55, 1.45]) + _cells([0.8, 1.25, 1.0], OPEN_LOOP)
    res = {c.what: c for c in calibration_checks(ok, [2.9, 6.3])}
    assert all(c.ok for c in res.values()), res
    bad = _cells([1.0] * 15 + [0.6, 1.9, 0.55, 1.45, 2.1]) + _cells([0.79, 1.0], OPEN_LOOP)
    out = calibration_checks(bad, [6.4])
    assert [c.ok for c in out] == [False, False, False, False]
    assert "15 of 20" in out[0].detail and "2.10x" in out[1].detail and "0.79" in out[2].detail


def test_the_papers_law_must_hold_16_of_20_cells_and_never_lose_track() -> None:
    ok = _cells([1.0] * 16 + [0.4, 2.5, 2.9, 0.3], CLOSED_LOOP)
    res = calibration_checks(ok, None)
    assert [c.ok for c in res] == [True, True], res
    assert "16 of 20" in res[0].detail and "0 of 20 above" in res[1].detail
    bad = calibration_checks(_cells([1.0] * 15 + [0.4, 2.5, 2.9, 0.3, 3.2], CLOSED_LOOP), None)
    assert [c.ok for c in bad] == [False, False]
    assert "15 of 20" in bad[0].detail and "planar 19 Hz at 3.20x" in bad[1].detail
    assert not calibration_checks(_cells([float("nan")], CLOSED_LOOP), None)[1].ok  # a NaN cell has lost track


def test_closed_loop_cells_are_the_result_controllers_rows_against_the_eerlsmc_column() -> None:
    rows = [
        ControlRow("x", "conical", 1.0, "open loop", 20.0, 16.9),
        ControlRow("x", "conical", 1.0, "eerlsmc:table_iii", 3.0, 2.88),
        ControlRow("x", "conical", 1.0, "eerlsmc:retuned", 1.0, 0.72),
        ControlRow("x", "conical", 1.0, "eerlsmc_adaptive", 1.0, 0.1),
    ]
    cells = {c.kind: c for c in calibration_cells(None, rows)}
    assert set(cells) == {OPEN_LOOP, CLOSED_LOOP}
    assert cells[CLOSED_LOOP].e_rms == 0.72 and cells[CLOSED_LOOP].ratio == pytest.approx(0.5)  # retuned ran
    assert cells[OPEN_LOOP].ratio == pytest.approx(1.0)
    (only_iii,) = [c for c in calibration_cells(None, rows[:2]) if c.kind == CLOSED_LOOP]
    assert only_iii.e_rms == 2.88 and only_iii.paper_e_rms == closed_loop_cells("conical", {1.0: 1.0})[0].paper_e_rms


def test_resonances_must_be_near_both_of_fig_6b() -> None:
    assert resonance_check([3.3, 5.2]).ok  # within 15 % of 3 and 6 Hz
    assert not resonance_check([3.6, 6.0]).ok and not resonance_check([]).ok


def test_cells_pair_with_the_papers_values() -> None:
    (c,) = identified_cells("conical", {10.0: 7.6, 2.0: 1.0})  # 2 Hz is no Table II column
    assert c.paper_e_rms == 7.6 and c.ratio == 1.0 and c.in_band
    cells = open_loop_cells("2dof_y", {0.1: 0.0, 2.0: 1.0})
    assert [x.frequency_hz for x in cells] == [0.1, 2.0] and not cells[0].in_band


def _reproduction(profile: str, quick: bool) -> Reproduction:
    case = load_case(case="2dof", overrides=[f"plant.profile={profile}"])
    plan = merge_plan(
        [
            BatchFile.model_validate(
                {"name": "t", "title": "t", "tables": ["V"], "cases": ["2dof"], "control": {"tune": False}}
            )
        ]
    )[0]
    o = CaseOutcome(plan, case)
    o.control_rows = [ControlRow(a, f"2dof_{a}", f, "open loop", 1.0, 1.0) for a in "xy" for f in (0.1, 0.5, 1, 2)]
    return Reproduction([o], [], Path("."), profile, quick, None)


def test_a_full_run_on_profile_paper_gates_on_the_calibration_targets() -> None:
    name = "open-loop e_rms within 0.8-1.25x of Tables IV/V in every cell"
    gated = {c.what: c for c in checks(_reproduction("paper", quick=False))}
    assert not gated[name].ok and "0 of 8" in gated[name].detail  # 1 % against the paper's 8-25 %
    assert name not in {c.what for c in checks(_reproduction("paper", quick=True))}
    assert name not in {c.what for c in checks(_reproduction("twin", quick=False))}


def test_open_loop_is_normalized_by_the_01_hz_range_after_its_first_cycle() -> None:
    case = load_case(case="mes")
    res = run_control(case, controllers=[], frequencies=[1.0])
    (row,) = res.rows
    seg = {s.attrs["frequency_hz"]: s for s in res.run.of_kind("open_loop", "x")}
    s01, s1 = seg[0.1], seg[1.0]
    x01 = s01["x"][after_first_cycle(s01.n, 0.1, case.rig.Ts), 0]
    assert x01.min() > 0.5e-3  # DEA-MES never returns near rest after its first cycle: the slip mattered here
    keep = after_first_cycle(s1.n, 1.0, case.rig.Ts)
    x, u = s1["x"][keep, 0], s1["u"][keep, 0]
    xn, un = (x - x01.min()) / np.ptp(x01), (u - u.min()) / np.ptp(u)
    assert row.e_rms == pytest.approx(100 * np.sqrt(np.mean((xn - un) ** 2)), rel=1e-12)
