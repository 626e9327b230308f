"""The generalized dynamic model of eq. (4): its parameters, equations and fast integration (the simulated plant,
with what a real DEA adds, is ``dea_cli.sim``).

Pure numpy/scipy/numba: nothing here knows of files, configs or the terminal.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import lazy_exports

if TYPE_CHECKING:
    from .equations import ForceDecomposition, force_decomposition, required_voltage, rhs, static_equilibrium
    from .integration import batch_coefficients, etd_coefficients, simulate_batch, simulate_records, simulate_states
    from .parameters import SCALAR_NAMES, ModelParameters
    from .response import ModelResponse, simulate
    from .stability import PullIn, pull_in

_EXPORTS = {
    "ForceDecomposition": "equations",
    "force_decomposition": "equations",
    "required_voltage": "equations",
    "rhs": "equations",
    "static_equilibrium": "equations",
    "SCALAR_NAMES": "parameters",
    "ModelParameters": "parameters",
    "ModelResponse": "response",
    "simulate": "response",
    "batch_coefficients": "integration",
    "etd_coefficients": "integration",
    "simulate_batch": "integration",
    "simulate_records": "integration",
    "simulate_states": "integration",
    "PullIn": "stability",
    "pull_in": "stability",
}
"""Each public name, and the submodule it comes from (imported when the name is first read)."""
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())

__all__ = [
    "SCALAR_NAMES",
    "ForceDecomposition",
    "ModelParameters",
    "ModelResponse",
    "PullIn",
    "batch_coefficients",
    "etd_coefficients",
    "force_decomposition",
    "pull_in",
    "required_voltage",
    "rhs",
    "simulate",
    "simulate_batch",
    "simulate_records",
    "simulate_states",
    "static_equilibrium",
]
