"""The cross-coupling of the 2-DOF DEA: the coupled model against an independent integration, its identification
from the records that drive one axis, its place in the config, and the EERLSMC that cancels it (the compiled loop
and the exported C against the loop through the hardware-abstraction layer)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fastcases import IDENTIFY_QUICK, SINUSOID_1S
from typer.testing import CliRunner
from zoh import held_input_solution

from dea_cli.backends import open_rig
from dea_cli.cli import app
from dea_cli.config import load_case
from dea_cli.errors import ConfigError
from dea_cli.identify.coupling import identify_coupling
from dea_cli.model import ModelParameters
from dea_cli.model.integration import simulate_coupled
from dea_cli.results import Run
from dea_cli.workflows.characterize import sinusoid_plan
from dea_cli.workflows.identify import coupling_records, run_identify
from dea_cli.workflows.recording import run_segments

TS = 1e-3
KAPPA = np.array([[[0.0, 0.0], [0.03, 4.0]], [[0.02, -2.5], [0.0, 0.0]]])  # (fraction, stiffness N/m) of j onto i


def _coupled_rhs(mps: list[ModelParameters], kappa: np.ndarray):
    """Eq. (4) for every axis with the coupling of the others written out: axis i feels ``kappa[i, j, 0]`` of axis
    j's actuation force U_j^2 (a_j x_j^2 + b_j x_j + c_j) and ``kappa[i, j, 1] x_j``."""
    offs = np.cumsum([0, *(2 + len(mp.k) for mp in mps)])

    def rhs(t: float, y: np.ndarray, uk: np.ndarray) -> np.ndarray:
        out = np.zeros_like(y)
        xs = [y[o] for o in offs[:-1]]
        fa = [uk[i] ** 2 * (mp.a * xs[i] ** 2 + mp.b * xs[i] + mp.c) for i, mp in enumerate(mps)]
        for i, mp in enumerate(mps):
            o, nz = offs[i], len(mp.k)
            x, v, z = y[o], y[o + 1], y[o + 2 : o + 2 + nz]
            k, eta = np.array(mp.k), np.array(mp.eta)
            f = fa[i] - mp.eta0 * v - mp.p * x - mp.q * x * x - k @ z
            f += sum(kappa[i, j, 0] * fa[j] + kappa[i, j, 1] * xs[j] for j in range(len(mps)) if j != i)
            out[o], out[o + 1], out[o + 2 : o + 2 + nz] = v, f / mp.m, v - k / eta * z
        return out

    return rhs, offs


def test_the_coupled_model_matches_an_independent_integration() -> None:
    mps = [a.model.parameters() for a in load_case(case="2dof").axes]
    t = np.arange(600) * TS
    u = np.stack([2.0 + 1.5 * np.sin(2 * np.pi * 2.0 * t), 1.5 + 1.0 * np.sin(2 * np.pi * 3.3 * t + 1.0)], axis=1)
    x = simulate_coupled(mps, KAPPA, u, TS)
    rhs, offs = _coupled_rhs(mps, KAPPA)
    ref = held_input_solution(rhs, np.zeros(offs[-1]), u, TS)[:, offs[:-1]]
    stroke = np.ptp(ref, axis=0)
    assert np.all(np.max(np.abs(x - ref), axis=0) < 1e-8 * stroke)
    uncoupled = simulate_coupled(mps, np.zeros((2, 2, 2)), u, TS)
    assert np.max(np.abs(x - uncoupled)) > 1e-3 * np.max(stroke)  # the coupling is there to be checked


def test_the_coupling_is_identified_from_records_driving_one_axis() -> None:
    """On the twin the axes are their models: the fraction found within 5 % of the plant's, with an interval that
    holds it; the stiffness candidate, tried, adds nothing the held-out records reward."""
    case = load_case(case="2dof", overrides=[*SINUSOID_1S, "identify.frequencies_hz=[1.0, 5.0]"])
    truth = np.array(case.plant.coupling)
    run = Run({"kind": "identify", "channels": [a.name for a in case.axes], "Ts": TS})
    plans = [*sinusoid_plan(case, [1.0, 5.0]), *sinusoid_plan(case, [2.0])]
    with open_rig(case, seed=3) as rig:
        run_segments(rig, plans, run)
    for s in run.segments:
        s.attrs["role"] = "validation" if s.attrs["frequency_hz"] == 2.0 else "fit"
    records = coupling_records(run, case)
    assert sorted({r.driven for r in records}) == [0, 1]
    fits = identify_coupling([a.model.parameters() for a in case.axes], records, stiffness_bounds=(-50.0, 50.0))
    assert {(f.onto, f.source) for f in fits} == {(0, 1), (1, 0)}
    for f in fits:
        k = truth[f.onto][f.source]
        assert f.value("fraction") == pytest.approx(k, rel=0.05)
        assert f.low95[0] < f.value("fraction") < f.high95[0]
        assert set(f.scores) == {"fraction", "fraction+stiffness"}


@pytest.mark.slow
def test_dea_identify_reports_the_coupling_within_5_percent_on_the_twin(tmp_path: Path) -> None:
    case = load_case(case="2dof", overrides=[*IDENTIFY_QUICK, "identify.frequencies_hz=[1.0, 5.0]"])
    rep = run_identify(case, trials=16, path=tmp_path / "i.h5")
    truth = np.array(case.plant.coupling)
    assert len(rep.couplings) == 2

    def static_gain(fraction: float, models: list, onto: int, source: int) -> float:
        """m of the undriven axis per kV^2 on the driven one, at rest: fraction c_source / p_onto."""
        return fraction * models[source].c / models[onto].p

    # a fraction is of the driven axis's modelled force: a quick identification's models carry a common force
    # scale a few % off (m alone fixes it), which the fraction takes up; the coupling's effect does not
    plant = [a.model for a in case.axes]
    identified = [a.model for a in rep.identified.axes]
    for f in rep.couplings:
        expected = static_gain(truth[f.onto][f.source], plant, f.onto, f.source)
        assert static_gain(f.value("fraction"), identified, f.onto, f.source) == pytest.approx(expected, rel=0.05)
        assert f.value("fraction") == pytest.approx(truth[f.onto][f.source], rel=0.15)
    assert "coupling" in rep.model_yaml and "ci95" in rep.model_yaml
    g = rep.run.groups["identify/coupling"]
    assert g.attrs["pairs"] == ["x->y", "y->x"]
    k = rep.identified.model_coupling()
    fractions = [f.value("fraction") for f in sorted(rep.couplings, key=lambda f: f.onto)]
    assert [k[0, 1, 0], k[1, 0, 0]] == pytest.approx(fractions, rel=1e-3)  # as written to the config (4 digits)
    shown = CliRunner().invoke(app, ["show", str(tmp_path / "i.h5")])  # dea show reads it back from the file
    assert shown.exit_code == 0, shown.output
    text = " ".join(shown.output.split())
    for f in rep.couplings:
        pair = f"{case.axes[f.source].name} -> {case.axes[f.onto].name}"
        assert f"coupling {pair}: fraction {100 * f.value('fraction'):.4g} % [" in text


@pytest.mark.parametrize(
    ("override", "field"),
    [
        ("axes.0.coupling={z: {fraction: 0.03}}", "axes.0.coupling.z"),
        ("axes.0.coupling={x: {fraction: 0.03}}", "axes.0.coupling.x"),
        ("axes.1.coupling={x: {fraction: 3.0}}", "axes.1.coupling.x.fraction"),
    ],
)
def test_a_malformed_coupling_is_one_clear_config_error(override: str, field: str) -> None:
    with pytest.raises(ConfigError) as e:
        load_case(case="2dof", overrides=[override])
    text = str(e.value)
    assert field in text and "2dof" in text
    assert text.count("\n") < 3


def _table_v_reference(case):  # one axis tracks 1 Hz, the other holds (Table V)
    from dea_cli.signals import excitation
    from dea_cli.signals.reference import Reference
    from dea_cli.workflows.references import reference_amplitude

    C1, C2, _ = reference_amplitude(case, 0, 1.0)
    t = excitation.sample_times(2.0, TS)
    xr = np.full((len(t), 2), case.control.hold_m)
    xr[:, 0] = excitation.sinusoid_reference(t, C1, C2, 1.0)
    return Reference.from_samples(xr, TS)


@pytest.mark.parametrize("velocity", ["alpha_beta", "backward"])
def test_the_coupled_law_compiled_reproduces_the_hal_loop_exactly(velocity: str) -> None:
    from dea_cli.backends.sim import SimRig
    from dea_cli.control.loop import run_closed_loop
    from dea_cli.sim.fastloop import fast_closed_loop, has_compiled_twin
    from dea_cli.workflows.controllers import make_controllers, make_observers

    case = load_case(case="2dof", overrides=[f"control.velocity={velocity}", "plant.profile=paper"])
    ref = _table_v_reference(case)
    ctls = make_controllers(case, "eerlsmc_coupl")
    assert all(has_compiled_twin(c) for c in ctls)
    with open_rig(case) as rig:
        seg = run_closed_loop(rig, ctls, make_observers(case), ref)
    fast = fast_closed_loop(SimRig(case), make_controllers(case, "eerlsmc_coupl"), make_observers(case), ref)
    assert fast.completed == len(ref.x)
    np.testing.assert_array_equal(fast.x, seg["x"])
    np.testing.assert_array_equal(fast.u, seg["u"])
    np.testing.assert_array_equal(fast.delta, seg["delta"])
    plain = fast_closed_loop(SimRig(case), make_controllers(case, "eerlsmc"), make_observers(case), ref)
    assert np.max(np.abs(plain.u[:, 1] - fast.u[:, 1])) > 1e-3  # the feedforward acts: the held axis differs
