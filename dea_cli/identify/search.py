"""Identification of eq. (4) from records: Bayesian optimization (optuna) of the loss eq. (33), then a
least-squares refinement, judged by e_m / e_rms of eq. (35).

Per axis an optuna study proposes parameter sets in batches (every set of a batch is simulated over every
record in one parallel call), the best distinct trials are refined with ``refine``,
and the identified model predicts the fitted and the held-out records. With a storage URL the study is
persistent: a killed run resumes, and several processes (on one machine or many) can work on one study;
the running trials of a killed worker are failed and evaluated again by the others, and the study records
the best refinement (``refined_loss``, ``refined_params``) for optuna-dashboard.
Nothing here reads a config: the search space and the options are Python values with documented defaults.
"""

from __future__ import annotations

import contextlib
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import optuna

from ..errors import DeaError, interruption
from ..model import ModelParameters
from ..model.integration import one_blas_thread
from ..signals.metrics import prediction_errors
from ..studies import quiet_optuna
from .fitting import Fit, ParameterSpace, Record, loss, predictions
from .intervals import Uncertainty, uncertainty
from .race import floor_ratio, refine_from_starts, split_starts
from .study.refined import distributions, record_refined
from .study.workers import fail_dead_workers, heartbeats, open_study
from .unit_order import renumbered, tau_permutation

__all__ = ["Identification", "SearchOptions", "identify_records"]

TrialsProgress = Callable[[int, int, float], None]


@dataclass(frozen=True)
class SearchOptions:
    """How identification searches (the defaults are those of the packaged configs)."""

    trials: int = 300  # Bayesian-optimization trials (complete ones in the study, with a storage)
    batch: int = 16  # trials proposed and simulated together
    sampler: str = "tpe"  # tpe | gp | cmaes
    seed: int = 0  # seed of the sampler
    patience: int | None = None  # stop when the best loss has not improved by 1 % over this many trials
    refine_starts: int = 2  # least-squares refinements from the best distinct trials
    refine_max_nfev: int = 600  # residual evaluations per refinement
    storage: str | None = None  # optuna storage URL (sqlite:///f.db, postgresql://..., journal:PATH)
    study_name: str = "dea"
    starts: tuple[Mapping[str, float], ...] = ()  # trials a new study evaluates first (e.g. a nested structure's fit)


@dataclass(frozen=True)
class Identification:
    """What identification found for one axis: the model, the search and refinement, the errors per record."""

    space: ParameterSpace
    study_name: str
    search_values: np.ndarray
    search_loss: float
    trial_losses: np.ndarray
    trial_params: np.ndarray
    new_trials: int
    fit: Fit | None
    unc: Uncertainty | None
    model: ModelParameters
    records: list[Record] = field(default_factory=list)
    errors: list[dict[str, Any]] = field(default_factory=list)  # per record: e_m, e_rms (identified and search)
    interrupted: str = ""  # why the search stopped early (a Ctrl-C, a signal), if it did
    seconds: float = 0.0
    stage_seconds: dict[str, float] = field(default_factory=dict)  # search, refinement, intervals
    structure: list[dict[str, float]] = field(default_factory=list)  # structure: auto, per candidate
    sampler_seed: int = 0
    noise_floor: float = float("nan")  # the loss a model without error would leave (the sensor noise), eq. (33)
    predictions: list[np.ndarray] = field(default_factory=list)  # identified model, (1, N_j) per record
    search_predictions: list[np.ndarray] = field(default_factory=list)  # the search's best
    axis: str = "x"
    key: str = ""  # the paper's column (e.g. conical, 2dof_x)

    @property
    def floor_ratio(self) -> float:
        """The refined loss over the noise floor (``.race.floor_ratio``)."""
        return floor_ratio(self.fit, self.noise_floor)

    @property
    def free_values(self) -> np.ndarray:
        """The identified values of the free parameters (refined, or the search's best)."""
        return self.fit.free_values if self.fit is not None else self.search_values

    def plot(self) -> Any:
        """Measured against predicted displacement, one panel per record (Fig. 8), a matplotlib Figure."""
        from ..report.figures import fit_figure

        recs = [
            (ex.name, np.arange(len(ex.x)) * ex.Ts, ex.x, p[0], ex.role, ex.frequency_hz)
            for ex, p in zip(self.records, self.predictions)
        ]
        return fit_figure(recs, f"axis {self.axis}: measured vs identified model (Fig. 8)")

    def to_dataframe(self) -> Any:
        """The identified parameters as a pandas DataFrame: unit, value, 95 % interval, determined, near a bound
        (needs the ``frames`` extra)."""
        from ..interop.frames import identification_frame

        return identification_frame(self)

    def trials_to_dataframe(self) -> Any:
        """The search's trials, best first, as a pandas DataFrame: the free parameters and the loss of eq. (33)
        (needs the ``frames`` extra)."""
        from ..interop.frames import trials_frame

        return trials_frame(self)


def _search(
    space: ParameterSpace,
    exps: Sequence[Record],
    study: optuna.Study,
    target: int,
    batch: int,
    progress: TrialsProgress | None,
    patience: int | None = None,
) -> tuple[int, str]:
    """Ask/tell batches until the study holds ``target`` complete trials, or (``patience``, once it holds half of
    them and twice ``patience``) until its best loss has not improved by more than ``PLATEAU_GAIN`` over the last
    ``patience`` trials; returns (new trials, why it was interrupted or "").

    Before each batch the running trials of dead workers are failed (and queued again); the trials of a batch
    record heartbeats while they are evaluated, and are failed if the search stops (Ctrl-C, an error).
    """
    dists = distributions(space)
    complete = (optuna.trial.TrialState.COMPLETE,)
    done = len(study.get_trials(deepcopy=False, states=complete))
    new = 0
    pending: list[optuna.trial.Trial] = []
    try:
        while done < target:
            fail_dead_workers(study)
            with warnings.catch_warnings():  # optuna warns that its heartbeat is meant for study.optimize
                warnings.filterwarnings("ignore", "Heartbeat of storage", UserWarning)
                for _ in range(min(batch, target - done)):
                    pending.append(study.ask(dists))
            P = np.array([[t.params[n] for n in space.free] for t in pending])
            with heartbeats(study, pending):
                values = loss(space, exps, P)
            for t, v in zip(pending, values):  # skipped: a trial another worker judged dead meanwhile
                if np.isfinite(v):
                    study.tell(t, float(v), skip_if_finished=True)
                else:
                    study.tell(t, state=optuna.trial.TrialState.FAIL, skip_if_finished=True)
            new += len(pending)
            pending = []
            done = len(study.get_trials(deepcopy=False, states=complete))  # other workers count too
            if patience and done >= max(2 * patience, target // 2) and _plateaued(study, patience):
                if progress is not None:
                    progress(target, target, study.best_value)
                break
            if progress is not None:
                progress(min(done, target), target, study.best_value)
    except KeyboardInterrupt as e:
        return new, interruption(e)
    finally:
        for t in pending:
            with contextlib.suppress(Exception):  # the storage itself may be what failed
                study.tell(t, state=optuna.trial.TrialState.FAIL, skip_if_finished=True)
    return new, ""


def _trial_loss(t: optuna.trial.FrozenTrial) -> float:
    """A complete trial's loss: optuna completes a trial of a single-objective study only with its value."""
    assert t.value is not None, f"complete trial {t.number} without a value"
    return t.value


PLATEAU_GAIN = 0.01
"""The search has plateaued when ``patience`` trials have lowered the best loss by less than this fraction."""


def _plateaued(study: optuna.Study, patience: int) -> bool:
    """Whether the last ``patience`` complete trials (by number) improved the best loss by less than 1 %."""
    done = sorted(study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,)), key=lambda t: t.number)
    if len(done) <= patience:
        return False
    before = min(_trial_loss(t) for t in done[:-patience])
    now = min(before, min(_trial_loss(t) for t in done[-patience:]))
    return bool(now >= before * (1 - PLATEAU_GAIN))


def _errors(exps: Sequence[Record], preds: list[np.ndarray], search_preds: list[np.ndarray]) -> list[dict[str, Any]]:
    rows = []
    for ex, p, ps in zip(exps, preds, search_preds):
        e_m, e_rms = prediction_errors(ex.x, p[0])
        s_m, s_rms = prediction_errors(ex.x, ps[0])
        rows.append(
            {"name": ex.name, "role": ex.role, "e_m": e_m, "e_rms": e_rms, "search_e_m": s_m, "search_e_rms": s_rms}
        )
    return rows


def identify_records(
    space: ParameterSpace,
    records: Sequence[Record],
    options: SearchOptions = SearchOptions(),
    *,
    progress: TrialsProgress | None = None,
    stage: Callable[[str], None] | None = None,
) -> Identification:
    """Identify eq. (4) in ``space`` from the records with ``role == 'fit'``; the others are only predicted.

    ``progress(done, total, best)`` hears of the search after each batch, ``stage(text)`` of each step after it
    (the refinement's stages, the intervals); ``Identification.stage_seconds`` says how long each took.
    """
    t0 = time.perf_counter()
    fit_exps = [e for e in records if e.role == "fit"]
    if not fit_exps:
        raise DeaError("no records to fit (give records with role 'fit': sinusoid segments or CSV files)")
    with one_blas_thread(), quiet_optuna():  # tiny matrices: BLAS threads would fight numba's
        study = open_study(options)
        new, interrupted = _search(space, fit_exps, study, options.trials, options.batch, progress, options.patience)
        complete = study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))
        done = sorted(complete, key=_trial_loss)
        if not done:
            raise DeaError(f"study {options.study_name!r}: no complete trial to start from")
        params = np.array([[t.params[n] for n in space.free] for t in done])
        t1, fit, floor = time.perf_counter(), None, float("nan")
        if not interrupted and options.refine_starts > 0:
            starts, spare = split_starts(params, options.refine_starts)
            ref = refine_from_starts(space, fit_exps, starts, options.refine_max_nfev, stage, spare)
            fit, interrupted, floor = ref.fit, ref.interrupted, ref.noise_floor
        t2 = time.perf_counter()
        values = fit.free_values if fit is not None else params[0]
        unc = _intervals(space, fit_exps, fit, stage)
        t3 = time.perf_counter()
        record_refined(study, space, fit, unc)
        if stage and fit is not None:
            stage(f"refined loss {fit.loss:.3g}")
        preds, search_preds = predictions(space, records, values), predictions(space, records, params[0])
        space, values, params, fit, unc = _by_tau(space, values, params, fit, unc)
    return Identification(
        space=space,
        study_name=options.study_name,
        search_values=params[0],
        search_loss=float(_trial_loss(done[0])),
        trial_losses=np.array([_trial_loss(t) for t in done]),
        trial_params=params,
        new_trials=new,
        fit=fit,
        unc=unc,
        model=space.model(values),
        records=list(records),
        errors=_errors(records, preds, search_preds),
        interrupted=interrupted,
        seconds=time.perf_counter() - t0,
        stage_seconds={"search": t1 - t0, "refinement": t2 - t1, "intervals": t3 - t2},
        sampler_seed=options.seed,
        noise_floor=floor,
        predictions=preds,
        search_predictions=search_preds,
    )


def _by_tau(
    space: ParameterSpace, values: np.ndarray, params: np.ndarray, fit: Fit | None, unc: Uncertainty | None
) -> tuple[ParameterSpace, np.ndarray, np.ndarray, Fit | None, Uncertainty | None]:
    """The identification's units numbered by tau (``.unit_order``); the study keeps the bands' numbering."""
    index = tau_permutation(space, values)
    if index is None:
        return space, values, params, fit, unc
    space, fit, unc = renumbered(space, index, fit, unc)
    return space, values[index], params[:, index], fit, unc


def _intervals(
    space: ParameterSpace,
    exps: Sequence[Record],
    fit: Fit | None,
    stage: Callable[[str], None] | None,
) -> Uncertainty | None:
    """The linearized uncertainty of the refined fit (``.intervals.uncertainty``)."""
    if fit is None:
        return None
    if stage:
        stage("intervals")
    return uncertainty(space, exps, fit)
