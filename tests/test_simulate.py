"""Both integrators (the model's ETDRK4, the plant's RK4) against an independent integration (LSODA);
equilibria, creep, hysteresis, coupling."""

from __future__ import annotations

import numpy as np
import pytest
from zoh import held_input_solution

from dea_cli import signals
from dea_cli.backends.sim import plant_arrays
from dea_cli.config import load_case
from dea_cli.model import ModelParameters, force_decomposition, rhs, static_equilibrium
from dea_cli.model.integration import simulate_batch, simulate_states
from dea_cli.signals import analysis
from dea_cli.sim.plant import PlantArrays, Stepper, simulate_plant, substeps_for
from dea_cli.workflows.forces import replay_states

TS = 1e-3
AXES = [("planar", 0), ("conical", 0), ("mes", 0), ("2dof", 0), ("2dof", 1)]


def _model(case: str, i: int) -> ModelParameters:
    return load_case(case=case).axes[i].model.parameters()


def _eq4(t: float, y: np.ndarray, mp: ModelParameters, u: float) -> np.ndarray:
    """Eq. (4) written out again, independently of dea_cli.model."""
    x, v, z = y[0], y[1], y[2:]
    k, eta = np.array(mp.k), np.array(mp.eta)
    acc = (u * u * (mp.a * x * x + mp.b * x + mp.c) - mp.eta0 * v - mp.p * x - mp.q * x * x - k @ z) / mp.m
    return np.concatenate(([v, acc], v - k / eta * z))


def _radau_zoh(mp: ModelParameters, u: np.ndarray) -> np.ndarray:
    """Reference: LSODA restarted on every sample interval with the voltage held (tests/zoh.py)."""
    y0 = np.zeros(2 + mp.rheological_units)
    return held_input_solution(lambda t, y, uk: _eq4(t, y, mp, float(uk)), y0, u, TS)[:, 0]


@pytest.mark.parametrize(("case", "i"), AXES)
@pytest.mark.parametrize(
    ("f", "duration"),
    [pytest.param(0.1, 2.0, marks=pytest.mark.slow), pytest.param(1.0, 1.0, marks=pytest.mark.slow), (10.0, 0.3)],
)
def test_matches_an_independent_solver_within_1e4_of_stroke(case: str, i: int, f: float, duration: float) -> None:
    mp = _model(case, i)
    si = load_case(case=case).experiments.sinusoid
    u = signals.sinusoid_voltage(signals.sample_times(duration, TS), si.B1, si.B2, f)
    ref = _radau_zoh(mp, u)
    stroke = ref.max() - ref.min()
    x_model = simulate_states(mp, u, TS)[:, 0]  # ETDRK4, one step per sample
    x_plant = simulate_plant(PlantArrays.from_models([mp]), u, TS)[:, 0, 0]  # RK4 of the simulated rig
    assert np.max(np.abs(x_model - ref)) < 1e-4 * stroke
    assert np.max(np.abs(x_plant - ref)) < 1e-4 * stroke


def test_one_step_per_sample_is_stable_for_mes_fast_unit() -> None:
    mp = _model("mes", 0)
    assert mp.time_constants[0] < TS  # unit 1 relaxes faster than a sample
    assert substeps_for(PlantArrays.from_models([mp]), TS) == 1
    # a much longer sample makes the plant's RK4 sub-step instead of blowing up; the model's ETD is exact
    assert substeps_for(PlantArrays.from_models([mp]), 0.01) > 1
    u = np.full(20000, 4.0)
    xs = static_equilibrium(mp, 4.0)
    for x in (simulate_plant(PlantArrays.from_models([mp]), u, 0.01)[:, 0, 0], simulate_states(mp, u, 0.01)[:, 0]):
        assert np.all(np.isfinite(x)) and abs(x[-1] - xs) < 0.02 * xs


def test_model_rhs_is_eq4() -> None:
    mp = _model("2dof", 1)
    y = np.array([1e-3, 2e-3, 1e-4, -2e-4, 3e-4, 5e-5])
    np.testing.assert_allclose(rhs(mp, y, 3.0), _eq4(0.0, y, mp, 3.0), rtol=1e-14)


@pytest.mark.parametrize(("case", "i"), AXES)
def test_static_equilibrium_at_steady_state(case: str, i: int) -> None:
    """p x + q x^2 = U^2 (a x^2 + b x + c) once every unit that matters has relaxed."""
    mp = _model(case, i)
    U = 4.0
    xs = static_equilibrium(mp, U)
    assert abs(mp.p * xs + mp.q * xs**2 - U**2 * (mp.a * xs**2 + mp.b * xs + mp.c)) < 1e-12
    # units with k_i / p below 1e-3 shift x by less than that fraction; relax the others 12 times over
    tau = max(t for t, k in zip(mp.time_constants, mp.k) if k / mp.p > 1e-3)
    Ts = 0.01 if tau > 50 else TS
    n = int(12 * tau / Ts) + 1
    slow = sum(k for k in mp.k if k / mp.p <= 1e-3) / mp.p
    for x in (
        simulate_states(mp, np.full(n, U), Ts)[:, 0],
        simulate_plant(PlantArrays.from_models([mp]), np.full(n, U), Ts)[:, 0, 0],
    ):
        assert abs(x[-1] - xs) < (2e-4 + slow) * abs(xs)
    # the equilibrium is a fixed point of both discrete maps
    y0 = np.zeros(2 + mp.rheological_units)
    y0[0] = xs
    assert np.max(np.abs(simulate_states(mp, np.full(2000, U), TS, state0=y0)[:, 0] - xs)) < 1e-9 * abs(xs)
    s0 = np.zeros((1, 4 + mp.rheological_units))
    s0[0, 0] = xs
    s = simulate_plant(PlantArrays.from_models([mp]), np.full(2000, U), TS, state0=s0)
    assert np.max(np.abs(s[:, 0, 0] - xs)) < 1e-9 * abs(xs)


@pytest.mark.parametrize(("case", "i"), AXES)
def test_creep_after_a_voltage_step(case: str, i: int) -> None:
    """A step of voltage gives a displacement that keeps growing for seconds (slow rheological units)."""
    mp = _model(case, i)
    x = simulate_states(mp, np.full(20000, 3.0), TS)[:, 0]
    at = x[[1000, 2000, 5000, 20000]]  # 1, 2, 5, 20 s: after the mechanical transient
    assert np.all(np.diff(at) > 0)
    assert at[-1] - at[0] > 1e-3 * at[0]  # a real drift, far above rounding


@pytest.mark.parametrize(("case", "i"), AXES)
def test_hysteresis_loop_area_grows_with_frequency(case: str, i: int) -> None:
    """Rate-dependent hysteresis: the x-U loop widens from 0.05 to 0.1 to 1 Hz on every axis.

    (The loss of a chain of Maxwell units is a sum of peaks at f = 1 / (2 pi tau_i), so between decades it
    need not rise at every frequency: DEA-MES, with tau_3 = 1.8 s, dips near 0.2 Hz.)
    """
    c = load_case(case=case)
    mp = c.axes[i].model.parameters()
    si = c.experiments.sinusoid
    areas = []
    for f in (0.05, 0.1, 1.0):
        t = signals.sample_times(max(5.0 / f, 5.0), TS)
        u = signals.sinusoid_voltage(t, si.B1, si.B2, f)
        x = simulate_states(mp, u, TS)[:-1, 0]
        areas.append(analysis.hysteresis_loop_area(u, x, f, TS))
    assert areas[0] < areas[1] < areas[2], areas


def test_2dof_cross_coupling_tens_of_micrometres() -> None:
    """Exciting X with eq. (32) moves Y by tens of micrometres (Table V's open-loop C_m: 24-80 um)."""
    c = load_case(case="2dof")
    si = c.experiments.sinusoid
    plant = plant_arrays(c)
    for f in (0.1, 1.0):
        t = signals.sample_times(max(3 / f, 10.0), TS)
        for axis in (0, 1):
            u = np.zeros((len(t), 2))
            u[:, axis] = signals.sinusoid_voltage(t, si.B1, si.B2, f)
            s = simulate_plant(plant, u, TS)
            other = np.max(np.abs(s[:, 1 - axis, 0]))
            assert 10e-6 < other < 150e-6, (f, axis, other)
    # without the configured coupling the axes are independent, as in eq. (4)
    uncoupled = PlantArrays.from_models([a.model.parameters() for a in c.axes])
    u = np.zeros((2000, 2))
    u[:, 0] = 3.0
    assert np.all(simulate_plant(uncoupled, u, TS)[:, 1, 0] == 0.0)


@pytest.mark.slow
def test_batch_equals_single_runs() -> None:
    base = _model("conical", 0)
    sets = [
        ModelParameters(base.m, base.eta0, base.p * s, base.q, base.a, base.b, base.c * s, base.k, base.eta)
        for s in (0.8, 1.0, 1.3)
    ]
    u = signals.sinusoid_voltage(signals.sample_times(2.0, TS), 2, 3, 1.0)
    xb = simulate_batch(sets, u, TS)
    for j, mp in enumerate(sets):
        np.testing.assert_allclose(xb[j], simulate_states(mp, u, TS)[:, 0], rtol=0, atol=1e-15)


def test_stepper_equals_record_integration() -> None:
    plant = plant_arrays(load_case(case="2dof"))
    u = np.column_stack([np.linspace(0, 4, 500), np.linspace(4, 1, 500)])
    ref = simulate_plant(plant, u, TS)
    st = Stepper(plant, TS)
    for k in range(len(u)):
        st.step(u[k])
    np.testing.assert_allclose(st.state, ref[-1], rtol=0, atol=1e-15)


def test_force_decomposition_balances_inertia() -> None:
    """The force terms of eq. (4) add up to m x'' (checked by differentiating the replayed velocity)."""
    mp = _model("mes", 0)
    u = signals.sinusoid_voltage(signals.sample_times(2.0, TS), 2, 3, 1.0)
    st = replay_states(mp, u, TS)
    fd = force_decomposition(mp, st[:, 0], st[:, 1], st[:, 2:], u)
    acc = np.array([rhs(mp, st[k], u[k])[1] for k in range(len(u))])
    np.testing.assert_allclose(fd.inertial, mp.m * acc, rtol=1e-9, atol=1e-12)
    rms = {k: float(np.sqrt(np.mean(v**2))) for k, v in fd.as_dict().items()}
    assert rms["actuation"] > 0 and rms["elastic"] > 0 and rms["viscoelastic"] > 0


def test_the_compiled_slots_follow_the_models_parameter_order() -> None:
    """The plant's and the compiled controller's vectors take eq. (4)'s scalars in ModelParameters order."""
    from dea_cli.control.kernels import CtlSlot
    from dea_cli.model import SCALAR_NAMES
    from dea_cli.model.kernels import PlantSlot

    assert [s.name.lower() for s in PlantSlot][: len(SCALAR_NAMES)] == list(SCALAR_NAMES)
    assert min(CtlSlot) == len(SCALAR_NAMES)  # the controller's own slots start after the model's
