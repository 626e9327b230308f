"""The ensemble a `--tune` trial runs on: the model's twin and plants around it (every eq. (4) parameter scaled by
exp(spread N(0, 1)), each with a sensor lag from ``control.tune_sensor_lag_s`` and the identified terms beyond eq.
(4)), seeded, while the controller keeps the nominal model."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..config.case import CaseConfig
from ..model import SCALAR_NAMES
from .controllers import control_section as _section

__all__ = ["PERTURBED", "perturbed_plants"]

PERTURBED = (*SCALAR_NAMES, "k", "eta")  # every parameter of eq. (4)


def perturbed_plants(case: CaseConfig, count: int, spread: float, seed: int, *, lag: bool = True) -> list[CaseConfig]:
    """The twin of ``case`` and ``count - 1`` plants with every model parameter scaled by exp(spread N(0,1));
    with ``lag``, each perturbed plant also has a sensor lag drawn uniformly from ``control.tune_sensor_lag_s``
    (the latency a model never has; drawn apart, so the parameter draws do not depend on it).
    An axis's terms beyond eq. (4) (``beyond_eq4``: cubic stiffening, a second mode, hysteresis) are in every
    plant, their cubic coefficient, mode frequency and hysteresis stiffness perturbed alike; the controllers, built
    on ``model``, never see them."""
    data = case.model_dump(mode="json")
    data["plant"].update(profile="twin", lab={}, paper={})
    out = [CaseConfig.model_validate(data)]
    rng = np.random.default_rng(seed)
    lags = np.zeros(count)
    if lag:
        lags = np.random.default_rng([seed, 1]).uniform(*_section(case).tune_sensor_lag_s, size=count)
    for j in range(1, count):
        d = case.model_dump(mode="json")
        lag_s = float(lags[j])
        for ax in d["axes"]:
            for key in PERTURBED:
                v = np.asarray(ax["model"][key], dtype=float)
                ax["model"][key] = (v * np.exp(spread * rng.standard_normal(v.shape))).tolist()
            _perturb_beyond(ax.get("beyond_eq4"), spread, rng)
        effects = {a["name"]: {"sensor_lag_s": lag_s, **(a.pop("beyond_eq4", None) or {})} for a in d["axes"]}
        d["plant"].update(seed=int(case.plant.seed) + j, profile="lab", lab=effects, paper={})
        out.append(CaseConfig.model_validate(d))
    return out


def _perturb_beyond(extra: dict[str, Any] | None, spread: float, rng: np.random.Generator) -> None:
    """Scale a `beyond_eq4` section's cubic coefficient, second-mode frequency and hysteresis stiffness by
    exp(spread N(0,1)) each, in place (three draws whichever terms it holds; none without the section: the eq. (4)
    draws stay as they were)."""
    if extra is None:
        return
    f_cubic, f_mode, f_hyst = np.exp(spread * rng.standard_normal(3))
    extra["cubic"] = float(extra.get("cubic", 0.0)) * float(f_cubic)
    if extra.get("second_mode"):
        extra["second_mode"]["frequency_hz"] *= float(f_mode)
    if extra.get("hysteresis"):
        extra["hysteresis"]["stiffness"] *= float(f_hyst)
