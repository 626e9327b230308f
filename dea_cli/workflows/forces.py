"""Replay a recorded voltage through the model: states and the force decomposition of any run (Fig. 9)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config.case import CaseConfig
from ..errors import DataError
from ..model import ForceDecomposition, ModelParameters, force_decomposition
from ..model.integration import simulate_states
from ..results import Run

__all__ = ["SegmentForces", "replay_states", "run_case", "run_forces"]


def replay_states(model: ModelParameters, u_kv: np.ndarray, Ts: float) -> np.ndarray:
    """Model states ``[x, v, z_1..z_n]`` at each row of a record (N, 2 + n), starting from rest.

    Row k is the state at t_k, before ``u[k]`` is applied (the run-file convention).
    """
    return simulate_states(model, np.asarray(u_kv, dtype=float), Ts)[:-1]


@dataclass(frozen=True)
class SegmentForces:
    segment: str
    axis: str
    t: np.ndarray
    forces: ForceDecomposition


def run_case(run: Run) -> CaseConfig:
    """The validated config a run was recorded with."""
    return CaseConfig.from_yaml(str(run.attrs.get("config_yaml", "")), f"{run.path} (its config_yaml)")


def run_forces(run: Run, case: CaseConfig | None = None, segment: str | None = None) -> list[SegmentForces]:
    """Force terms of eq. (4) for each (or one) segment's excited axis, the model replayed on ``u``.

    ``case`` supplies the model (default: the config recorded in the run).
    """
    case = case or run_case(run)
    names = [a.name for a in case.axes]
    channels = list(run.attrs.get("channels", names))
    if channels != names:
        raise DataError(f"{run.path}: recorded on axes {channels}, but the model's config has axes {names}")
    out = []
    for s in run.segments:
        if segment is not None and s.name != segment and not s.name.endswith(f"_{segment}"):
            continue
        if s.n == 0:
            continue
        axis = s.attrs.get("axis", names[0])
        i = names.index(axis)
        u = s.column("u", i)
        model = case.axes[i].model.parameters()
        st = replay_states(model, u, float(s.attrs.get("Ts", case.rig.Ts)))
        out.append(SegmentForces(s.name, axis, s["t"], force_decomposition(model, st[:, 0], st[:, 1], st[:, 2:], u)))
    if segment is not None and not out:
        raise DataError(f"{run.path}: no segment named {segment!r}; segments: {[s.name for s in run.segments]}")
    return out
