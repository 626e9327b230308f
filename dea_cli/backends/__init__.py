"""Backends of the hardware-abstraction layer: ``open_rig(case, backend)`` finds one and wraps it in the safety
layer. ``sim`` (the simulated rig) is built in; others register a factory ``factory(case, seed) -> Rig`` in the
entry-point group ``dea_cli.backends`` (``udp``, a real-time I/O target over dea-udp v1, is registered so).
"""

from __future__ import annotations

from collections.abc import Callable
from importlib import import_module
from importlib.metadata import entry_points
from typing import TYPE_CHECKING, Any

from ..errors import BackendError, DeaError
from ..limits import check_seed
from ..rig import PacedRig, RealtimePolicy, Rig, SafeRig

if TYPE_CHECKING:
    from ..config.case import CaseConfig

__all__ = ["available_backends", "open_rig", "register_backend"]

GROUP = "dea_cli.backends"
_BUILTIN = {"sim": "dea_cli.backends.sim:open_sim_rig"}  # `udp` is registered through the entry points (pyproject)


def register_backend(name: str, target: str | Callable[..., Any]) -> None:
    """Make backend ``name`` available in this process: ``target`` is a factory ``factory(case, seed=None) ->
    Rig`` or its ``"module:attr"`` path. (A package registers its backends in the entry-point group
    ``dea_cli.backends`` instead, for every process.)"""
    _BUILTIN[name] = target if isinstance(target, str) else f"{target.__module__}:{target.__qualname__}"


def available_backends() -> dict[str, str]:
    """Backend name -> ``module:factory`` for the built-in and every registered backend."""
    found = dict(_BUILTIN)
    for ep in entry_points(group=GROUP):
        found[ep.name] = ep.value
    return found


def _load(name: str, target: str) -> Callable[..., Any]:
    module, _, attr = target.partition(":")
    try:
        obj: Any = import_module(module)
        for part in attr.split("."):
            obj = getattr(obj, part)
    except Exception as e:  # a broken plugin must not crash the CLI
        raise BackendError(f"backend {name!r} ({target}) failed to load: {type(e).__name__}: {e}") from None
    return obj


def open_rig(case: CaseConfig, backend: str = "sim", *, seed: int | None = None, realtime: bool = False) -> SafeRig:
    """Open the rig of a validated case config behind the safety layer.

    Parameters
    ----------
    case : CaseConfig
        The case: its axes (channels and voltage limits) and, for the simulated rig, its plant.
    backend : str
        A backend name (``sim``, or one registered in the entry-point group ``dea_cli.backends``).
    seed : int, optional
        Seed of the simulated sensor noise (default: the config's ``plant.seed``).
    realtime : bool
        Pace every sample on a monotonic clock (``PacedRig``, policy ``rig.realtime``),
        recording each one's wall time, compute time and lateness.

    Returns
    -------
    SafeRig
        The rig; no command above a channel's limit or below 0 kV ever leaves it.

    Examples
    --------
    >>> import dea_cli as dea
    >>> case = dea.load_case(case="conical")
    >>> with dea.open_rig(case, seed=0) as rig:
    ...     rig.Ts, float(rig.limits_kv[0])   # the sample time, s, and the channel's voltage limit, kV
    (0.001, 5.0)

    See Also
    --------
    [`closed_loop`][dea_cli.closed_loop]: a controller on the rig; [`run_sinusoid`][dea_cli.run_sinusoid],
    [`run_sweep`][dea_cli.run_sweep]: open-loop experiments that open it themselves.
    """
    check_seed(seed, "seed of the sensor noise (--seed)")
    name = backend
    backends = available_backends()
    if name not in backends:
        raise BackendError(f"--backend {name!r}: unknown backend; installed: {', '.join(sorted(backends))}")
    policy = RealtimePolicy(**case.rig.realtime.model_dump()) if realtime else None  # checked before the backend
    factory = _load(name, backends[name])
    try:
        rig = factory(case, seed=seed)
    except DeaError:
        raise
    except Exception as e:
        raise BackendError(f"backend {name!r} failed to start: {type(e).__name__}: {e}") from None
    if not isinstance(rig, Rig):
        raise BackendError(f"backend {name!r} returned {type(rig).__name__}, not a dea_cli.rig.Rig")
    axes = [a.name for a in case.axes]
    channels = [c.name for c in rig.channels]
    if channels != axes:
        rig.safe_stop()
        raise BackendError(f"backend {name!r} has channels {channels}, the config's axes are {axes}")
    if policy is not None:
        rig = PacedRig(rig, policy)
    return SafeRig(rig, limits_kv=[a.voltage_limit_kv for a in case.axes])
