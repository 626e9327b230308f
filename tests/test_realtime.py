"""`--realtime`: samples paced on the monotonic clock, each one's timing recorded and summarized, and the
policy's safe stop when the loop cannot keep the pace (a backend slower than Ts)."""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import dea_cli.backends
from dea_cli.backends.sim import SimRig
from dea_cli.cli import app
from dea_cli.config import load_case
from dea_cli.errors import SafetyStop
from dea_cli.io.runfile import read_run
from dea_cli.signals import excitation as signals
from dea_cli.workflows.recording import SegmentPlan, record

pytestmark = pytest.mark.realtime  # paced to the wall clock: alone on the machine (conftest)


def _plan(case, seconds: float) -> list[SegmentPlan]:  # type: ignore[no-untyped-def]
    t = signals.sample_times(seconds, case.rig.Ts)
    u = signals.sinusoid_voltage(t, 1.0, 2.0, 2.0)[:, None]
    return [SegmentPlan("paced", u, {"kind": "sinusoid"})]


UNSTOPPED = ["rig.realtime.max_late_fraction=1"]  # paced, but never stopped by a busy machine (the policy: below)


def test_a_paced_record_takes_its_real_duration_and_records_each_sample_timing() -> None:
    case = load_case(case="conical", overrides=UNSTOPPED)
    t0 = time.perf_counter()
    run = record(case, "sinusoid", _plan(case, 0.5), realtime=True)
    elapsed = time.perf_counter() - t0
    seg = run.segments[0]
    assert elapsed >= 0.5 and seg.n == 500
    wall = np.ravel(seg["wall_s"])
    assert wall[0] == 0.0 and np.all(np.diff(wall[1:]) > 0)  # the clock's times, increasing
    assert wall[-1] >= 0.498  # row k is read at the end of sample k-1: 499 samples of 1 ms
    assert seg.units["lateness_s"] == "s" and np.all(np.ravel(seg["lateness_s"]) >= 0)
    assert seg.attrs["realtime_samples"] == 499 and 0 <= seg.attrs["realtime_late_fraction"] <= 1
    assert seg.attrs["realtime_p99_s"] <= seg.attrs["realtime_max_s"]
    unpaced = record(case, "sinusoid", _plan(case, 0.5))
    assert "lateness_s" not in unpaced.segments[0] and "realtime_samples" not in unpaced.segments[0].attrs


class _Slow(SimRig):
    """A backend that takes 3 ms per sample of 1 ms: no pacer can keep that."""

    def make_step(self, u_kv: np.ndarray):  # type: ignore[no-untyped-def]
        time.sleep(0.003)
        return super().make_step(u_kv)


def slow_rig(case, seed=None):  # type: ignore[no-untyped-def]
    return _Slow(case, seed)


def test_the_policy_stops_safely_when_the_loop_falls_behind(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setitem(dea_cli.backends._BUILTIN, "slow", f"{__name__}:slow_rig")
    case = load_case(case="conical")  # every sample late: the 11th is more than 1% of a 1000-sample window
    with pytest.raises(SafetyStop, match="real time lost: 11 of the last"):
        record(case, "sinusoid", _plan(case, 2.0), backend="slow", realtime=True, path=tmp_path / "r.h5")
    run = read_run(tmp_path / "r.h5")
    seg = run.segments[0]
    assert run.attrs["status"] == "aborted" and "real time lost" in run.attrs["abort_reason"]
    assert 10 <= seg.n < 2000 and seg["u"][-1, 0] == 0.0  # the rows before the stop kept, then 0 kV
    assert np.max(seg["lateness_s"]) > 0.5e-3


@pytest.mark.slow
def test_cli_track_realtime_prints_its_timing(tmp_path: Path) -> None:
    res = CliRunner().invoke(
        app, ["track", "--traj", "sine", "--set", "control.track_period_s=0.5", "--set", UNSTOPPED[0], "--realtime",
              "--model-range", "--no-plot", "--out", str(tmp_path)],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "real time:" in res.output and "lateness p50" in res.output
    seg = read_run(next(tmp_path.glob("*.h5"))).segments[-1]
    assert {"wall_s", "compute_s", "lateness_s"} <= set(seg.data) and seg.attrs["realtime_samples"] == seg.n - 1


def test_the_garbage_collector_is_back_after_a_paced_segment_even_when_armed_twice() -> None:
    import gc

    from dea_cli.rig.pacing import PacedRig

    rig = PacedRig(SimRig(load_case(case="conical")))
    assert gc.isenabled()
    rig.arm()
    assert not gc.isenabled()
    rig.arm()  # armed again before a stop: what the first arm() found is kept
    rig.safe_stop()
    assert gc.isenabled() and gc.get_freeze_count() == 0
    rig.arm()
    rig.close()  # closed without a stop (e.g. the contract checks' rigs)
    assert gc.isenabled() and gc.get_freeze_count() == 0


def test_a_realtime_priority_is_taken_while_paced_and_given_back_or_refused_clearly(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """rig.realtime.priority / cpu: SCHED_FIFO and the CPU pin while the segment runs, the scheduler and affinity
    as before after it; an OS that refuses stops the run before any command with one message saying what to
    allow; a priority with the pacer spinning the whole sample is a config error (the kernel would throttle it)."""
    import os

    before = (os.sched_getscheduler(0), os.sched_getaffinity(0))
    rt = ["rig.realtime.priority=10", "rig.realtime.spin_s=0.0003", "rig.realtime.cpu=0", *UNSTOPPED]
    case = load_case(case="conical", overrides=rt)
    seen: list[tuple[int, set[int]]] = []
    original = SimRig.make_step

    def spy(self, u_kv):  # type: ignore[no-untyped-def]
        seen.append((os.sched_getscheduler(0), os.sched_getaffinity(0)))
        return original(self, u_kv)

    monkeypatch.setattr(SimRig, "make_step", spy)
    try:
        record(case, "sinusoid", _plan(case, 0.05), realtime=True)
        assert seen and all(s == (os.SCHED_FIFO, {0}) for s in seen)
    except SafetyStop as e:  # this machine does not allow real-time priority: the refusal, said clearly
        assert "CAP_SYS_NICE" in str(e) and not seen
    assert (os.sched_getscheduler(0), os.sched_getaffinity(0)) == before

    def refuse(*_: object) -> None:
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    seen.clear()
    with pytest.raises(SafetyStop, match=r"refused SCHED_FIFO priority 10 .*CAP_SYS_NICE"):
        record(case, "sinusoid", _plan(case, 0.05), realtime=True, path=tmp_path / "r.h5")
    assert not seen and os.sched_getaffinity(0) == before[1]
    monkeypatch.undo()
    args = ["track", "--traj", "sine", "--set", "rig.realtime.priority=10", "--realtime", "--out", str(tmp_path / "t")]
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 2 and "rig.realtime.spin_s: must be at most 0.8 Ts" in res.output
    assert not (tmp_path / "t").exists()


def test_a_cpu_this_process_may_not_use_is_refused_before_anything_is_made(tmp_path: Path) -> None:
    cpus = sorted(os.sched_getaffinity(0))
    args = ["sinusoid", "--case", "conical", "--freq", "5", "--realtime", "--set", "rig.realtime.cpu=99", "--no-plot"]
    res = CliRunner().invoke(app, [*args, "--out", str(tmp_path / "out")])
    assert res.exit_code == 2 and "rig.realtime.cpu = 99: no CPU 99" in " ".join(res.output.split()), res.output
    assert f"may use CPUs {cpus[0]}" in res.output and not (tmp_path / "out").exists()


class _LateAt(SimRig):
    """A backend that takes 6 ms over the samples numbered in ``late`` (1, 2, ...), on time otherwise."""

    def __init__(self, case, late: set[int]) -> None:  # type: ignore[no-untyped-def]
        super().__init__(case)
        self.late, self.k = late, 0

    def make_step(self, u_kv: np.ndarray):  # type: ignore[no-untyped-def]
        self.k += 1
        if self.k in self.late:
            time.sleep(0.006)
        return super().make_step(u_kv)


def test_the_real_time_rule_is_more_than_1_percent_of_a_1000_sample_window() -> None:
    """Two stalls among the first 130 samples (each makes a sample or two late) are within the rule (10 of
    1000); the stall that makes the 11th late sample stops the run."""
    from dea_cli.rig.pacing import PacedRig, RealtimePolicy

    case = load_case(case="conical")
    policy = RealtimePolicy(late_after_s=0.004)  # window 1000, 1%; late beyond 4 ms: no busy machine's jitter
    rig = PacedRig(_LateAt(case, {50, 120}), policy)
    rig.arm()
    for _ in range(300):
        rig.make_step(np.zeros(1))
    rig.safe_stop()
    late = set(range(20, 400, 20))
    rig = PacedRig(_LateAt(case, late), policy)
    rig.arm()
    with pytest.raises(SafetyStop, match=r"real time lost: 11 of the last \d+ samples .* of a 1000-sample window"):
        for _ in range(400):
            rig.make_step(np.zeros(1))
    rig.safe_stop()
