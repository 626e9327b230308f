"""Control (Section III): controllers behind one ``make_step`` contract, the state observer of Proposition 3 and
the closed loop on a rig."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import lazy_exports

if TYPE_CHECKING:
    from .controllers import EERLSMC, PID, ControlInput, Controller, SlidingModeController
    from .loop import closed_loop, run_closed_loop
    from .observer import AlphaBetaVelocity, BackwardDifference, RheologicalObserver, make_velocity

_EXPORTS = {
    "EERLSMC": "controllers",
    "PID": "controllers",
    "ControlInput": "controllers",
    "Controller": "controllers",
    "SlidingModeController": "controllers",
    "closed_loop": "loop",
    "run_closed_loop": "loop",
    "AlphaBetaVelocity": "observer",
    "BackwardDifference": "observer",
    "RheologicalObserver": "observer",
    "make_velocity": "observer",
}
"""Each public name, and the submodule it comes from (imported when the name is first read)."""
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())

__all__ = [
    "EERLSMC",
    "PID",
    "AlphaBetaVelocity",
    "BackwardDifference",
    "ControlInput",
    "Controller",
    "RheologicalObserver",
    "SlidingModeController",
    "closed_loop",
    "make_velocity",
    "run_closed_loop",
]
