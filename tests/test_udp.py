"""The `udp` backend against `dea rig-serve` on the loopback (127.0.0.1 only, every server bounded by --seconds
and a timeout): closed-loop tracking agrees with the in-process simulated rig, injected loss is survived and
counted, a run of lost readings stops safely, the host killed with -9 is caught by the target's watchdog, and
malformed, corrupt, replayed and wrong-version packets are rejected and counted."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import time
import zlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from udpserve import DEA, serving, stats

from dea_cli.config import load_case
from dea_cli.io.runfile import read_run
from dea_cli.results import Segment
from dea_cli.rig import udp_protocol as P
from dea_cli.workflows.track import run_track

pytestmark = pytest.mark.realtime  # paced to the wall clock: alone on the machine (conftest)

TRACK = ["--set", "control.track_period_s=1", "--model-range"]
"""2 s lead-in + 2 cycles of 1 s: 4 s of samples, spanning the model's range (no 0.1 Hz record of 30 s first)."""


def _track(port: int, tmp_path: Path, *more: str) -> subprocess.CompletedProcess[str]:
    cmd = [*DEA, "track", "--case", "conical", "--traj", "sine", *TRACK, "--set", f"rig.udp.port={port}", *more]
    return subprocess.run([*cmd, "--backend", "udp", "--no-plot", "--out", str(tmp_path)], capture_output=True,
                          text=True, timeout=120)  # fmt: skip


MAX_GAPS = 10
"""Samples (of 4000) the host may be late for in a run judged against the in-process rig: 26 late samples (seen on
an otherwise idle but shared 2-core VM) already move the tracking error by 3.6 noise sigmas."""


@pytest.mark.slow
def test_tracking_through_udp_agrees_with_the_in_process_rig(tmp_path: Path) -> None:
    """Closed-loop tracking through the udp backend agrees with the in-process rig within the sensor noise. The
    target holds a command one more sample when the host is late for one (a gap in its sample counter), so the
    two runs are not the same samples: a run with more than MAX_GAPS gaps (a loaded host) is repeated once, and
    the one with the fewest judged; with more in both the test is skipped, saying so (on this
    shared VM, idle but for the test: 158, 1745 and 247 late samples of 4000 in one sitting, 0-26 in others)."""
    runs = []
    for attempt in range(2):
        out = tmp_path / f"run{attempt}"
        out.mkdir()
        with serving() as (port, _):  # the loss policy off: this test judges a loaded host by its gaps
            res = _track(port, out, "--set", "rig.udp.max_lost_fraction=1")
            assert res.returncode == 0, res.stdout + res.stderr
            served = stats(port)
        seg = read_run(next(out.glob("*.h5"))).segments[0]
        runs.append((int(np.sum(np.diff(np.ravel(seg["udp_sample"])) != 1)), attempt, seg, served))
        if runs[-1][0] <= MAX_GAPS:
            break
    gaps, _, seg, served = min(runs, key=lambda r: r[:2])
    assert seg.n == 4000 and served["applied"] >= 0.95 * seg.n
    if gaps > MAX_GAPS:  # the runs completed, but the host could not keep 1 kHz: their agreement cannot be judged
        pytest.skip(f"the host was late for {[r[0] for r in runs]} of {seg.n} samples in 2 runs (CPU steal or load)")
    local = run_track(load_case(case="conical", overrides=TRACK[1:2]), "sine", ranges_m="model").segment
    assert seg.n == local.n
    noise = load_case(case="conical").plant.sensor.noise_std
    e_udp = np.sqrt(np.mean((seg["x"] - seg["x_r"])[2000:] ** 2))
    e_local = np.sqrt(np.mean((local["x"] - local["x_r"])[2000:] ** 2))
    assert abs(e_udp - e_local) < 3 * noise, (e_udp, e_local, gaps)


@pytest.mark.slow
def test_one_percent_loss_is_survived_counted_and_reported(tmp_path: Path) -> None:
    """1% injected each way (about 2% of the round trips) with rig.udp.max_lost_fraction at 5%: the run ends,
    the numbers are in the run file and printed, with a warning (above rig.udp.warn_lost_fraction)."""
    with serving("--loss", "0.01", "--seed", "3") as (port, _):
        res = _track(port, tmp_path, "--set", "rig.udp.max_lost_fraction=0.05")
        assert res.returncode == 0, res.stdout + res.stderr
        served = stats(port)
    run = read_run(next(tmp_path.glob("*.h5")))
    seg = run.segments[0]
    lost = int(np.max(seg["udp_lost"]))
    assert lost > 0 and served["dropped_injected"] > 0  # about 2% of 4000 round trips: a command or a reading
    assert run.attrs["backend_udp_lost"] == lost and run.attrs["backend_udp_commands"] == seg.n
    out = " ".join((res.stdout + res.stderr).split())
    assert f"udp link: {seg.n} commands; readings lost {lost}" in out and "warning" in out, out
    late = late_samples(seg, served["dropped_injected"])
    if late > MAX_GAPS:  # as above: a host that cannot keep 1 kHz cannot be judged
        pytest.skip(f"the host was late for {late} of {seg.n} samples besides the {lost} lost readings (CPU load)")
    assert np.sqrt(np.mean((seg["x"] - seg["x_r"])[2000:] ** 2)) < 20e-6


def late_samples(seg: Segment, dropped: int) -> int:
    """The steps of the target's sample counter other than 1 that ``dropped`` injected losses do not explain: the
    host was late. A dropped command loses its reading: the host repeats the last one (a step of 0) and takes the
    next after ``rig.udp.timeout_samples`` (a step of about 5); a dropped reading is sent again with the next
    sample (a step of 2). The first step is the host's setup between ARM and its first command."""
    steps = np.diff(np.ravel(seg["udp_sample"]))
    lost_step = np.diff(np.ravel(seg["udp_lost"])) > 0  # the step onto a row whose reading was lost
    explained = lost_step | np.concatenate([[False], lost_step[:-1]])  # it and the step after it
    explained[0] = True
    other = (steps != 1) & ~explained
    dropped_readings = dropped - int(np.sum(lost_step))
    return int(np.sum(other)) - min(int(np.sum(other & (steps == 2))), max(dropped_readings, 0))


@pytest.mark.slow
def test_a_degraded_link_stops_the_run_with_its_numbers(tmp_path: Path) -> None:
    """30% injected loss: more than 1% of the last 1000 readings lost (rig.udp.max_lost_fraction) stops the run
    at 0 kV with exit 2 and the numbers, not a green run of 49 s for 22."""
    with serving("--loss", "0.3", "--seed", "2") as (port, _):
        res = _track(port, tmp_path)
    out = " ".join((res.stdout + res.stderr).split())
    assert res.returncode == 2 and "11 of the last" in out and "rig.udp.max_lost_fraction = 0.01" in out, out
    run = read_run(next(tmp_path.glob("*.h5")))
    assert run.attrs["status"] == "aborted" and run.attrs["voltage_at_stop_kv"] == [0.0]
    assert run.attrs["backend_udp_lost"] == 11


@pytest.mark.slow
def test_readings_lost_in_a_row_stop_the_run_safely(tmp_path: Path) -> None:
    with serving("--loss", "0.6", "--seed", "1") as (port, _):
        res = _track(port, tmp_path, "--set", "rig.udp.max_lost=4", "--set", "rig.udp.max_lost_fraction=1")
    assert res.returncode == 2 and "readings in a row lost" in res.stderr + res.stdout
    run = read_run(next(tmp_path.glob("*.h5")))
    assert run.attrs["status"] == "aborted" and run.attrs["voltage_at_stop_kv"] == [0.0]


@pytest.mark.slow
def test_the_watchdog_zeroes_the_voltage_when_the_host_is_killed(tmp_path: Path) -> None:
    with serving("--watchdog-samples", "20") as (port, _):
        cmd = [*DEA, "track", "--case", "conical", "--traj", "sine", "--set", "control.track_period_s=30"]
        host = subprocess.Popen([*cmd, "--set", f"rig.udp.port={port}", "--backend", "udp", "--no-plot", "--out",
                                 str(tmp_path)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
        try:
            deadline = time.monotonic() + 30
            while stats(port).get("applied", 0) < 3000 and time.monotonic() < deadline:  # well into the run
                time.sleep(0.1)
            before = stats(port)
            assert before["u_kv"][0] > 0.5  # it was driving the actuator
            os.kill(host.pid, signal.SIGKILL)
            host.wait(timeout=10)
            time.sleep(0.2)
            after = stats(port)
        finally:
            host.kill()
    assert after["watchdog_trips"] == before.get("watchdog_trips", 0) + 1 and after["u_kv"] == [0.0]
    assert after["watchdog_sample"] - after["last_command_sample"] == 20


@pytest.mark.slow
def test_malformed_corrupt_replayed_and_foreign_packets_are_rejected_and_counted() -> None:
    with serving() as (port, _), socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.settimeout(1.0)
        to = ("127.0.0.1", port)
        s.sendto(P.pack(P.ARM, 100), to)
        assert P.parse(s.recv(65536)).type == P.READING
        good = P.pack(P.COMMAND, 101, np.array([1.0]))
        s.sendto(good, to)
        s.sendto(good, to)  # the same packet again: a replay
        s.sendto(P.pack(P.COMMAND, 50, np.array([2.0])), to)  # an old sequence number
        s.sendto(b"hello", to)  # too short
        s.sendto(good[:-1] + bytes([good[-1] ^ 0xFF]), to)  # CRC broken
        head = P._HEADER.pack(P.MAGIC, 2, P.COMMAND, 102, 1) + np.array([1.0], dtype="<f8").tobytes()
        s.sendto(head + P._CRC.pack(zlib.crc32(head)), to)  # a version-2 packet, valid otherwise
        s.sendto(P.pack(P.COMMAND, 103, np.array([1.0, 2.0])), to)  # two voltages for one channel
        time.sleep(0.2)
        st = stats(port)
    assert st["rejected_replay"] == 2 and st["rejected_malformed"] == 2, st
    assert st["rejected_crc"] == 1 and st["rejected_version"] == 1, st


@pytest.mark.slow
def test_a_command_not_finite_or_beyond_the_limit_is_refused_and_the_target_holds_0_kV() -> None:
    with serving("--watchdog-samples", "10000") as (port, _), socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.settimeout(1.0)
        to = ("127.0.0.1", port)
        s.sendto(P.pack(P.ARM, 1), to)
        assert P.parse(s.recv(65536)).type == P.READING
        s.sendto(P.pack(P.COMMAND, 2, np.array([2.0])), to)
        time.sleep(0.05)
        assert stats(port)["u_kv"] == [2.0]  # a valid command is applied
        s.sendto(P.pack(P.COMMAND, 3, np.array([np.inf])), to)
        time.sleep(0.05)
        s.sendto(P.pack(P.COMMAND, 4, np.array([3.0])), to)  # refused too, until ARM
        time.sleep(0.05)
        st = stats(port)
        flags = []  # every reading sent so far
        s.setblocking(False)
        with contextlib.suppress(BlockingIOError):
            while True:
                flags.append(P.parse(s.recv(65536)).flags)
        s.settimeout(1.0)
        s.sendto(P.pack(P.ARM, 5), to)
        s.sendto(P.pack(P.COMMAND, 6, np.array([-0.5])), to)  # negative: refused
        time.sleep(0.05)
        after = stats(port)
    assert st["u_kv"] == [0.0] and st["rejected_command"] == 1 and st["rejected_after_refusal"] == 1, st
    assert any(f & P.FLAG_REFUSED for f in flags)
    assert after["u_kv"] == [0.0] and after["rejected_command"] == 2, after


@pytest.mark.slow
def test_the_udp_host_stops_on_a_refused_command(tmp_path: Path) -> None:
    from dea_cli.backends.udp import UdpRig
    from dea_cli.errors import BackendError

    with serving() as (port, _):
        rig = UdpRig(load_case(case="conical"), "127.0.0.1", port)
        try:
            rig.arm()
            rig.make_step(np.array([1.0]))
            with pytest.raises(BackendError, match="refused a command"):
                for _ in range(5):  # the reading that echoes it may come a sample later
                    rig.make_step(np.array([np.nan]))
        finally:
            rig.close()


def test_a_late_duplicate_arm_neither_rearms_nor_lets_old_commands_through() -> None:
    """A host's packets number up over its socket's life: a late copy of its ARM, mid-run or after its STOP, is a
    replay like any other (it would open the session again and the late COMMANDs after it would be applied, an old
    voltage the host no longer asks for). A new socket (a host started again) arms from 1."""
    from dea_cli.backends.udp_target import RigServer

    server = RigServer(_CONICAL, watchdog_samples=10000)
    host, again = ("127.0.0.1", 40001), ("127.0.0.1", 40002)
    now = 0.0

    def send(addr: tuple[str, int], *packet: object) -> None:
        nonlocal now
        server.handle(P.pack(*packet), addr, now)  # type: ignore[arg-type]
        server.tick(now)
        now += 1e-3

    try:
        send(host, P.ARM, 1)
        send(host, P.COMMAND, 2, np.array([1.0]))
        send(host, P.COMMAND, 3, np.array([4.0]))
        send(host, P.COMMAND, 4, np.array([0.5]))
        send(host, P.ARM, 1)  # late copies, mid-run
        send(host, P.COMMAND, 3, np.array([4.0]))
        assert server.cmd.tolist() == [0.5] and server.stats["rejected_replay"] == 2
        send(host, P.STOP, 5)
        send(host, P.ARM, 1)  # and after the STOP
        send(host, P.COMMAND, 3, np.array([4.0]))
        assert server.cmd.tolist() == [0.0] and server.released and server.stats["rejected_replay"] == 4
        send(host, P.ARM, 6)  # the same host arming again, numbering on
        send(host, P.COMMAND, 7, np.array([2.0]))
        assert server.cmd.tolist() == [2.0]
        send(host, P.STOP, 8)
        send(again, P.ARM, 1)  # a new socket
        send(again, P.COMMAND, 2, np.array([3.0]))
        assert server.cmd.tolist() == [3.0] and server.peer == again
    finally:
        server.close()


_VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.sampled_from([0.0, -0.0, 1.0, 4.999, 5.0, 5.000001, -1e-300, 1e308, float("nan"), float("inf")]),
)
_FRAMED = st.fixed_dictionaries(
    {
        "kind": st.sampled_from([P.ARM, P.COMMAND, P.COMMAND, P.COMMAND, P.STOP, P.STATS, 0, 9, P.READING, 65535]),
        "version": st.sampled_from([P.VERSION] * 6 + [0, 2, 65535]),
        "seq": st.one_of(st.integers(0, 40), st.integers(0, 2**32 - 1)),
        "values": st.lists(_VALUES, max_size=3),
        "n_off": st.sampled_from([0] * 6 + [1, -1, 1000]),
        "damage": st.sampled_from([None] * 6 + ["crc", "short", "long", "magic"]),
    }
)


def _datagram(spec: dict[str, object]) -> tuple[bytes, np.ndarray | None]:
    """The datagram of ``spec`` and, if it is a well-formed dea-udp v1 COMMAND of one finite voltage within
    [0, 5] kV (the conical DEA's limit), its value: the only commands the target may apply."""
    values = np.asarray(spec["values"], dtype="<f8")
    n = max(len(values) + int(spec["n_off"]), 0) & 0xFFFF  # type: ignore[call-overload]
    head = P._HEADER.pack(P.MAGIC, spec["version"], spec["kind"], spec["seq"], n) + values.tobytes()
    data = head + P._CRC.pack(zlib.crc32(head))
    damage = spec["damage"]
    if damage == "crc":
        data = data[:-1] + bytes([data[-1] ^ 0x5A])
    elif damage == "short":
        data = data[: len(data) // 2]
    elif damage == "long":
        data += b"\0\1"
    elif damage == "magic":
        data = b"DEAV" + data[4:]
    ok = (
        damage is None
        and spec["kind"] == P.COMMAND
        and spec["version"] == P.VERSION
        and spec["n_off"] == 0
        and len(values) == 1
        and bool(np.isfinite(values[0]))
        and 0.0 <= values[0] <= 5.0
    )
    return data, (values.copy() if ok else None)


@pytest.mark.slow
@settings(max_examples=300, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.one_of(_FRAMED, st.binary(max_size=80).map(lambda b: {"raw": b})), max_size=25))
def test_the_targets_parser_never_fails_and_never_applies_a_bad_packet(packets: list[dict[str, object]]) -> None:
    """Short, long, foreign, corrupt, out-of-order packets and NaN, infinite, huge or negative voltages, a
    datagram at a time into the target with a tick after each: no exception, the output always finite and within
    [0, 5] kV, and never a voltage that no valid COMMAND carried."""
    from dea_cli.backends.udp_target import RigServer

    server = RigServer(_CONICAL)
    peer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        peer.bind(("127.0.0.1", 0))
        addr, allowed = peer.getsockname(), [0.0]
        for i, spec in enumerate(packets):
            if "raw" in spec:
                data, good = spec["raw"], None
            else:
                data, good = _datagram(spec)
            if good is not None:
                allowed.append(float(good[0]))
            server.handle(data, addr, now=i * 1e-3)  # type: ignore[arg-type]
            server.tick(now=i * 1e-3)
            u = server.cmd
            assert np.all(np.isfinite(u)) and np.all((u >= 0) & (u <= 5.0)), u
            assert float(u[0]) in allowed, (u, allowed)
    finally:
        peer.close()
        server.close()


_CONICAL = load_case(case="conical")


def test_a_second_host_cannot_arm_while_a_session_is_active() -> None:
    """Host A arms and commands; host B's ARM is refused, naming A, and A's session goes on; after A's STOP,
    B may arm."""
    from dea_cli.backends.udp import UdpRig
    from dea_cli.errors import BackendError

    case = load_case(case="conical")
    with serving("--watchdog-samples", "10000") as (port, _):
        a, b = UdpRig(case, "127.0.0.1", port), UdpRig(case, "127.0.0.1", port)
        try:
            a.arm()
            a.make_step(np.array([2.0]))
            with pytest.raises(BackendError, match=r"refused to arm: in session with 127\.0\.0\.1:\d+"):
                b.arm()
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as c:  # a third host's command: not applied
                c.sendto(P.pack(P.COMMAND, 10**6, np.array([4.0])), ("127.0.0.1", port))
            a.make_step(np.array([2.5]))  # A is not displaced: its command is the one applied
            st = stats(port)
            assert st["rejected_other_host"] >= 2 and st["u_kv"] == [2.5], st
            a.safe_stop()
            b.arm()  # A released the target
        finally:
            a.close()
            b.close()
