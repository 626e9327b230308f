"""The critical triangle slope (`dea analyze-slope`, `dea.analyze_slope`): the bisection on a known threshold, the
limits on arrays, the run that e_rms comes from (the one `dea track` makes), a limit set by voltage saturation and
one by the amplifier's slew, the command end to end, a bad value refused before anything is written, and the report
of `dea reproduce`."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from cli_output import flat, stderr_of
from fastcases import TRIANGLE_QUICK, set_options
from typer.testing import CliRunner

import dea_cli as dea
from dea_cli.cli import app
from dea_cli.control.controllers.sliding import reaching_time_bound
from dea_cli.control.slope import (
    NO_LIMIT,
    SHARE_FLOOR,
    SlopeLimits,
    bisect_slope,
    corner_reaching_time,
    ramp_slew,
    reaching_times,
    slew_fraction,
)
from dea_cli.errors import DeaError
from dea_cli.io.paper import paper_values
from dea_cli.io.runfile import read_run
from dea_cli.report.batch import load_batches, merge_plan, packaged_batches
from dea_cli.report.markdown import _critical_slopes
from dea_cli.report.reproduce import CaseOutcome, Reproduction
from dea_cli.workflows.controllers import make_controller
from dea_cli.workflows.slope import STEPS

runner = CliRunner()


def _case(name: str, *overrides: str) -> dea.CaseConfig:
    return dea.load_case(case=name, overrides=[*TRIANGLE_QUICK, *overrides])


def test_bisection_brackets_the_threshold_of_a_monotone_error() -> None:
    """e(s) = s^2 crosses 4 at s = 2: the critical slope is tried and within, the next beyond, the bracket as
    narrow as the steps make it, every slope tried once and in order."""
    b = bisect_slope(lambda s: s * s, 4.0, 0.1, 100.0, 12)
    assert b.critical <= 2.0 < b.beyond and b.critical**2 <= 4.0
    assert b.bracket == pytest.approx(1000.0 ** (2.0**-12), rel=1e-9)
    assert [s for s, _ in b.tried][:2] == [0.1, 100.0] and len(b.tried) == 14
    assert all(e == s * s for s, e in b.tried) and (b.critical, 4.0) not in b.tried
    assert bisect_slope(lambda s: 50.0, 4.0, 0.1, 100.0, 5).tried == ((0.1, 50.0),)  # beyond even at the lowest
    low = bisect_slope(lambda s: 50.0, 4.0, 0.1, 100.0, 5)
    assert math.isnan(low.critical) and low.beyond == 0.1 and math.isnan(low.bracket)
    high = bisect_slope(lambda s: 1.0, 4.0, 0.1, 100.0, 5)
    assert high.critical == 100.0 and math.isnan(high.beyond) and len(high.tried) == 2
    cut = bisect_slope(lambda s: s if s < 3 else math.nan, 50.0, 0.1, 100.0, 10)  # a run cut short: beyond
    assert 2.9 < cut.critical < 3.0 <= cut.beyond
    with pytest.raises(ValueError, match="0 < low < high"):
        bisect_slope(lambda s: s, 1.0, 1.0, 0.5, 3)


def test_the_limits_on_arrays_and_the_largest_share_names_the_limit() -> None:
    u = np.array([0.0, 0.5, 1.0, 1.2, 1.2, 0.7])  # three of five steps at a slew limit of 0.5 kV per sample
    assert slew_fraction(u, 0.5) == pytest.approx(3 / 5)
    Ts, a_r = 1e-3, np.zeros(9)
    a_r[4] = 7.0  # a corner: the sample at it and its two differences are left out
    u2 = np.array([0, 1, 4, 9, 100, 16, 25, 36, 49.0])  # U = 0 1 2 3 (10) 4 5 6 7 kV
    assert ramp_slew(u2, a_r, Ts, 20.0) == pytest.approx(1e3)
    assert ramp_slew(u2, a_r, Ts, 2.0) == pytest.approx(1e3)  # clamped to the limit as a controller clamps U^2

    v_r = np.array([1, 1, 1, 0, -1, -1, -1, -1, 1, 1.0])  # corners at samples 4 (one at 0 first) and 8
    delta = np.array([0, 0, 0, 0, 5, 3, 0.5, 0, 9, 9])
    assert reaching_times(delta, v_r, 1.0, 0.1) == pytest.approx([0.2, 0.2])  # the last ramp never reached: whole

    def limits(clamped: float = 0.0, slew: float = 0.0, demanded: float = 10.0, t_r: float = 0.0) -> SlopeLimits:
        return SlopeLimits(1e-3, clamped, slew, demanded, 500.0, 2 * t_r, t_r, 1.0)  # eq. (27) bounds what ran

    assert limits(clamped=0.3, slew=0.1, t_r=0.2).limited_by == "voltage saturation"
    assert limits(slew=0.2, t_r=0.1).limited_by == "amplifier slew"
    assert limits(demanded=600.0).limited_by == NO_LIMIT  # judged on what the loop ran, not on the demand
    assert limits(clamped=0.01, t_r=0.2).limited_by == "reaching time"
    below = SHARE_FLOOR * 0.9
    assert limits(clamped=below, slew=below, t_r=below).limited_by == NO_LIMIT


def test_the_reaching_time_after_a_corner_is_eq_27() -> None:
    """delta jumps by 2 xi slope at a corner; in the delta_rate form eq. (27) takes K2 as it is, in the printed
    form (delta' = xi / m U_R) K2 xi / m."""
    slope = 3e-3
    for name in ("planar", "conical"):  # delta_rate and printed forms
        case = dea.load_case(case=name)
        ctl = make_controller(case, 0, "eerlsmc")
        e, m = case.control.gain_set("x"), case.axes[0].model.m  # type: ignore[union-attr]
        k2 = e.K2 if e.form == "delta_rate" else e.K2 * e.xi / m
        want = reaching_time_bound(2 * e.xi * slope, k2, e.alpha, e.beta, e.gamma)
        assert corner_reaching_time(ctl, slope) == pytest.approx(want, rel=1e-12)  # type: ignore[arg-type]
    assert math.isnan(corner_reaching_time(make_controller(case, 0, "smc"), slope))  # type: ignore[arg-type]


def test_e_rms_is_the_one_dea_track_measures_and_the_result_is_in_memory() -> None:
    """Each slope runs the compiled loop on a fresh rig: e_rms at a slope tried equals `dea track --traj triangle`
    at that slope and those ranges (the loop through the hardware-abstraction layer), to the last bit."""
    case = _case("conical")
    r = dea.analyze_slope(case, ranges_m="model", steps=2)
    (a,) = r.axes
    assert r.path is None and r.bound_pct == paper_values()["text_figures"]["triangle_tracking_bound_pct"]["e_rms"]
    assert a.axis == "x" and a.key == "conical" and len(a.bisection.tried) == 4
    slope, e_rms = a.bisection.tried[2]
    at = dea.load_case(case="conical", overrides=[*TRIANGLE_QUICK, f"control.triangle_slope_m_per_s={slope!r}"])
    ranges = [r.ranges_m["x"]]
    tracked = dea.run_track(at, "triangle", ranges_m=ranges)
    assert tracked.errors[0][2] == e_rms
    assert r.run.attrs["kind"] == "slope" and r.run.groups["slope/x"].data["e_rms_pct"][2] == e_rms


def test_a_limit_set_by_voltage_saturation() -> None:
    """The DEA-MES model: the triangle's ramps soon ask for more than the voltage limit (or a pull): the clamped
    share grows past the others where the bound breaks."""
    (a,) = dea.analyze_slope(_case("mes"), ranges_m="model", steps=4).axes
    assert 10e-3 < a.critical_m_per_s < 60e-3 and a.beyond is not None
    assert a.limited_by == "voltage saturation"
    assert a.beyond.clamped_fraction > max(a.beyond.slew_fraction, a.beyond.reaching_share, SHARE_FLOOR)
    assert a.beyond.clamped_fraction > a.limits.clamped_fraction


def test_a_limit_set_by_the_amplifiers_slew() -> None:
    """A 50 kV/s amplifier on the conical DEA: the loop breaks into a limit cycle at the slew limit between two
    slopes (abruptly: at the critical slope the amplifier is hardly at its limit), far below the 500 kV/s one's."""
    slow = dea.analyze_slope(_case("conical", "plant.amplifier.slew_rate_kv_per_s=50"), ranges_m="model", steps=4)
    fast = dea.analyze_slope(_case("conical"), ranges_m="model", steps=4)
    (a,), (b,) = slow.axes, fast.axes
    assert a.limited_by == "amplifier slew" and a.beyond is not None
    assert a.beyond.slew_fraction > 0.2 > a.limits.slew_fraction
    assert a.limits.slew_limit_kv_per_s == 50.0 and a.critical_m_per_s < b.critical_m_per_s / 3
    assert b.limited_by != "amplifier slew"


def test_two_axes_each_bisected() -> None:
    r = dea.analyze_slope(_case("2dof"), ranges_m="model", steps=2)
    assert [a.axis for a in r.axes] == ["x", "y"] and [a.key for a in r.axes] == ["2dof_x", "2dof_y"]
    assert all(math.isfinite(a.critical_m_per_s) for a in r.axes)
    assert {s.name for s in r.run.segments} == {"000_critical_x", "001_critical_y"}


def test_bad_inputs_are_refused_before_anything_runs() -> None:
    case = _case("conical")
    for kw, what in (
        ({"bound_pct": -1.0}, "--bound -1"),
        ({"bound_pct": math.nan}, "--bound nan"),
        ({"slopes_mm_per_s": (5.0, 1.0)}, "--slopes 5 1"),
        ({"steps": 41}, "--steps 41"),
        ({"controller": "pid"}, "--controller pid"),
    ):
        with pytest.raises(DeaError, match=what):
            dea.analyze_slope(case, **kw)  # type: ignore[arg-type]
    with pytest.raises(DeaError, match="simulated rig"):
        dea.analyze_slope(case, backend="udp")


@pytest.mark.slow
def test_the_command_end_to_end(tmp_path: Path) -> None:
    """`dea analyze-slope`: exit 0, the tables, the run file (the open-loop records, per axis the slopes tried
    and the run at the critical slope), both figures; `dea show` prints the tables again from the file."""
    out = tmp_path / "s.h5"
    res = runner.invoke(
        app, ["analyze-slope", "--case", "conical", *set_options(TRIANGLE_QUICK), "--steps", "3", "--out", str(out)]
    )
    assert res.exit_code == 0, res.output
    text = flat(res.output)
    for head in ("thecriticaltriangleslope", "critical", "beyond", "limited", "e_rmsateachslopetried", "runfile:"):
        assert head in text, head
    run = read_run(out)
    assert run.attrs["kind"] == "slope" and run.attrs["status"] == "complete" and run.attrs["bound_pct"] == 3.81
    kinds = [s.attrs["kind"] for s in run.segments]
    assert kinds == ["open_loop", "critical_slope"]  # the 0.1 Hz range measured first, as `dea track` does
    g = run.groups["slope/x"]
    assert len(g.data["slope_m_per_s"]) == 5 and g.attrs["critical_m_per_s"] in g.data["slope_m_per_s"]
    crit = run.segment("critical_x")
    assert crit.attrs["slope_m_per_s"] == g.attrs["critical_m_per_s"] and crit["x"].shape == crit["x_r"].shape
    for label in ("slope", "critical"):
        assert (tmp_path / f"s_{label}.png").stat().st_size > 10_000
    shown = flat(runner.invoke(app, ["show", str(out)]).output)
    assert "thecriticaltriangleslope" in shown and f"{1e3 * g.attrs['critical_m_per_s']:.3f}" in shown


@pytest.mark.parametrize(
    ("args", "what"),
    [
        (["--bound", "-1"], "--bound -1: the e_rms bound must be a positive number of percent"),
        (["--slopes", "3", "0.5"], "--slopes 3 0.5: need 0 < lowest < highest slope"),
    ],
)
def test_a_bad_value_is_one_error_and_writes_nothing(tmp_path: Path, args: list[str], what: str) -> None:
    out = tmp_path / "runs"
    res = runner.invoke(app, ["analyze-slope", "--case", "conical", *args, "--out", str(out)])
    assert res.exit_code == 2, res.output
    err = stderr_of(res)
    assert err.count("error:") == 1 and flat(what) in flat(err) and "Traceback" not in res.output
    assert not out.exists()


def test_the_reproduction_reports_the_critical_slope_beside_the_papers() -> None:
    """Table IV's batch asks for it (planar, conical, DEA-MES); the report's row: the paper's restricted slope read
    from the packaged paper values beside the computed critical slope, and e_rms at every slope tried."""
    plans = {p.case: p for p in merge_plan(load_batches(packaged_batches()))}
    assert [c for c, p in plans.items() if p.slope] == ["planar", "conical", "mes"]
    assert plans["conical"].quick.slope_steps < STEPS
    o = CaseOutcome(plans["conical"], _case("conical"))
    o.slope = dea.analyze_slope(o.config, ranges_m="model", steps=2)
    rep = Reproduction([o], [], Path("."), None, True, None)
    text = "\n".join(_critical_slopes(rep))
    row = next(line for line in text.splitlines() if line.startswith("| conical |"))
    cells = [c.strip() for c in row.split("|")[1:-1]]
    assert cells[2] == f"{paper_values()['text_figures']['triangle_max_slope_mm_per_s']['conical']:g}"
    assert float(cells[3]) == pytest.approx(1e3 * o.slope.axes[0].critical_m_per_s, rel=1e-3)
    assert cells[-1] == o.slope.axes[0].limited_by
    assert "reference values" in text and "conical conical, e_rms (%) at each slope tried (mm/s): 0.1: " in text


def test_the_tables_fit_80_columns_and_the_figures_are_readable() -> None:
    """Every cell of the tables on one line within 80 columns; the figures within 1800 px, an aspect of at most 3,
    no text under 8 pt, the figure number said once."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.text import Text
    from rich.console import Console

    from dea_cli.cli.tables import slope_table, slopes_tried_table

    r = dea.analyze_slope(_case("2dof"), ranges_m="model", steps=2)
    for grid in (slope_table(r.run), slopes_tried_table(r.run)):
        console = Console(width=80, record=True)
        console.print(grid)
        lines = console.export_text().splitlines()
        assert max(len(line) for line in lines) <= 80
        for row in grid.rows:
            assert all(any(cell in line for line in lines) for cell in row), row
    figures = r.plot()
    assert [f.get_label() for f in figures] == ["slope", "critical"]
    for fig in figures:
        w, h = fig.get_size_inches() * 110
        assert w <= 1800 and h <= 1800 and max(w, h) / min(w, h) <= 3.0
        small = [t.get_text() for t in fig.findobj(Text) if t.get_visible() and t.get_text() and t.get_fontsize() < 8]
        assert not small, small
        assert fig._suptitle is not None and fig._suptitle.get_text().count("(Fig. 12A") == 1  # type: ignore[attr-defined]
