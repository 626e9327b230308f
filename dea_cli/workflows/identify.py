"""One `dea identify` session: gather the records (on the rig, or from files), identify every axis, and
write one run file holding the data, the predictions, the optimizer history and the identified models."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml

from ..backends import open_rig
from ..config.case import CaseConfig
from ..config.identify import IdentifySection
from ..errors import DataError, DeaError
from ..identify.bootstrap import with_bootstrap
from ..identify.coupling import COUPLING_NAMES, CouplingFit, CouplingRecord, identify_coupling
from ..identify.fitting import ParameterSpace, Record, search_space
from ..identify.search import Identification, SearchOptions, TrialsProgress, identify_records
from ..identify.structure import TERM_LABELS, mode_summary, select_structure
from ..identify.study.samplers import make_sampler
from ..identify.study.storage import open_storage as _check_storage
from ..identify.study.storage import safe_url
from ..io.sources import experiments_from_files, experiments_from_run
from ..limits import check_seed
from ..model import SCALAR_NAMES
from ..results import Run
from .characterize import sinusoid_plan, sweep_plan
from .models import axis_entry, coupling_sections, identified_case, model_section
from .pull_in import check_pull_in, plan_peaks
from .recording import Recording, SegmentPlan, recording_subscribers, rig_attrs, run_attrs, run_segments

if TYPE_CHECKING:
    from typing_extensions import Unpack

__all__ = [
    "IdentifyReport",
    "coupling_records",
    "identify_axis",
    "identify_couplings",
    "identify_plans",
    "parameter_space",
    "run_identify",
]


@dataclass
class IdentifyReport:
    """What `dea identify` found: per axis the identification, the records used, the identified config."""

    run: Run
    case: CaseConfig
    identified: CaseConfig
    results: list[Identification]
    experiments: dict[str, list[Record]]
    model_yaml: str
    interrupted: str  # why the search stopped early (a Ctrl-C, a signal), or ""
    couplings: list[CouplingFit] = field(default_factory=list)  # between the axes (two or more axes recorded)

    @property
    def path(self) -> Path | None:
        return self.run.path

    def plot(self) -> list[Any]:
        """Per axis: measured against predicted (Fig. 8) and the forces near 1 Hz (Fig. 9), matplotlib Figures."""
        return self.run.plot()


def identify_plans(case: CaseConfig) -> list[SegmentPlan]:
    """On the rig: eq. (32) at the identify frequencies (fitted), then the held-out records."""
    ident = _section(case)
    plans = []
    for role, freqs in (("fit", ident.frequencies_hz), ("validation", ident.validation.frequencies_hz)):
        for p in sinusoid_plan(case, freqs):
            plans.append(SegmentPlan(f"{role}_{p.name}", p.u_cmd, {**p.attrs, "role": role}))
    if ident.validation.sweep:
        for p in sweep_plan(case):
            plans.append(SegmentPlan(f"validation_{p.name}", p.u_cmd, {**p.attrs, "role": "validation"}))
    return plans


def _section(case: CaseConfig) -> IdentifySection:
    if case.identify is None:
        raise DeaError(f"case {case.name}: the config has no `identify` section (bounds of the parameters)")
    return case.identify


def parameter_space(case: CaseConfig, axis: int) -> ParameterSpace:
    """The search space of one axis: the config's bounds, and the fixed parameters at the model's values."""
    ident = _section(case)
    mp = case.axes[axis].model.parameters()
    values = {s: float(getattr(mp, s)) for s in SCALAR_NAMES}
    if mp.rheological_units == len(ident.bounds.k):
        for i, (k, e) in enumerate(zip(mp.k, mp.eta)):
            values[f"k{i + 1}"], values[f"tau{i + 1}"] = k, e / k
    return search_space({f: values[f] for f in ident.fixed}, ident.bounds.model_dump())


def identify_axis(
    case: CaseConfig,
    axis: int,
    records: Sequence[Record],
    *,
    trials: int | None = None,
    sampler: str | None = None,
    seed: int | None = None,
    storage: str | None = None,
    study_name: str | None = None,
    progress: TrialsProgress | None = None,
    stage: Callable[[str], None] | None = None,
) -> Identification:
    """Identify one axis of ``case`` (its bounds and options, overridden by the arguments) from its records."""
    ident = _section(case)
    a = case.axes[axis]
    name = study_name or f"{case.name}-{a.name}"
    if study_name and len(case.axes) > 1:
        name = f"{study_name}-{a.name}"
    options = SearchOptions(
        trials=trials or ident.trials,
        batch=ident.batch,
        sampler=sampler or ident.sampler,
        seed=(ident.seed if seed is None else seed) + axis,
        patience=None if trials else ident.patience,  # trials asked for explicitly are all run
        refine_starts=ident.refine_starts,
        refine_max_nfev=ident.refine_max_nfev,
        storage=storage,
        study_name=name,
    )
    try:
        if ident.structure == "auto":
            res = auto_structure(case, axis, records, options, progress, stage)
        else:
            res = identify_records(parameter_space(case, axis), records, options, progress=progress, stage=stage)
        if ident.intervals == "bootstrap":
            res = with_bootstrap(res, options, ident.bootstrap_replicates, stage)
    except DeaError as e:
        raise DeaError(f"axis {a.name}: {e}") from None
    return replace(res, axis=a.name, key=case.axis_key(a))


def _add_records(run: Run, exps: dict[str, list[Record]]) -> None:
    """Records read from data files, one segment each."""
    for axis, lst in exps.items():
        for ex in lst:
            attrs = {"kind": ex.kind or "data", "axis": axis, "role": ex.role, "source": ex.name, "Ts": ex.Ts}
            if ex.frequency_hz is not None:
                attrs["frequency_hz"] = ex.frequency_hz
            t = np.arange(len(ex.u)) * ex.Ts
            data = {"t": (t, "s"), "u": (ex.u[:, None], "kV"), "x": (ex.x[:, None], "m")}
            run.add_segment(f"{ex.role}_{axis}_{len(run.segments)}", attrs, data)


def run_identify(
    case: CaseConfig,
    *,
    data: Sequence[Path] = (),
    validate: Sequence[Path] = (),
    x_unit: str = "m",
    u_unit: str = "kV",
    columns: str | None = None,
    trials: int | None = None,
    sampler: str | None = None,
    sampler_seed: int | None = None,
    storage: str | None = None,
    study_name: str | None = None,
    trials_progress: Callable[[str], Callable[[int, int, float], None]] | None = None,
    stage_progress: Callable[[str], Callable[[str], None]] | None = None,
    allow_pull_in: bool = False,
    **recording: Unpack[Recording],
) -> IdentifyReport:
    """Identify every axis of ``case`` from eq. (32) records made on the rig or read from files (`dea identify`).

    Parameters
    ----------
    case : CaseConfig
        The case: its rig, ``identify`` section (fixed parameters, bounds, records, optimizer).
    data, validate : sequence of Path
        Fit these run files (.h5) or lab files (.csv/.tsv/.txt, .mat, .tdms) instead of recording; held-out ones.
        A lab file's record is identified at its own uniform sample time (the config's Ts, or the file's rate).
    x_unit, u_unit : str
        Units of x (m, mm or um) and u (kV or V) in lab files whose columns do not name their unit.
    columns : str, optional
        Which column (variable, channel) of a lab file is each role: ``t=0,u=2,x=Laser displacement (mm)`` (a name
        or a 0-based index; roles t, u, x, or t, u_<axis>, x_<axis> with several axes); unmapped ones by name.
    trials, sampler, sampler_seed : int, str, int
        Override the config's trials per axis (then all are run: no stop at a plateau), optuna sampler and its seed.
    storage, study_name : str, optional
        An optuna storage URL (resumable, shared by several processes) and the study's name.
    trials_progress : callable, optional
        ``trials_progress(axis)`` returns the callback ``(done, total, best_loss)`` of that axis's search.
    stage_progress : callable, optional
        ``stage_progress(axis)`` returns the callback ``(text)`` told of each step after the search (the
        refinement's stages, the intervals).
    allow_pull_in : bool
        Record on the rig even when the records' peak voltage comes within ``axes[].pull_in_margin`` of the
        config's model's pull-in voltage (refused before arming otherwise; records from files are not checked).
    **recording : Recording
        How the run is recorded: ``backend``, ``seed``, ``command``, ``path`` (an HDF5 file), ``subscribers``.

    Returns
    -------
    IdentifyReport
        Per axis the identification (model, errors, intervals), the records, the identified config and the
        run; ``.plot()`` draws Figs. 8, 9.

    Examples
    --------
    >>> import dea_cli as dea
    >>> report = dea.run_identify(dea.load_case(case="conical"), trials=32)
    >>> axis = report.results[0]
    >>> axis.axis, bool(axis.floor_ratio < 1.1)   # the loss at the sensor-noise floor
    ('x', True)

    See Also
    --------
    [`identify_model`][dea_cli.identify_model]: the same from arrays, without a config; the
    [identification guide](../guide/identification.md).
    """
    ident = _section(case)
    backend, seed = recording.get("backend", "sim"), recording.get("seed")
    check_seed(sampler_seed, "--sampler-seed")
    check_seed(seed, "--seed")
    make_sampler(sampler or ident.sampler, 0, 1)  # refuse an unavailable sampler before any work
    _check_storage(storage)
    files = experiments_from_files(data, case, x_unit, None, u_unit, columns) if data else None
    held = experiments_from_files(validate, case, x_unit, "validation", u_unit, columns) if validate else None
    if files is not None:  # refused before anything is written
        _check_records(case, files, data, validate)
    if files is None:  # recorded on the rig: the peak it plays against the config's model's pull-in
        check_pull_in(case, peaks_kv=plan_peaks(identify_plans(case), len(case.axes)), allow=allow_pull_in)
    attrs = {
        **run_attrs(case, "identify", backend if files is None else "data", recording.get("command", ""), seed=seed),
        "data_files": [str(p) for p in [*data, *validate]] or ["(recorded on the rig)"],
        "sampler": sampler or ident.sampler,
        "storage": safe_url(storage),
        "planned_samples": sum(len(p.u_cmd) for p in identify_plans(case)) if files is None else 0,
    }
    if files is not None:
        attrs["seed"] = -1  # no rig noise: the records came from files
    subs = recording_subscribers(recording)
    with Run(attrs, subs) as run:
        if files is None:
            with open_rig(case, backend, seed=seed, realtime=bool(recording.get("realtime"))) as rig:
                run.set_attrs(**rig_attrs(rig))
                run_segments(rig, identify_plans(case), run)
        else:
            for axis, extra in (held or {}).items():
                files[axis].extend(extra)
            _add_records(run, files)
        exps = experiments_from_run(run, case)
        search = {"trials": trials, "sampler": sampler, "seed": sampler_seed, "storage": storage}
        search["study_name"] = study_name
        results = _identify_axes(case, run, exps, search, trials_progress, stage_progress)
        couplings = identify_couplings(case, run, results)
        if couplings:
            _add_couplings(run, case, couplings)
        identified = identified_case(case, results, couplings)
        coupled = coupling_sections(couplings, [a.name for a in case.axes], "dea identify")
        entries = [axis_entry(r) | ({"coupling": coupled[r.axis]} if r.axis in coupled else {}) for r in results]
        model_yaml = yaml.safe_dump({"axes": entries}, sort_keys=False)
        run.set_attrs(identified_models_yaml=model_yaml, fixed=list(ident.fixed))
        interrupted = next((r.interrupted for r in results if r.interrupted), "")
        if interrupted:
            run.finish("aborted", f"{interrupted}; the best result found so far is kept")
    return IdentifyReport(run, case, identified, results, exps, model_yaml, interrupted, couplings)


def coupling_records(run: Run, case: CaseConfig) -> list[CouplingRecord]:
    """The run's records of every axis with one driven (eq. (32) sinusoids fitted, the eq. (31) sweep and the
    held-out frequencies held out, as the axes' own records are), in the case's axis order; none from records
    of one axis each (data files)."""
    names, channels = [a.name for a in case.axes], run.channels
    if len(names) < 2 or any(n not in channels for n in names):
        return []
    cols = [channels.index(n) for n in names]
    out = []
    for s in run.segments:
        kind, axis = s.attrs.get("kind"), s.attrs.get("axis")
        if kind not in ("sinusoid", "sweep") or axis not in names or s.n == 0 or "u" not in s or "x" not in s:
            continue
        if np.ndim(s["u"]) != 2 or np.shape(s["u"])[1] != len(channels):
            continue
        role = str(s.attrs.get("role") or ("fit" if kind == "sinusoid" else "validation"))
        u, x = np.asarray(s["u"])[:, cols], np.asarray(s["x"])[:, cols]
        Ts = float(s.attrs.get("Ts", run.attrs.get("Ts", case.rig.Ts)))
        out.append(CouplingRecord(s.name, u, x, Ts, names.index(str(axis)), "fit" if role == "fit" else "validation"))
    return out


def identify_couplings(case: CaseConfig, run: Run, results: Sequence[Identification]) -> list[CouplingFit]:
    """The coupling between the axes (``identify_coupling``) from the run's records that drive one axis, on the
    models just identified; with ``identify.structure: auto`` and ``identify.candidates.coupling_stiffness`` the
    stiffness term is tried too. None for one axis, an identification cut short or records of one axis each."""
    records = coupling_records(run, case)
    if not records or len(results) != len(case.axes) or any(r.interrupted for r in results):
        return []
    ident = _section(case)
    cand = ident.candidates
    stiffness = cand.coupling_stiffness if ident.structure == "auto" and cand is not None else None
    return identify_coupling([r.model for r in results], records, stiffness)


def _add_couplings(run: Run, case: CaseConfig, fits: Sequence[CouplingFit]) -> None:
    """The couplings as the run's group ``identify/coupling``: per pair (``<source>-><onto>``) the values and
    95 % intervals of ``COUPLING_NAMES`` (0 where not identified), the structures' scores, the prediction errors."""
    names = [a.name for a in case.axes]

    def row(f: CouplingFit, what: np.ndarray) -> list[float]:
        return [float(what[f.names.index(n)]) if n in f.names else 0.0 for n in COUPLING_NAMES]

    run.add_group(
        "identify/coupling",
        {
            "pairs": [f"{names[f.source]}->{names[f.onto]}" for f in fits],
            "param_names": list(COUPLING_NAMES),
            "structures": [f.structure for f in fits],
            "scores_yaml": yaml.safe_dump([f.scores for f in fits]),
            "coupling_yaml": yaml.safe_dump(coupling_sections(fits, names), sort_keys=False),
        },
        {
            "values": np.array([row(f, f.values) for f in fits]),
            "ci95_low": np.array([row(f, f.low95) for f in fits]),
            "ci95_high": np.array([row(f, f.high95) for f in fits]),
            "fit_rms_m": np.array([f.fit_rms_m for f in fits]),
            "held_out_rms_m": np.array([f.held_out_rms_m for f in fits]),
        },
    )


def _check_records(
    case: CaseConfig, files: dict[str, list[Record]], data: Sequence[Path], validate: Sequence[Path]
) -> None:
    """Refuse data that cannot be identified from: an axis without a record to fit, or a file both fitted and held
    out (its held-out errors would be those of the fit)."""
    both = sorted({p.resolve() for p in data} & {p.resolve() for p in validate})
    if both:
        raise DataError(f"--validate {both[0]}: also given to --data; a held-out record must not be one that is fitted")
    for a in case.axes:
        if not any(r.role == "fit" for r in files[a.name]):
            found = "no records" if not files[a.name] else "only held-out records (a sweep is held out)"
            raise DataError(
                f"--data: {found} for axis {a.name}; give records to fit: the sinusoid segments of a run file "
                "(dea sinusoid, dea identify) or lab files"
            )


def _identify_axes(
    case: CaseConfig,
    run: Run,
    exps: dict[str, list[Record]],
    search: dict[str, Any],
    trials_progress: Callable[[str], Callable[[int, int, float], None]] | None,
    stage_progress: Callable[[str], Callable[[str], None]] | None = None,
) -> list[Identification]:
    """Identify each axis in turn from its records and add the results to the run (stops at a Ctrl-C)."""
    segment_of = {ex.name: ex.name.split("/", 1)[1] for lst in exps.values() for ex in lst}
    results = []
    for i, a in enumerate(case.axes):
        if not exps[a.name]:
            raise DataError(f"no records for axis {a.name} in the data given")
        progress = trials_progress(a.name) if trials_progress else None
        stage = stage_progress(a.name) if stage_progress else None
        res = identify_axis(case, i, exps[a.name], **search, progress=progress, stage=stage)
        results.append(res)
        _add_results(run, res, exps[a.name], segment_of)
        if res.interrupted:
            break
    return results


def _add_results(run: Run, res: Identification, exps: list[Record], segment_of: dict[str, str]) -> None:
    for ex, p, ps, err in zip(exps, res.predictions, res.search_predictions, res.errors):
        run.segment(segment_of[ex.name]).add(
            {k: err[k] for k in ("e_m", "e_rms", "search_e_m", "search_e_rms")},
            {"x_pred": (p[0][:, None], "m"), "x_pred_search": (ps[0][:, None], "m")},
        )
    u = res.unc
    run.add_group(
        f"identify/{res.axis}",
        {
            "study_name": res.study_name,
            "param_names": list(res.space.free),
            "fixed_yaml": yaml.safe_dump(dict(res.space.fixed)),
            "search_loss": res.search_loss,
            "refined_loss": res.fit.loss if res.fit else float("nan"),
            "noise_floor": res.noise_floor,
            "new_trials": res.new_trials,
            "sampler_seed": res.sampler_seed,
            "seconds": res.seconds,
            "interrupted": res.interrupted,
            "model_yaml": yaml.safe_dump(model_section(res.model), sort_keys=False),
            "structure_yaml": yaml.safe_dump(res.structure) if res.structure else "fixed",
            "second_mode_yaml": yaml.safe_dump(mode_summary(res.model)) if res.model.second_mode else "none",
            "cubic": res.model.cubic,  # N/m^3, beyond eq. (4); 0: none
            "hysteresis": list(res.model.hysteresis) or [0.0, 0.0],  # Bouc-Wen stiffness N/m, yield m; 0: none
            "intervals_method": u.method if u else "none",
            "poorly_constrained": (u.not_determined if u else []) or ["(none)"],
            "determined_combinations": [
                f"{c.name} = {c.value:.6g} [{c.low95:.6g}, {c.high95:.6g}]" for c in (u.combinations if u else [])
            ]
            or ["(none)"],
        },
        {
            "trial_loss": res.trial_losses,
            "trial_params": res.trial_params,
            "search_values": res.search_values,
            "values": res.free_values,
            **(
                {
                    "ci95_low": u.low95,
                    "ci95_high": u.high95,
                    "rel_se": u.rel_se,
                    "effect_m": u.effect_m,
                    "determined": u.determined.astype(float),
                    "near_bound": u.near_bound.astype(float),
                }
                | ({"bootstrap_values": u.samples} if u.samples is not None else {})
                if u
                else {}
            ),
        },
    )


def auto_structure(
    case: CaseConfig,
    axis: int,
    records: Sequence[Record],
    options: SearchOptions,
    progress: TrialsProgress | None,
    stage: Callable[[str], None] | None,
) -> Identification:
    """`identify.structure: auto`: eq. (4) with 1 to MAX_UNITS units, and the best of them with the terms beyond
    eq. (4) that ``identify.bounds`` or ``identify.candidates`` gives ranges for (``second_mode``, ``cubic``,
    ``hysteresis``: each, and all together), each identified in a study of its own; the one with the best
    penalized held-out error kept (its ``structure`` lists every candidate)."""
    ident = case.identify
    if ident is None:
        raise DeaError(f"case {case.name}: the config has no `identify` section (bounds of the parameters)")
    if not any(r.role != "fit" for r in records):
        raise DeaError("identify.structure: auto needs held-out records (identify.validation, or --validate)")
    mp = case.axes[axis].model.parameters()
    fixed = {f: float(getattr(mp, f)) for f in ident.fixed if f in SCALAR_NAMES}
    bounds = ident.bounds.model_dump()
    tried = ident.candidates.model_dump(exclude={"coupling_stiffness"}) if ident.candidates is not None else {}
    bounds |= {t: r for t, r in tried.items() if r is not None and bounds.get(t) is None}
    terms = [t for t in TERM_LABELS if bounds.get(t) is not None]
    return select_structure(records, fixed, bounds, terms, options, progress, stage)
