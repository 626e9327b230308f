"""Controllers behind one contract (``make_step``), registered by name: the EERLSMC and the baselines.

A new controller is one module here (its class, its gains model and a ``ControllerSpec``) and one line
below, or a module of another package registered in the entry-point group ``dea_cli.controllers``; configs,
the CLI's ``--controller`` choices, ``--tune`` and the report read it from ``CONTROLLERS``.
"""

from __future__ import annotations

import warnings
from importlib.metadata import entry_points

from ...registry import Registry
from . import compensated, coupled, hysteresis, pid, sliding
from .base import ControlInput, Controller, ControllerSpec
from .pid import PID, PidGains
from .sliding import (
    EERLSMC,
    EerlsmcGains,
    EnhancedExponentialReachingLaw,
    SignReachingLaw,
    SlidingModeController,
    SuperTwisting,
    equivalent_force,
    sliding_surface,
)

__all__ = [
    "CONTROLLERS",
    "EERLSMC",
    "PID",
    "ControlInput",
    "Controller",
    "ControllerSpec",
    "EerlsmcGains",
    "EnhancedExponentialReachingLaw",
    "PidGains",
    "SignReachingLaw",
    "SlidingModeController",
    "SuperTwisting",
    "equivalent_force",
    "sliding_surface",
]

CONTROLLERS: Registry[ControllerSpec] = Registry("controller")
"""Every controller by name (the first is the paper's, the default)."""
for _spec in (*sliding.SPECS, *compensated.SPECS, *hysteresis.SPECS, *coupled.SPECS, pid.SPEC):
    CONTROLLERS.add(_spec.name, _spec)

GROUP = "dea_cli.controllers"
"""Entry-point group of controllers from other packages (each entry a ControllerSpec)."""
for _ep in entry_points(group=GROUP):
    try:
        _spec = _ep.load()
        if not isinstance(_spec, ControllerSpec):
            raise TypeError(f"{type(_spec).__name__} is not a ControllerSpec")
        CONTROLLERS.add(_spec.name, _spec)
    except Exception as _e:  # a broken plugin must not break dea
        warnings.warn(f"controller plugin {_ep.name!r} ({_ep.value}) not loaded: {_e}", stacklevel=1)
