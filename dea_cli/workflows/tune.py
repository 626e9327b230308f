"""`dea control --tune`: EERLSMC gains tuned with optuna on the simulated closed loop built from the model.

The paper tuned Table III by trial and error. Here lambda, K1, K2 and omega of each axis are searched (log
scale, within decades around Table III) on simulated rigs built from the controller's model (the identified
one with ``--model``), with the rig's noise, quantization and limits; xi, beta, gamma, alpha and the form stay
as configured. Each trial runs the compiled loop of ``dea_cli.sim.fastloop`` (the same samples as the HAL loop).

Tuning on the model's exact twin overfits it: gains that exploit a perfect model ring on a real actuator.
So the loop is run on an *ensemble*: the twin plus ``ensemble - 1`` plants whose every parameter is the
model's times ``exp(spread N(0, 1))`` (seeded, and each with its own sensor noise), while the controller and
observer keep the nominal model; each perturbed plant also gets a sensor lag drawn uniformly from
``control.tune_sensor_lag_s`` (the latency a model never has; by default 0-1 ms). Objective
per trial: the mean over the ensemble, the axes and the control frequencies (two cycles each, at least 2 s,
after the first cycle) of the tracking axis's e_rms (%), the holding axes' C_rms (in % of the reference span),
``chatter_weight`` times the chattering of every axis's applied voltage (V) and ``clamp_weight`` times its
fraction of clamped samples.

A set tuned on the model can still lose track on the actuator the model was identified on. Given that rig
(``rig``: the simulated rig's case), the search's best few sets (``RIG_FINALISTS``) and the starting sets are
each run once on it with the same references and objective, and the finalist that does best there is used, if it
does at least as well as the best start; otherwise that start is kept and the result says so.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from optuna.distributions import FloatDistribution
from pydantic import ValidationError

from ..backends import open_rig
from ..backends.sim import SimRig
from ..config.case import CaseConfig
from ..control.controllers import CONTROLLERS
from ..control.loop import run_closed_loop
from ..control.tuning import SPAN, Scored, best_trials, gain_ranges, run_cost, search_gains
from ..errors import DeaError, SafetyStop
from ..signals.reference import Reference
from ..sim.fastloop import FastRun, fast_closed_loop, has_compiled_twin
from .controllers import control_section as _section
from .controllers import controller_gains, controller_spec, make_controller, make_observers
from .ensemble import PERTURBED, perturbed_plants
from .references import after_first_cycle, check_hold, tracking_reference

__all__ = [
    "PERTURBED",
    "SPAN",
    "TuneResult",
    "perturbed_plants",
    "tune_axis",
    "tune_case",
    "with_gains",
    "with_retuned",
]

TUNED = CONTROLLERS.get("eerlsmc").tunable  # lam, K1, K2, omega: what control.retuned holds
BANDWIDTH = "velocity_bandwidth_hz"
"""The velocity estimator's bandwidth (``control.velocity_bandwidth_hz``), searched with the first axis's gains."""
BANDWIDTH_CEILING = 0.25
"""The highest alpha-beta bandwidth searched, fraction of the sampling rate (250 Hz at 1 kHz); the lowest is the
configured one: a slower estimate only adds lag, and the other controllers share it (a planar paper-profile
search allowed down to 10 Hz picks 11 Hz, where the adaptive variant's observer settles at no bandwidth)."""


@dataclass
class TuneResult:
    """One axis's tuning: the gains found beside the configured ones (Table III for the EERLSMC)."""

    axis: str
    gains: dict[str, float]
    table_iii: dict[str, float]  # the configured gains the search started from
    objective: float
    objective_table_iii: float
    trials: int
    ensemble: int
    spread: float
    from_start: bool = False  # no search trial beat a starting set (Table III or the config's retuned one)
    controller: str = "eerlsmc"
    rig_objective: float = float("nan")  # the tuned set's objective on the rig (NaN: not checked on one)
    rig_objective_start: float = float("nan")  # the best starting set's there
    kept_start: bool = False  # the tuned set did worse on the rig than a starting set, which is used instead


def with_gains(case: CaseConfig, axis: str, gains: dict[str, float], section: str = "eerlsmc") -> CaseConfig:
    """The config with some of an axis's gains under ``control.<section>`` replaced (for the EERLSMC, the
    Table III slot); a ``BANDWIDTH`` among them is the velocity estimator's, ``control.velocity_bandwidth_hz``."""
    data = case.model_dump(mode="json")
    own = dict(gains)
    if BANDWIDTH in own:
        data["control"][BANDWIDTH] = float(own.pop(BANDWIDTH))
    data["control"][section][axis].update(own)
    return CaseConfig.model_validate(data)


def with_retuned(case: CaseConfig, gains: dict[str, dict[str, float]], source: str = "") -> CaseConfig:
    """The config with retuned gains for the given axes (the others keep theirs, or Table III's), selected; a
    ``BANDWIDTH`` among an axis's gains is written as ``control.velocity_bandwidth_hz``."""
    data = case.model_dump(mode="json")
    c = data["control"]
    for name, e in c["eerlsmc"].items():
        if name in gains:
            c["retuned"][name] = {**{k: float(gains[name][k]) for k in TUNED}, "source": source}
            if BANDWIDTH in gains[name]:
                c[BANDWIDTH] = float(gains[name][BANDWIDTH])
        elif name not in c["retuned"]:
            c["retuned"][name] = {**{k: e[k] for k in TUNED}, "source": "Table III"}
    c["gains"] = "retuned"
    return CaseConfig.model_validate(data)


def _selected(case: CaseConfig) -> CaseConfig:
    """The config with every axis's selected gain set written into the Table III slot (what trials vary)."""
    data = case.model_dump(mode="json")
    c = _section(case)
    for name in c.eerlsmc:
        data["control"]["eerlsmc"][name] = c.gain_set(name).model_dump(mode="json")
    data["control"].update(retuned={}, gains="table_iii")
    return CaseConfig.model_validate(data)


Refs = list[list[tuple[float, Reference, float]]]  # per tracking axis, per frequency: (f, reference, C1)


def _references(model: CaseConfig, freqs: list[float]) -> Refs:
    """Eq. (34) on each axis in turn at each frequency (two cycles, at least 2 s); they depend on the model
    only, not on the gains, so a tuning computes them once."""
    return [
        [(f, *tracking_reference(model, axis, f, max(2.0, 3.0 / f))[:2]) for f in freqs]
        for axis in range(len(model.axes))
    ]


def _loop(plant: CaseConfig, model: CaseConfig, controller: str, ref: Reference) -> FastRun:
    """One closed loop of ``controller`` (built on ``model``) on a fresh simulated rig of ``plant``: compiled
    when the controller has a compiled twin, else through the hardware-abstraction layer (the same samples)."""
    ctls = [make_controller(model, i, controller) for i in range(len(model.axes))]
    if all(has_compiled_twin(c) for c in ctls):
        return fast_closed_loop(SimRig(plant), ctls, make_observers(model), ref)  # type: ignore[arg-type]
    with open_rig(plant) as rig:
        try:
            seg = run_closed_loop(rig, ctls, make_observers(model), ref)
        except SafetyStop:  # the stroke left the sensor's range
            return FastRun(np.zeros((0, len(ctls))), np.zeros((0, len(ctls))), np.zeros((0, len(ctls))), np.zeros(0), 0)
    sat = np.array([c.saturated for c in ctls])
    return FastRun(seg["x"], seg["u"], seg["delta"], sat, seg.n)


def _objective(
    model: CaseConfig, plants: list[CaseConfig], refs: Refs, weights: tuple[float, float], controller: str = "eerlsmc"
) -> float:
    """Mean over plants and over every axis tracking at every frequency (the others holding) of e_rms of the
    tracking axis, plus C_rms of the holding axes in % of the reference span, plus the penalties (all axes)."""
    Ts = model.rig.Ts
    hold = _section(model).hold_m
    total, count = 0.0, 0
    for axis, per_f in enumerate(refs):
        for plant in plants:
            for f, ref, C1 in per_f:
                run = _loop(plant, model, controller, ref)
                n = len(ref.x)
                if run.completed < n:  # the stroke left the sensor's range
                    return 1e3
                keep = after_first_cycle(n, f, Ts)
                total += run_cost(ref.x[keep], run.x[keep], run.u[keep], run.saturated, n, axis, hold, 2 * C1, weights)
                count += 1
    return total / count


def _score(
    model: CaseConfig,
    axis: str,
    gains: dict[str, float],
    section: str,
    plants: list[CaseConfig],
    refs: Refs,
    weights: tuple[float, float],
    controller: str,
) -> float:
    """``_objective`` of ``model`` with ``axis``'s gains replaced; 1e3 for gains the config rejects, a
    reference the model cannot reach, or a non-finite value."""
    try:
        value = _objective(with_gains(model, axis, gains, section), plants, refs, weights, controller)
    except (DeaError, ValidationError):
        return 1e3
    return value if math.isfinite(value) else 1e3


def _own_section(case: CaseConfig, controller: str) -> CaseConfig:
    """The config with the gains a variant of the EERLSMC takes from it (where its own section has none) written
    into its own section, the slot its trials vary."""
    section = controller_spec(controller).gains_section
    data = case.model_dump(mode="json")
    own = data["control"].setdefault(section, {})
    missing = [i for i, a in enumerate(case.axes) if section != "eerlsmc" and a.name not in own]
    if not missing:
        return case
    for i in missing:
        own[case.axes[i].name] = controller_gains(case, i, controller).model_dump(mode="json")
    return CaseConfig.model_validate(data)


def _start_sets(case: CaseConfig, section: str, name: str, tunable: tuple[str, ...]) -> list[dict[str, float]]:
    """The first trials: the configured gains (Table III for the EERLSMC), then any retuned EERLSMC set."""
    c = _section(case)
    gains = c.section_gains(section)[name]
    base = {k: float(getattr(gains, k)) for k in tunable}
    bad = [k for k, v in base.items() if not v > 0]
    if bad:
        raise DeaError(f"--tune: control.{section}.{name}.{bad[0]} = {base[bad[0]]:g}; tuning searches positive gains")
    starts = [base]
    if section == "eerlsmc" and name in c.retuned and any(getattr(c.retuned[name], k) != base[k] for k in tunable):
        starts.append({k: float(getattr(c.retuned[name], k)) for k in tunable})
    return starts


def _search_space(
    case: CaseConfig, section: str, name: str, tunable: tuple[str, ...], bandwidth: bool
) -> tuple[list[dict[str, float]], dict[str, FloatDistribution]]:
    """The starting sets and each searched value's range: the gains within ``SPAN`` of the configured ones,
    with ``bandwidth`` also the velocity estimator's, from the configured one up to ``BANDWIDTH_CEILING``:
    the noise a faster estimate lets into U against the lag it removes is settled by the same objective."""
    starts = _start_sets(case, section, name, tunable)
    extra = {}
    if bandwidth:
        bw = float(_section(case).velocity_bandwidth_hz)
        extra[BANDWIDTH] = (bw, BANDWIDTH_CEILING / case.rig.Ts)
        starts = [{**s, BANDWIDTH: bw} for s in starts]
    return starts, gain_ranges({n: starts[0][n] for n in tunable}, extra)


def tune_axis(
    case: CaseConfig,
    axis: int,
    *,
    controller: str = "eerlsmc",
    trials: int = 40,
    seed: int = 0,
    chatter_weight: float = 0.02,
    clamp_weight: float = 10.0,
    ensemble: int = 6,
    spread: float = 0.05,
    progress: Callable[[int, int, float], None] | None = None,
    rig: CaseConfig | None = None,
    bandwidth: bool | None = None,
) -> TuneResult:
    """Tune one axis's ``controller`` (its ``tunable`` gains, log scale within ``SPAN`` of the configured
    values) on an ensemble of plants around ``case``'s model (``ensemble=1``: its twin); the other axes keep
    their gains (tune them in turn, passing the result on: ``tune_case``). ``bandwidth`` (default: on the
    first axis, with the alpha-beta estimator): the velocity estimator's bandwidth too (``_search_space``).
    With ``rig`` (a simulated rig's case), the tuned set is checked on it against the starting sets first."""
    spec = controller_spec(controller)
    if not spec.tunable:
        raise DeaError(f"--tune: controller {controller!r} has no tunable gains (it shares the {spec.gains_section}'s)")
    case = _own_section(case, controller)
    plants = perturbed_plants(case, ensemble, spread, seed)
    model = _selected(plants[0])  # the controller's model: the twin, with the selected gains as trial slot
    name, section = model.axes[axis].name, spec.gains_section
    c = _section(case)
    searched = bandwidth if bandwidth is not None else (axis == 0 and c.velocity == "alpha_beta")
    starts, dists = _search_space(case, section, name, spec.tunable, searched)
    refs = _references(model, list(c.frequencies_hz))
    weights = (chatter_weight, clamp_weight)

    def score(gains: dict[str, float]) -> float:
        return _score(model, name, gains, section, plants, refs, weights, controller)

    study, values = search_gains(score, starts, dists, trials, seed, progress)
    best = study.best_trial
    assert best.value is not None  # the best trial of a single-objective study is a complete one, with its value
    from_start = best.number < len(starts)
    result = TuneResult(
        name,
        dict(best.params),
        starts[0],
        float(best.value),
        values[0],
        len(values),
        ensemble,
        spread,
        from_start,
        spec.name,
    )
    if rig is None:
        return result
    finalists = best_trials(study, len(starts), RIG_FINALISTS) or [(result.gains, result.objective)]
    return _checked_on_rig(result, rig, model, list(zip(starts, values)), finalists, refs, weights)


RIG_FINALISTS = 4
"""Search trials (the best by the ensemble's objective) run on the rig beside the starting sets when a tuning is
checked there: the model's ranking of near-equal sets is not the actuator's, and one run each settles it."""


def _checked_on_rig(
    result: TuneResult,
    rig: CaseConfig,
    model: CaseConfig,
    starts: Scored,
    finalists: Scored,
    refs: Refs,
    weights: tuple[float, float],
) -> TuneResult:
    """The search's finalists and each start run once on ``rig`` (same references and objective); the set that
    does best there is used: a finalist, or a start when every finalist does worse there (``kept_start``). A
    finalist used is a search trial, so the result is then not ``from_start`` even where no trial beat a start on
    the ensemble."""
    args = (controller_spec(result.controller).gains_section, [rig], refs, weights, result.controller)
    on_rig = [[_score(model, result.axis, g, *args) for g, _ in sets] for sets in (finalists, starts)]
    j, k = int(np.argmin(on_rig[0])), int(np.argmin(on_rig[1]))
    kept = on_rig[1][k] < on_rig[0][j]
    gains, objective = starts[k] if kept else finalists[j]
    return replace(
        result,
        gains=dict(gains),
        objective=objective,
        from_start=result.from_start and kept,
        rig_objective=on_rig[0][j],
        rig_objective_start=on_rig[1][k],
        kept_start=kept,
    )


def tune_case(
    case: CaseConfig,
    *,
    controller: str = "eerlsmc",
    trials: int = 60,
    ensemble: int = 6,
    spread: float = 0.05,
    seed: int = 0,
    source: str = "",
    progress: Callable[[str], Callable[[int, int, float], None]] | None = None,
    rig: CaseConfig | None = None,
) -> tuple[CaseConfig, list[TuneResult]]:
    """Tune every axis in turn (each on the gains already tuned for the ones before it); returns the config with
    the tuned gains (for the EERLSMC as its selected ``control.retuned`` set, for another controller in its
    own section), and the per-axis results. With ``rig`` (the simulated rig's case), each axis's tuned set is
    checked on it first and a starting set kept where the tuned one does worse there (``TuneResult.kept_start``)."""
    check_hold(case)  # before the tuning: its objective scores the other axes holding control.hold_m
    section = controller_spec(controller).gains_section
    case = _own_section(case, controller)
    results = []
    for i, a in enumerate(case.axes):
        bar = progress(a.name) if progress is not None else None
        r = tune_axis(
            case,
            i,
            controller=controller,
            trials=trials,
            ensemble=ensemble,
            spread=spread,
            seed=seed,
            progress=bar,
            rig=rig,
        )
        results.append(r)
        if section == "eerlsmc":
            case = with_retuned(case, {r.axis: r.gains}, source)
        else:
            case = with_gains(case, r.axis, r.gains, section)
    return case, results
