"""Control of an actuator that is not its model: the extended-state observer against a known force
error, the DOB variants of the EERLSMC against the paper's law on a plant 20% off its model, and on the twin."""

from __future__ import annotations

import shlex
from pathlib import Path

import numpy as np
import pytest
from fastcases import CONTROL_QUICK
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
    assert set(r.gains) == {"lam", "K1", "K2", "omega", "omega_o", "velocity_bandwidth_hz"} and r.trials == 3
    assert tuned.control.velocity_bandwidth_hz == pytest.approx(r.gains["velocity_bandwidth_hz"])
    own = tuned.control.eerlsmc_dob["x"]
    assert own.omega_o == pytest.approx(r.gains["omega_o"]) and own.lam == pytest.approx(r.gains["lam"])
    assert tuned.control.eerlsmc["x"] == case.control.eerlsmc["x"]  # the paper's law keeps its gains


def test_the_reference_spring_variant_evaluates_eq9_springs_on_x_r() -> None:
    """eerlsmc_xr: eq. (9) written out with p x_r + q x_r^2; the rest (eta0 v, the units, the surface) on x."""
    from dea_cli.control.controllers import ControlInput
    from dea_cli.workflows.controllers import make_controller

    case = load_case(case="planar")
    ctl, mp = make_controller(case, 0, "eerlsmc_xr"), case.axes[0].model.parameters()
    s = ControlInput(x=4.1e-4, v=2e-3, viscoelastic=0.01, x_r=3.9e-4, v_r=1e-3, a_r=0.2)
    g = case.control.eerlsmc_xr["x"]
    springs = mp.p * s.x_r + mp.q * s.x_r**2
    f_hat = mp.eta0 * s.v + springs + s.viscoelastic + mp.m * (s.a_r - g.lam / g.xi * (s.v - s.v_r))
    delta = g.xi * (s.v - s.v_r) + g.lam * (s.x - s.x_r)
    sat = max(-1.0, min(1.0, delta / g.omega))
    law = g.K2 * abs(delta) ** g.gamma / (g.alpha + (1 - g.alpha) * np.exp(-g.beta * abs(delta)))
    u_r = -(g.K1 * delta + law * sat)
    u2 = (f_hat + mp.m / g.xi * u_r) / (mp.a * s.x**2 + mp.b * s.x + mp.c)
    assert ctl.u_squared(s) == pytest.approx(u2, rel=1e-12)


def test_the_reference_spring_variant_keeps_a_softer_planar_dea_near_its_reference() -> None:
    """Planar DEA, plant p 20% below the model: the paper's law cancels a spring that is not there and loses the
    reference (above 50% e_rms); with the springs on x_r (its tuned gains) the actuator's own spring acts on the
    error. On the twin it is no worse than the paper's law by more than 10% (compiled loop and HAL agree)."""
    case = load_case(case="planar")
    soft = _plant(case, "p", 0.8)
    paper, xr = _e_rms(soft, case, "eerlsmc", 1.0)[0], _e_rms(soft, case, "eerlsmc_xr", 1.0)[0]
    assert paper > 50 and xr < paper / 3
    assert _e_rms(case, case, "eerlsmc_xr", 3.0)[0] <= 1.1 * _e_rms(case, case, "eerlsmc", 3.0)[0]


def test_the_sampled_loop_check_predicts_which_gains_ring_with_the_springs_on_x_r() -> None:
    """The spectral radius of the linearized sampled loop against the simulated loop, planar DEA with the springs
    on x_r: the EERLSMC's gains with the alpha-beta velocity are refused with one clear error (radius 1.018), and
    built past the check they do ring (tens of um); with the backward difference they pass and track (< 2 um)."""
    from dea_cli.backends import open_rig
    from dea_cli.control.controllers import EERLSMC
    from dea_cli.control.loop import run_closed_loop
    from dea_cli.errors import DeaError
    from dea_cli.workflows.controllers import make_observers

    case = load_case(case="planar")
    g = case.control.retuned["x"]
    sets = [f"control.eerlsmc_xr.x.{k}={getattr(g, k)}" for k in ("lam", "K1", "K2", "omega")]
    ringing = load_case(case="planar", overrides=sets)
    ref = tracking_reference(case, 0, 1.0, 3.0)[0]
    with pytest.raises(DeaError, match=r"control\.eerlsmc_xr\.x\): the sampled loop .* spectral radius 1\.01"):
        _loop(ringing, ringing, "eerlsmc_xr", ref)
    gains = {**case.control.eerlsmc["x"].model_dump(exclude={"form"}), "lam": g.lam, "K1": g.K1, "K2": g.K2,
             "omega": g.omega}  # fmt: skip
    past = EERLSMC(case.axes[0].model.parameters(), **gains, u_max_kv=5.0, Ts=TS, spring_at="x_r")
    with open_rig(case) as rig:
        x = run_closed_loop(rig, [past], make_observers(case), ref)["x"][1000:, 0]
    assert np.std(x - ref.x[1000:, 0]) > 20e-6
    backward = load_case(case="planar", overrides=[*sets, "control.velocity=backward"])
    assert np.std(_loop(backward, backward, "eerlsmc_xr", ref).x[1000:, 0] - ref.x[1000:, 0]) < 2e-6


def test_the_sampled_loop_check_takes_a_plant_with_a_second_mode() -> None:
    """A controller built on eq. (4) checked on a plant with a second mode (its states) and eq. (4)'s observer
    units: a stiff, light mode far above the loop's bandwidth leaves the radius where it was."""
    from dea_cli.control.controllers import EERLSMC
    from dea_cli.control.stability import sampled_loop_radius
    from dea_cli.model import ModelParameters
    from dea_cli.workflows.controllers import make_observers

    case = load_case(case="planar")
    mp, g = case.axes[0].model.parameters(), case.control.eerlsmc_xr["x"]
    m2, w = 1e-3 * mp.m, 2 * np.pi * 400.0
    moded = ModelParameters(mp.m, mp.eta0, mp.p, mp.q, mp.a, mp.b, mp.c, mp.k, mp.eta, (m2, m2 * w * w, 0.2 * m2 * w))
    ctl = EERLSMC(mp, **g.model_dump(exclude={"form"}), u_max_kv=5.0, Ts=TS, form=g.form, spring_at="x_r")
    radii = [sampled_loop_radius(plant, ctl, make_observers(case)[0]) for plant in (mp, moded)]
    assert radii[1] == pytest.approx(radii[0], abs=1e-3) and radii[0] < 1.0


def test_the_sampled_loop_check_with_the_rigs_sensor_lag_agrees_with_the_simulated_loop() -> None:
    """The conical DEA's Table III loop on the `paper` profile read through a laser sensor's lag: the check puts
    it below 1 at 1 ms and above at 6.8 ms, `dea control`'s gain check warns only then, and the simulated rig
    agrees: at 6.8 ms the loop rings (U^2 clamped on a third of the samples, tens of volts of chattering)."""
    from dea_cli.workflows.control import run_control
    from dea_cli.workflows.controllers import gain_warnings, make_controller, sampled_radius

    rows = {}
    for lag in (1e-3, 6.8e-3):
        over = ["plant.profile=paper", f"plant.paper.x.sensor_lag_s={lag}", "control.gains=table_iii"]
        case = load_case(case="conical", overrides=[*over, *CONTROL_QUICK])
        radius = sampled_radius(case, 0, make_controller(case, 0, "eerlsmc"))
        warned = any("eerlsmc's sampled loop rings" in w for w in gain_warnings(case, ["eerlsmc"]))
        assert (radius >= 1.0) == warned == (lag > 2e-3), (lag, radius)
        res = run_control(case, controllers=["eerlsmc:table_iii"], frequencies=[1.0], seed=1)
        (row,) = [r for r in res.rows if r.controller != "open loop"]
        rows[lag] = row
    assert rows[6.8e-3].saturation > 0.2 > 0.02 > rows[1e-3].saturation
    assert rows[6.8e-3].chattering_v > 3 * rows[1e-3].chattering_v


@pytest.mark.slow
@pytest.mark.parametrize("leak", [0.0, 1.0])
def test_the_adaptive_estimates_do_not_drift_at_a_slow_reference(leak: float, monkeypatch: pytest.MonkeyPatch) -> None:
    """The conical `paper` actuator at 0.1 Hz, the adaptive variant after the paper's law (the film's drift has
    built up): without the leak its p and c estimates drift along what a slow reference does not excite, reach
    their bounds and the loop loses track (as bad as the open loop); with the packaged leak it tracks to a fraction
    of the paper's 0.84 %."""
    from dea_cli.control.controllers import compensated
    from dea_cli.workflows.control import run_control

    assert compensated.CompensatedGains.model_fields["adapt_leak"].default == 1.0  # the leak tested here
    init = compensated.CompensatedSMC.__init__

    def with_leak(self: compensated.CompensatedSMC, *args: object, **kw: object) -> None:
        init(self, *args, **kw)  # type: ignore[arg-type]
        self.adapt_leak = leak

    monkeypatch.setattr(compensated.CompensatedSMC, "__init__", with_leak)
    case = load_case(case="conical", overrides=["plant.profile=paper"])
    rows = run_control(case, controllers=["eerlsmc", "eerlsmc_adaptive"], frequencies=[0.1]).rows
    open_loop, adaptive = rows[0].e_rms, rows[-1].e_rms
    if leak:
        assert adaptive < 0.2
    else:
        assert adaptive > 0.5 * open_loop
