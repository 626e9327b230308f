"""Study storages: a bad --storage is one clear error before any work; several workers on one study (starting
together on a new SQLite file, one killed mid-search, a journal lock left by a killed process, a PostgreSQL
server); the refined result recorded in the study. Everything is local files and 127.0.0.1, bounded in time."""

from __future__ import annotations

import contextlib
import json
import os
import select
import signal
import sqlite3
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import optuna
import pytest
from fastcases import STUDY_FAST
from typer.testing import CliRunner

from dea_cli.cli import app
from dea_cli.config import CaseConfig, load_case
from dea_cli.errors import DeaError
from dea_cli.identify.fitting import Record
from dea_cli.identify.study.identity import worker_id
from dea_cli.identify.study.storage import _JournalLock, open_storage
from dea_cli.io.runfile import read_run
from dea_cli.io.sources import experiments_from_run
from dea_cli.workflows.characterize import sinusoid_plan
from dea_cli.workflows.identify import identify_axis
from dea_cli.workflows.recording import record

sys.path.insert(0, str(Path(__file__).parent))
from pgcluster import throwaway_cluster, why_not

DEA = str(Path(sys.executable).with_name("dea"))

FAST = STUDY_FAST
RUNNING = optuna.trial.TrialState.RUNNING
COMPLETE = optuna.trial.TrialState.COMPLETE
FAIL = optuna.trial.TrialState.FAIL
NL = b"\n"
CSV = b"t,u,x\n0,1,2\n"

# A worker in its own process: `python -c WORKER DATA STORAGE STUDY TRIALS SEED [hang]`. It prints "ready"
# once imported and waits for a start time (unix seconds) on stdin; with "hang" it prints "evaluating" and
# sleeps in its first batch, its trials running, to be killed there.
WORKER = """
import json, sys, time
from pathlib import Path
import dea_cli.identify.search as search
from dea_cli.config import CaseConfig, load_case
from dea_cli.io.runfile import read_run
from dea_cli.io.sources import experiments_from_run
from dea_cli.workflows.identify import identify_axis

data, storage, study, trials, seed = sys.argv[1:6]
case = load_case(case="planar", overrides=json.loads(sys.argv[7]))
exps = experiments_from_run(read_run(Path(data)), case)["x"]
if sys.argv[6] == "hang":
    real, calls = search.loss, []

    def loss(*args):
        calls.append(1)
        if len(calls) == 1:
            print("evaluating", flush=True)
            time.sleep(120)
        return real(*args)

    search.loss = loss
print("ready", flush=True)
start = float(sys.stdin.readline())
while time.time() < start:
    pass
res = identify_axis(case, 0, exps, trials=int(trials), seed=int(seed), storage=storage, study_name=study)
print(json.dumps({"new": res.new_trials}), flush=True)
"""


_SPAWNED: list[subprocess.Popen] = []


@pytest.fixture(autouse=True)
def _no_stray_process() -> Iterator[None]:
    """Whatever a test ends with, the processes it started are ended."""
    yield
    while _SPAWNED:
        proc = _SPAWNED.pop()
        if proc.poll() is None:
            proc.kill()
        proc.communicate(timeout=10)


@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A short recorded run of the planar case to identify from."""
    case = load_case(case="planar", overrides=FAST)
    path = tmp_path_factory.mktemp("data") / "data.h5"
    return record(case, "sinusoid", sinusoid_plan(case, [1.0]), path=path).path


@pytest.fixture
def fast_dir(tmp_path: Path) -> Iterator[Path]:
    """A folder in memory (/dev/shm) where there is one, for SQLite files: a commit there takes no fsync."""
    shm = Path("/dev/shm")
    if not (shm.is_dir() and os.access(shm, os.W_OK)):
        yield tmp_path
        return
    with tempfile.TemporaryDirectory(dir=shm, prefix="dea-test-") as d:
        yield Path(d)


def _exps(data: Path) -> tuple[CaseConfig, list[Record]]:
    case = load_case(case="planar", overrides=FAST)
    return case, experiments_from_run(read_run(data), case)["x"]


def _worker(data: Path, storage: str, trials: int, seed: int, mode: str = "run") -> subprocess.Popen:
    args = [str(data), storage, "s", str(trials), str(seed), mode, json.dumps(FAST)]
    pipes = {"stdin": subprocess.PIPE, "stdout": subprocess.PIPE, "stderr": subprocess.PIPE}
    _SPAWNED.append(subprocess.Popen([sys.executable, "-c", WORKER, *args], text=True, **pipes))
    return _SPAWNED[-1]


def _line(proc: subprocess.Popen, timeout: float) -> str:
    """The next line the process prints, waiting at most ``timeout`` seconds."""
    assert proc.stdout is not None
    ready, _, _ = select.select([proc.stdout], [], [], timeout)
    if not ready:
        proc.kill()
        raise AssertionError(f"no line from the worker within {timeout} s: {proc.communicate(timeout=10)}")
    return proc.stdout.readline().strip()


def _start(procs: list[subprocess.Popen], delay: float = 0.3) -> None:
    """Once every worker is ready, start them all at one instant."""
    for p in procs:
        assert _line(p, 60) == "ready"
    start = f"{time.time() + delay}\n"
    for p in procs:
        assert p.stdin is not None
        p.stdin.write(start)
        p.stdin.flush()


def _study(storage: str) -> optuna.Study:
    return optuna.load_study(study_name="s", storage=open_storage(storage))


# 1. a bad --storage: one DeaError, before any work


@pytest.mark.parametrize(
    ("make", "why"),
    [
        (lambda d: f"sqlite:///{d}", "is a directory; give a file in it"),
        (lambda d: f"sqlite:///{_write(d / 'x.csv', CSV)}", "is not an SQLite database"),
        (lambda d: f"sqlite:///{_other_db(d / 'other.db')}", "an SQLite database of another program"),
        (lambda d: f"journal:{d}", "is a directory; give a file in it"),
        (lambda d: f"journal:{_write(d / 'j.log', b'hello world' + NL)}", "is not an optuna journal"),
        (lambda d: f"journal:{_write(d / 'j.bin', bytes(range(256)) * 4)}", "is not an optuna journal"),
        (lambda d: "foo://x", "unknown database kind 'foo'"),
        (lambda d: "postgres://u:secret@127.0.0.1:1/db", "write postgresql://"),
        (lambda d: "runs/studies.db", "not a storage"),
    ],
)
def test_bad_storage_is_one_clear_error(tmp_path: Path, make: Callable[[Path], str], why: str) -> None:
    url = make(tmp_path)
    with pytest.raises(DeaError) as e:
        open_storage(url)
    msg = str(e.value)
    assert msg.startswith("--storage ") and why in msg, msg
    assert "secret" not in msg and "\n" not in msg
    assert "give" in msg  # what is allowed instead
    assert not list(tmp_path.glob("*.lock"))  # nothing left beside a refused file


def _write(path: Path, content: bytes) -> Path:
    path.write_bytes(content)
    return path


def _other_db(path: Path) -> Path:
    with sqlite3.connect(path) as db:
        db.execute("CREATE TABLE samples (t REAL)")
    return path


def test_unreachable_postgresql_fails_fast_without_the_password() -> None:
    t0 = time.perf_counter()
    with pytest.raises(DeaError) as e:
        open_storage("postgresql://u:secret@127.0.0.1:1/db")
    msg = str(e.value)
    assert time.perf_counter() - t0 < 5
    assert msg.startswith("--storage 'postgresql://u:***@127.0.0.1:1/db': ") and "secret" not in msg
    assert "Connection refused" in msg or "no Python driver for postgresql" in msg, msg


@pytest.mark.parametrize(
    ("url", "masked"),
    [
        ("postgresql://u:secret@127.0.0.1:1/db", "postgresql://u:***@127.0.0.1:1/db"),
        ("postgresql://u@127.0.0.1:1/db?password=secret", "postgresql://u@127.0.0.1:1/db?password=***"),
        ("postgresql://u@127.0.0.1:1/db?connect_timeout=2&PassWord=secret", "connect_timeout=2&PassWord=***"),
        ("postgresql://u@127.0.0.1:1/db?sslpassword=secret&sslmode=disable", "sslpassword=***&sslmode=disable"),
        ("mysql://u:se%40cret@127.0.0.1:1/db", "mysql://u:***@127.0.0.1:1/db"),
        ("redis://:secret@127.0.0.1:1/0", "redis://:***@127.0.0.1:1/0"),
        ("host=127.0.0.1 port=1 password=secret", "host=127.0.0.1 port=1 password=***"),
    ],
)
def test_every_form_of_credential_is_masked(url: str, masked: str) -> None:
    from dea_cli.credentials import mask_credentials, mask_secrets_of, secrets_in

    assert masked in mask_credentials(f"dea identify --storage {url} --out r") and "secret" not in masked
    secrets = secrets_in(url)
    assert secrets and all("cret" in x for x in secrets)
    for x in secrets:  # echoed by a driver, as given or decoded
        assert x not in mask_secrets_of(f"FATAL: password authentication failed ({x})", url)


@pytest.mark.parametrize(
    "url",
    ["postgresql://u@127.0.0.1:1/x?password=secret", "postgresql://u:secret@127.0.0.1:1/x?sslpassword=secret"],
)
def test_a_storage_password_is_in_no_message(tmp_path: Path, url: str) -> None:
    res = CliRunner().invoke(app, ["identify", "--case", "planar", "--storage", url, "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and "error: --storage" in res.output and "***" in res.output, res.output
    assert "secret" not in res.output and "Traceback" not in res.output


@pytest.mark.parametrize("kind", ["sqlite", "journal"])
def test_cli_refuses_a_bad_storage_before_recording(tmp_path: Path, kind: str) -> None:
    bad = _write(tmp_path / "d.csv", CSV)
    out = tmp_path / "out"
    url = f"sqlite:///{bad}" if kind == "sqlite" else f"journal:{bad}"
    res = CliRunner().invoke(app, ["identify", "--case", "planar", "--storage", url, "--out", str(out), "--no-plot"])
    assert res.exit_code == 2, res.output
    text = res.output.replace("\n", " ")
    assert "error: --storage" in text and "Traceback" not in text and not out.exists()


def test_storage_is_opened_once_per_process(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'studies.db'}"
    assert open_storage(url) is open_storage(url) and (tmp_path / "studies.db").exists()


# 2. workers starting together on a new SQLite file


@pytest.mark.slow
def test_workers_starting_together_on_a_new_sqlite_file(fast_dir: Path, data: Path) -> None:
    storage = f"sqlite:///{fast_dir / 'new.db'}"
    procs = [_worker(data, storage, 16, k) for k in range(3)]
    _start(procs)
    outs = [p.communicate(timeout=120) for p in procs]
    assert [p.returncode for p in procs] == [0, 0, 0], [o[1][-2000:] for o in outs]
    trials = _study(storage).get_trials(deepcopy=False)
    assert sum(json.loads(o[0].splitlines()[-1])["new"] for o in outs) == len(trials)
    assert sum(t.state == COMPLETE for t in trials) >= 16 and not any(t.state == RUNNING for t in trials)


# 3. a worker killed mid-search


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["sqlite", "journal"])
def test_trials_of_a_killed_worker_are_failed_and_retried(fast_dir: Path, data: Path, kind: str) -> None:
    storage = f"sqlite:///{fast_dir / 's.db'}" if kind == "sqlite" else f"journal:{fast_dir / 's.log'}"
    dead = _worker(data, storage, 16, 1, "hang")
    _start([dead], 0.0)
    assert _line(dead, 60) == "evaluating"
    deadline = time.monotonic() + 10
    while not (running := {t.number for t in _study(storage).get_trials(deepcopy=False, states=(RUNNING,))}):
        assert time.monotonic() < deadline, "the worker has no running trial"
        time.sleep(0.05)
    dead.send_signal(signal.SIGKILL)
    dead.communicate(timeout=10)
    if kind == "sqlite":  # its trials have optuna's heartbeat (which a worker on another machine goes by)
        with contextlib.closing(sqlite3.connect(fast_dir / "s.db")) as con:
            assert con.execute("SELECT COUNT(*) FROM trial_heartbeats").fetchone()[0] >= len(running)
    case, exps = _exps(data)
    identify_axis(case, 0, exps, trials=16, seed=2, storage=storage, study_name="s")
    trials = _study(storage).get_trials(deepcopy=False)
    theirs = {t.number for t in trials if t.user_attrs.get("worker", "").endswith(f" {dead.pid}")}
    assert running <= theirs and not any(t.state == RUNNING for t in trials)
    assert all(trials[n].state == FAIL for n in running) and sum(t.state == COMPLETE for t in trials) >= 16
    retried = [t for t in trials if "failed_trial" in t.system_attrs]  # each of them evaluated again, once
    assert sorted(t.system_attrs["failed_trial"] for t in retried) == sorted(running)
    assert all(t.state.is_finished() for t in retried)


@pytest.mark.filterwarnings("ignore:Heartbeat of storage")
def test_trial_with_a_stale_heartbeat_is_failed(fast_dir: Path, data: Path) -> None:
    """A worker of another machine (its process cannot be looked at) whose heartbeat stopped."""
    db = fast_dir / "s.db"
    storage = f"sqlite:///{db}"
    study = optuna.create_study(study_name="s", storage=open_storage(storage))
    lost = study.ask()
    study._storage.set_trial_user_attr(lost._trial_id, "worker", "elsewhere/pid:[1] 4242")
    study._storage.record_heartbeat(lost._trial_id)
    with sqlite3.connect(db) as con:
        con.execute("UPDATE trial_heartbeats SET heartbeat = datetime('now', '-10 minutes')")
    case, exps = _exps(data)
    identify_axis(case, 0, exps, trials=8, seed=2, storage=storage, study_name="s")
    trials = _study(storage).trials
    assert trials[lost.number].state == FAIL
    assert [t.state.is_finished() for t in trials if t.system_attrs.get("failed_trial") == lost.number] == [True]


# 4. a journal lock left by a killed process

HOLDER = """
import sys, time, optuna
from dea_cli.identify.study.storage import open_storage
storage = open_storage(sys.argv[1])
optuna.create_study(storage=storage, study_name="s", load_if_exists=True)
storage._backend._lock.acquire()
print("locked", flush=True)
time.sleep(120)
"""


def _holder(url: str) -> subprocess.Popen:
    """A process that holds the journal's lock as a worker writing it does."""
    proc = subprocess.Popen([sys.executable, "-c", HOLDER, url], stdout=subprocess.PIPE, text=True)
    _SPAWNED.append(proc)
    assert _line(proc, 60) == "locked"
    return proc


def test_journal_lock_of_a_killed_process_does_not_stall(tmp_path: Path) -> None:
    url = f"journal:{tmp_path / 's.log'}"
    holder = _holder(url)
    holder.send_signal(signal.SIGKILL)
    holder.communicate(timeout=10)
    assert os.path.lexists(tmp_path / "s.log.lock")  # left behind
    t0 = time.perf_counter()
    study = optuna.create_study(storage=open_storage(url), study_name="s", load_if_exists=True)
    study.enqueue_trial({})
    assert time.perf_counter() - t0 < 3 and not os.path.lexists(tmp_path / "s.log.lock")


def test_journal_lock_waits_for_a_living_holder(tmp_path: Path) -> None:
    journal = str(tmp_path / "s.log")
    holder = _holder(f"journal:{journal}")
    got = threading.Event()
    lock = _JournalLock(journal, grace_s=60)
    thread = threading.Thread(target=lambda: (lock.acquire(), got.set()), daemon=True)
    thread.start()
    try:
        assert not got.wait(0.5)  # the holder is alive: its lock is kept
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.communicate(timeout=10)
    assert got.wait(2)  # and taken as soon as it has died
    assert Path(journal + ".lock").read_text().strip() == worker_id()
    lock.release()
    thread.join(5)


def test_optuna_symlink_lock_is_removed_after_the_grace_period(tmp_path: Path) -> None:
    journal = str(tmp_path / "s.log")
    Path(journal).touch()
    os.symlink(journal, journal + ".lock")  # as optuna's JournalFileSymlinkLock leaves it (no owner written)
    t0 = time.perf_counter()
    _JournalLock(journal, grace_s=1).acquire()
    assert 1 <= time.perf_counter() - t0 < 3 and not os.path.islink(journal + ".lock")


# 5. the refined result in the study


@pytest.mark.slow
def test_refined_result_is_recorded_in_the_study(fast_dir: Path, data: Path) -> None:
    storage = f"sqlite:///{fast_dir / 's.db'}"
    case = load_case(case="planar", overrides=[*FAST, "identify.refine_starts=1", "identify.refine_max_nfev=10"])
    _, exps = _exps(data)
    res = identify_axis(case, 0, exps, trials=8, storage=storage, study_name="s")
    assert res.fit is not None
    attrs = optuna.load_study(study_name="s", storage=storage).user_attrs
    assert attrs["refined_loss"] == pytest.approx(res.fit.loss)
    assert attrs["refined_params"] == pytest.approx(dict(zip(res.space.free, res.fit.free_values)))
    assert attrs["refined_loss"] <= res.search_loss
    assert attrs["intervals_method"] == "linearized"


@pytest.mark.slow
def test_bootstrap_intervals_replace_the_studys_linearized_ones(fast_dir: Path, data: Path) -> None:
    storage = f"sqlite:///{fast_dir / 'b.db'}"
    fast = [*FAST, "identify.refine_starts=1", "identify.refine_max_nfev=10"]
    case = load_case(
        case="planar", overrides=[*fast, "identify.intervals=bootstrap", "identify.bootstrap_replicates=2"]
    )
    _, exps = _exps(data)
    res = identify_axis(case, 0, exps, trials=8, storage=storage, study_name="b")
    assert res.unc is not None and res.unc.method == "bootstrap (hull, 2 replicates)" and res.unc.seconds > 0
    attrs = optuna.load_study(study_name="b", storage=storage).user_attrs
    assert attrs["intervals_method"] == res.unc.method
    expected = {
        n: [lo, hi] if d else "not determined"
        for n, lo, hi, d in zip(res.space.free, res.unc.low95, res.unc.high95, res.unc.determined)
    }
    got = {n: v for n, v in attrs["refined_intervals"].items() if n in expected}
    assert got.keys() == expected.keys()
    for n, v in expected.items():
        assert got[n] == (pytest.approx(v) if isinstance(v, list) else v), n


# A real PostgreSQL server


@pytest.fixture
def postgresql() -> Iterator[str]:
    """A throwaway PostgreSQL cluster on a free 127.0.0.1 port (as the user postgres when run as root)."""
    if why_not():
        pytest.skip(why_not())
    with throwaway_cluster() as url:
        yield url


@pytest.mark.slow
def test_two_workers_share_a_postgresql_study(postgresql: str, data: Path) -> None:
    procs = [_worker(data, postgresql, 16, k) for k in (1, 2)]
    _start(procs)
    outs = [p.communicate(timeout=120) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [o[1][-2000:] for o in outs]
    trials = _study(postgresql).get_trials(deepcopy=False)
    assert sum(json.loads(o[0].splitlines()[-1])["new"] for o in outs) == len(trials)
    assert sum(t.state == COMPLETE for t in trials) >= 16 and not any(t.state == RUNNING for t in trials)
    assert {t.user_attrs["worker"].split()[-1] for t in trials} == {str(p.pid) for p in procs}


@pytest.mark.slow
def test_two_dea_identify_commands_share_a_postgresql_study(postgresql: str, data: Path, tmp_path: Path) -> None:
    """`dea identify` twice at once on one PostgreSQL study: the study ends with the trials asked for, run by
    both, and holds the refined result of the better worker."""
    args = ["identify", "--case", "planar", "--data", str(data), "--storage", postgresql, "--study-name", "w"]
    sets = [s for s in FAST if not s.startswith("identify.refine_starts")]  # refine: the study keeps the result
    args += ["--trials", "48", "--no-plot", *(a for s in sets for a in ("--set", s))]
    procs = [
        subprocess.Popen(
            [DEA, *args, "--sampler-seed", str(k), "--out", str(tmp_path / str(k))],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for k in (1, 2)
    ]
    outs = [p.communicate(timeout=180) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [o[1][-2000:] for o in outs]
    study = optuna.load_study(study_name="w", storage=open_storage(postgresql))
    trials = study.get_trials(deepcopy=False, states=(COMPLETE,))
    searched = [t for t in trials if not t.user_attrs.get("refined")]
    assert 48 <= len(searched) <= 48 + 2 * 8  # each stops once the study holds 48 (a batch may overshoot)
    assert {t.user_attrs["worker"].split()[-1] for t in searched} == {str(p.pid) for p in procs}
    runs = [read_run(next((tmp_path / str(k)).glob("*.h5"))) for k in (1, 2)]
    refined = [float(r.groups["identify/x"].attrs["refined_loss"]) for r in runs]
    assert study.user_attrs["refined_loss"] == pytest.approx(min(refined))
    assert study.best_value == pytest.approx(min(refined))  # the dashboard's best is the refined result


def test_sqlite_url_arguments_are_refused_and_the_file_left_alone(tmp_path: Path) -> None:
    import sqlite3

    db = tmp_path / "ro.db"
    sqlite3.connect(db).close()
    before = db.read_bytes()
    url = f"sqlite:///{db}?mode=ro"
    res = CliRunner().invoke(app, ["identify", "--case", "planar", "--storage", url, "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and "SQLite URL arguments (mode) are not used" in " ".join(res.output.split())
    assert "SAWarning" not in res.output and db.read_bytes() == before and not (tmp_path / "o").exists()
