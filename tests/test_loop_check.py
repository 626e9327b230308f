"""The sampled-loop check of every controller (dea_cli.control.stability): each controller's linearization at rest
against its own code run on the sampled plant, the observer bandwidth it chooses, and what `dea control` says
before arming."""

from __future__ import annotations

import numpy as np
import pytest
from fastcases import CONTROL_QUICK
from scipy.signal import cont2discrete
from typer.testing import CliRunner

from dea_cli.cli import app
from dea_cli.config import load_case
from dea_cli.control.controllers import CONTROLLERS, ControlInput, Controller
from dea_cli.control.controllers.compensated import CompensatedGains, CompensatedSMC
from dea_cli.control.controllers.pid import PID
from dea_cli.control.observer import RheologicalObserver, make_velocity
from dea_cli.control.stability import NotLinearizable, sampled_loop_map, sampled_loop_radius
from dea_cli.model import ModelParameters
from dea_cli.workflows.controllers import gain_warnings, make_controller, make_observers, observer_bandwidth

TS = 1e-3
LAG = 3e-3  # a sensor lag at which the conical DEA's Table III loop is close to ringing


def _moded(mp: ModelParameters) -> ModelParameters:
    """The conical model with a 30 Hz second mode of a tenth of its mass (five plant states more than none)."""
    m2, w = 0.1 * mp.m, 2 * np.pi * 30.0
    return ModelParameters(mp.m, mp.eta0, mp.p, mp.q, mp.a, mp.b, mp.c, mp.k, mp.eta, (m2, m2 * w * w, 0.1 * m2 * w))


def _linear_gains(name: str) -> dict[str, float]:
    """The conical Table III gains with the reaching law made linear inside a wide boundary layer (gamma -> 0,
    alpha = 1, omega = 1 with K2 / omega kept), so the controller's own code is its linearization exactly."""
    g = load_case(case="conical").control.eerlsmc["x"].model_dump()  # type: ignore[union-attr]
    g.update(gamma=1e-9, alpha=1.0, K2=g["K2"] / g["omega"], omega=1.0)
    return g


def _controller(name: str, model: ModelParameters) -> Controller:
    if name == "pid":
        return PID(0.5 * model.p / model.c, 2.0 * model.p / model.c, 0.0, 5.0, TS)
    g = _linear_gains(name)
    spec = CONTROLLERS.get(name)
    if issubclass(spec.gains, CompensatedGains):
        g["omega_o"] = 400.0
    return spec.build(model, spec.gains.model_validate(g), 5.0, TS)


def _simulated(plant: ModelParameters, ctl: Controller, obs: RheologicalObserver, v0: float, n: int) -> np.ndarray:
    """Displacement of the controller's own ``u_squared`` on ``plant`` sampled by scipy's ZOH, read through the
    sensor's lag, unclamped; about x_r = X0 > 0 for the PID (whose anti-windup needs U^2 > 0), at rest otherwise."""
    A = plant.linear_matrix()
    B = np.zeros((A.shape[0], 1))
    B[1, 0] = 1.0 / plant.m
    Ad, Bd, *_ = cont2discrete((A, B, np.eye(A.shape[0]), np.zeros((A.shape[0], 1))), TS, method="zoh")
    X0 = 1e-3 if isinstance(ctl, PID) else 0.0
    x = np.zeros(A.shape[0])
    x[0], x[1] = X0, v0
    if plant.second_mode:
        x[2 + plant.rheological_units] = X0
    ctl.reset()
    obs.reset(X0)
    if isinstance(ctl, PID):
        ctl.integral = plant.p * X0 / (plant.c * ctl.ki)  # U^2 = ki I holds x at X0
    f, b, out = X0, 1.0 - np.exp(-TS / LAG), []
    for _ in range(n):
        out.append(x[0] - X0)
        f += b * (x[0] - f)
        obs.make_step(f)
        u2 = ctl.u_squared(ControlInput(obs.x, obs.v, obs.viscoelastic_force, X0))
        if isinstance(ctl, CompensatedSMC):
            ctl._u2 = u2  # what is applied over the next sample, here unclamped
        x = Ad @ x + Bd[:, 0] * plant.c * u2
    return np.array(out)


@pytest.mark.parametrize("name", ["eerlsmc", "eerlsmc_xr", "eerlsmc_dob", "eerlsmc_dob_i", "eerlsmc_adaptive", "pid"])
def test_each_controllers_linearization_is_its_own_code_on_the_sampled_plant(name: str) -> None:
    """The check's one-sample map, started from a small velocity, follows the controller's ``u_squared`` (and
    the observer's and estimator's ``make_step``) run on the plant sampled by scipy, sample by sample, with a
    second mode in the plant and a 3 ms sensor lag."""
    case = load_case(case="conical")
    mp = case.axes[0].model.parameters()
    plant = _moded(mp)
    v0, n = 1e-7, 600  # small: the quadratic terms of eq. (4) and eq. (12) stay below the tolerance
    obs = RheologicalObserver(mp, TS, make_velocity("alpha_beta", TS, 40.0))
    ctl = _controller(name, mp)
    T = sampled_loop_map(plant, ctl, obs, LAG)
    state = np.zeros(T.shape[0])
    state[1] = v0
    linear = []
    for _ in range(n):
        linear.append(state[0])
        state = T @ state
    simulated = _simulated(plant, ctl, obs, v0, n)
    scale = np.abs(simulated).max()
    assert scale > 1e-11 and np.abs(np.array(linear) - simulated).max() < 1e-5 * scale, name


def test_the_check_says_a_discontinuous_law_has_no_linearization() -> None:
    case = load_case(case="conical")
    mp, obs = case.axes[0].model.parameters(), make_observers(case)[0]
    for name in ("smc", "supertwisting"):
        with pytest.raises(NotLinearizable, match="discontinuous"):
            sampled_loop_radius(mp, make_controller(case, 0, name), obs)


@pytest.mark.slow
def test_the_observer_bandwidth_is_half_the_highest_that_settles_and_the_simulated_rig_agrees() -> None:
    """The DEA-MES's DOB variant on the `paper` profile: with omega_o unset it is half the highest bandwidth at
    which the sampled loop settles (twice it, less 3 %, settles; twice it, plus 3 %, rings), and the simulated
    rig agrees: at that bandwidth it tracks as at a fixed 600 rad/s with less chattering (9 against 35 V), at 1.1
    times the highest it rings (hundreds of volts, U^2 clamped on 40 % of the samples)."""
    from dea_cli.workflows.control import run_control

    over = ["plant.profile=paper", *CONTROL_QUICK]
    case = load_case(case="mes", overrides=over)
    g = CompensatedGains.model_validate(case.control.gain_set("x").model_dump())  # type: ignore[union-attr]
    w = observer_bandwidth(case, 0, "eerlsmc_dob", g)
    a, obs, lag = case.axes[0], make_observers(case)[0], case.effects(case.axes[0]).sensor_lag_s

    def radius(omega_o: float) -> float:
        ctl = CompensatedSMC(a.model.parameters(), g.model_copy(update={"omega_o": omega_o}), 5.0, TS)
        return sampled_loop_radius(a.prediction_parameters(), ctl, obs, lag)

    assert 200 < w < 500 and radius(w) < 1 and radius(1.94 * w) < 1 <= radius(2.06 * w)
    rows = {}
    for omega_o in (None, 600.0, 2.2 * w):
        own = {**case.control.gain_set("x").model_dump(), "omega_o": omega_o}  # type: ignore[union-attr]
        sets = [] if omega_o is None else [f"control.eerlsmc_dob.x.{k}={v}" for k, v in own.items()]
        res = run_control(
            load_case(case="mes", overrides=[*over, *sets]), controllers=["eerlsmc_dob"], frequencies=[1.0], seed=1
        )
        rows[omega_o] = next(r for r in res.rows if r.controller != "open loop")
    assert rows[None].e_rms < 3.0 and rows[None].e_rms < 1.1 * rows[600.0].e_rms
    assert rows[None].chattering_v < 0.5 * rows[600.0].chattering_v
    assert rows[2.2 * w].chattering_v > 10 * rows[None].chattering_v and rows[2.2 * w].saturation > 0.4


def test_control_warns_before_arming_naming_a_gain_set_that_settles_or_saying_none_does() -> None:
    """The conical DEA's retuned set rings with the `paper` profile's sensor lag (about 1 ms) and Table III
    settles there; on the 2-DOF DEA's lab profile no EERLSMC set settles on axis X. `--analyze` runs the check for
    every controller of the registry."""
    conical = load_case(case="conical", overrides=["plant.profile=paper"])
    lag_ms = 1e3 * conical.plant.paper["x"].sensor_lag_s
    (w,) = [w for w in gain_warnings(conical, ["eerlsmc:retuned"]) if "sampled loop" in w]
    assert f"rings with the rig's {lag_ms:.3g} ms sensor lag" in w and "eerlsmc:table_iii settles there" in w
    assert "plant.paper.x.sensor_lag_s" in w
    two = load_case(case="2dof", overrides=["plant.profile=lab"])
    (w,) = [w for w in gain_warnings(two, ["eerlsmc:table_iii"]) if "sampled loop" in w]
    assert w.startswith("axis x:") and "no gain set of the EERLSMC settles there" in w
    res = CliRunner().invoke(app, ["control", "--case", "conical", "--profile", "paper", "--analyze"])
    assert res.exit_code == 0, res.output
    text = " ".join(res.output.split())
    for name in CONTROLLERS.names():
        assert f"{name}, axis x:" in text
    assert "smc, axis x: a discontinuous reaching law" in text
    assert "eerlsmc_dob, axis x: spectral radius" in text and "observer bandwidth omega_o =" in text


@pytest.mark.parametrize("form", ["printed", "delta_rate"])
def test_the_reaching_time_bound_of_analyze_takes_the_forms_weight(form: str) -> None:
    """Eq. (27) is written for delta' = U_R; as printed, eq. (12) gives delta' = (xi / m) U_R, so its K2 is the
    law's times xi / m there (the conical DEA: a T_R six times longer than K2 as written says)."""
    from dea_cli.control.controllers.sliding import reaching_time_bound
    from dea_cli.workflows.controllers import analyze, control_section

    case = load_case(case="conical", overrides=["control.gains=table_iii", f"control.eerlsmc.x.form={form}"])
    e, m = control_section(case).gain_set("x"), case.axes[0].model.m
    row = analyze(case)[0]
    k2 = e.K2 * e.xi / m if form == "printed" else e.K2
    assert row["T_R_s"] == pytest.approx(reaching_time_bound(row["delta0"], k2, e.alpha, e.beta, e.gamma), rel=1e-12)
