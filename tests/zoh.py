"""The independent reference of the integration tests: ODEPACK's LSODA (``scipy.integrate.odeint``, stiff-capable,
compiled) restarted on every sample interval with the input held, as the DAC holds it. (solve_ivp's Radau gives
the same solution to 1e-11 of the stroke, at seven times the cost of its per-call Python set-up.)"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from scipy.integrate import odeint


def held_input_solution(
    rhs: Callable[[float, np.ndarray, Any], Sequence[float] | np.ndarray],
    y0: np.ndarray,
    inputs: Sequence[Any] | np.ndarray,
    dt: float,
    *,
    rtol: float = 1e-11,
    atol: float = 1e-15,
) -> np.ndarray:
    """The states at every sample instant, shape ``(len(inputs) + 1, len(y0))``: ``rhs(t, y, u_k)`` integrated
    over each interval of ``dt`` with ``u_k`` held. A failed interval raises (odeint itself only warns)."""
    y = np.array(y0, dtype=float)
    out = [y.copy()]
    for uk in inputs:
        sol, info = odeint(rhs, y, [0.0, dt], args=(uk,), tfirst=True, rtol=rtol, atol=atol, full_output=True)
        if info["message"] != "Integration successful.":
            raise RuntimeError(f"the reference integration failed: {info['message']}")
        y = sol[-1]
        out.append(y.copy())
    return np.array(out)
