"""Faults and odd inputs, as a user and a failing machine cause them: signals at a chosen sample, a disk that
fills, write failures, non-finite and oversized inputs, data in the wrong units, colliding and existing outputs.
Every case ends with the voltage at 0, a readable file that says how it ended (or no file at all for bad
input), one clear message and the documented exit code; never a traceback."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fastcases import NO_SWEEP, SINUSOID_05S, set_options
from typer.testing import CliRunner

from dea_cli.cli import app
from dea_cli.errors import DataError
from dea_cli.io.runfile import read_run

runner = CliRunner()
DEA = str(Path(sys.executable).with_name("dea"))
SHORT = set_options(SINUSOID_05S)


def _clean_error(result: object, *fragments: str) -> str:
    out = result.output  # type: ignore[attr-defined]
    assert result.exit_code == 2, (result.exit_code, out)  # type: ignore[attr-defined]
    assert "Traceback" not in out and out.count("error: ") == 1, out
    for f in fragments:
        assert " ".join(f.split()) in " ".join(out.split()), (f, out)
    return out


def _samples(path: Path) -> int:
    try:
        run = read_run(path, with_data=False)
    except DataError:  # caught half way through a flush
        return 0
    return sum(int(s.attrs.get("n_samples", 0)) for s in run.segments)


def _run_until(args: list[str], out: Path, samples: int, timeout: float = 90) -> tuple[subprocess.Popen[str], Path]:
    """Start `dea` in a process and wait until its run file holds ``samples`` samples."""
    proc = subprocess.Popen([DEA, *args, "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + timeout
    while time.time() < deadline:
        files = list(out.glob("*.h5"))
        if files and _samples(files[0]) >= samples:
            return proc, files[0]
        if proc.poll() is not None:
            raise AssertionError(f"ended before {samples} samples: {proc.communicate()}")
        time.sleep(0.05)
    proc.kill()
    raise AssertionError("the run did not start in time")


# ---------------------------------------------------------------------------------------- signals, one path


@pytest.mark.slow
@pytest.mark.parametrize(
    ("sig", "code", "args", "after"),
    [
        (signal.SIGTERM, 143, ["sinusoid", "--case", "conical", "--freq", "0.001", "--no-plot"], 3000),
        (signal.SIGHUP, 129, ["sinusoid", "--case", "2dof", "--freq", "0.001", "--no-plot"], 3000),
        # after the 30 000 samples of its 0.1 Hz range record: the signal comes while the loop tracks
        (signal.SIGTERM, 143, ["track", "--traj", "sine", "--set", "control.track_period_s=150", "--no-plot"], 33000),
        (
            signal.SIGTERM,
            143,
            ["identify", "--case", "planar", "--set", "identify.frequencies_hz=[0.01]", "--no-plot"],
            3000,
        ),
    ],
    ids=["sinusoid-SIGTERM", "2dof-SIGHUP", "track-SIGTERM", "identify-recording-SIGTERM"],
)
def test_a_termination_signal_stops_at_0_kV_and_closes_the_run(
    tmp_path: Path, sig: signal.Signals, code: int, args: list[str], after: int
) -> None:
    proc, path = _run_until(args, tmp_path, after)
    seen = _samples(path)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert "Traceback" not in err and f"terminated by {sig.name}" in err and "kept" in err
    run = read_run(path)
    assert run.status == "aborted" and f"terminated by {sig.name}" in run.abort_reason
    assert np.asarray(run.attrs["voltage_at_stop_kv"]).tolist() == [0.0] * len(
        run.channels
    )  # the safety layer set 0 kV first
    assert sum(s.n for s in run.segments) >= seen  # every sample up to the signal is kept
    last = run.segments[-1]  # cut short, with a last row at the 0 kV the stop set
    assert not last.attrs.get("complete") and last.data["t"][-1] > 0
    assert last.data["u"][-1].tolist() == last.data["u_sent"][-1].tolist() == [0.0] * len(run.channels)
    assert np.any(last.data["u"][:-1] > 0)


@pytest.mark.slow
def test_a_termination_signal_during_the_search_keeps_the_best_result(tmp_path: Path) -> None:
    args = ["identify", "--case", "planar", "--trials", "100000", "--set", "identify.refine_starts=0", *SHORT]
    args += ["--set", "identify.frequencies_hz=[1.0]", "--set", NO_SWEEP, "--no-plot"]
    proc = subprocess.Popen(
        [DEA, *args, "--out", str(tmp_path)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    deadline = time.time() + 90
    while time.time() < deadline:  # the two records (1 Hz fitted, 2 Hz held out) done: the search is running
        files = list(tmp_path.glob("*.h5"))
        try:
            segs = read_run(files[0], with_data=False).segments if files else []
        except DataError:
            segs = []
        if len(segs) == 2 and all(s.attrs.get("complete") for s in segs):
            break
        time.sleep(0.1)
    time.sleep(2.0)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    run = read_run(next(tmp_path.glob("*.h5")))
    assert run.status == "aborted" and "p:" in run.attrs["identified_models_yaml"]
    assert run.abort_reason == "terminated by SIGTERM; the best result found so far is kept"
    assert "cut short: terminated by SIGTERM; the best result found so far is kept" in " ".join(err.split())
    assert np.asarray(run.attrs["voltage_at_stop_kv"]).tolist() == [0.0]
    model = next(tmp_path.glob("*.model.yaml")).read_text()
    assert model.startswith("# from an identification cut short (terminated by SIGTERM") and "p:" in model


_SCRIPT = """
import sys, time
import numpy as np
from dea_cli.io.runwriter import RunFileWriter
from dea_cli.results import Run
from dea_cli.rig import Channel, Reading, Rig, SafeRig
from dea_cli.workflows.recording import SegmentPlan, run_segments

log = open(sys.argv[2], "w", buffering=1)

class Slow(Rig):  # a DAQ that takes its time over each sample, one make_step at a time
    name = "slow"
    channels = (Channel("x", 5.0),)
    Ts = 1e-3
    def arm(self):
        return Reading(np.zeros(1), np.zeros(1), np.ones(1, bool))
    def make_step(self, u):
        time.sleep(float(sys.argv[3]))
        log.write(f"U {u[0]:g}\\n")
        return Reading(np.array([1e-6 * u[0]]), np.array(u, dtype=float), np.ones(1, bool))
    def safe_stop(self):
        log.write("SAFE_STOP\\n")

with Run({"kind": "script"}, [RunFileWriter(sys.argv[1])]) as run:
    run_segments(SafeRig(Slow(), [5.0]), [SegmentPlan("p", np.full((100000, 1), 3.0))], run)
"""


@pytest.mark.parametrize(("signals", "step_s"), [(1, 1e-3), (2, 0.3)], ids=["once", "twice-within-a-sample"])
def test_a_script_terminated_stops_at_0_kV_keeps_its_rows_and_says_aborted(
    tmp_path: Path, signals: int, step_s: float
) -> None:
    """A script driving a rig, with SIGTERM's default handler (the process ends at once, no cleanup): the run still
    ends at 0 kV with every sample played recorded and the file aborted, whether the signal comes once (the loop
    stops at its next sample) or twice within one sample (no waiting: at once, the block's rows kept)."""
    script, path, log = tmp_path / "drive.py", tmp_path / "run.h5", tmp_path / "log.txt"
    script.write_text(_SCRIPT)
    proc = subprocess.Popen(
        [sys.executable, str(script), str(path), str(log), str(step_s)], stderr=subprocess.PIPE, text=True
    )
    deadline = time.time() + 60
    while time.time() < deadline and (not log.exists() or log.read_text().count("U 3") < 3):
        time.sleep(0.05)
    for _ in range(signals):
        proc.send_signal(signal.SIGTERM)
        time.sleep(0.05)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode != 0 and "terminated by SIGTERM" in err, err
    lines = log.read_text().splitlines()
    assert lines[-1] == "SAFE_STOP" and "SAFE_STOP" not in lines[: lines.index("U 3") + 1]
    run = read_run(path)
    assert run.status == "aborted" and "terminated by SIGTERM" in run.abort_reason
    (seg,) = run.segments
    played = lines.count("U 3")
    assert seg.n == played + 1 and run.attrs["played_samples"] >= played - 1  # every row played, then 0 kV
    assert seg.data["u"][-1].tolist() == [0.0] and np.all(seg.data["u"][:-1] == 3.0)


@pytest.mark.slow
def test_sigkill_leaves_a_readable_file_that_says_it_is_incomplete(tmp_path: Path) -> None:
    proc, path = _run_until(["sinusoid", "--case", "conical", "--freq", "0.001", "--no-plot"], tmp_path, 3000)
    proc.kill()
    proc.communicate(timeout=30)
    res = runner.invoke(app, ["show", str(path)])
    assert res.exit_code == 0 and "INCOMPLETE" in res.output
    assert read_run(path).segments[0].n >= 3000


# ---------------------------------------------------------------------------------------- disk full, write errors


def _tmpfs(path: Path, size: str) -> Path:
    if os.geteuid() != 0:
        pytest.skip("mounting a small tmpfs needs root (the injected-failure tests cover this case otherwise)")
    path.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)], capture_output=True)
    if r.returncode:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.decode().strip()}")
    return path


@pytest.fixture
def small_disk(tmp_path: Path) -> object:
    mounted: list[Path] = []

    def make(size: str) -> Path:
        mounted.append(_tmpfs(tmp_path / f"disk{len(mounted)}", size))
        return mounted[-1]

    yield make
    for m in mounted:
        subprocess.run(["umount", str(m)], capture_output=True)


@pytest.mark.slow
def test_a_run_larger_than_the_free_space_is_refused_before_it_starts(small_disk: object) -> None:
    disk = small_disk("1m")  # type: ignore[operator]
    res = subprocess.run(
        [DEA, "sinusoid", "--case", "conical", "--freq", "0.1", "--no-plot", "--out", str(disk)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 2 and "MB free" in res.stderr and "Traceback" not in res.stderr
    assert not list(disk.iterdir())  # nothing half-written


@pytest.mark.slow
def test_the_disk_filling_up_during_a_run_keeps_a_whole_file(small_disk: object) -> None:
    """Another process fills the disk while the run records: the run's reserved space keeps it going."""
    disk = small_disk("20m")  # type: ignore[operator]
    proc, path = _run_until(
        ["sinusoid", "--case", "conical", "--freq", "0.1", "--freq", "0.05", "--no-plot"], disk, 2000
    )
    with open(disk / "filler", "wb") as fh, pytest.raises(OSError):
        while True:
            fh.write(b"\0" * (1 << 20))
            fh.flush()
    _, err = proc.communicate(timeout=120)
    assert proc.returncode in (0, 2) and "Traceback" not in err, err  # completed, or stopped safely
    run = read_run(path)
    assert run.status in ("complete", "aborted") and np.asarray(run.attrs["voltage_at_stop_kv"]).tolist() == [0.0]
    assert sum(s.n for s in run.segments) >= 2000


def test_a_disk_filled_while_tracking_keeps_every_sample_played(
    small_disk: object, monkeypatch: pytest.MonkeyPatch
) -> None:
    """On a file system that cannot reserve space ahead, another process takes the free space while `dea track`
    records (at its 8000th tracking sample): the run stops before it plays samples the file could not take;
    every sample it played is in the file, then a row at 0 kV."""
    from dea_cli import load_case
    from dea_cli.io import runwriter
    from dea_cli.subscriber import Subscriber
    from dea_cli.workflows.track import run_track

    disk = small_disk("16m")  # type: ignore[operator]
    monkeypatch.setattr(runwriter, "reserve", lambda fd, nbytes: None)  # as where fallocate is missing

    class Filler(Subscriber):  # the other process: leaves 5 MB, less than one write and the 4 MB kept free
        def rows(self, run: object, seg: object, lo: int, hi: int) -> None:
            if "track" in seg.name and hi >= 8000 and not (disk / "filler").exists():  # type: ignore[attr-defined]
                free = shutil.disk_usage(disk).free
                (disk / "filler").write_bytes(b"\0" * max(free - (5 << 20), 0))

    with pytest.raises(DataError, match=r"disk is nearly full.*every sample played"):
        run_track(load_case(case="conical"), "sine", path=disk / "t.h5", subscribers=[Filler()])
    run = read_run(disk / "t.h5")
    assert run.status == "aborted" and "disk is nearly full" in run.abort_reason
    played, rows = run.attrs["played_samples"], sum(s.n for s in run.segments)
    assert played >= 30000 + 8000 and rows == played + 1  # every sample played, and the stop's row
    last = run.segments[-1].data
    assert last["u"][-1].tolist() == last["u_sent"][-1].tolist() == [0.0] and last["u"][-2, 0] > 0
    assert np.asarray(run.attrs["voltage_at_stop_kv"]).tolist() == [0.0]


def test_a_failing_write_stops_the_run_safely_and_keeps_what_was_flushed(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Injected at the h5py layer: the third flush of samples fails as a full disk would."""
    import h5py

    from dea_cli import load_case
    from dea_cli.workflows.characterize import run_sinusoid

    calls = {"n": 0, "size": 0}
    resize = h5py.Dataset.resize

    def failing(self: h5py.Dataset, size: int, axis: int = 0) -> None:
        calls["n"] += 1
        if calls["n"] > 2 * 8:  # 8 datasets per write (t, u_cmd, u_sent, u, x, x_true, v_true, z_true): the 3rd fails
            raise OSError(28, "No space left on device (injected)")
        resize(self, size, axis)
        calls["size"] = size

    monkeypatch.setattr(h5py.Dataset, "resize", failing)
    with pytest.raises(DataError, match=r"cannot write the run file .*No space left on device"):
        run_sinusoid(load_case(case="conical"), [0.1], path=tmp_path / "r.h5")
    monkeypatch.setattr(h5py.Dataset, "resize", resize)
    run = read_run(tmp_path / "r.h5")
    assert run.status == "aborted" and "cannot write the run file" in run.abort_reason
    assert 2000 <= run.segments[0].n == calls["size"] and np.asarray(run.attrs["voltage_at_stop_kv"]).tolist() == [0.0]


# ---------------------------------------------------------------------------------------- bad values and limits


@pytest.mark.parametrize(
    ("override", "field"),
    [
        ("axes.0.model.q=.nan", "axes.0.model.q"),
        ("axes.0.model.a=.inf", "axes.0.model.a"),
        ("axes.0.model.b=-.inf", "axes.0.model.b"),
        ("axes.0.model.m=.inf", "axes.0.model.m"),
        ("axes.0.model.p=.inf", "axes.0.model.p"),
        ("rig.sensor.range_m=[-.inf, .inf]", "rig.sensor.range_m"),
        ("control.pid.x.kp=.nan", "control.pid.x.kp"),
    ],
)
def test_non_finite_numbers_are_refused_naming_the_field(tmp_path: Path, override: str, field: str) -> None:
    res = runner.invoke(app, ["sinusoid", "--case", "conical", "--set", override, "--out", str(tmp_path / "o")])
    _clean_error(res, field, "finite number")
    assert not (tmp_path / "o").exists()


def test_a_key_given_twice_is_refused(tmp_path: Path) -> None:
    src = (Path(__file__).parents[1] / "configs" / "conical.yaml").read_text()
    path = tmp_path / "twice.yaml"
    path.write_text(src.replace("name: conical\n", "name: conical\nname: planar\n", 1))
    _clean_error(
        runner.invoke(app, ["sinusoid", str(path), "--out", str(tmp_path / "o")]), f"{path}", "key 'name' given twice"
    )


@pytest.mark.parametrize(
    ("args", "fragments"),
    [
        (["--freq", "1e-6"], ["experiments.sinusoid.frequencies_hz.0", "3e+09 samples", "at most 1e+07"]),
        (["--set", "experiments.sinusoid.cycles=1e12"], ["1e+12 cycles", "at most 1e+07"]),
        (["--set", "rig.Ts=1e-9"], ["experiments.sweep.T", "at most 1e+07"]),
    ],
)
def test_records_too_long_are_refused_before_anything_runs(
    tmp_path: Path, args: list[str], fragments: list[str]
) -> None:
    res = runner.invoke(app, ["sinusoid", "--case", "conical", *args, "--out", str(tmp_path / "o")])
    _clean_error(res, *fragments)
    assert not (tmp_path / "o").exists()


def test_oversized_config_and_lists_are_refused(tmp_path: Path) -> None:
    src = (Path(__file__).parents[1] / "configs" / "conical.yaml").read_text()
    big = tmp_path / "big.yaml"
    big.write_text(src + "\n# " + "x" * (2 << 20) + "\n")
    _clean_error(runner.invoke(app, ["sinusoid", str(big), "--out", str(tmp_path / "o")]), "at most 1024 KiB")
    freqs = "[" + ", ".join(["1.0"] * 2000) + "]"
    res = runner.invoke(app, ["sinusoid", "--case", "conical", "--set", f"experiments.sinusoid.frequencies_hz={freqs}"])
    _clean_error(res, "experiments.sinusoid.frequencies_hz", "at most 1000")


def test_a_csv_trajectory_spanning_years_is_refused(tmp_path: Path) -> None:
    p = tmp_path / "long.csv"
    p.write_text("t,x\n0,1.0\n1e9,1.2\n")
    res = runner.invoke(app, ["track", "--traj", str(p), "--x-unit", "mm", "--out", str(tmp_path / "o")])
    _clean_error(res, "long.csv", "1e+12 samples")
    assert not (tmp_path / "o").exists()


def test_holding_a_constant_position_is_tracked_and_measured(tmp_path: Path) -> None:
    p = tmp_path / "hold.csv"
    p.write_text("t,x\n0,1.0\n3,1.0\n")
    res = runner.invoke(
        app, ["track", "--traj", str(p), "--x-unit", "mm", "--no-plot", "--out", str(tmp_path / "t.h5")]
    )
    assert res.exit_code == 0, res.output
    assert "max |e| (µm)" in res.output and "RMS e (% sensor)" in res.output
    import yaml

    from dea_cli.io.runfile import read_run

    (row,) = yaml.safe_load(read_run(tmp_path / "t.h5").attrs["errors_yaml"])
    assert 0 < row["rms_abs_m"] < 5e-6 and row["rms_sensor_pct"] == pytest.approx(100 * row["rms_abs_m"] / 0.04)


# ---------------------------------------------------------------------------------------- data in other units


def _csv(path: Path, u: np.ndarray, x: np.ndarray, Ts: float = 1e-3) -> Path:
    t = np.arange(len(u)) * Ts
    np.savetxt(path, np.column_stack([t, u, x]), delimiter=",", header="t,u,x", comments="")
    return path


@pytest.mark.parametrize(
    ("u_scale", "x", "fragments"),
    [
        (1000.0, 1e-3, ["u reaches", "--u-unit V"]),  # u in volts
        (1.0, 2.2, ["outside the sensor's range", "--x-unit mm"]),  # x in mm read as m
        (-1.0, 1e-3, ["never negative"]),
    ],
    ids=["volts", "mm-as-m", "negative-u"],
)
def test_data_in_the_wrong_units_is_refused_with_the_flag_that_fixes_it(
    tmp_path: Path, u_scale: float, x: float, fragments: list[str]
) -> None:
    n = 2000
    u = u_scale * (3 - 2 * np.cos(2 * np.pi * np.arange(n) / 1000))
    p = _csv(tmp_path / "d.csv", u, x * (1 + 0.1 * np.sin(np.arange(n) / 100)))
    res = runner.invoke(app, ["identify", "--case", "planar", "--data", str(p), "--out", str(tmp_path / "o")])
    _clean_error(res, "d.csv", *fragments)
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_the_tools_own_export_is_read_back_with_its_units(tmp_path: Path) -> None:
    """`dea export` writes t_s, u_kV, x_m: `dea identify --data` reads them, units from the header."""
    rec = tmp_path / "rec.h5"
    res = runner.invoke(app, ["sinusoid", "--case", "conical", "--freq", "5", *SHORT, "--no-plot", "--out", str(rec)])
    assert res.exit_code == 0, res.output
    assert runner.invoke(app, ["export", str(rec), "--csv", str(tmp_path / "csv")]).exit_code == 0
    (csv,) = tmp_path.glob("csv/*.csv")
    assert csv.read_text().startswith("t_s,u_cmd_kV,u_sent_kV,u_kV,x_m,")
    res = runner.invoke(
        app,
        [
            "identify",
            "--case",
            "conical",
            "--data",
            str(csv),
            "--trials",
            "4",
            "--no-plot",
            "--out",
            str(tmp_path / "o"),
        ],
    )
    assert res.exit_code == 0, res.output


@pytest.mark.slow
def test_csv_inputs_read_as_written(tmp_path: Path) -> None:
    """A byte-order mark before the header; t in ms named t_ms; t in ms given as t (refused, as --data does)."""
    t = np.arange(3000) * 1e-3
    x = 1e-3 * (1.2 + 0.2 * np.sin(2 * np.pi * t))
    bom = tmp_path / "bom.csv"
    bom.write_bytes(b"\xef\xbb\xbf" + b"t,x\n" + "".join(f"{a:.6g},{b:.9g}\n" for a, b in zip(t, x)).encode())
    common = ["--case", "conical", "--model-range", "--no-plot"]
    res = runner.invoke(app, ["track", "--traj", str(bom), *common, "--out", str(tmp_path / "a")])
    assert res.exit_code == 0, res.output
    ms = tmp_path / "ms.csv"
    ms.write_text("t,x\n" + "".join(f"{1e3 * a:.6g},{b:.9g}\n" for a, b in zip(t, x)))
    res = runner.invoke(app, ["track", "--traj", str(ms), *common, "--out", str(tmp_path / "b")])
    _clean_error(res, "ms.csv", "t looks like milliseconds; name the column t_ms")
    ms.write_text(ms.read_text().replace("t,x", "t_ms,x", 1))
    res = runner.invoke(app, ["track", "--traj", str(ms), *common, "--out", str(tmp_path / "c")])
    assert res.exit_code == 0, res.output
    u = 3 - 2 * np.cos(2 * np.pi * t)
    data = _csv(tmp_path / "d.csv", u, x)
    data.write_bytes(b"\xef\xbb\xbf" + data.read_bytes())
    args = ["identify", "--case", "conical", "--data", str(data), "--trials", "4", "--no-plot"]
    res = runner.invoke(app, [*args, "--out", str(tmp_path / "d")])
    assert res.exit_code == 0, res.output


def test_times_that_go_back_and_a_directory_for_data_say_so(tmp_path: Path) -> None:
    t = np.arange(20) * 1e-3
    t[7] = t[5]  # back by a sample at row 8
    p = tmp_path / "back.csv"
    p.write_text("t,u,x\n" + "".join(f"{a:.6g},2,0.001\n" for a in t))
    res = runner.invoke(app, ["identify", "--case", "conical", "--data", str(p), "--out", str(tmp_path / "o")])
    _clean_error(res, "back.csv: t decreases at row 8 (0.006 s, then 0.005 s)")
    res = runner.invoke(app, ["identify", "--case", "conical", "--data", str(tmp_path), "--out", str(tmp_path / "o")])
    _clean_error(res, f"{tmp_path}: is a directory; give the run files (.h5) or CSV files in it")


def test_a_track_of_the_limit_and_its_lead_in_and_endless_trials_are_refused(tmp_path: Path) -> None:
    p = tmp_path / "limit.csv"
    p.write_text("t,x\n0,1.0\n10000,1.2\n")  # 10 000 001 samples, and 2000 of the lead-in
    res = runner.invoke(app, ["track", "--traj", str(p), "--x-unit", "mm", "--out", str(tmp_path / "o")])
    _clean_error(res, "limit.csv", "after a 2 s lead-in", "1e+07 samples; at most 1e+07")
    res = runner.invoke(
        app, ["identify", "--case", "planar", "--trials", "1000000000000", "--out", str(tmp_path / "o")]
    )
    assert res.exit_code == 2 and "--trials" in res.output and "100000" in res.output, res.output
    assert not (tmp_path / "o").exists()


# ---------------------------------------------------------------------------------------- outputs


@pytest.mark.slow
def test_two_identical_commands_at_once_write_two_runs(tmp_path: Path) -> None:
    args = [DEA, "sinusoid", "--case", "conical", "--freq", "5", *SHORT, "--no-plot", "--out", str(tmp_path)]
    procs = [subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(3)]
    results = [p.communicate(timeout=120) for p in procs]
    assert [p.returncode for p in procs] == [0, 0, 0], results
    files = sorted(tmp_path.glob("*.h5"))
    assert len(files) == 3 and all(read_run(f).status == "complete" for f in files)


def test_an_existing_run_file_is_refused_and_left_as_it_was(tmp_path: Path) -> None:
    path = tmp_path / "r.h5"
    assert (
        runner.invoke(
            app, ["sinusoid", "--case", "conical", "--freq", "5", *SHORT, "--no-plot", "--out", str(path)]
        ).exit_code
        == 0
    )
    before = path.stat().st_mtime_ns
    res = runner.invoke(app, ["sinusoid", "--case", "conical", "--freq", "5", *SHORT, "--no-plot", "--out", str(path)])
    out = _clean_error(res, "exists already")
    assert "cut short" not in out and path.stat().st_mtime_ns == before and read_run(path).status == "complete"


def test_outputs_are_checked_before_any_work(tmp_path: Path) -> None:
    """--write-config and --out into places that cannot take them: refused at once, before any recording."""
    a_file = tmp_path / "a-file"
    a_file.write_text("")
    res = runner.invoke(
        app, ["identify", "--case", "planar", "--write-config", str(a_file / "c.yaml"), "--out", str(tmp_path / "o")]
    )
    _clean_error(res, "--write-config", "is a file, not a directory")
    res = runner.invoke(app, ["sinusoid", "--case", "conical", "--out", str(a_file / "runs")])
    _clean_error(res, "is a file, not a directory")
    assert not (tmp_path / "o").exists()
    if os.geteuid() != 0:  # permissions bind only other users
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o500)
        res = runner.invoke(
            app,
            ["identify", "--case", "planar", "--write-config", str(locked / "c.yaml"), "--out", str(tmp_path / "o")],
        )
        _clean_error(res, "--write-config", "not writable")


def test_files_beside_a_run_are_never_overwritten(tmp_path: Path) -> None:
    (tmp_path / "r.model.yaml").mkdir()  # a directory where the identified model would go
    res = runner.invoke(app, ["identify", "--case", "planar", "--no-plot", "--out", str(tmp_path / "r.h5")])
    _clean_error(res, "r.model.yaml", "exists already")
    (tmp_path / "s.png").write_text("keep me")
    res = runner.invoke(app, ["sinusoid", "--case", "conical", "--freq", "5", *SHORT, "--out", str(tmp_path / "s.h5")])
    _clean_error(res, "s.png", "exists already")
    assert (tmp_path / "s.png").read_text() == "keep me" and not (tmp_path / "s.h5").exists()


def test_ctrl_c_while_the_figures_are_drawn_keeps_the_run_and_no_partial_figure(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The run is recorded and complete when a Ctrl-C lands in the figures (here in the middle of writing the first
    PNG): exit 130, the message names the run file and how to draw its figures, and no half-written PNG is left."""
    from matplotlib.figure import Figure

    def interrupted(self: Figure, fh: Any, **kw: Any) -> None:
        fh.write(b"\x89PNG half")
        raise KeyboardInterrupt

    monkeypatch.setattr(Figure, "savefig", interrupted)
    out = tmp_path / "s.h5"
    res = runner.invoke(app, ["sinusoid", "--case", "conical", "--freq", "5", *SHORT, "--out", str(out)])
    assert res.exit_code == 130, res.output
    text = " ".join(res.output.split())
    assert f"interrupted while drawing the figures: the run file {out} is kept as it was (dea plot {out}" in text
    assert read_run(out).status == "complete" and not list(tmp_path.glob("*.png"))


def test_a_model_that_is_not_a_model_and_an_unknown_trajectory(tmp_path: Path) -> None:
    csv = tmp_path / "m.csv"
    csv.write_text("t,u,x\n0,1,2\n")
    _clean_error(
        runner.invoke(app, ["control", "--case", "conical", "--model", str(csv)]), "--model", "not an identify run"
    )
    res = runner.invoke(app, ["track", "--traj", "zigzag", "--out", str(tmp_path / "o")])
    _clean_error(res, "--traj 'zigzag'", "choose one of sine, triangle, chirp, step", "or a CSV file")


def test_every_run_records_its_limits_and_the_safety_stop_records_0_kV(tmp_path: Path) -> None:
    res = runner.invoke(
        app,
        ["track", "--traj", "sine", "--set", "control.track_period_s=1", "--no-plot", "--out", str(tmp_path / "t.h5")],
    )
    assert res.exit_code == 0, res.output
    assert read_run(tmp_path / "t.h5", with_data=False).attrs["voltage_limits_kv"].tolist() == [5.0]
    args = ["sinusoid", "--case", "mes", "--freq", "1", "--set", "rig.sensor.range_m=[-0.001, 0.001]", "--no-plot"]
    res = runner.invoke(app, [*args, "--out", str(tmp_path / "s.h5")])
    _clean_error(res, "out of range")
    seg = read_run(tmp_path / "s.h5").segments[0]
    assert seg["u_sent"][-1, 0] == 0.0 and seg["u"][-1, 0] == 0.0 and seg["u_cmd"][-1, 0] > 0  # the stop, recorded


@pytest.mark.slow
def test_a_password_in_the_command_line_is_masked_in_the_run(tmp_path: Path) -> None:
    args = ["sinusoid", "--case", "conical", "--freq", "5", *SHORT, "--no-plot"]
    url = "postgresql://user:secret@db.lab/dea?sslpassword=secret2"
    res = subprocess.run(
        [DEA, *args, "--set", f"description={url}", "--out", str(tmp_path / "r.h5")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 0, res.stderr
    attrs = read_run(tmp_path / "r.h5", with_data=False).attrs
    assert "secret" not in attrs["command"] and "user:***@db.lab/dea?sslpassword=***" in attrs["command"]


def test_yaml_aliases_that_expand_without_end_are_refused(tmp_path: Path) -> None:
    bomb = "a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\n" + "".join(
        f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join(['*' + chr(97 + i)] * 10)}]\n" for i in range(8)
    )
    cfg = tmp_path / "bomb.yaml"
    cfg.write_text(bomb)
    res = runner.invoke(app, ["sinusoid", str(cfg), "--out", str(tmp_path / "r.h5")])
    _clean_error(res, f"{cfg}: expands to more than 200000 values")
    assert not (tmp_path / "r.h5").exists()


def test_a_model_too_stiff_to_simulate_is_refused_naming_the_parameter(tmp_path: Path) -> None:
    res = runner.invoke(app, ["sweep", "--case", "conical", "--set", "axes.0.model.eta.0=1e-7", "--out", str(tmp_path)])
    _clean_error(res, "axes.0.model.eta.0: with k.0, gives a mode of time constant", "(at most 1000:")
    assert not list(tmp_path.iterdir())


def test_a_seed_out_of_range_is_refused_before_anything_runs(tmp_path: Path) -> None:
    for args in (["--sampler-seed", "-1"], ["--sampler-seed", str(2**32)], ["--seed", str(2**32)]):
        res = runner.invoke(app, ["identify", "--case", "planar", *args, "--out", str(tmp_path / "i.h5")])
        _clean_error(res, "4294967295")
        assert not (tmp_path / "i.h5").exists(), args


@pytest.mark.realtime  # a signal at a set time after the start: a busy machine starts slower (conftest)
@pytest.mark.parametrize("after_s", [0.1, 0.3, 0.8, pytest.param(1.5, marks=pytest.mark.slow)])
def test_ctrl_c_while_the_command_line_starts_is_interrupted_without_a_traceback(
    tmp_path: Path, after_s: float
) -> None:
    """SIGINT while `dea` still imports (or parses, or has just started the run): 'interrupted', exit 130."""
    proc = subprocess.Popen(
        [DEA, "sinusoid", "--case", "conical", "--freq", "0.001", "--no-plot", "--out", str(tmp_path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(after_s)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "interrupted" in err and "Traceback" not in err, (proc.returncode, err)
