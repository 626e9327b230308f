"""The model's response to a voltage record, as a result object: what ``dea_cli.simulate`` returns."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .equations import ForceDecomposition, force_decomposition
from .integration import simulate_states
from .parameters import ModelParameters

__all__ = ["ModelResponse", "simulate"]


@dataclass(frozen=True)
class ModelResponse:
    """Eq. (4) driven by a held voltage record, at the sample instants.

    Attributes
    ----------
    t : ndarray, (N + 1,)
        Sample instants, s.
    u : ndarray, (N,)
        Voltage held over ``[t_k, t_k+1)``, kV.
    x : ndarray, (N + 1,)
        Displacement, m.
    v : ndarray, (N + 1,)
        Velocity, m/s.
    z : ndarray, (N + 1, n)
        Displacements of the rheological units' springs, m.
    model : ModelParameters
        The parameters simulated.
    """

    t: np.ndarray
    u: np.ndarray
    x: np.ndarray
    v: np.ndarray
    z: np.ndarray
    model: ModelParameters

    @property
    def states(self) -> np.ndarray:
        """``[x, v, z_1 .. z_n]`` per sample instant, (N + 1, 2 + n)."""
        return np.column_stack([self.x, self.v, self.z])

    def forces(self) -> ForceDecomposition:
        """The force terms of eq. (4) along the record (Fig. 9), at the rows where a voltage is applied (N,)."""
        return force_decomposition(self.model, self.x[:-1], self.v[:-1], self.z[:-1], self.u)

    def plot(self) -> Any:
        """Displacement and voltage against time, a matplotlib Figure."""
        from ..report.figures import response_figure

        return response_figure(self.t, self.x, self.u)


def simulate(model: ModelParameters, u_kv: np.ndarray, Ts: float, state0: np.ndarray | None = None) -> ModelResponse:
    """Eq. (4) under the voltages ``u_kv`` (kV, each held over one sample of ``Ts`` s), from rest or ``state0``.

    Parameters
    ----------
    model : ModelParameters
        The parameters of eq. (4) (Table I layout, SI units with U in kV).
    u_kv : (N,) array
        Voltage per sample, kV.
    Ts : float
        Sample time, s.
    state0 : (2 + n,) array, optional
        Initial ``[x, v, z_1 .. z_n]`` (m, m/s, m); rest by default.

    Returns
    -------
    ModelResponse
        ``t``, ``u``, ``x``, ``v``, ``z`` at ``0, Ts, ..., N Ts``; ``.plot()`` draws it.

    Examples
    --------
    >>> import numpy as np, dea_cli as dea
    >>> case = dea.load_case(case="conical")
    >>> model = case.axes[0].model.parameters()
    >>> response = dea.simulate(model, np.full(2000, 3.0), case.rig.Ts)   # 3 kV held for 2 s
    >>> response.x.shape, bool(response.x[-1] > 0)
    ((2001,), True)

    See Also
    --------
    [`ModelParameters`][dea_cli.ModelParameters]: eq. (4)'s parameters; [`run_sinusoid`][dea_cli.run_sinusoid]:
    the same voltages on the (simulated) rig.
    """
    u = np.asarray(u_kv, dtype=float).ravel()
    st = simulate_states(model, u, Ts, state0)
    return ModelResponse(np.arange(len(st)) * Ts, u, st[:, 0], st[:, 1], st[:, 2:], model)
