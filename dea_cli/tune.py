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

import optuna

from .config import CaseConfig
from .control import _section, after_first_cycle, make_controller, make_observers, tracking_reference
from .fastloop import fast_closed_loop
from .metrics import chattering, prediction_errors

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
    Ts = case.rig.Ts
    total = 0.0
    for f in freqs:
        ref, _, _, _ = tracking_reference(case, axis, f, max(2.0, 3.0 / f))
        ctls = [make_controller(case, i, "eerlsmc") for i in range(len(case.axes))]
        run = fast_closed_loop(case, ctls, make_observers(case), ref)  # type: ignore[arg-type]
        n = len(ref.x)
        if run.completed < n:  # the stroke left the sensor's range
            return 1e3
        keep = after_first_cycle(n, f, Ts)
        e_rms = prediction_errors(ref.x[keep, axis], run.x[keep, axis])[1]
        total += e_rms + chatter_weight * 1e3 * chattering(run.u[keep, axis]) + 100 * run.saturated[axis] / n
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
