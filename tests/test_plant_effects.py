"""The simulated plant's effects beyond eq. (4) (the `lab` and `paper` profiles) against an independent
LSODA integration of the same equations written out here, and their defining properties."""

from __future__ import annotations

import numpy as np
import pytest
from zoh import held_input_solution

from dea_cli import signals
from dea_cli.config import load_case
from dea_cli.model import ModelParameters
from dea_cli.sim.plant import PlantArrays, Stepper, simulate_plant

TS = 1e-3
EXTRA = [(40.0, 0.09), (20.0, 600.0)]  # (k, eta) per extra unit
CUBIC = 6e7
SECOND = (0.002, 30.0, 0.02)  # m2, k2, c2
HYST = (150.0, 1e-4)  # stiffness, yield displacement
DRIFT = (0.3, 2.0, 5.0, -0.2)  # gain, time constant, voltage, stiffness gain
RC = 4e-4  # the electrodes' RC, s


def _plant_rhs(t: float, y: np.ndarray, mps: list[ModelParameters], u: np.ndarray, kappa: np.ndarray) -> np.ndarray:
    """Every effect written out again: per axis [x, v, z (model's, then extra), y2, w2, h, e, d] (e: the film's
    voltage behind the electrodes' RC, charged from the amplifier's u)."""
    n = len(mps)
    nz = len(mps[0].k) + len(EXTRA)
    ys = y.reshape(n, 7 + nz)
    dy = np.zeros_like(ys)
    fa = np.zeros(n)
    for i, mp in enumerate(mps):
        x, e, d = ys[i, 0], ys[i, 5 + nz], ys[i, 6 + nz]
        fa[i] = e**2 * (mp.a * x * x + mp.b * x + mp.c) * (1 + DRIFT[0] * d)
        dy[i, 5 + nz] = (u[i] - e) / RC
        dy[i, 6 + nz] = ((e / DRIFT[2]) ** 2 - d) / DRIFT[1]
    for i, mp in enumerate(mps):
        x, v = ys[i, 0], ys[i, 1]
        k = np.array([*mp.k, *(e[0] for e in EXTRA)])
        eta = np.array([*mp.eta, *(e[1] for e in EXTRA)])
        z = ys[i, 2 : 2 + nz]
        y2, w2, h = ys[i, 2 + nz], ys[i, 3 + nz], ys[i, 4 + nz]
        spring2 = SECOND[1] * (x - y2) + SECOND[2] * (v - w2)
        p = mp.p * (1 + DRIFT[3] * ys[i, 6 + nz])
        force = fa[i] + kappa[i] @ fa - mp.eta0 * v - p * x - mp.q * x * x - CUBIC * x**3 - k @ z
        force -= spring2 + HYST[0] * h
        beta = 1 / (2 * HYST[1])
        dy[i, 0], dy[i, 1] = v, force / mp.m
        dy[i, 2 : 2 + nz] = v - k / eta * z
        dy[i, 2 + nz], dy[i, 3 + nz] = w2, spring2 / SECOND[0]
        dy[i, 4 + nz] = v - beta * (abs(v) * h + v * abs(h))
    return dy.ravel()


def _plant(mps: list[ModelParameters], kappa: np.ndarray) -> PlantArrays:
    n = len(mps)
    return PlantArrays.from_models(
        mps,
        cubic=[CUBIC] * n,
        second_mode=[SECOND] * n,
        extra_units=[EXTRA] * n,
        kappa=kappa,
        hysteresis=[HYST] * n,
        drift=[DRIFT] * n,
        electrode_rc=[RC] * n,
    )


@pytest.mark.slow
def test_every_effect_matches_an_independent_integration() -> None:
    case = load_case(case="2dof")
    mps = [a.model.parameters() for a in case.axes]
    kappa = np.array([[0.0, 0.02], [0.03, 0.0]])
    t = signals.sample_times(1.5, TS)
    u = np.column_stack([signals.sinusoid_voltage(t, 1.5, 2.5, f) for f in (2.0, 3.0)])
    plant = _plant(mps, kappa)
    got = simulate_plant(plant, u, TS)
    y = np.zeros(plant.n_axes * plant.n_states)
    ref = held_input_solution(lambda t, y, uk: _plant_rhs(t, y, mps, uk, kappa), y, u, TS)
    ref = list(ref.reshape(len(ref), plant.n_axes, -1))
    ref_x = np.array(ref)[:, :, 0]
    stroke = np.ptp(ref_x, axis=0)
    assert np.all(np.max(np.abs(got[:, :, 0] - ref_x), axis=0) < 1e-3 * stroke)
    np.testing.assert_allclose(got[-1, :, -1], np.array(ref)[-1, :, -1], rtol=1e-6)  # the drift level
    np.testing.assert_allclose(got[:, :, -2], np.array(ref)[:, :, -2], atol=1e-9)  # the film's voltage


def test_hysteresis_saturates_at_its_yield_and_is_rate_independent() -> None:
    mp = load_case(case="planar").axes[0].model.parameters()
    quasi = ModelParameters(mp.m, 0.0, mp.p, 0.0, 0.0, 0.0, mp.c, [], [])  # no viscous part: only Bouc-Wen is lossy
    plant = PlantArrays.from_models([quasi], hysteresis=[HYST])
    H = plant.n_states - 3  # h: before the film's voltage and the drift level
    areas = []
    for f in (0.05, 0.2):
        t = signals.sample_times(3 / f, TS)
        u = signals.sinusoid_voltage(t, 2.0, 3.0, f)
        s = simulate_plant(plant, u, TS)[1:, 0]
        assert np.max(np.abs(s[:, H])) <= HYST[1] * (1 + 1e-9)  # |h| <= yield
        last = t >= 2 / f
        x, force = s[last, 0], HYST[0] * s[last, H]
        areas.append(abs(np.trapezoid(force, x)))  # energy lost per cycle in the hysteretic spring
    assert areas[0] > 0 and abs(areas[1] / areas[0] - 1) < 0.02


def test_the_drift_level_is_kept_when_the_actuator_is_brought_to_rest() -> None:
    mp = load_case(case="planar").axes[0].model.parameters()
    st = Stepper(PlantArrays.from_models([mp], drift=[DRIFT]), TS)
    for _ in range(2000):  # 2 s at 5 kV: d -> 1 - exp(-1)
        st.step(np.array([5.0]))
    d = float(st.state[0, -1])
    assert abs(d - (1 - np.exp(-1))) < 1e-3
    st.reset()
    assert st.state[0, -1] == d and not st.state[0, :-1].any()


def test_a_drifted_actuator_rests_where_its_drifted_force_meets_its_drifted_spring() -> None:
    """Held at U until d -> 1: U^2 (a x^2 + b x + c)(1 + gain) = p (1 + stiffness_gain) x + q x^2 (no units)."""
    mp = load_case(case="planar").axes[0].model.parameters()
    bare = ModelParameters(mp.m, 5.0, mp.p, mp.q, mp.a, mp.b, mp.c, [], [])  # damped near critically
    u_kv, drift = 4.0, (0.2, 0.5, 4.0, -0.2)
    x = simulate_plant(PlantArrays.from_models([bare], drift=[drift]), np.full((8000, 1), u_kv), TS)[-1, 0, 0]
    g, gp = 1 + drift[0], 1 + drift[3]
    residual = u_kv**2 * (mp.a * x * x + mp.b * x + mp.c) * g - mp.p * gp * x - mp.q * x * x
    assert abs(residual) < 1e-6 * mp.p * abs(x)
    x0 = simulate_plant(PlantArrays.from_models([bare]), np.full((8000, 1), u_kv), TS)[-1, 0, 0]
    assert x > 1.3 * x0  # a force 20% up on a spring 20% down: a real change, not rounding


def test_twin_and_lab_plants_are_unchanged_by_the_new_effects() -> None:
    """Effects left at zero cost nothing: the plant of every case equals eq. (4)'s own (twin) or the lab's."""
    for name in ("planar", "2dof"):
        case = load_case(case=name)
        mps = [a.model.parameters() for a in case.axes]
        u = np.full((300, len(mps)), 3.0)
        base = simulate_plant(PlantArrays.from_models(mps), u, TS)
        off = PlantArrays.from_models(mps, hysteresis=[(0.0, 0.0)] * len(mps), drift=[(0.0, 0.0, 0.0)] * len(mps))
        np.testing.assert_array_equal(simulate_plant(off, u, TS), base)


def test_an_electrode_rc_far_below_the_sample_time_is_the_plain_voltage() -> None:
    """RC lags the film's voltage: 20 us behind a 1 ms sample moves the actuator by a tiny fraction of its stroke
    (the sub-steps resolve it), 1 ms lags it visibly; the steady state is the same."""
    mp = load_case(case="planar").axes[0].model.parameters()
    t = signals.sample_times(3.0, TS)
    u = signals.sinusoid_voltage(t, 2.0, 2.0, 2.0)[:, None]
    plain = simulate_plant(PlantArrays.from_models([mp]), u, TS)[:, 0, 0]
    stroke = np.ptp(plain)
    fast = simulate_plant(PlantArrays.from_models([mp], electrode_rc=[2e-5]), u, TS)[:, 0, 0]
    slow = simulate_plant(PlantArrays.from_models([mp], electrode_rc=[1e-3]), u, TS)[:, 0, 0]
    assert np.max(np.abs(fast - plain)) < 2e-3 * stroke
    assert np.max(np.abs(slow - plain)) > 10 * np.max(np.abs(fast - plain))
    held = np.full((3000, 1), 3.0)
    ends = [simulate_plant(PlantArrays.from_models([mp], electrode_rc=[rc]), held, TS)[-1, 0, 0] for rc in (0, 1e-3)]
    assert abs(ends[1] / ends[0] - 1) < 1e-6
