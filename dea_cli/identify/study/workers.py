"""The workers of a shared study: each process tags the trials it evaluates (``worker_id``), records their
heartbeats while it evaluates them (database storages), and fails, and queues again once, the running trials of a
dead worker (an ended process of this machine at once; with a database, any whose heartbeat is stale;
``.identity``).
``open_study`` opens a study with its sampler so tagged."""

from __future__ import annotations

import contextlib
import copy
import threading
import warnings
from collections.abc import Iterator, Sequence
from typing import TYPE_CHECKING, Any

import optuna
from optuna.storages._heartbeat import BaseHeartbeat, is_heartbeat_enabled

from .identity import worker_dead, worker_id
from .refined import WORKER_ATTR
from .samplers import make_sampler
from .storage import open_storage

if TYPE_CHECKING:
    from ..search import SearchOptions

__all__ = ["fail_dead_workers", "heartbeats", "open_study"]


class _WorkerTagging(optuna.samplers.BaseSampler):
    """A sampler that first writes this worker on each new trial (user attribute ``worker``), then samples
    with ``inner``: the tag is in the storage before the (slow) sampling, so a killed worker leaves no
    untagged running trial but for a write's time."""

    def __init__(self, inner: optuna.samplers.BaseSampler) -> None:
        self.inner = inner
        self.worker = worker_id()

    def before_trial(self, study: optuna.Study, trial: optuna.trial.FrozenTrial) -> None:
        study._storage.set_trial_user_attr(trial._trial_id, WORKER_ATTR, self.worker)
        beating = _heartbeat_storage(study._storage)
        if beating is not None:
            beating.record_heartbeat(trial._trial_id)
        self.inner.before_trial(study, trial)

    def infer_relative_search_space(self, study: optuna.Study, trial: optuna.trial.FrozenTrial) -> dict[str, Any]:
        return self.inner.infer_relative_search_space(study, trial)

    def sample_relative(self, study: optuna.Study, trial: optuna.trial.FrozenTrial, space: dict[str, Any]) -> Any:
        return self.inner.sample_relative(study, trial, space)

    def sample_independent(self, study: optuna.Study, trial: optuna.trial.FrozenTrial, name: str, dist: Any) -> Any:
        return self.inner.sample_independent(study, trial, name, dist)

    def after_trial(self, study: optuna.Study, trial: optuna.trial.FrozenTrial, state: Any, values: Any) -> None:
        self.inner.after_trial(study, trial, state, values)

    def reseed_rng(self) -> None:
        self.inner.reseed_rng()


def _heartbeat_storage(storage: optuna.storages.BaseStorage) -> BaseHeartbeat | None:
    """``storage`` when it records heartbeats (optuna's ``is_heartbeat_enabled``: a ``BaseHeartbeat`` with an
    interval), else None."""
    return storage if isinstance(storage, BaseHeartbeat) and is_heartbeat_enabled(storage) else None


def fail_dead_workers(study: optuna.Study) -> None:
    """Fail, and queue again once, the running trials of dead workers: with a database, those whose heartbeat
    is older than its grace period (optuna's check); on any storage, those of ended processes of this machine.

    A journal has no heartbeat in optuna, so the running trials of a worker killed on another machine that
    shares the journal file stay running (its wall clock is not comparable to ours).
    """
    storage = study._storage
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        if is_heartbeat_enabled(storage):
            optuna.storages.fail_stale_trials(study)
        retry = optuna.storages.RetryHeartbeatStaleTrialCallback(max_retry=1)
    for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
        owner = t.user_attrs.get(WORKER_ATTR)
        if not (isinstance(owner, str) and worker_dead(owner)):
            continue
        try:
            if not storage.set_trial_state_values(t._trial_id, state=optuna.trial.TrialState.FAIL):
                continue
        except optuna.exceptions.UpdateFinishedTrialError:
            continue  # another worker was first
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            retry(study, copy.deepcopy(storage.get_trial(t._trial_id)))


@contextlib.contextmanager
def heartbeats(study: optuna.Study, trials: Sequence[optuna.trial.Trial]) -> Iterator[None]:
    """Record the heartbeat of ``trials`` every heartbeat interval until the block ends (database storages:
    with ask/tell, optuna records none by itself)."""
    storage = _heartbeat_storage(study._storage) if trials else None
    if storage is None:
        yield
        return
    stop = threading.Event()

    def beat() -> None:
        while not stop.wait(storage.get_heartbeat_interval()):
            for t in trials:
                with contextlib.suppress(Exception):  # a busy database: the next beat will do
                    storage.record_heartbeat(t._trial_id)

    thread = threading.Thread(target=beat, name="dea-heartbeat", daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()


def open_study(options: SearchOptions) -> optuna.Study:
    """The study of ``options`` (new, or resumed from its storage), its trials tagged by worker; a new one gets
    ``options.starts`` enqueued."""
    study = optuna.create_study(
        storage=open_storage(options.storage),
        study_name=options.study_name,
        load_if_exists=True,
        sampler=_WorkerTagging(make_sampler(options.sampler, options.seed, max(options.batch, 16))),
    )
    if options.starts and not study.get_trials(deepcopy=False):
        for start in options.starts:
            study.enqueue_trial(dict(start))
    return study
