"""`dea control --tune`: EERLSMC gains tuned with optuna on the simulated closed loop built from the model.

The paper tuned Table III by trial and error. Here lambda, K1, K2 and omega of each axis are searched (log
scale, within decades around Table III) on the simulated rig whose plant *is* the controller's model (the
identified one with ``--model``), with the rig's noise, quantization and limits; xi, beta, gamma, alpha and
the form stay as configured. Objective per trial: the mean e_rms (%) over the control frequencies (two
cycles each, at least 2 s, after the first cycle) plus ``chatter_weight`` times the chattering of the applied
voltage (V) plus 100 times the fraction of clamped samples.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import optuna

from . import signals
from .closedloop import Reference, run_closed_loop
from .config import CaseConfig
from .control import _section, make_controller, reference_amplitude
from .metrics import chattering, prediction_errors
from .observer import RheologicalObserver, make_velocity
from .rig import open_rig
from .runfile import RunWriter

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


def _objective(case: CaseConfig, axis: int, freqs: list[float], chatter_weight: float, workdir: Path) -> float:
    c = _section(case)
    Ts = case.rig.Ts
    names = [a.name for a in case.axes]
    total = 0.0
    with (
        open_rig("sim", case) as rig,
        RunWriter(workdir / f"t{np.random.default_rng().integers(1 << 60)}.h5", {"channels": names}) as w,
    ):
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
            try:
                run_closed_loop(rig, ctls, obs, Reference.from_samples(xr, Ts), w, f"f{f:g}", {})
            except Exception:  # a trial that drives the stroke out of the sensor's range
                return 1e3
            s = w.read().segments[-1]
            keep = slice(int(1 / (f * Ts)), None)
            x = s.data["x"].reshape(s.n_samples, -1)[keep, axis]
            u = s.data["u"].reshape(s.n_samples, -1)[keep, axis]
            e_rms = prediction_errors(xr[keep, axis], x)[1]
            total += e_rms + chatter_weight * 1e3 * chattering(u) + 100 * ctls[axis].saturation_fraction
    Path(w.path).unlink(missing_ok=True)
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
    with tempfile.TemporaryDirectory() as d:
        work = Path(d)
        ref_obj = _objective(twin, axis, freqs, chatter_weight, work)
        study.enqueue_trial(base)  # Table III itself is the first candidate
        for k in range(trials):
            tr = study.ask(
                {n: optuna.distributions.FloatDistribution(base[n] / 30, base[n] * 30, log=True) for n in TUNED}
            )
            gains = dict(tr.params)
            try:
                value = _objective(with_gains(twin, name, gains), axis, freqs, chatter_weight, work)
            except Exception:  # gains the config rejects (e.g. a reference the model cannot reach)
                value = 1e3
            study.tell(tr, value if math.isfinite(value) else 1e3)
            if progress is not None:
                progress(k + 1, trials, study.best_value)
    return TuneResult(name, dict(study.best_params), base, float(study.best_value), ref_obj, trials)
