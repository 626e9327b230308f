"""dea: model, identify and control dielectric elastomer actuators (Zou et al., the generalized framework).

The Python API (``import dea_cli as dea``); every command of the `dea` CLI is one of these calls::

    case = dea.load_case(case="conical")                  # a packaged case, or a YAML file
    model = case.axes[0].model.parameters()               # eq. (4), Table I
    response = dea.simulate(model, u_kv, Ts=1e-3)         # the model over a voltage record
    run = dea.run_sinusoid(case, [1.0])                   # eq. (32) on the (simulated) rig: a Run in memory
    ident = dea.identify_model([(u, x)], mass=0.3)        # eq. (33) from arrays, no config needed
    with dea.open_rig(case) as rig:                       # the rig behind its safety layer
        run = dea.closed_loop(rig, dea.make_controllers(case), dea.make_observers(case), reference)
    run.plot()                                            # matplotlib Figures

Names are imported on first use, so ``import dea_cli`` stays light; the subpackages (``dea.model``,
``dea.signals``, ``dea.rig``, ``dea.backends``, ``dea.sim``, ``dea.identify``, ``dea.control``, ``dea.config``,
``dea.workflows``, ``dea.io``, ``dea.report``, ``dea.interop``) hold the rest.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .lazy import lazy_exports


def _version() -> str:
    """The installed distribution's version (looked up on first use: the package's import does nothing)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("dea-cli")
    except PackageNotFoundError:  # running from a source tree
        return "0.1.0+src"


_API = {
    "CASES": "dea_cli.config.case",
    "CaseConfig": "dea_cli.config.case",
    "load_case": "dea_cli.config.case",
    "ModelParameters": "dea_cli.model.parameters",
    "simulate": "dea_cli.model.response",
    "open_rig": "dea_cli.backends",
    "Reference": "dea_cli.signals.reference",
    "trajectory": "dea_cli.signals.trajectories",
    "prediction_errors": "dea_cli.signals.metrics",
    "identify_model": "dea_cli.identify.arrays",
    "EERLSMC": "dea_cli.control.controllers.sliding",
    "RheologicalObserver": "dea_cli.control.observer",
    "closed_loop": "dea_cli.control.loop",
    "make_controllers": "dea_cli.workflows.controllers",
    "make_observers": "dea_cli.workflows.controllers",
    "Run": "dea_cli.results",
    "read_run": "dea_cli.io.runfile",
    "run_sweep": "dea_cli.workflows.characterize",
    "run_sinusoid": "dea_cli.workflows.characterize",
    "run_identify": "dea_cli.workflows.identify",
    "run_control": "dea_cli.workflows.control",
    "run_track": "dea_cli.workflows.track",
    "analyze_slope": "dea_cli.workflows.slope",
    "LiveView": "dea_cli.live.view",
    "view_run": "dea_cli.live.view",
    "DeaError": "dea_cli.errors",
}
"""The public names, and the module each comes from."""
_SUBPACKAGES = (
    "backends",
    "config",
    "control",
    "identify",
    "interop",
    "io",
    "live",
    "model",
    "report",
    "results",
    "rig",
    "signals",
    "sim",
    "workflows",
)

__all__ = [
    "CASES",
    "EERLSMC",
    "CaseConfig",
    "DeaError",
    "LiveView",
    "ModelParameters",
    "Reference",
    "RheologicalObserver",
    "Run",
    "__version__",
    "analyze_slope",
    "closed_loop",
    "identify_model",
    "load_case",
    "make_controllers",
    "make_observers",
    "open_rig",
    "prediction_errors",
    "read_run",
    "run_control",
    "run_identify",
    "run_sinusoid",
    "run_sweep",
    "run_track",
    "simulate",
    "trajectory",
    "view_run",
]

if TYPE_CHECKING:  # for type checkers and documentation tools: the same names, imported eagerly
    __version__: str
    from .backends import open_rig
    from .config.case import CASES, CaseConfig, load_case
    from .control.controllers.sliding import EERLSMC
    from .control.loop import closed_loop
    from .control.observer import RheologicalObserver
    from .errors import DeaError
    from .identify.arrays import identify_model
    from .io.runfile import read_run
    from .live.view import LiveView, view_run
    from .model.parameters import ModelParameters
    from .model.response import simulate
    from .results import Run
    from .signals.metrics import prediction_errors
    from .signals.reference import Reference
    from .signals.trajectories import trajectory
    from .workflows.characterize import run_sinusoid, run_sweep
    from .workflows.control import run_control
    from .workflows.controllers import make_controllers, make_observers
    from .workflows.identify import run_identify
    from .workflows.slope import analyze_slope
    from .workflows.track import run_track


_exported, _ = lazy_exports(__name__, {n: m.removeprefix(f"{__name__}.") for n, m in _API.items()}, globals())


def __getattr__(name: str) -> Any:
    if name == "__version__":
        globals()[name] = value = _version()
        return value
    return _exported(name)


def __dir__() -> list[str]:
    """The public names and subpackages (what ``__all__`` lists), not the module's own machinery."""
    return sorted({*__all__, *_SUBPACKAGES})
