"""`dea control --tune`: EERLSMC gains tuned with optuna on the simulated closed loop built from the model.

The paper tuned Table III by trial and error. Here lambda, K1, K2 and omega of each axis are searched (log
scale, within decades around Table III) on the simulated rig whose plant *is* the controller's model (the
identified one with ``--model``), with the rig's noise, quantization and limits; xi, beta, gamma, alpha and
the form stay as configured. Each trial runs the compiled loop of :mod:`dea_cli.fastloop` (the same
samples as the HAL loop). Objective per trial: the mean e_rms (%) over the control frequencies (two
cycles each, at least 2 s, after the first cycle) plus ``chatter_weight`` times the chattering of the applied
voltage (V) plus 100 times the fraction of clamped samples.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import optuna

from . import signals
from .closedloop import Reference
from .config import CaseConfig
from .control import _section, make_controller, reference_amplitude
from .fastloop import fast_closed_loop
from .metrics import chattering, prediction_errors
from .observer import RheologicalObserver, make_velocity

__all__ = ["TuneResult", "tune_axis", "with_gains"]

TUNED = ("lam", "K1", "K2", "omega")
optuna.logging.set_verbosity(optuna.logging.WARNING)


@dataclass
class TuneResult:
    axis: str
    gains: dict[str, float]
    table_iii: dict[str, float]
    objective: float
    objective_table_iii: float
    trials: int


def with_gains(case: CaseConfig, axis: str, gains: dict[str, float]) -> CaseConfig:
    """The config with an axis's EERLSMC gains replaced."""
    data = case.model_dump(mode="json")
    data["control"]["eerlsmc"][axis].update(gains)
    return CaseConfig.model_validate(data)


def _objective(case: CaseConfig, axis: int, freqs: list[float], chatter_weight: float) -> float:
    c = _section(case)
    Ts = case.rig.Ts
    names = [a.name for a in case.axes]
    total = 0.0
    for f in freqs:
        C1, C2, _ = reference_amplitude(case, axis, f)
        t = signals.sample_times(max(2.0, 3.0 / f), Ts)
        xr = np.full((len(t), len(names)), c.hold_m)
        xr[:, axis] = signals.sinusoid_reference(t, C1, C2, f)
        ctls = [make_controller(case, i, "eerlsmc") for i in range(len(names))]
        obs = [
            RheologicalObserver(a.model.parameters(), Ts, make_velocity(c.velocity, Ts, c.velocity_bandwidth_hz))
            for a in case.axes
        ]
        run = fast_closed_loop(case, ctls, obs, Reference.from_samples(xr, Ts))  # type: ignore[arg-type]
        if run.completed < len(t):  # the stroke left the sensor's range
            return 1e3
        keep = slice(int(1 / (f * Ts)), None)
        e_rms = prediction_errors(xr[keep, axis], run.x[keep, axis])[1]
        total += e_rms + chatter_weight * 1e3 * chattering(run.u[keep, axis]) + 100 * run.saturated[axis] / len(t)
    return total / len(freqs)


def tune_axis(
    case: CaseConfig,
    axis: int,
    *,
    trials: int = 40,
    seed: int = 0,
    chatter_weight: float = 0.05,
    progress: Callable[[int, int, float], None] | None = None,
) -> TuneResult:
    """Tune one axis's EERLSMC on the twin of ``case``'s model (profile twin: the plant is the model)."""
    data = case.model_dump(mode="json")
    data["plant"]["profile"] = "twin"
    twin = CaseConfig.model_validate(data)
    c = _section(twin)
    name = twin.axes[axis].name
    base = {k: float(getattr(c.eerlsmc[name], k)) for k in TUNED}
    freqs = list(c.frequencies_hz)
    study = optuna.create_study(sampler=optuna.samplers.TPESampler(seed=seed, multivariate=True))
    ref_obj = _objective(twin, axis, freqs, chatter_weight)
    study.enqueue_trial(base)  # Table III itself is the first candidate
    for k in range(trials):
        tr = study.ask({n: optuna.distributions.FloatDistribution(base[n] / 30, base[n] * 30, log=True) for n in TUNED})
        try:
            value = _objective(with_gains(twin, name, dict(tr.params)), axis, freqs, chatter_weight)
        except Exception:  # gains the config rejects (e.g. a reference the model cannot reach)
            value = 1e3
        study.tell(tr, value if math.isfinite(value) else 1e3)
        if progress is not None:
            progress(k + 1, trials, study.best_value)
    return TuneResult(name, dict(study.best_params), base, float(study.best_value), float(ref_obj), trials)
