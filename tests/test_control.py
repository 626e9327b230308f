"""Control: the EERLSMC law against a hand computation of eqs. (9)-(13), the observer (Proposition 3), the
reaching time of eq. (27), limits under random gains, and `dea control` end to end."""

from __future__ import annotations

import math
import shlex
from pathlib import Path

import numpy as np
import pytest
from fastcases import CONTROL_QUICK
from typer.testing import CliRunner

from dea_cli import signals
from dea_cli.backends import open_rig
from dea_cli.cli import app
from dea_cli.config import load_case
from dea_cli.control.controllers import EERLSMC, ControlInput
from dea_cli.control.controllers.sliding import reaching_time_bound
from dea_cli.control.loop import run_closed_loop
from dea_cli.control.observer import AlphaBetaVelocity, BackwardDifference, RheologicalObserver
from dea_cli.io.runfile import read_run
from dea_cli.io.runwriter import RunFileWriter
from dea_cli.model import required_voltage, static_equilibrium
from dea_cli.model.integration import simulate_states
from dea_cli.results import Run
from dea_cli.signals.reference import Reference

TS = 1e-3


@pytest.mark.parametrize("form", ["printed", "delta_rate"])
def test_eerlsmc_law_by_hand(form: str) -> None:
    mp = load_case(case="mes").axes[0].model.parameters()
    g = dict(lam=12.0, K1=2.0, K2=0.34, beta=20.0, omega=0.0045, xi=1.0, gamma=0.01, alpha=2.0)
    ctl = EERLSMC(mp, **g, u_max_kv=50.0, Ts=TS, form=form)
    s = ControlInput(x=3.1e-3, v=0.02, viscoelastic=0.05, x_r=3.0e-3, v_r=0.015, a_r=-0.3)
    eps, deps = s.x - s.x_r, s.v - s.v_r
    delta = g["xi"] * deps + g["lam"] * eps  # eq. (5)
    F = mp.eta0 * s.v + mp.p * s.x + mp.q * s.x**2 + s.viscoelastic + mp.m * (s.a_r - g["lam"] / g["xi"] * deps)  # (9)
    sat = max(-1.0, min(1.0, delta / g["omega"]))  # (21)
    U_R = -(
        g["K1"] * delta
        + g["K2"] * abs(delta) ** g["gamma"] / (g["alpha"] + (1 - g["alpha"]) * math.exp(-g["beta"] * abs(delta))) * sat
    )  # (13)
    W = U_R if form == "printed" else mp.m / g["xi"] * U_R
    U2 = (F + W) / (mp.a * s.x**2 + mp.b * s.x + mp.c)  # (12)
    assert ctl.u_squared(s) == pytest.approx(U2, rel=1e-12)
    assert ctl.make_step(s) == pytest.approx(math.sqrt(min(max(U2, 0.0), 50.0**2)), rel=1e-12)
    assert ctl.last_delta == pytest.approx(delta)


def test_u_squared_is_clamped_and_counted() -> None:
    mp = load_case(case="conical").axes[0].model.parameters()
    ctl = EERLSMC(mp, lam=2, K1=0.1, K2=0.5, beta=1.5, omega=4e-4, xi=0.05, gamma=0.05, alpha=0.25, u_max_kv=5.0, Ts=TS)
    assert ctl.make_step(ControlInput(0.0, 0.0, 0.0, x_r=0.05)) == 5.0  # far below the reference: U at the limit
    assert ctl.make_step(ControlInput(0.0, 0.0, -10.0, x_r=0.0)) == 0.0  # U^2 < 0 (a pull) -> 0
    assert ctl.saturated == 2 and ctl.saturation_fraction == 1.0


def test_stability_conditions_are_checked() -> None:
    mp = load_case(case="conical").axes[0].model.parameters()
    base = dict(lam=2, K1=0.1, K2=0.5, beta=1.5, omega=4e-4, xi=0.05, gamma=0.05, alpha=0.25, u_max_kv=5.0, Ts=TS)
    for bad in ({"gamma": 1.0}, {"omega": 0.0}, {"K2": -1.0}, {"xi": 0.0}):
        with pytest.raises(ValueError):
            EERLSMC(mp, **{**base, **bad})


def test_observer_converges_to_the_true_rheological_states() -> None:
    """Proposition 3: driven by the measured x of the simulated rig, z_hat converges to the plant's z."""
    case = load_case(case="mes")
    mp = case.axes[0].model.parameters()
    u = signals.sinusoid_voltage(signals.sample_times(6.0, TS), 2, 3, 1.0)
    states = simulate_states(mp, u, TS)
    rng = np.random.default_rng(0)
    x_meas = states[:, 0] + rng.normal(0, 0.5e-6, len(states))
    for vel in (BackwardDifference(TS), AlphaBetaVelocity(TS, 40.0)):
        obs = RheologicalObserver(mp, TS, vel)
        obs.reset(0.0)
        z = np.array([obs.make_step(x).copy() for x in x_meas])
        true_force = states[:, 2:] @ np.array(mp.k)
        est_force = z @ np.array(mp.k)
        late = slice(3000, None)
        err = np.sqrt(np.mean((est_force[late] - true_force[late]) ** 2)) / np.ptp(true_force[late])
        assert err < 0.05, (type(vel).__name__, err)
    # the alpha-beta estimate of the velocity is much smoother than the backward difference
    bd, ab = BackwardDifference(TS), AlphaBetaVelocity(TS, 40.0)
    bd.reset(0.0)
    ab.reset(0.0)
    noise = rng.normal(0, 0.5e-6, 5000)
    jitter = [np.std([e.make_step(n)[1] for n in noise]) for e in (bd, ab)]
    assert jitter[1] < jitter[0] / 5


def test_sliding_variable_reaches_the_boundary_layer_within_eq27(tmp_path: Path) -> None:
    """On the nominal plant (twin, no noise) with the delta' = U_R form, from an initial tracking error."""
    case = load_case(case="mes", overrides=["plant.sensor.noise_std=0"])
    a = case.axes[0]
    mp = a.model.parameters()
    g = dict(lam=12.0, K1=2.0, K2=0.34, beta=20.0, omega=0.0045, xi=1.0, gamma=0.01, alpha=2.0)
    ctl = EERLSMC(mp, **g, u_max_kv=a.voltage_limit_kv, Ts=TS)
    obs = RheologicalObserver(mp, TS, BackwardDifference(TS))
    x_r = np.full(3000, 3e-3)  # a step of 3 mm from rest: delta_0 = lambda * 3 mm
    delta0 = g["lam"] * -3e-3
    bound = reaching_time_bound(delta0, g["K2"], g["alpha"], g["beta"], g["gamma"])
    with open_rig(case) as rig:
        delta = run_closed_loop(rig, [ctl], [obs], Reference.from_samples(x_r, TS), name="step")["delta"][:, 0]
    inside = np.flatnonzero(np.abs(delta) <= g["omega"])
    assert len(inside) and inside[0] * TS <= bound, (inside[0] * TS if len(inside) else None, bound)


def test_random_gains_never_exceed_the_limits(tmp_path: Path) -> None:
    from dea_cli.workflows.track import _clamped_after

    case = load_case(case="2dof")
    rng = np.random.default_rng(3)
    clamped = 0
    with open_rig(case) as rig, Run({"channels": ["x", "y"]}, [RunFileWriter(tmp_path / "r.h5")]) as run:
        for trial in range(4):
            ctls = []
            for a in case.axes:
                mp = a.model.parameters()
                ctls.append(
                    EERLSMC(
                        mp,
                        lam=10 ** rng.uniform(-1, 2),
                        K1=10 ** rng.uniform(-2, 3),
                        K2=10 ** rng.uniform(-2, 2),
                        beta=10 ** rng.uniform(-1, 2),
                        omega=10 ** rng.uniform(-5, -2),
                        xi=10 ** rng.uniform(-2, 1),
                        gamma=rng.uniform(0.01, 0.9),
                        alpha=rng.uniform(0.1, 3),
                        u_max_kv=50.0,
                        Ts=TS,
                        form=str(rng.choice(["printed", "delta_rate"])),
                    )
                )
            obs = [RheologicalObserver(a.model.parameters(), TS, BackwardDifference(TS)) for a in case.axes]
            xr = np.column_stack([signals.sinusoid_reference(signals.sample_times(0.6, TS), 5e-4, 1e-3, 2.0)] * 2)
            try:
                seg = run_closed_loop(rig, ctls, obs, Reference.from_samples(xr, TS), run, f"t{trial}")
            except Exception as e:  # a wild controller may drive the stroke out of the sensor's range
                assert "out of range" in str(e), e
                continue
            for i, c in enumerate(ctls):  # what a track run reports as clamped, from its commands: the law's count
                assert _clamped_after(seg["u_cmd"][:, i], c.u_max) == c.saturated
            clamped += sum(c.saturated for c in ctls)
    assert clamped > 0
    run = read_run(tmp_path / "r.h5")
    for s in run.segments:
        assert np.all(s.data["u_sent"] >= 0) and np.all(s.data["u_sent"] <= 4.0)
        assert np.all(s.data["u"] <= 4.0 + 1e-12) and np.all(s.data["u"] >= 0)


def test_required_voltage_is_the_model_inverse() -> None:
    """Driving the model with the inverse's voltage reproduces the reference."""
    mp = load_case(case="conical").axes[0].model.parameters()
    t = signals.sample_times(3.0, TS)
    ref = Reference.from_samples(signals.sinusoid_reference(t, 0.5e-3, 1.2e-3, 1.0), TS)
    u2 = required_voltage(mp, ref.x[:, 0], ref.v[:, 0], ref.a[:, 0], TS)
    x = simulate_states(mp, np.sqrt(np.maximum(u2, 0)), TS)[:-1, 0]
    assert np.max(np.abs(x[1000:] - ref.x[1000:, 0])) < 0.05 * 1e-3  # after the start from rest


def test_cli_control_end_to_end(tmp_path: Path) -> None:
    res = CliRunner().invoke(
        app,
        [
            *shlex.split(
                "control --case conical --freq 1 --controller eerlsmc --controller pid --set control.cycles=2 --out"
            ),
            str(tmp_path),
        ],
    )
    assert res.exit_code == 0, res.output
    assert "paper e_rms" in res.output and "eerlsmc" in res.output and "pid" in res.output
    run = read_run(next(tmp_path.glob("*.h5")))
    seg = next(s for s in run.segments if s.attrs.get("controller") == "eerlsmc")
    for key in ("x_r", "x", "u_cmd", "u_sent", "u", "v_hat", "z_hat", "delta"):
        assert key in seg.data
    err = np.sqrt(np.mean((seg.data["x"][1000:] - seg.data["x_r"][1000:]) ** 2)) / np.ptp(seg.data["x_r"])
    assert err < 0.01  # EERLSMC on the twin conical DEA at 1 Hz: well under 1 % e_rms
    figs = sorted(p.name for p in tmp_path.glob("*.png"))  # Figs. 10, 11: one per axis and controller
    assert len(figs) == 2 and figs[0].endswith("_eerlsmc_x.png") and figs[1].endswith("_pid_x.png")


def test_at_each_frequency_every_controller_runs_before_the_next_frequency() -> None:
    """An actuator that drifts with use meets the controllers of one table cell in about the same state; the rows
    keep their order (per controller, then frequency)."""
    from dea_cli.workflows.control import run_control

    case = load_case(case="conical", overrides=list(CONTROL_QUICK))
    result = run_control(case, controllers=["eerlsmc", "pid"], frequencies=[1.0, 2.0])
    played = [(s.attrs["frequency_hz"], s.attrs["controller"]) for s in result.run.of_kind("tracking", "x")]
    assert played == [(1.0, "eerlsmc"), (1.0, "pid"), (2.0, "eerlsmc"), (2.0, "pid")]
    rows = [(r.controller, r.frequency_hz) for r in result.rows if r.controller != "open loop"]
    assert rows == [("eerlsmc", 1.0), ("eerlsmc", 2.0), ("pid", 1.0), ("pid", 2.0)]


@pytest.mark.slow
def test_references_lie_in_the_range_the_actuator_reached_at_01_hz(tmp_path: Path) -> None:
    from dea_cli.workflows.control import run_control
    from dea_cli.workflows.references import after_first_cycle

    # the paper profile's actuator is stiffer than its eq. (4) model: the model's static range is out of its reach
    case = load_case(case="conical", overrides=["plant.profile=paper", "control.cycles=2"])
    res = run_control(case, controllers=["eerlsmc"], frequencies=[1.0])
    (s01,) = [s for s in res.run.of_kind("open_loop", "x") if s.attrs["frequency_hz"] == 0.1]
    x01 = s01["x"][after_first_cycle(s01.n, 0.1, TS), 0]
    lo, hi = res.ranges_m["x"]
    assert (lo, hi) == (x01.min(), x01.max())
    (seg,) = res.run.of_kind("tracking", "x")
    C1, C2 = seg.attrs["C1"], seg.attrs["C2"]
    span = case.control.span  # type: ignore[union-attr]
    assert pytest.approx((lo + hi) / 2) == C2
    assert C1 - span * (hi - lo) / 2 <= 1e-12
    xr = seg["x_r"][:, 0]
    assert lo <= xr.min() and xr.max() <= hi
    model_hi = static_equilibrium(case.axes[0].model.parameters(), 5.0)
    assert hi < 0.9 * model_hi  # it mattered: the model's range would ask more than the actuator reached
    assert "reference_ranges_m_yaml" in res.run.attrs
    out = CliRunner().invoke(
        app,
        [
            "control",
            "--case",
            "conical",
            "--freq",
            "1",
            "--set",
            "control.cycles=2",
            "--no-plot",
            "--out",
            str(tmp_path),
        ],
    )
    assert out.exit_code == 0 and "references within the 0.1 Hz open-loop range: x 0.1" in out.output, out.output


@pytest.mark.parametrize(
    "name", ["sine", "triangle", "chirp", "step", "circle", "butterfly", "flower", "xsine-ytriangle", "xstep-ysine"]
)
def test_every_trajectory_kind(name: str) -> None:
    from dea_cli.signals.trajectories import TWO_AXES, lead_in, trajectory

    n_axes = 2 if name in TWO_AXES else 1
    centre, half = [1.5e-3] * n_axes, [0.5e-3] * n_axes
    x = trajectory(name, centre, half, TS, period_s=4.0, slope=[2e-3] * n_axes)
    assert x.shape == (8000, n_axes) and np.all(np.isfinite(x))
    assert np.all(x >= 1e-3 - 1e-9) and np.all(x <= 2e-3 + 1e-9)  # inside centre +- half
    if name == "triangle":
        assert np.max(np.abs(np.diff(x[:, 0]))) / TS <= 2e-3 * (1 + 1e-9)
    if name in ("circle", "butterfly", "flower"):
        assert np.allclose(x[0], x[4000], atol=1e-6)  # closed curves
    y, n0 = lead_in(x, TS)
    assert y[0].tolist() == [0.0] * n_axes and np.allclose(y[n0], x[0])
    with pytest.raises(ValueError):
        trajectory("circle", [1e-3], [1e-4], TS)


@pytest.mark.slow
def test_cli_track_default_case_and_a_2d_drawing(tmp_path: Path) -> None:
    runner = CliRunner()
    res = runner.invoke(app, ["track", "--traj", "triangle", "--out", str(tmp_path / "a")])
    assert res.exit_code == 0, res.output
    run = read_run(next((tmp_path / "a").glob("*.h5")))
    assert run.attrs["case"] == "conical" and run.attrs["trajectory"] == "triangle"
    s = run.segments[-1]  # after the 0.1 Hz open-loop record that measured the range
    n0 = s.attrs["lead_in_samples"]
    e_m, e_rms = (
        100 * np.max(np.abs(s.data["x"][n0:] - s.data["x_r"][n0:])) / np.ptp(s.data["x_r"][n0:]),
        100 * np.sqrt(np.mean((s.data["x"][n0:] - s.data["x_r"][n0:]) ** 2)) / np.ptp(s.data["x_r"][n0:]),
    )
    assert e_m <= 9.88 and e_rms <= 3.81  # the paper's triangle bound (Fig. 12A)
    res = runner.invoke(
        app,
        [*shlex.split("track --case 2dof --traj circle --set control.track_period_s=5 --out"), str(tmp_path / "b")],
    )
    assert res.exit_code == 0, res.output
    assert "closes on itself within" in res.output and len(list((tmp_path / "b").glob("*_xy.png"))) == 1
    run = read_run(next((tmp_path / "b").glob("*.h5")))
    rms_um, max_um = 1e6 * run.attrs["contour_rms_m"], 1e6 * run.attrs["contour_max_m"]
    assert f"contour error (the pen's distance from the drawn path): RMS {rms_um:.1f} µm" in " ".join(
        res.output.split()
    )
    seg = run.segments[-1]
    n0 = int(seg.attrs["lead_in_samples"])
    timed = np.sqrt(np.mean(np.sum((seg["x"][n0:, :2] - seg["x_r"][n0:, :2]) ** 2, axis=1)))
    assert 0 < rms_um <= 1e6 * timed and max_um >= rms_um  # never more than the error at the same instant
    res = runner.invoke(app, ["track", "--traj", "circle", "--out", str(tmp_path / "c")])
    assert res.exit_code == 2 and "needs two axes" in res.output and not (tmp_path / "c").exists()


def test_cli_track_from_csv(tmp_path: Path) -> None:
    t = np.arange(0, 4, 0.01)
    p = tmp_path / "ref.csv"
    np.savetxt(
        p, np.column_stack([t, 1.2 + 0.4 * np.sin(2 * np.pi * 0.5 * t)]), delimiter=",", header="t,x", comments=""
    )
    res = CliRunner().invoke(
        app, ["track", "--traj", str(p), "--x-unit", "mm", "--no-plot", "--out", str(tmp_path / "o")]
    )
    assert res.exit_code == 0, res.output
    s = read_run(next((tmp_path / "o").glob("*.h5"))).segments[-1]
    assert s.data["x_r"].max() == pytest.approx(1.6e-3, rel=1e-3)


@pytest.mark.slow
def test_track_spans_the_measured_open_loop_range_and_refuses_a_trajectory_beyond_it(tmp_path: Path) -> None:
    """dea track measures the 0.1 Hz open-loop range first (as dea control does), builds a named trajectory in it
    and prints it; a CSV beyond it is refused before it is played, one beyond the model's static range at the
    limit before arming, and --allow-saturation plays it anyway."""
    import yaml

    from dea_cli.workflows.track import run_track

    case = load_case(case="conical", overrides=["control.track_period_s=1"])
    res = run_track(case, "sine", seed=2)
    (open_loop,) = res.run.of_kind("open_loop")
    x01 = open_loop["x"][10_000:, 0]  # after the first cycle at 0.1 Hz
    assert res.ranges_m["x"] == (pytest.approx(x01.min()), pytest.approx(x01.max()))
    lo, hi = res.ranges_m["x"]
    mid, half = (lo + hi) / 2, case.control.span * (hi - lo) / 2  # type: ignore[union-attr]
    xr = res.segment["x_r"][res.start :, 0]
    assert xr.min() >= lo and xr.max() <= hi and np.ptp(xr) <= 2 * half + 1e-9
    assert np.mean(xr) == pytest.approx(mid, abs=0.02 * (hi - lo))
    assert yaml.safe_load(res.run.attrs["reference_ranges_m_yaml"]) == {"x": [lo, hi]}
    model = run_track(case, "sine", seed=2, ranges_m="model").ranges_m["x"]
    assert model != res.ranges_m["x"] and not list(run_track(case, "sine", ranges_m="model").run.of_kind("open_loop"))

    t = np.arange(0, 2, 0.01)
    runner = CliRunner()
    for name, x_mm, where, rows in [
        ("below", 0.6 * lo * 1e3 + 0 * t, "the range it reached in its 0.1 Hz open-loop record", 1),
        ("ramp", 10 * t, "the model's static range at the voltage limit", 0),
    ]:
        p = tmp_path / f"{name}.csv"
        np.savetxt(p, np.column_stack([t, x_mm]), delimiter=",", header="t,x", comments="")
        out = tmp_path / name
        r = runner.invoke(app, ["track", "--traj", str(p), "--x-unit", "mm", "--no-plot", "--out", str(out)])
        assert r.exit_code == 2 and where in r.output and "--allow-saturation" in r.output, r.output
        files = list(out.glob("*.h5")) if out.exists() else []
        assert len(files) == rows  # refused after the range record (kept, aborted) or before arming (no file)
        if files:
            run = read_run(files[0])
            assert run.attrs["status"] == "aborted" and [s.attrs["kind"] for s in run.segments if s.n] == ["open_loop"]
        r = runner.invoke(
            app, ["track", "--traj", str(p), "--x-unit", "mm", "--allow-saturation", "--no-plot", "--out", str(out)]
        )
        assert r.exit_code == 0 and "references within the 0.1 Hz open-loop range" in r.output, r.output


def test_lead_in_joins_a_csv_trajectory_smoothly_within_the_voltage_limit(tmp_path: Path) -> None:
    """A multi-sine that starts mid-range and moving: the lead-in meets its position, velocity and acceleration,
    so neither the model inverse nor the controller asks for more than the limit around the junction."""
    from dea_cli.model import required_voltage
    from dea_cli.signals.reference import Reference
    from dea_cli.workflows.track import build_reference, run_track

    t = np.arange(0, 6, 0.001)
    x = 1.0 + 0.3 * np.sin(2 * np.pi * 0.3 * t) + 0.2 * np.sin(2 * np.pi * 1.1 * t + 0.5)  # mm
    p = tmp_path / "multisine.csv"
    np.savetxt(p, np.column_stack([t, x]), delimiter=",", header="t,x", comments="")
    case = load_case(case="conical")
    x_r, n0, _ = build_reference(case, str(p), "mm")
    ref = Reference.from_samples(x_r, case.rig.Ts)
    w = slice(n0 - 50, n0 + 50)
    for d in (ref.x[:, 0], ref.v[:, 0], ref.a[:, 0]):  # continuous up to x'': no step at the junction
        assert np.max(np.abs(np.diff(d[w]))) < 5 * np.max(np.abs(np.diff(d[n0 + 100 : n0 + 1100])))
    u2 = required_voltage(case.axes[0].model.parameters(), ref.x[:, 0], ref.v[:, 0], ref.a[:, 0], case.rig.Ts)
    limit = case.axes[0].voltage_limit_kv
    assert np.all(u2[: n0 + 50] <= 0.8 * limit**2) and np.all(u2[: n0 + 50] >= 0)
    res = run_track(case, str(p), x_unit="mm", seed=3)
    u = res.segment["u_cmd"][:, 0]
    assert np.max(u[n0 - 50 : n0 + 50]) < 0.8 * limit  # measured 3.6 kV; the smoothstep to a standstill asked 4.6


@pytest.mark.slow
def test_controller_built_on_another_model(tmp_path: Path) -> None:
    """--model: the controller and observer use the given model, the simulated rig keeps the config's plant."""
    import yaml

    from dea_cli.errors import DataError
    from dea_cli.workflows.models import case_with_models

    case = load_case(case="conical")
    m = case.axes[0].model.model_dump()
    m["p"] *= 1.2  # a model 20 % off the plant
    src = tmp_path / "m.model.yaml"
    src.write_text(yaml.safe_dump({"axes": [{"name": "x", "model": m}]}))
    mc = case_with_models(case, src)
    assert mc.axes[0].model.p == pytest.approx(1.2 * case.axes[0].model.p) and mc.plant == case.plant
    res = CliRunner().invoke(
        app,
        [
            *shlex.split("control --case conical --freq 1 --model"),
            str(src),
            *shlex.split("--set control.cycles=2 --out"),
            str(tmp_path / "o"),
        ],
    )
    assert res.exit_code == 0, res.output
    run = read_run(next((tmp_path / "o").glob("*.h5")))
    segs = [s for s in run.segments if str(s.attrs.get("controller", "")).startswith("eerlsmc")]
    assert {s.attrs["controller"] for s in segs} == {"eerlsmc:table_iii", "eerlsmc:retuned"}
    (open_loop,) = [r["e_rms"] for r in yaml.safe_load(run.attrs["rows_yaml"]) if r["controller"] == "open loop"]
    for seg in segs:
        err = np.sqrt(np.mean((seg.data["x"][1000:] - seg.data["x_r"][1000:]) ** 2)) / np.ptp(seg.data["x_r"])
        # still tracks with a 20 % stiffness error, in the range the actuator reached (measured 7.6 % e_rms with
        # Table III, 3.7 % retuned; the open loop 11.5 %)
        assert err < 0.75 * open_loop / 100 and np.all(seg.data["u_sent"] <= 5.0) and np.all(seg.data["u_sent"] >= 0.0)
    src.write_text(yaml.safe_dump({"axes": [{"name": "y", "model": m}]}))
    with pytest.raises(DataError, match="no model for axis x"):
        case_with_models(case, src)


@pytest.mark.parametrize(
    ("case_name", "velocity", "controller", "plant"),
    [
        ("conical", "alpha_beta", "eerlsmc", ["plant.profile=lab"]),
        ("2dof", "backward", "eerlsmc", ["plant.profile=lab"]),
        ("mes", "alpha_beta", "eerlsmc", ["plant.profile=lab"]),
        ("planar", "alpha_beta", "eerlsmc_xr", ["plant.profile=lab"]),
        ("conical", "alpha_beta", "eerlsmc_hyst", ["plant.profile=lab"]),
        ("planar", "alpha_beta", "eerlsmc", ["plant.profile=paper"]),  # hysteresis, drift, second mode, lag
        ("2dof", "alpha_beta", "eerlsmc", ["plant.profile=paper", "plant.paper.y.electrode_rc_s=5e-4"]),
    ],
)
def test_compiled_loop_reproduces_the_hal_loop_exactly(
    tmp_path: Path, case_name: str, velocity: str, controller: str, plant: list[str]
) -> None:
    from dea_cli.backends.sim import SimRig
    from dea_cli.control.observer import make_velocity
    from dea_cli.sim.fastloop import fast_closed_loop
    from dea_cli.workflows.controllers import make_controller
    from dea_cli.workflows.references import reference_amplitude

    hyst = ["axes.0.beyond_eq4={hysteresis: {stiffness: 181.9, yield_m: 3.194e-4}}"] if "hyst" in controller else []
    case = load_case(case=case_name, overrides=[f"control.velocity={velocity}", *plant, *hyst])
    c = case.control
    names = [a.name for a in case.axes]
    C1, C2, _ = reference_amplitude(case, 0, 1.0)
    t = signals.sample_times(3.0, TS)
    xr = np.full((len(t), len(names)), c.hold_m)
    xr[:, 0] = signals.sinusoid_reference(t, C1, C2, 1.0)
    ref = Reference.from_samples(xr, TS)

    def parts() -> tuple[list, list]:
        return (
            [make_controller(case, i, controller) for i in range(len(names))],
            [
                RheologicalObserver(a.model.parameters(), TS, make_velocity(c.velocity, TS, c.velocity_bandwidth_hz))
                for a in case.axes
            ],
        )

    ctls, obs = parts()
    with open_rig(case) as rig:
        seg = run_closed_loop(rig, ctls, obs, ref)
    fast = fast_closed_loop(SimRig(case), *parts(), ref)
    assert fast.completed == len(t)
    np.testing.assert_array_equal(fast.x, seg["x"])
    np.testing.assert_array_equal(fast.u, seg["u"])
    np.testing.assert_array_equal(fast.delta, seg["delta"])
    assert fast.saturated.tolist() == [k.saturated for k in ctls]
