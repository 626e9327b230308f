"""The electromechanical instability (pull-in) of eq. (4): the fold of the static branch against analytic cases and
a dense scan, the terms beyond eq. (4), the model's own response at and past it, the refusal before arming, and
`dea show`."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from fastcases import SINUSOID_1S, STUDY_FAST, set_options
from typer.testing import CliRunner

from dea_cli.cli import app
from dea_cli.config import load_case
from dea_cli.config.case import packaged_case_path
from dea_cli.errors import ConfigError, DeaError
from dea_cli.io.runfile import read_run
from dea_cli.model import ModelParameters, PullIn, pull_in, simulate, static_equilibrium
from dea_cli.workflows.pull_in import check_pull_in, pull_in_margins

BELOW = "axes.0.model.a=2210"  # the conical DEA with this a: pull-in at 4.40 kV, below its 5 kV limit
WITHIN = "axes.0.model.a=1090"  # pull-in at 5.25 kV: 5% above the limit, inside the 10% asked for


def _model(
    p: float = 100.0, q: float = 0.0, a: float = 2.0, b: float = 0.0, c: float = 0.01, **kw: Any
) -> ModelParameters:
    """Eq. (4) without rheological units (m = 10 g, no damping), with the terms beyond it given."""
    return replace(ModelParameters(0.01, 0.0, p, q, a, b, c), **kw)


def _first_maximum(mp: ModelParameters, y: np.ndarray) -> tuple[float, float]:
    """(U_pull, x) by brute force: the first local maximum of s / g on a dense grid (hysteresis from rest)."""
    kh, yld = mp.hysteresis or (0.0, 1.0)
    s = mp.p * y + mp.q * y**2 + mp.cubic * y**3 + kh * yld * (1 - np.exp(-y / yld))
    r = s / (mp.a * y**2 + mp.b * y + mp.c)
    j = int(np.flatnonzero(np.diff(r) <= 0)[0])
    return math.sqrt(r[j]), float(y[j])


def test_the_fold_of_eq4_without_q_and_b_is_analytic() -> None:
    """q = b = 0: U^2 = p x / (a x^2 + c) folds at x = sqrt(c / a), U_pull^2 = p / (2 sqrt(a c)); the margin is
    (U_pull - U_lim) / U_lim."""
    p, a, c = 100.0, 2.0, 0.01
    r = pull_in(_model(p=p, a=a, c=c), 10.0)
    assert isinstance(r, PullIn) and r.exists
    assert r.voltage_kv == pytest.approx(math.sqrt(p / (2 * math.sqrt(a * c))), rel=1e-12)
    assert r.displacement_m == pytest.approx(math.sqrt(c / a), rel=1e-9)
    assert r.margin == pytest.approx((r.voltage_kv - 10.0) / 10.0, rel=1e-12)
    assert math.isnan(pull_in(_model()).margin)  # no limit given: no margin


def test_a_mirrored_actuator_folds_at_the_same_voltage_on_the_other_side() -> None:
    """(p, q, a, b, c) and (p, -q, -a, b, -c) are one actuator with x -> -x: the branch is followed where c pushes."""
    planar = load_case(case="planar").axes[0].model.parameters()
    mirrored = replace(planar, q=-planar.q, a=-planar.a, c=-planar.c)
    r, m = pull_in(planar, 5.0), pull_in(mirrored, 5.0)
    assert m.voltage_kv == pytest.approx(r.voltage_kv, rel=1e-12)
    assert m.displacement_m == pytest.approx(-r.displacement_m, rel=1e-9) and r.displacement_m > 0


def test_the_cubic_spring_raises_the_fold_and_removes_it_when_stiff_enough() -> None:
    """q = b = 0 with cubic k: the fold solves k a y^4 + (3 k c - p a) y^2 + p c = 0 (its smaller root); with
    3 k c > p a and (p a - 3 k c)^2 < 4 k a p c there is none (s outgrows g)."""
    p, a, c, k = 100.0, 2.0, 0.01, 1.0e3
    disc = (p * a - 3 * k * c) ** 2 - 4 * k * a * p * c
    y2 = ((p * a - 3 * k * c) - math.sqrt(disc)) / (2 * k * a)
    y = math.sqrt(y2)
    r = pull_in(_model(p=p, a=a, c=c, cubic=k))
    assert r.displacement_m == pytest.approx(y, rel=1e-9)
    assert r.voltage_kv == pytest.approx(math.sqrt((p * y + k * y**3) / (a * y2 + c)), rel=1e-12)
    assert r.voltage_kv > pull_in(_model(p=p, a=a, c=c)).voltage_kv
    assert not pull_in(_model(p=p, a=a, c=c, cubic=1e5)).exists


def test_a_softening_spring_folds_and_a_ceiling_is_a_pull_in_too() -> None:
    """a = b = 0, q < 0: s = p x + q x^2 peaks at x = p / (2 |q|), U_pull^2 = p^2 / (4 |q| c). q b > p a: s / g
    rises to q / a without a maximum: above sqrt(q / a) no equilibrium exists (x runs away)."""
    p, q, c = 100.0, -500.0, 0.01
    r = pull_in(_model(p=p, q=q, a=0.0, c=c))
    assert r.displacement_m == pytest.approx(p / (2 * abs(q)), rel=1e-9)
    assert r.voltage_kv == pytest.approx(math.sqrt(p**2 / (4 * abs(q) * c)), rel=1e-12)
    ceiling = pull_in(_model(p=1.0, q=10.0, a=1.0, b=1.0, c=1.0), 2.0)
    assert ceiling.voltage_kv == pytest.approx(math.sqrt(10.0), rel=1e-12) and ceiling.displacement_m == math.inf
    assert not pull_in(_model(a=0.0, b=0.0)).exists  # eq. (4) with a linear spring and a constant actuation


def test_the_fold_is_the_first_maximum_of_s_over_g_with_every_static_term() -> None:
    """Every static term at once (q, b, the cubic, the hysteresis on its curve from rest) against a dense scan of
    s / g; a second mode carries no static force, and a hysteresis of huge yield is a spring of its stiffness."""
    mp = _model(p=300.0, q=-400.0, a=900.0, b=0.5, c=0.03, cubic=2e4, hysteresis=(80.0, 2e-3))
    u, x = _first_maximum(mp, np.linspace(1e-7, 0.05, 2_000_001))
    r = pull_in(mp)
    assert r.voltage_kv == pytest.approx(u, rel=1e-9) and r.displacement_m == pytest.approx(x, abs=1e-7)
    assert pull_in(replace(mp, second_mode=(0.002, 50.0, 0.1))) == r
    spring = pull_in(_model(p=150.0))
    assert pull_in(_model(hysteresis=(50.0, 1e3))).voltage_kv == pytest.approx(spring.voltage_kv, rel=1e-5)


@pytest.mark.parametrize("name", ["planar", "mes", "2dof"])
def test_static_equilibrium_ends_where_the_fold_is(name: str) -> None:
    """eq. (4)'s closed-form static root exists just below the pull-in voltage, at the fold's x, and not above."""
    for a in load_case(case=name).axes:
        mp = a.model.parameters()
        r = pull_in(mp, a.voltage_limit_kv)
        assert static_equilibrium(mp, r.voltage_kv * (1 - 1e-10)) == pytest.approx(r.displacement_m, rel=1e-3)
        with pytest.raises(ValueError, match="electromechanical instability"):
            static_equilibrium(mp, r.voltage_kv * (1 + 1e-6))


def test_a_stiffening_spring_holds_a_static_equilibrium_past_p_equal_b_u2() -> None:
    """p = 1, q = 10, a = b = c = 1: at 1.41 kV the linear stiffness p - b U^2 is gone but q - a U^2 still holds a
    stable root (x = 0.566); the branch ends only at the ceiling, U^2 = q / a (3.16 kV)."""
    mp = _model(p=1.0, q=10.0, a=1.0, b=1.0, c=1.0)
    x = static_equilibrium(mp, 1.41)
    u2 = 1.41**2
    assert (mp.q - mp.a * u2) * x**2 + (mp.p - mp.b * u2) * x - mp.c * u2 == pytest.approx(0.0, abs=1e-12)
    assert u2 * (2 * mp.a * x + mp.b) - (mp.p + 2 * mp.q * x) < 0  # stable: the net force falls with x
    r = pull_in(mp, 5.0)
    assert r.voltage_kv == pytest.approx(np.sqrt(10.0))
    assert static_equilibrium(mp, r.voltage_kv * (1 - 1e-6)) > 0
    with pytest.raises(ValueError, match="electromechanical instability"):
        static_equilibrium(mp, r.voltage_kv * (1 + 1e-6))


def test_the_model_held_just_below_pull_in_settles_and_just_above_runs_away() -> None:
    """The model's own response (no rheological units, so it settles within seconds): a voltage ramped to 0.98
    U_pull and held settles below the fold's x; ramped to 1.02 U_pull it passes the fold and runs away."""
    case = load_case(case="conical", overrides=[BELOW])
    mp = replace(case.axes[0].model.parameters(), k=(), eta=(), eta0=20.0)
    r = pull_in(mp, 5.0)
    t = np.arange(0, 8.0, 1e-3)
    ramp = np.clip(t / 4.0, 0.0, 1.0)
    held = simulate(mp, 0.98 * r.voltage_kv * ramp, 1e-3).x
    assert abs(held[-1] - held[-500]) < 1e-9 and 0 < held[-1] < r.displacement_m
    with np.errstate(all="ignore"):
        past = simulate(mp, 1.02 * r.voltage_kv * ramp, 1e-3).x
    assert not np.all(np.abs(past) < 3 * r.displacement_m)


def test_an_undamped_step_runs_away_a_few_percent_below_the_static_pull_in() -> None:
    """Why a margin: a voltage step from rest overshoots. The planar DEA's Table I model, undamped and without its
    units (their stiffness under a fast step only helps), stays bounded after a step to 0.92 U_pull (past the
    fold's x, then back) and runs away after one to 0.95 (the energy balance puts it at 0.933): inside the default
    10%."""
    mp = replace(load_case(case="planar").axes[0].model.parameters(), k=(), eta=(), eta0=1e-4)
    r = pull_in(mp, 5.0)
    with np.errstate(all="ignore"):
        below, above = (simulate(mp, np.full(2000, f * r.voltage_kv), 1e-4).x for f in (0.92, 0.95))
    assert r.displacement_m < np.max(below) < 1.5 * r.displacement_m
    assert not np.all(np.abs(above) < 10 * r.displacement_m)


def test_the_packaged_cases_keep_their_margins_and_run() -> None:
    """The Table I models: planar 35.3 kV, DEA-MES 14.3, 2-DOF X 16.0 and Y 11.9 (conical: none), far above the
    5 / 4 kV limits (the numbers in docs/guide/stability.md); none is refused."""
    expected = {"planar": [35.34], "conical": [math.inf], "mes": [14.26], "2dof": [16.01, 11.87]}
    for name, volts in expected.items():
        case = load_case(case=name)
        rows = check_pull_in(case)
        assert [r.pull_in.voltage_kv for r in rows] == pytest.approx(volts, rel=1e-3), name
        assert not any(r.refused for r in rows)


def test_the_margin_asked_for_is_a_validated_field_of_the_axis() -> None:
    """axes[].pull_in_margin: 10% by default; 4% lets the model 5% above the limit run; negative is refused."""
    case = load_case(case="conical", overrides=[WITHIN])
    (row,) = pull_in_margins(case)
    assert row.required == 0.1 and row.refused and row.pull_in.margin == pytest.approx(0.05, abs=1e-3)
    with pytest.raises(DeaError, match=r"5\.0% above the 5 kV voltage limit"):
        check_pull_in(case)
    assert check_pull_in(case, allow=True) == [row]
    assert not check_pull_in(load_case(case="conical", overrides=[WITHIN, "axes.0.pull_in_margin=0.04"]))[0].refused
    with pytest.raises(ConfigError, match="pull_in_margin"):
        load_case(case="conical", overrides=["axes.0.pull_in_margin=-0.1"])
    peak = check_pull_in(case, peaks_kv=[4.0])[0]  # an open-loop record's peak: 31% below the pull-in
    assert peak.pull_in.limit_kv == 4.0 and peak.against == "peak of the records" and not peak.refused


@pytest.mark.parametrize(
    "command",
    [
        ["track", "--traj", "sine", "--model-range"],
        ["control", "--freq", "1"],
        ["sinusoid", "--freq", "1", *set_options(SINUSOID_1S)],
        ["identify", "--trials", "4"],
    ],
    ids=["track", "control", "sinusoid", "identify"],
)
def test_a_run_that_could_reach_pull_in_is_refused_before_anything_is_written(
    tmp_path: Path, command: list[str]
) -> None:
    """A model with its pull-in below the limit: every command that arms the rig exits 2 with one message naming
    the axis, the pull-in voltage, the limit and the margin, and writes nothing."""
    out = tmp_path / "out"
    res = CliRunner().invoke(app, [*command, "--case", "conical", "--set", BELOW, "--no-plot", "--out", str(out)])
    assert res.exit_code == 2, res.output
    against = "5 kV peak of the records" if command[0] in ("sinusoid", "identify") else "5 kV voltage limit"
    for text in ("axis x", "pull-in (electromechanical instability) voltage is 4.4 kV", against, "-12.0%"):
        assert text in " ".join(res.output.split()), (text, res.output)
    assert "--allow-pull-in" in res.output and not out.exists()


def test_allow_pull_in_runs_it(tmp_path: Path) -> None:
    """The same model with --allow-pull-in: a trajectory within the model's range at a 3 kV open-loop record
    tracks (the closed loop stays below the fold), and its run file is written."""
    sets = [BELOW, "experiments.sinusoid.B1=1", "experiments.sinusoid.B2=2", "control.track_period_s=1"]
    args = ["track", "--case", "conical", *set_options(sets), "--traj", "sine", "--model-range", "--no-plot"]
    res = CliRunner().invoke(app, [*args, "--allow-pull-in", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    (run,) = tmp_path.glob("track-conical-*.h5")
    fold = pull_in(load_case(case="conical", overrides=[BELOW]).axes[0].model.parameters())
    assert 0 < read_run(run).segments[-1]["x"].max() < fold.displacement_m


def test_show_prints_the_identified_models_margin(tmp_path: Path) -> None:
    """`dea show` of an identify run and of its .model.yaml: the identified model's pull-in voltage, its x and the
    margin over the run's 5 kV limit; a .model.yaml alone has no limit, a config its own."""
    runner = CliRunner()
    args = ["identify", "--case", "conical", "--trials", "4", *set_options(STUDY_FAST), "--no-plot"]
    assert runner.invoke(app, [*args, "--out", str(tmp_path)]).exit_code == 0
    (run,) = tmp_path.glob("*.h5")
    model_yaml = run.with_suffix(".model.yaml")
    entry = yaml.safe_load(model_yaml.read_text())["axes"][0]["model"]
    mp = ModelParameters(**{k: v for k, v in entry.items() if k not in ("k", "eta")}, k=entry["k"], eta=entry["eta"])
    expected = pull_in(mp, 5.0)
    volts = f"{expected.voltage_kv:.4g}" if expected.exists else "none"
    margin = f"{100 * expected.margin:.1f}%" if expected.exists else "inf"
    for path in (run, model_yaml):
        res = runner.invoke(app, ["show", str(path)])
        assert res.exit_code == 0, res.output
        text = " ".join(res.output.split())  # as wrapped to the terminal's width
        assert "pull-in (electromechanical instability)" in text
        assert volts in text and margin in text
    alone = tmp_path / "alone" / "m.model.yaml"
    alone.parent.mkdir()
    alone.write_text(model_yaml.read_text())
    res = runner.invoke(app, ["show", str(alone)])
    assert res.exit_code == 0 and volts in res.output and "no voltage limit" in " ".join(res.output.split())
    res = runner.invoke(app, ["show", str(packaged_case_path("planar"))])
    assert res.exit_code == 0 and "35.34" in res.output and "606.9%" in res.output, res.output


def test_reproduce_refuses_a_case_near_pull_in_unless_allowed(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """`dea reproduce` of a case whose model folds below the peak of its records: refused before its first step
    arms the rig (exit 2, the axis and the option named, no run file). With --allow-pull-in the records are played:
    the actuator pulls in, the safety layer stops at the out-of-range reading with 0 kV, and the report keeps the
    run and says the check was overridden."""
    import dea_cli.report.reproduce as reproduce

    plain = reproduce.case_overrides
    monkeypatch.setattr(reproduce, "case_overrides", lambda *a: [*plain(*a), BELOW])
    args = ["reproduce", "table_ii", "--quick", "--case", "conical"]
    refused = CliRunner().invoke(app, [*args, "--out", str(tmp_path / "refused")])
    assert refused.exit_code == 2, refused.output
    text = " ".join(refused.output.split())
    assert "axis x" in text and "refused before arming" in text and "--allow-pull-in" in text
    assert not list((tmp_path / "refused" / "runs").glob("*.h5"))
    allowed = CliRunner().invoke(app, [*args, "--allow-pull-in", "--out", str(tmp_path / "allowed")])
    assert allowed.exit_code == 2, allowed.output
    text = " ".join(allowed.output.split())
    assert "sensor reading out of range" in text and "voltage set to 0 kV" in text
    (run,) = (tmp_path / "allowed" / "runs").glob("*.h5")
    assert run.name == "identify-conical.h5" and read_run(run).attrs["status"] == "aborted"
    assert "overridden (`--allow-pull-in`)" in (tmp_path / "allowed" / "report.md").read_text()
