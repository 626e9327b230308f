"""The command line end to end, on the simulated rig."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from fastcases import NO_SWEEP, SINUSOID_1S, set_options
from typer.testing import CliRunner

from dea_cli.cli import app
from dea_cli.errors import DataError
from dea_cli.io.runfile import read_run

ROOT = Path(__file__).resolve().parents[1]
SHORT = set_options(SINUSOID_1S)
runner = CliRunner()


def _run(*args: str) -> object:
    result = runner.invoke(app, list(args))
    assert result.exit_code == 0, result.output
    return result


def _only(out: Path, suffix: str) -> Path:
    files = sorted(out.glob(f"*{suffix}"))
    assert len(files) == 1, files
    return files[0]


def test_sinusoid_from_config_file(tmp_path: Path) -> None:
    res = _run(
        "sinusoid", str(ROOT / "configs" / "conical.yaml"), "--freq", "1", "--freq", "5", *SHORT, "--out", str(tmp_path)
    )
    h5 = _only(tmp_path, ".h5")
    assert h5.name.startswith("sinusoid-conical-") and h5.with_suffix(".png").stat().st_size > 10_000
    assert "stroke" in res.output and "sinusoidal voltages" in res.output
    run = read_run(h5)
    assert run.attrs["status"] == "complete" and run.attrs["command"].startswith("dea ")
    assert [s.attrs["frequency_hz"] for s in run.segments] == [1.0, 5.0]


def test_packaged_case_from_any_directory(tmp_path: Path) -> None:
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        _run("sinusoid", "--case", "mes", "--freq", "0.5", "--freq", "2", *SHORT, "--no-plot")
    finally:
        os.chdir(cwd)
    run = read_run(_only(tmp_path / "runs", ".h5"))
    assert run.attrs["case"] == "mes" and len(run.segments) == 2


def test_set_overrides_any_field(tmp_path: Path) -> None:
    _run(
        "sinusoid",
        "--case",
        "planar",
        "--freq",
        "2",
        *SHORT,
        "--no-plot",
        "--out",
        str(tmp_path),
        "--set",
        "plant.sensor.noise_std=0",
        "--seed",
        "7",
    )
    run = read_run(_only(tmp_path, ".h5"))
    s = run.segments[0].data
    assert np.max(np.abs(s["x"] - s["x_true"])) <= 0.04 / 2**16  # only ADC rounding left
    assert run.attrs["seed"] == 7 and "noise_std: 0" in run.attrs["config_yaml"]


def test_sweep_2dof_each_axis_and_figure(tmp_path: Path) -> None:
    res = _run(
        "sweep",
        "--case",
        "2dof",
        "--set",
        "experiments.sweep.T=20",
        "--set",
        "experiments.sweep.f2=8",
        "--out",
        str(tmp_path),
    )
    run = read_run(_only(tmp_path, ".h5"))
    assert [s.attrs["axis"] for s in run.segments] == ["x", "y"]
    assert _only(tmp_path, ".png").stat().st_size > 10_000
    assert "amplitude" in res.output and "coupling" in res.output


def test_sweep_finds_the_conical_resonance(tmp_path: Path) -> None:
    """The Table I conical model resonates near 6.5 Hz (Fig. 6B shows 3 and 6 Hz on the real DEA)."""
    from dea_cli.workflows.characterize import sweep_summary

    _run(
        "sweep",
        "--case",
        "conical",
        "--set",
        "experiments.sweep.T=60",
        "--set",
        "experiments.sweep.f2=12",
        "--no-plot",
        "--out",
        str(tmp_path),
    )
    row = sweep_summary(read_run(_only(tmp_path, ".h5")))[0]
    assert any(5.5 < f < 7.5 for f in row["resonances_hz"]), row["resonances_hz"]
    # the first cycle (from rest) is skipped: the response starts at the middle of the second cycle, where the
    # phase pi t ((f2 - f1) t / T + f1) of eq. (31) is 3 pi; it ends near f2 - f1/2
    f1, f2, T = 0.1, 12.0, 60.0
    t_mid = (-f1 / 2 + np.sqrt(f1**2 / 4 + 4 * 1.5 * (f2 - f1) / (2 * T))) / ((f2 - f1) / T)
    assert abs(row["f_range_hz"][0] - ((f2 - f1) * t_mid / T + f1 / 2)) < 0.02
    assert row["f_range_hz"][1] > 11.5


def test_show_export_forces(tmp_path: Path) -> None:
    _run("sinusoid", "--case", "2dof", "--freq", "1", *SHORT, "--no-plot", "--out", str(tmp_path))
    h5 = _only(tmp_path, ".h5")
    res = _run("show", str(h5))
    assert "complete" in res.output and "sin_x_1Hz" in res.output and "sin_y_1Hz" in res.output
    res = _run("export", str(h5), "--csv", str(tmp_path / "csv"))
    assert len(list((tmp_path / "csv").glob("*.csv"))) == 2
    res = _run("forces", str(h5), "--segment", "sin_x_1Hz")
    assert "viscoelastic" in res.output
    assert len(list(tmp_path.glob("*_forces_*.png"))) == 1


def test_schema_and_backends() -> None:
    assert '"CaseConfig"' in _run("schema").output
    assert "sim" in _run("backends").output


SINUSOID_LONG = ["sinusoid", "--case", "conical", "--freq", "0.1", "--set", "experiments.sinusoid.cycles=300"]
"""A 3000 s record: a minute or more of simulation on an idle machine, so a signal always lands while it runs."""


@pytest.mark.slow
@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
def test_ctrl_c_keeps_the_run_and_says_so(tmp_path: Path) -> None:
    dea = Path(sys.executable).with_name("dea")
    proc = subprocess.Popen(
        [str(dea), *SINUSOID_LONG, "--no-plot", "--out", str(tmp_path)],  # still running when the signal lands
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # a test run started in the background of a script inherits SIGINT ignored (POSIX shells do that to `&`
        # jobs), and dea rightly keeps it ignored; this test is about a terminal's Ctrl-C, so it restores it
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.time() + 60
    while time.time() < deadline:
        files = list(tmp_path.glob("*.h5"))
        try:
            segments = read_run(files[0], with_data=False).segments if files else []
        except DataError:  # read while the writer was half way through a flush
            segments = []
        if segments and segments[0].attrs.get("n_samples", 0) > 0:
            break
        time.sleep(0.1)
    assert proc.poll() is None, "the record ended before the signal could be sent"
    proc.send_signal(signal.SIGINT)
    try:  # Python can drop a SIGINT that lands inside a finalizer ("Exception ignored"): then send another
        _, err = proc.communicate(timeout=5)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted" in err and "kept" in err
    run = read_run(files[0])
    assert run.attrs["status"] == "aborted" and "interrupted" in run.attrs["abort_reason"]
    assert 0 < run.segments[0].n_samples < 3_000_000


def test_every_command_has_an_example_and_dea_has_a_version() -> None:
    from dea_cli import __version__

    res = _run("--version")
    assert res.output.strip() == f"dea {__version__}"
    commands = [c.name or c.callback.__name__ for c in app.registered_commands]
    assert {"sweep", "sinusoid", "identify", "control", "track", "reproduce", "show", "plot"} <= set(commands)
    for name in commands:
        assert "Example:" in _run(name, "--help").output, name


def test_choices_are_listed_and_an_unknown_one_lists_them(tmp_path: Path) -> None:
    help_track = " ".join(_run("track", "--help").output.split())
    for name in ("butterfly", "xstep-ysine", "eerlsmc:retuned", "supertwisting", "twin, lab"):
        assert name in help_track.replace("│ ", "").replace(" │", ""), name
    res = runner.invoke(app, ["track", "--traj", "spiral", "--out", str(tmp_path / "t")])
    assert res.exit_code == 2 and "unknown trajectory; choose one of sine, triangle" in " ".join(res.output.split())
    assert not (tmp_path / "t").exists()
    res = runner.invoke(app, ["sweep", "--case", "conical", "--format", "gif", "--out", str(tmp_path / "f")])
    assert res.exit_code == 2 and "--format 'gif': choose one of png, svg, pdf" in res.output
    res = runner.invoke(app, ["sweep", "--case", "conical", "--set", "plant.seed", "--out", str(tmp_path / "s")])
    assert res.exit_code == 2 and "expected KEY=VALUE" in res.output


@pytest.mark.slow
def test_show_results_several_runs_and_plot_again(tmp_path: Path) -> None:
    """`dea show` prints what a run found; several runs list one line each; `dea plot` redraws any run."""
    _run("sinusoid", "--case", "conical", "--freq", "1", *SHORT, "--no-plot", "--out", str(tmp_path / "s.h5"))
    _run("track", "--traj", "sine", "--set", "control.track_period_s=2", "--no-plot", "--out", str(tmp_path / "t.h5"))
    res = _run(
        "identify",
        "--case",
        "conical",
        "--trials",
        "8",
        "--set",
        "identify.refine_starts=1",
        "--set",
        NO_SWEEP,
        *SHORT,
        "--no-plot",
        "--out",
        str(tmp_path / "i.h5"),
    )
    show = _run("show", str(tmp_path / "i.h5")).output
    assert "identified parameters (95% CI" in show and "tau4" in show and "prediction errors" in show
    assert "e_rms (%)" in _run("show", str(tmp_path / "t.h5")).output
    listing = _run("show", str(tmp_path)).output
    assert "3 runs" in listing and all(n in listing for n in ("i.h5", "s.h5", "t.h5")) and "fitted e_rms" in listing
    assert not list(tmp_path.glob("*.svg"))
    _run("plot", str(tmp_path / "t.h5"), "--format", "svg", "--out", str(tmp_path / "figs"))
    assert sorted(p.name for p in (tmp_path / "figs").glob("*.svg")) == ["t.svg"]
    _run("plot", str(tmp_path / "i.h5"), "--dpi", "60")
    assert {p.name for p in tmp_path.glob("i_*.png")} == {"i_fit_x.png", "i_forces_x.png"}
    assert "identified model" in res.output


def test_an_interrupt_swallowed_by_a_finalizer_is_raised_again() -> None:
    """Python drops an exception raised in __del__ or a weakref callback ("Exception ignored in ..."); a Ctrl-C or
    SIGTERM landing there must still stop the command."""
    from dea_cli.cli.common import termination_as_interrupt

    class Finalizer:
        def __del__(self) -> None:
            raise KeyboardInterrupt  # as if the signal had arrived while this ran

    reached_end = False
    with pytest.raises(KeyboardInterrupt), termination_as_interrupt():
        Finalizer()  # collected at once: Python would print the exception and carry on
        deadline = time.time() + 2.0
        while time.time() < deadline:
            time.sleep(0.01)
        reached_end = True
    assert not reached_end


def test_track_a_reference_from_a_lab_csv(tmp_path: Path) -> None:
    """`dea track --traj FILE.csv`: semicolons, decimal commas and units in the header, tracked and recorded as read."""
    t = np.arange(3000) * 1e-3
    x_mm = 1.1 + 0.5 * np.sin(2 * np.pi * t)
    rows = "".join(f"{a * 1e3:.0f};{b:.6f}\n".replace(".", ",") for a, b in zip(t, x_mm))
    ref = tmp_path / "ref.csv"
    ref.write_text("Time [ms];Laser x (mm)\n" + rows)
    _run("track", "--case", "conical", "--traj", str(ref), "--no-plot", "--out", str(tmp_path / "t.h5"))
    seg = read_run(tmp_path / "t.h5").segments[-1]  # after the 0.1 Hz open-loop record the reference's range is from
    x_r = seg["x_r"][:, 0]
    np.testing.assert_allclose(x_r[-3000:], x_mm * 1e-3, atol=1e-8)
    e_rms = float(np.sqrt(np.mean((seg["x"][-3000:, 0] - x_r[-3000:]) ** 2)))
    assert e_rms < 0.05 * 1e-3  # tracked: under 5% of the reference's 1 mm range
