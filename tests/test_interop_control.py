"""The python-control bridge (dea_cli.interop.pycontrol) against dea's own simulation and equilibria."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

control = pytest.importorskip("control")

from dea_cli.config import load_case  # noqa: E402
from dea_cli.interop.pycontrol import linearize, nonlinear_system  # noqa: E402
from dea_cli.model import ModelParameters, static_equilibrium  # noqa: E402
from dea_cli.model.integration import simulate_states  # noqa: E402

TS = 1e-3
U0 = 3.0  # kV, the operating point of the linearizations
AXES = [("planar", 0), ("conical", 0), ("mes", 0), ("2dof", 0), ("2dof", 1)]
AXIS_IDS = [f"{c}{i}" for c, i in AXES]


def _model(case: str, i: int) -> ModelParameters:
    return load_case(case=case).axes[i].model.parameters()


def _equilibrium(mp: ModelParameters, u_kv: float) -> np.ndarray:
    """``[x0, 0, 0 .. 0]``: the static equilibrium state at ``u_kv``."""
    return np.r_[static_equilibrium(mp, u_kv), np.zeros(1 + mp.rheological_units)]


def test_signal_names() -> None:
    mp = _model("mes", 0)
    sys_nl = nonlinear_system(mp, name="mes")
    assert sys_nl.name == "mes"
    assert sys_nl.isctime()
    assert [sys_nl.input_labels, sys_nl.output_labels] == [["u"], ["x"]]
    assert sys_nl.state_labels == ["x", "v", "z1", "z2", "z3", "z4"]
    lin = linearize(mp, U0)
    assert lin.isctime()
    assert [lin.input_labels, lin.output_labels] == [["du"], ["dx"]]
    assert lin.nstates == 2 + mp.rheological_units


@pytest.mark.parametrize(("case", "axis"), AXES, ids=AXIS_IDS)
def test_nonlinear_system_matches_simulate_states(case: str, axis: int) -> None:
    """A 3 kV step from rest over 2 s: python-control's solve_ivp against dea's ETDRK4 at the sample instants."""
    mp = _model(case, axis)
    n = 2000
    t = np.arange(n + 1) * TS
    states = simulate_states(mp, np.full(n, 3.0), TS)
    ref = states[:, 0]
    resp = control.input_output_response(
        nonlinear_system(mp),
        t,
        3.0,
        0.0,
        solve_ivp_method="LSODA",
        solve_ivp_kwargs={"rtol": 1e-9, "atol": 1e-14},
    )
    x = np.asarray(resp.outputs).ravel()
    stroke = np.abs(ref).max()
    assert stroke > 1e-4  # a real transient, not a trivially small one
    assert np.abs(x - ref).max() < 1e-4 * stroke
    assert np.allclose(resp.states[:, -1], states[-1], rtol=1e-4, atol=1e-4 * stroke)  # v and z agree too


@pytest.mark.parametrize(("case", "axis"), AXES, ids=AXIS_IDS)
def test_linearize_equals_numerical_linearization(case: str, axis: int) -> None:
    mp = _model(case, axis)
    lin = linearize(mp, U0)
    num = control.linearize(nonlinear_system(mp), _equilibrium(mp, U0), U0)
    assert np.allclose(lin.A, num.A, rtol=1e-5, atol=0.0)
    assert np.allclose(lin.B, num.B, rtol=1e-5, atol=0.0)
    assert np.allclose(lin.C, num.C)
    assert np.allclose(lin.D, num.D)


def test_linearize_without_rheological_units() -> None:
    mp = ModelParameters(m=0.02, eta0=0.5, p=100.0, q=10.0, a=1.0, b=0.01, c=0.03)
    lin = linearize(mp, 2.0)
    num = control.linearize(nonlinear_system(mp), _equilibrium(mp, 2.0), 2.0)
    assert lin.nstates == 2
    assert np.allclose(lin.A, num.A, rtol=1e-5, atol=0.0)
    assert np.allclose(lin.B, num.B, rtol=1e-5, atol=0.0)


@pytest.mark.parametrize(("case", "axis"), AXES, ids=AXIS_IDS)
def test_dc_gain_is_slope_of_static_equilibrium(case: str, axis: int) -> None:
    mp = _model(case, axis)
    h = 1e-3  # kV
    slope = (static_equilibrium(mp, U0 + h) - static_equilibrium(mp, U0 - h)) / (2 * h)
    gain = float(np.squeeze(control.dcgain(linearize(mp, U0))))
    assert gain > 0
    assert np.isclose(gain, slope, rtol=1e-4, atol=0.0)


@pytest.mark.parametrize(("case", "axis"), AXES, ids=AXIS_IDS)
def test_small_signal_step_matches_nonlinear_model(case: str, axis: int) -> None:
    """0.01 kV on top of 3 kV from the equilibrium: linear step response vs the nonlinear model minus x0."""
    mp = _model(case, axis)
    du = 0.01
    n = 2000
    t = np.arange(n + 1) * TS
    xeq = _equilibrium(mp, U0)
    nonlinear = simulate_states(mp, np.full(n, U0 + du), TS, xeq)[:, 0] - xeq[0]
    linear = du * np.asarray(control.step_response(linearize(mp, U0), t).outputs).ravel()
    amplitude = np.abs(nonlinear).max()
    assert amplitude > 0.5 * du * float(np.squeeze(control.dcgain(linearize(mp, U0))))
    assert np.abs(linear - nonlinear).max() < 0.02 * amplitude


def test_package_imports_without_control() -> None:
    """``dea_cli.interop`` never imports python-control; the bridge says how to install it when it is missing."""
    code = (
        "import sys; sys.modules['control'] = None\n"  # `import control` now fails, as if not installed
        "import dea_cli.interop\n"
        "try:\n"
        "    import dea_cli.interop.pycontrol\n"
        "except ImportError as exc:\n"
        "    print(exc)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60)
    assert out.stdout.strip() == "the python-control bridge needs the control package: pip install 'dea-cli[control]'"


def test_a_second_mode_is_linearized_with_the_rest() -> None:
    """An identified model with a second mode (beyond eq. (4)): the written-out linearization equals the numerical
    one of the nonlinear system (mode included), and the mode's spring carries no force at rest, so the DC gain
    is the plain model's."""
    mp = _model("conical", 0)
    m2, w = 0.1 * mp.m, 2 * np.pi * 2.84
    mode = (m2, m2 * w * w, 0.3 * m2 * w)
    with_mode = ModelParameters(mp.m, mp.eta0, mp.p, mp.q, mp.a, mp.b, mp.c, mp.k, mp.eta, mode)
    lin = linearize(with_mode, U0)
    x_eq = np.r_[_equilibrium(mp, U0), static_equilibrium(mp, U0), 0.0]  # the mode's mass rests where x does
    num = control.linearize(nonlinear_system(with_mode), x_eq, U0)
    assert lin.nstates == 2 + mp.rheological_units + 2 and lin.state_labels[-2:] == ["y2", "w2"]
    assert np.allclose(lin.A, num.A, rtol=1e-5, atol=1e-6)
    assert np.allclose(lin.B, num.B, rtol=1e-5, atol=0.0)
    gain = float(np.squeeze(control.dcgain(lin)))
    assert np.isclose(gain, float(np.squeeze(control.dcgain(linearize(mp, U0)))), rtol=1e-9)
