"""Run files: layout, round trip, interrupted and killed runs, CSV export."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml
from fastcases import SINUSOID_05S

from dea_cli.config import CaseConfig, load_case
from dea_cli.errors import DataError, SafetyStop
from dea_cli.io.runfile import read_run, run_state
from dea_cli.io.runwriter import RunFileWriter
from dea_cli.io.tables import export_csv
from dea_cli.results import Run, Segment
from dea_cli.subscriber import Subscriber
from dea_cli.workflows.characterize import sinusoid_plan
from dea_cli.workflows.recording import record

SHORT = SINUSOID_05S


def _case(name: str = "2dof", extra: tuple[str, ...] = ()) -> CaseConfig:
    return load_case(case=name, overrides=[*SHORT, *extra])


def test_layout_readable_with_h5py_alone(tmp_path: Path) -> None:
    case = _case()
    path = record(case, "sinusoid", sinusoid_plan(case, [2.0, 4.0]), path=tmp_path / "r.h5", command="dea test").path
    with h5py.File(path, "r") as f:
        a = f.attrs
        for key in (
            "dea_version",
            "command",
            "config_yaml",
            "backend",
            "seed",
            "created_utc",
            "finished_utc",
            "status",
            "abort_reason",
        ):
            assert key in a, key
        assert a["status"] == "complete" and a["backend"] == "sim" and a["command"] == "dea test"
        assert CaseConfig.model_validate(yaml.safe_load(a["config_yaml"])) == case
        segs = sorted(f["segments"])
        assert segs == ["000_sin_x_2Hz", "001_sin_x_4Hz", "002_sin_y_2Hz", "003_sin_y_4Hz"]
        g = f["segments"]["002_sin_y_2Hz"]
        assert g.attrs["axis"] == "y" and g.attrs["frequency_hz"] == 2.0 and g.attrs["complete"]
        n = 500
        assert g["t"].shape == (n,) and g["x"].shape == (n, 2) and g["u"].shape == (n, 2)
        assert g["z_true"].shape == (n, 2, 4)
        units = {k: g[k].attrs["units"] for k in g}
        assert units["u_sent"] == "kV" and np.all(g["u_sent"][()] <= 4.0)
        assert units["t"] == "s" and units["u"] == "kV" and units["u_cmd"] == "kV" and units["x"] == "m"
        assert units["x_true"] == "m" and units["v_true"] == "m/s"
        np.testing.assert_allclose(g["t"][:3], [0, 0.001, 0.002])
        # the excited axis gets eq. (32), the other 0 kV
        assert np.all(g["u_cmd"][:, 0] == 0) and g["u_cmd"][:, 1].max() == pytest.approx(4.0)


def test_single_axis_shapes_and_round_trip(tmp_path: Path) -> None:
    case = _case("conical")
    live = record(case, "sinusoid", sinusoid_plan(case, [2.0]), path=tmp_path / "r.h5")
    with h5py.File(live.path, "r") as f:  # the documented file layout: (N,) for one axis
        g = f["segments/000_sin_x_2Hz"]
        assert g["x"].shape == (500,) and g["z_true"].shape == (500, 4)
    run = read_run(live.path)
    s = run.segments[0]
    assert s.data["x"].shape == (500, 1) and s.data["z_true"].shape == (500, 1, 4)  # in memory: (N, axes)
    for key, arr in live.segments[0].data.items():  # the file holds exactly what the run recorded
        np.testing.assert_array_equal(s.data[key], arr)
    assert run_state(run.attrs) == "complete"
    # measured x is the true x plus sensor noise of about 0.5 um
    assert 0.2e-6 < np.std(s.data["x"] - s.data["x_true"]) < 1e-6


def test_interrupted_run_keeps_what_it_recorded(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Ctrl-C (a real SIGINT) while the rig plays the second segment's first block: that block, which the actuator
    played, is recorded, then the run stops and the file says it was cut short."""
    from dea_cli.backends.sim import SimRig

    case = _case("planar")
    calls = {"n": 0}
    play = SimRig.play_block

    def play_block(self: SimRig, u: np.ndarray, stop: object = None) -> object:
        calls["n"] += 1
        if calls["n"] == 2:
            os.kill(os.getpid(), signal.SIGINT)
        return play(self, u)

    monkeypatch.setattr(SimRig, "play_block", play_block)
    plans = sinusoid_plan(case, [1.0, 0.5, 2.0])  # 1000, 2000 and 500 samples: blocks of 1000
    with pytest.raises(KeyboardInterrupt):
        record(case, "sinusoid", plans, path=tmp_path / "r.h5")
    run = read_run(tmp_path / "r.h5")
    assert run.attrs["status"] == "aborted" and "interrupted" in run.attrs["abort_reason"]
    assert run.attrs["finished_utc"]
    assert [s.attrs["complete"] for s in run.segments] == [True, False]
    assert [s.n_samples for s in run.segments] == [1000, 1001]  # every sample played, then the stop's row
    stop = run.segments[1].data
    assert stop["u"][-1].tolist() == stop["u_sent"][-1].tolist() == stop["u_cmd"][-1].tolist() == [0.0]
    assert stop["t"][-1] == pytest.approx(1.0) and stop["u"][-2, 0] > 0
    assert calls["n"] == 2


@pytest.mark.realtime
def test_a_signal_stops_a_paced_block_at_the_next_sample(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """In real time (--realtime) a block of 1000 samples takes 1 s: Ctrl-C during its 300th sample stops it
    after that sample, with a row at 0 kV, not 700 samples (0.7 s at kilovolts) later."""
    from dea_cli.rig.pacing import PacedRig

    case = _case("conical", ("rig.realtime.max_late_fraction=1",))  # a busy test machine may run late
    step, played = PacedRig.make_step, {"n": 0}

    def make_step(self: PacedRig, u: np.ndarray) -> object:
        played["n"] += 1
        if played["n"] == 300:
            os.kill(os.getpid(), signal.SIGINT)
        return step(self, u)

    monkeypatch.setattr(PacedRig, "make_step", make_step)
    with pytest.raises(KeyboardInterrupt):
        record(case, "sinusoid", sinusoid_plan(case, [1.0]), path=tmp_path / "r.h5", realtime=True)
    seg = read_run(tmp_path / "r.h5").segments[0]
    assert played["n"] == 300 and seg.n_samples == 301
    assert seg.data["u"][-1].tolist() == seg.data["u_sent"][-1].tolist() == [0.0] and seg.data["u"][-2, 0] > 0


def test_a_subscriber_sees_the_run_as_it_is_recorded(tmp_path: Path) -> None:
    class Log(Subscriber):
        def __init__(self) -> None:
            self.events: list[tuple[str, int]] = []

        def segment_start(self, run: Run, seg: Segment) -> None:
            self.events.append(("start", 0))

        def rows(self, run: Run, seg: Segment, lo: int, hi: int) -> None:
            self.events.append(("rows", hi))

        def segment_end(self, run: Run, seg: Segment) -> None:
            self.events.append(("end", seg.n))

        def stop(self, run: Run) -> None:
            self.events.append((run.status, len(run.segments)))

    case = _case("planar")
    log = Log()
    run = record(case, "sinusoid", sinusoid_plan(case, [0.4]), subscribers=[log])  # 2500 samples, no file
    assert log.events == [("start", 0), ("rows", 1000), ("rows", 2000), ("rows", 2500), ("end", 2500), ("complete", 1)]
    assert run.path is None and run.segments[0]["x"].shape == (2500, 1) and not list(tmp_path.iterdir())


def test_safety_stop_is_recorded(tmp_path: Path) -> None:
    case = _case("mes", ("rig.sensor.range_m=[-0.001, 0.001]",))
    with pytest.raises(SafetyStop):
        record(case, "sinusoid", sinusoid_plan(case, [1.0]), path=tmp_path / "r.h5")
    run = read_run(tmp_path / "r.h5")
    assert run.attrs["status"] == "aborted" and "out of range" in run.attrs["abort_reason"]
    assert run_state(run.attrs).startswith("aborted: SafetyStop")


def test_hard_killed_run_still_opens_and_is_recognized(tmp_path: Path) -> None:
    path = tmp_path / "killed.h5"
    code = textwrap.dedent(f"""
        import os
        import time
        import numpy as np
        from dea_cli.io.runwriter import WRITE_EVERY_S, RunFileWriter
        from dea_cli.results import Run
        run = Run({{"command": "x", "channels": ["x"]}}, [RunFileWriter({str(path)!r})], chunk=100)
        seg = run.begin_segment("s", {{"kind": "test"}}, {{"t": ((), "s"), "x": ((1,), "m")}}, 250)
        for k in range(250):
            if k == 150:
                time.sleep(WRITE_EVERY_S + 0.1)  # rows 100-199 then wait longer than a write may: written at 200
            seg.append(t=k * 1e-3, x=[float(k)])
        os._exit(9)  # no close, no write of the last 50 samples: as after kill -9
    """)
    subprocess.run([sys.executable, "-c", code], check=False)
    run = read_run(path)
    assert run.attrs["status"] == "running"
    assert run_state(run.attrs).startswith("INCOMPLETE")
    np.testing.assert_array_equal(run.segments[0].data["x"][:, 0], np.arange(200.0))


def test_writer_refuses_to_overwrite(tmp_path: Path) -> None:
    p = tmp_path / "r.h5"
    Run({}, [RunFileWriter(p)]).finish()
    with pytest.raises(DataError, match="exists already"):
        RunFileWriter(p)
    with pytest.raises(DataError, match=r"cannot create the run file: .* is a file, not a directory"):
        RunFileWriter(p / "sub" / "r.h5")  # a file where a directory should be: refused before any work


def test_csv_export(tmp_path: Path) -> None:
    case = _case()
    path = record(case, "sinusoid", sinusoid_plan(case, [2.0]), path=tmp_path / "r.h5").path
    files = export_csv(read_run(path), tmp_path / "csv")
    assert [f.name for f in files] == ["r_000_sin_x_2Hz.csv", "r_001_sin_y_2Hz.csv"]
    header = files[1].read_text().splitlines()[0].split(",")
    assert header[:9] == [
        "t_s",
        "u_cmd_x_kV",
        "u_cmd_y_kV",
        "u_sent_x_kV",
        "u_sent_y_kV",
        "u_x_kV",
        "u_y_kV",
        "x_x_m",
        "x_y_m",
    ]
    assert "z_true_y_4_m" in header
    data = np.loadtxt(files[1], delimiter=",", skiprows=1)
    run = read_run(path)
    np.testing.assert_allclose(data[:, header.index("x_y_m")], run.segments[1].data["x"][:, 1], rtol=1e-8)
    before = [f.read_bytes() for f in files]
    with pytest.raises(DataError, match=r"already holds r_000_sin_x_2Hz\.csv; nothing is overwritten"):
        export_csv(read_run(path), tmp_path / "csv")
    assert [f.read_bytes() for f in files] == before


def test_csv_export_refuses_a_name_taken_before_writing_any(tmp_path: Path) -> None:
    """The second segment's name taken (by a directory): refused naming it before the first file is written; a run
    without segments is refused."""
    case = _case()
    path = record(case, "sinusoid", sinusoid_plan(case, [2.0]), path=tmp_path / "r.h5").path
    (tmp_path / "csv" / "r_001_sin_y_2Hz.csv").mkdir(parents=True)
    with pytest.raises(DataError, match=r"already holds r_001_sin_y_2Hz\.csv"):
        export_csv(read_run(path), tmp_path / "csv")
    assert sorted(p.name for p in (tmp_path / "csv").iterdir()) == ["r_001_sin_y_2Hz.csv"]
    empty = tmp_path / "empty.h5"
    Run({}, [RunFileWriter(empty)]).finish()
    with pytest.raises(DataError, match="has no segments; nothing to export"):
        export_csv(read_run(empty), tmp_path / "csv2")
    assert not (tmp_path / "csv2").exists()
