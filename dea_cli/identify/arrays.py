"""Identification from arrays, without a config: what ``dea_cli.identify_model`` runs."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .fitting import Record, search_space
from .search import Identification, SearchOptions, TrialsProgress, identify_records

__all__ = ["as_records", "identify_model"]

RecordLike = Record | tuple[np.ndarray, np.ndarray]


def as_records(
    records: Sequence[RecordLike] | Mapping[str, tuple[np.ndarray, np.ndarray]], Ts: float, role: str = "fit"
) -> list[Record]:
    """Records from ``Record`` objects, ``(u, x)`` pairs or a mapping name -> ``(u, x)``.

    ``u`` is the voltage the actuator saw, kV, held over each sample; ``x`` the measured displacement, m,
    at the start of each sample (row k before ``u[k]`` is applied); both (N,), sampled at ``Ts`` s.
    """
    items = records.items() if isinstance(records, Mapping) else ((f"record{i}", r) for i, r in enumerate(records))
    out = []
    for name, r in items:
        if isinstance(r, Record):
            out.append(r)
            continue
        u, x = (np.asarray(a, dtype=float).ravel() for a in r)
        if len(u) != len(x) or len(u) < 10 or not (np.all(np.isfinite(u)) and np.all(np.isfinite(x))):
            raise ValueError(f"record {name}: u and x must be finite arrays of one length (at least 10 samples)")
        out.append(Record(str(name), u, x, Ts, role))
    return out


def identify_model(
    records: Sequence[RecordLike] | Mapping[str, tuple[np.ndarray, np.ndarray]],
    *,
    Ts: float = 1e-3,
    mass: float | None = None,
    fixed: Mapping[str, float] | None = None,
    bounds: Mapping[str, Any] | None = None,
    validation: Sequence[RecordLike] | Mapping[str, tuple[np.ndarray, np.ndarray]] = (),
    trials: int = 300,
    sampler: str = "tpe",
    seed: int = 0,
    storage: str | None = None,
    study_name: str = "dea",
    progress: TrialsProgress | None = None,
) -> Identification:
    """Identify the model of eq. (4) from recorded voltages and displacements (Section IV-B ii).

    Bayesian optimization (optuna) of the loss of eq. (33), then a least-squares refinement; the result's
    ``errors`` give e_m / e_rms of eq. (35) per record, ``model`` the identified parameters, ``unc`` the
    linearized 95% intervals.

    Parameters
    ----------
    records : sequence of (u, x) pairs, mapping or Record
        The fitted records: ``(u, x)`` arrays (u in kV, held over each sample; x in m, at the start of each
        sample), a mapping name -> ``(u, x)``, or ``Record`` objects.
    Ts : float
        Sample time of the records, s.
    mass : float, optional
        The measured moving mass m, kg, held fixed (eq. (4) is invariant to scaling every force coefficient,
        so one must be held); or give ``fixed``.
    fixed : mapping, optional
        Parameters held, name -> value (``{"m": 0.023}``); names m, eta0, p, q, a, b, c, k1.., tau1.. .
    bounds : mapping, optional
        Search bounds: ``[low, high]`` per scalar, lists ``k`` (N/m) and ``tau`` (s) per rheological unit
        (log scale when low > 0); ``DEFAULT_BOUNDS`` when None.
    validation : sequence or mapping
        Held-out records, predicted but not fitted.
    trials : int
        Bayesian-optimization trials.
    sampler : str
        The optuna sampler: tpe, gp (needs PyTorch) or cmaes.
    seed : int
        Seed of the sampler.
    storage : str, optional
        An optuna storage URL (``sqlite:///f.db``, ``postgresql://...``, ``journal:PATH``): resumable, shared.
    study_name : str
        The study's name in the storage.
    progress : callable, optional
        Called as ``progress(done, total, best_loss)`` after each batch of trials.

    Returns
    -------
    Identification
        ``model`` (ModelParameters), ``errors``, ``unc``, the trial history; ``.plot()`` draws Fig. 8.

    Examples
    --------
    >>> import dea_cli as dea
    >>> case = dea.load_case(case="conical")
    >>> run = dea.run_sinusoid(case, [0.1, 1.0, 5.0], seed=0)
    >>> records = [(s["u"][:, 0], s["x"][:, 0]) for s in run.segments]
    >>> ident = dea.identify_model(records, mass=0.3, trials=48)
    >>> all(e["e_rms"] < 1.0 for e in ident.errors)   # % of each record's range
    True

    See Also
    --------
    [`run_identify`][dea_cli.run_identify]: the same from a case's config, with its records, bounds and run file.
    """
    if fixed is None:
        if mass is None:
            raise ValueError("give the measured moving mass (mass=..., kg) or the parameters to hold (fixed={...})")
        fixed = {"m": float(mass)}
    space = search_space(fixed, bounds)
    recs = as_records(records, Ts) + as_records(validation, Ts, role="validation")
    options = SearchOptions(trials=trials, sampler=sampler, seed=seed, storage=storage, study_name=study_name)
    return identify_records(space, recs, options, progress=progress)
