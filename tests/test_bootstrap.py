"""`dea identify --intervals bootstrap`: a parametric bootstrap over the sensor noise (dea_cli.identify.bootstrap),
checked against the linearized intervals where the model is near linear, on records simulated from a known model;
a Ctrl-C keeps the replicates done; the CLI and the run file."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest
from fastcases import NO_SWEEP, SINUSOID_1S, set_options
from scipy.stats import chi2
from typer.testing import CliRunner

from dea_cli import signals
from dea_cli.cli import app
from dea_cli.identify.bootstrap import (
    Replicates,
    bootstrap_intervals,
    bootstrap_replicates,
    depth_slack,
    matched_units,
    replicate_records,
)
from dea_cli.identify.fitting import DEFAULT_BOUNDS, Record, refine, search_space
from dea_cli.identify.intervals import _natural_scale, polish, uncertainty
from dea_cli.identify.race import noise_sigma
from dea_cli.model import ModelParameters
from dea_cli.model.integration import simulate_states

TS = 1e-3
NOISE = 0.5e-6  # m, the sensor noise of the simulated rig
# two units with one relaxation time (0.03 s) act as one: only their stiffness sum is in the data
TWINS = ModelParameters(0.3, 0.04, 325.0, 0.0, 0.0, 0.0, 0.032, [130.0, 150.0, 90.0, 15.0], [0.46, 4.5, 2.7, 13.0])
BOUNDS = {**DEFAULT_BOUNDS, "k": [(1.0, 1e4)] * 4, "tau": [(1e-4, 0.05), (5e-3, 2.0), (5e-3, 2.0), (0.05, 50.0)]}


def _records(mp: ModelParameters, seed: int) -> list[Record]:
    rng = np.random.default_rng(seed)
    out = []
    for f in (0.5, 2.0, 5.0):
        t = signals.sample_times(2.5, TS)
        u = signals.sinusoid_voltage(t, 2.0, 3.0, f)
        x = simulate_states(mp, u, TS)[:-1, 0] + rng.normal(0, NOISE, len(u))
        out.append(Record(f"{f:g} Hz", u, x, TS, "fit", "sinusoid", f))
    return out


@pytest.fixture(scope="module")
def fitted() -> tuple:
    space = search_space({"m": 0.3, "q": 0.0, "a": 0.0, "b": 0.0}, BOUNDS)
    recs = _records(TWINS, 0)
    truth = space.free_values_of(TWINS)
    fit = polish(space, recs, refine(space, recs, truth, 60))
    return space, recs, truth, fit


def test_replicates_carry_the_records_noise() -> None:
    space = search_space({"m": 0.3, "q": 0.0, "a": 0.0, "b": 0.0}, BOUNDS)
    recs = _records(TWINS, 3)
    reps = replicate_records(space, recs, space.free_values_of(TWINS), np.random.default_rng(0))
    for ex, rep in zip(recs, reps):
        assert noise_sigma(rep) == pytest.approx(NOISE, rel=0.05)  # the truth's residual is the noise itself
        assert np.std(rep.x - ex.x) == pytest.approx(np.sqrt(2) * NOISE, rel=0.05)  # a new draw, not the old one
        assert (rep.u is ex.u) and rep.name == ex.name and rep.role == ex.role


@pytest.mark.slow
def test_bootstrap_lies_between_the_jacobians_limits_and_leaves_open_what_the_records_do_not_determine(fitted) -> None:
    """For what the records determine (p, c, the slow unit), the replicates' spread lies between the Jacobian's two
    limits: the determined parameters alone (the others held: too narrow where they couple) and every direction
    stretched as far as its singular value says (too wide where the sloppy valleys are bounded and curved: p, c and
    k4 come out about 8 times wider than the replicates move them). The twin units stay open, their sum determined;
    every parameter's interval contains the truth."""
    space, recs, truth, fit = fitted
    linear = uncertainty(space, recs, fit)
    rng = np.random.default_rng(2)  # starts as a search's trials would be: around the optimum, 0.3 e-folds off
    th = space.to_theta(truth)
    varied = space.from_theta(np.clip(th + rng.normal(0, 0.3, (8, len(truth))), *space.theta_bounds))
    reps = bootstrap_replicates(space, recs, fit, truth[None], None, 60, 8, seed=0, varied=varied)
    assert len(reps.values) == 8 and not reps.cut_short and reps.seconds > 0 and np.all(reps.kept)
    u = bootstrap_intervals(space, fit, linear, reps)
    assert u.method == "bootstrap (hull, 8 replicates)" and u.samples is not None
    det = dict(zip(u.names, u.determined))
    assert det["p"] and det["c"] and not det["k2"] and not det["k3"]
    held = [u.names.index(n) for n in ("p", "c", "k4", "tau4")]
    scale = _natural_scale(space, fit.free_values)
    J = fit.jacobian[:, held] * scale[held]
    s2 = float(fit.residual @ fit.residual) / (len(fit.residual) - len(truth))
    alone = np.sqrt(np.diag(np.linalg.inv(J.T @ J)) * s2)
    for i, j in enumerate(held):
        assert linear.determined[j] and u.determined[j], u.names[j]
        assert 0.5 * alone[i] < u.rel_se[j] < 1.5 * linear.rel_se[j], (u.names[j], alone[i], u.rel_se[j])
    for name, lo, hi, d, t in zip(u.names, u.low95, u.high95, u.determined, truth):
        assert (lo <= t <= hi) if d else (np.isnan(lo) and np.isnan(hi)), name
    assert u.combinations == linear.combinations  # the linearization's, interval and all
    combo = {c.name: c for c in u.combinations}
    assert "k2 + k3" in combo  # the sum is known to a few percent
    c = combo["k2 + k3"]
    assert c.value == pytest.approx(240.0, rel=0.01) and c.low95 <= c.value <= c.high95 and c.high95 / c.low95 < 1.2


@pytest.mark.slow
def test_replicates_with_the_units_in_each_others_bands_are_matched_back_and_those_in_another_basin_dropped(
    fitted,
) -> None:
    """Units 2 and 3 share a tau band: a replicate that finds them swapped is the same model (matched back to the
    fit's order before the spread is taken); a replicate whose refit ends above the loss of the model that made it by
    more than the 95 % chi-square depth is dropped."""
    space, recs, truth, _fit = fitted
    free = list(space.free)
    fast = truth.copy()
    fast[free.index("tau2")] = 0.01  # the fit's unit 2 at 0.01 s, unit 3 at 0.03 s
    swapped = fast.copy()
    for s_ in ("k", "tau"):
        i, j = free.index(f"{s_}2"), free.index(f"{s_}3")
        swapped[[i, j]] = swapped[[j, i]]
    out = matched_units(space, fast, np.stack([swapped, fast]))
    np.testing.assert_array_equal(out, np.stack([fast, fast]))
    n_samples = sum(len(r.x) for r in recs)
    slack = depth_slack(len(free), n_samples)
    assert slack == pytest.approx(chi2.ppf(0.95, len(free)) / n_samples)
    reps = Replicates(np.stack([swapped, fast, fast]), np.array([0.9998, 1.0, 1.0 + 2 * slack]), slack, 1.0, 3)
    assert reps.kept.tolist() == [True, True, False]


@pytest.mark.slow
def test_a_ctrl_c_keeps_the_replicates_done(fitted) -> None:
    space, recs, truth, fit = fitted
    heard: list[str] = []

    def stage(text: str) -> None:
        heard.append(text)
        raise KeyboardInterrupt  # as after the first replicate

    reps = bootstrap_replicates(space, recs, fit, truth[None], None, 20, 5, seed=1, stage=stage)
    assert reps.cut_short and len(reps.values) == 1 and heard == ["bootstrap replicate 1 of 5"]
    linear = uncertainty(space, recs, fit)
    assert bootstrap_intervals(space, fit, linear, reps) is linear  # one replicate is no spread: linearized stays


@pytest.mark.slow
def test_cli_bootstrap_intervals_in_the_output_and_the_run_file(tmp_path: Path) -> None:
    args = ["identify", "--case", "planar", "--trials", "8", "--set", "identify.refine_starts=1"]
    args += ["--set", "identify.refine_max_nfev=10", *set_options([NO_SWEEP, *SINUSOID_1S]), "--no-plot"]
    res = CliRunner().invoke(app, [*args, "--intervals", "exact", "--out", str(tmp_path / "bad.h5")])
    assert res.exit_code == 2 and "--intervals 'exact': choose one of linearized, bootstrap" in res.output
    assert not (tmp_path / "bad.h5").exists()
    boot = ["--intervals", "bootstrap", "--set", "identify.bootstrap_replicates=3"]
    res = CliRunner().invoke(app, [*args, *boot, "--out", str(tmp_path / "b.h5")])
    assert res.exit_code == 0, res.output
    text = " ".join(res.output.split())
    assert "bootstrap (hull, 3 replicates)" in text and "intervals " in text
    with h5py.File(tmp_path / "b.h5") as f:
        g = f["identify/x"]
        assert g.attrs["intervals_method"] == "bootstrap (hull, 3 replicates)"
        assert g["bootstrap_values"].shape == (3, len(g.attrs["param_names"]))
