"""Excitation voltages, reference trajectories and the characterization figures of merit."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dea_cli import signals
from dea_cli.errors import DataError
from dea_cli.io.tables import read_trajectory_csv
from dea_cli.signals import analysis

TS = 1e-3


def test_sweep_is_eq31_as_printed_and_its_true_frequency() -> None:
    A1, A2, f1, f2, T = 2.0, 3.0, 0.1, 15.0, 150.0
    t = signals.sample_times(T, TS)
    u = signals.sweep_voltage(t, A1, A2, f1, f2, T)
    np.testing.assert_allclose(u, A1 * np.sin(np.pi * t * ((f2 - f1) / T * t + f1) - np.pi / 2) + A2)
    assert u[0] == pytest.approx(A2 - A1) and u.min() >= A2 - A1 - 1e-12 and u.max() <= A1 + A2 + 1e-12
    # instantaneous frequency = d(phase)/dt / (2 pi), by finite differences of the printed phase
    phase = np.pi * t * ((f2 - f1) / T * t + f1)
    f_num = np.gradient(phase, t) / (2 * np.pi)
    f_inst = signals.sweep_instantaneous_frequency(t, f1, f2, T)
    np.testing.assert_allclose(f_inst[1:-1], f_num[1:-1], rtol=1e-6)
    assert f_inst[0] == pytest.approx(f1 / 2) and f_inst[-1] == pytest.approx(f2 - f1 / 2, rel=1e-4)


def test_eq32_and_eq34_start_at_their_minimum() -> None:
    t = signals.sample_times(2.0, TS)
    u = signals.sinusoid_voltage(t, 2.0, 3.0, 1.0)
    assert u[0] == pytest.approx(1.0) and u[500] == pytest.approx(5.0) and u[1000] == pytest.approx(1.0)
    x = signals.sinusoid_reference(t, 1e-3, 2e-3, 0.5)
    assert x[0] == pytest.approx(1e-3) and x[1000] == pytest.approx(3e-3)


def test_triangle_respects_its_slope() -> None:
    t = signals.sample_times(10.0, TS)
    x = signals.triangle(t, 0.5e-3, 2.5e-3, slope=2e-3)  # 2 mm/s, the conical DEA's limit
    assert x.min() == pytest.approx(0.5e-3) and x.max() == pytest.approx(2.5e-3, abs=2e-6)
    assert np.max(np.abs(np.diff(x))) / TS <= 2e-3 * (1 + 1e-9)
    with pytest.raises(ValueError):
        signals.triangle(t, 1.0, 0.5, 1.0)


def test_changing_sine_amplitude_and_frequency() -> None:
    t = signals.sample_times(20.0, TS)
    x = signals.changing_sine(t, 2e-3, (0.5e-3, 1.5e-3), (0.2, 1.0))
    first, last = x[:5000], x[-2000:]
    assert (first.max() - first.min()) / 2 < 0.8e-3 < (last.max() - last.min()) / 2
    crossings = np.flatnonzero(np.diff(np.sign(x - 2e-3)) != 0)
    gaps = np.diff(crossings)
    assert gaps[0] > 2 * gaps[-1]  # the half-period shrinks as the frequency rises


def test_steps_and_tabulated() -> None:
    t = signals.sample_times(3.0, TS)
    s = signals.steps(t, [0.0, 1e-3, 2e-3], [1.0, 1.0, 1.0])
    assert s[999] == 0 and s[1000] == 1e-3 and s[2500] == 2e-3
    y = signals.tabulated(t, np.array([0.0, 3.0]), np.array([0.0, 3e-3]))
    np.testing.assert_allclose(y, t * 1e-3)
    with pytest.raises(ValueError):
        signals.tabulated(t, np.array([0.0, 0.0]), np.array([1.0, 2.0]))


def test_trajectory_csv(tmp_path: Path) -> None:
    p = tmp_path / "ref.csv"
    p.write_text("t,x,y\n0,0,1\n1,2,3\n2,4,5\n")
    t, v, names = read_trajectory_csv(p, x_unit="mm")
    np.testing.assert_allclose(t, [0, 1, 2])
    np.testing.assert_allclose(v, [[0, 1e-3], [2e-3, 3e-3], [4e-3, 5e-3]])
    assert names == ["x", "y"]
    for text, why in (
        ("a,b\n1,2\n3,4\n", "time column"),
        ("t,x\n0,1\n0,2\n", "increase"),
        ("t,x\n0,1\n1,q\n", "line 3: not a number"),
        ("t,x\n0,1\n1,nan\n", "finite"),
        ("t,x\n0,1\n", "at least 2 data rows"),
        ("t,x\n0,1\n1,2\n", "allowed are m, mm, um"),
    ):
        p.write_text(text)
        with pytest.raises(DataError, match=why):
            read_trajectory_csv(p, x_unit="in" if "allowed" in why else "m")


def test_trajectory_csv_as_a_lab_writes_it(tmp_path: Path) -> None:
    """Semicolons, decimal commas, a byte-order mark and units in the header: t in ms, x in mm, y in um."""
    p = tmp_path / "ref.csv"
    p.write_bytes("\ufeffTime [ms];x (mm);y_um\n0;0,5;100\n1;1,5;200\n2;2,5;300\n".encode())
    t, v, names = read_trajectory_csv(p, x_unit="m", Ts=1e-3)
    np.testing.assert_allclose(t, [0, 1e-3, 2e-3])
    np.testing.assert_allclose(v, [[0.5e-3, 100e-6], [1.5e-3, 200e-6], [2.5e-3, 300e-6]])
    assert names == ["x (mm)", "y_um"]
    p.write_text("t;x\n0;1\n1;2\n2;3\n")  # seconds by default: 1000 samples per step looks like ms
    with pytest.raises(DataError, match="looks like milliseconds"):
        read_trajectory_csv(p, Ts=1e-3)


def test_amplitude_frequency_recovers_a_known_response() -> None:
    """A synthetic sweep response whose amplitude is a known function of the instantaneous frequency."""
    f1, f2, T = 0.1, 12.0, 120.0
    t = signals.sample_times(T, TS)
    f_inst = signals.sweep_instantaneous_frequency(t, f1, f2, T)
    gain = 1e-3 * (1 + 2 * np.exp(-(((f_inst - 6.0) / 0.5) ** 2)))  # a resonance at 6 Hz
    x = 2e-3 + gain * np.sin(np.pi * t * ((f2 - f1) / T * t + f1) - np.pi / 2)
    freq, amp = analysis.amplitude_frequency(t, x, f1, f2, T)
    truth = 1e-3 * (1 + 2 * np.exp(-(((freq - 6.0) / 0.5) ** 2)))
    assert np.max(np.abs(amp - truth)) < 0.02 * truth.max()
    res = analysis.resonances(freq, amp)
    assert len(res) == 1 and abs(res[0] - 6.0) < 0.1
    # against the nominal f1..f2 axis the peak would sit at 6 + f1/2 Hz: the true frequency matters
    assert freq[0] < 0.6 and freq[-1] > f2 - f1 / 2 - 0.2  # the first cycle, from rest, is skipped


def test_loop_area_and_creep_of_known_signals() -> None:
    f = 1.0
    t = signals.sample_times(3.0, TS)
    u = 3 + 2 * np.cos(2 * np.pi * f * t)
    x = 1e-3 * np.sin(2 * np.pi * f * t) + 1e-4 * t  # an ellipse (area pi * 2 * 1e-3) drifting by 1e-4 m/s
    assert analysis.hysteresis_loop_area(u, 1e-3 * np.sin(2 * np.pi * f * t), f, TS) == pytest.approx(
        np.pi * 2 * 1e-3, rel=1e-4
    )
    assert analysis.creep_drift(x, f, TS) == pytest.approx(2e-4, rel=1e-3)
    assert analysis.stroke(np.array([1.0, -2.0, 0.5])) == 3.0
