"""The optuna samplers identification can use, by name (``dea_cli.names.SAMPLER_NAMES``); optuna is imported
when one is made."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

from ...errors import DeaError
from ...names import SAMPLER_NAMES
from ...registry import Registry

__all__ = ["SAMPLERS", "SAMPLER_NAMES", "make_sampler"]


def _tpe(seed: int, n_startup: int) -> Any:
    import optuna

    return optuna.samplers.TPESampler(seed=seed, multivariate=True, n_startup_trials=n_startup)


def _cmaes(seed: int, n_startup: int) -> Any:
    import optuna

    return optuna.samplers.CmaEsSampler(seed=seed, n_startup_trials=n_startup)


def _gp(seed: int, n_startup: int) -> Any:
    import optuna

    try:
        importlib.import_module("torch")  # only whether it imports (optional, without type information)
    except ImportError:
        raise DeaError("--sampler gp: optuna's GP sampler needs PyTorch; pip install 'dea-cli[gp]'") from None
    return optuna.samplers.GPSampler(seed=seed, n_startup_trials=n_startup)


SAMPLERS: Registry[Callable[[int, int], Any]] = Registry("sampler")
"""Optuna samplers by name: factory(seed, n_startup_trials) -> sampler (optuna imported when one is made):
multivariate TPE (the default), a Gaussian process (needs PyTorch), CMA-ES."""
for _name, _factory in zip(SAMPLER_NAMES, (_tpe, _gp, _cmaes), strict=True):
    SAMPLERS.add(_name, _factory)


def make_sampler(name: str, seed: int, n_startup: int) -> Any:
    """The optuna sampler ``name`` (``SAMPLER_NAMES``), seeded, after ``n_startup`` random trials."""
    return SAMPLERS.get(name, option="--sampler")(seed, n_startup)
