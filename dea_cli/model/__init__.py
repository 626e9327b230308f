"""The generalized dynamic model of eq. (4): its parameters, equations and fast integration (the simulated plant,
with what a real DEA adds, is ``dea_cli.sim``).

Pure numpy/scipy/numba: nothing here knows of files, configs or the terminal.
"""

from __future__ import annotations

from .equations import ForceDecomposition, force_decomposition, required_voltage, rhs, static_equilibrium
from .parameters import SCALAR_NAMES, ModelParameters
from .response import ModelResponse, simulate
from .simulate import batch_coefficients, etd_coefficients, simulate_batch, simulate_records, simulate_states

__all__ = [
    "SCALAR_NAMES",
    "ForceDecomposition",
    "ModelParameters",
    "ModelResponse",
    "batch_coefficients",
    "etd_coefficients",
    "force_decomposition",
    "required_voltage",
    "rhs",
    "simulate",
    "simulate_batch",
    "simulate_records",
    "simulate_states",
    "static_equilibrium",
]
