"""The simulated actuator: eq. (4) per axis plus what a real DEA adds, integrated with RK4 (numba).

The integrator is classical RK4 on each sample interval of length Ts, with the voltage held
constant over the interval. The number of RK4 sub-steps per sample is chosen from the stiffest
eigenvalue of the linearized model so that ``Ts/nsub * |lambda|max <= 1.5``, well inside RK4's
stability interval (2.78); for the paper's five axes at Ts = 1 ms this is one step per sample
(DEA-MES, whose unit 1 relaxes in 0.82 ms < Ts, has ``Ts |lambda|max = 1.12``). The accuracy
against a tight ``solve_ivp(Radau)`` integration is pinned by ``tests/test_simulate.py``.

A *plant* generalizes the model with what a real actuator adds (cubic stiffening, a second
mechanical mode, extra rheological units, cross-coupling of the actuation forces between axes); with
those set to zero it is eq. (4) exactly. The simulated rig steps it one sample at a time
(``Stepper``); the model alone, for replay and identification, has the faster exponential
integrator of ``dea_cli.model.integration``.
State layout per axis: ``[x, v, z_1 .. z_nz, y2, w2, h, d]`` (y2, w2: the second-mode mass; h: Bouc-Wen; d: drift).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..limits import HYSTERESIS_MAX_SPEED
from ..model.kernels import STATES_BEYOND_UNITS, PlantSlot, plant_row
from ..model.parameters import ModelParameters
from .plant_kernels import plant_advance, plant_simulate

__all__ = ["PlantArrays", "Stepper", "simulate_plant", "substeps_for"]

SCAL = tuple(s.name.lower() for s in PlantSlot)
"""Columns of PlantArrays.scal (the slots of ``PlantSlot``)."""
_RK4_STABLE_MARGIN = 1.5


@dataclass(frozen=True)
class PlantArrays:
    """Packed parameters of one or several coupled axes.

    scal:  (axes, 18) columns ``m, eta0, p, q, a, b, c, cubic, m2, k2, c2, bw_k, bw_x, drift, drift_tau, drift_u,
           drift_p, rc``
           (the slots of ``PlantSlot``)
    k, eta: (axes, nz) rheological units (a unit with k = 0 does nothing)
    kappa: (axes, axes, 2) the coupling of axis j onto axis i (diagonal 0): ``kappa[i, j, 0]`` the fraction of axis
           j's actuation force acting on axis i, ``kappa[i, j, 1]`` the stiffness (N/m) through which axis j's
           displacement pulls axis i (``dea_cli.model.kernels.coupling_force``)
    """

    scal: np.ndarray
    k: np.ndarray
    eta: np.ndarray
    kappa: np.ndarray

    @property
    def n_axes(self) -> int:
        return self.scal.shape[0]

    @property
    def n_units(self) -> int:
        return self.k.shape[1]

    @property
    def n_states(self) -> int:
        return STATES_BEYOND_UNITS + self.n_units

    @classmethod
    def from_models(
        cls,
        models: Sequence[ModelParameters],
        *,
        cubic: Sequence[float] | None = None,
        second_mode: Sequence[tuple[float, float, float]] | None = None,
        extra_units: Sequence[Sequence[tuple[float, float]]] | None = None,
        kappa: np.ndarray | None = None,
        kappa_x: np.ndarray | None = None,
        hysteresis: Sequence[tuple[float, float]] | None = None,
        drift: Sequence[tuple[float, ...]] | None = None,
        electrode_rc: Sequence[float] | None = None,
    ) -> PlantArrays:
        """Pack models (one per axis) and optional unmodeled effects.

        second_mode: per axis ``(m2, k2, c2)``; extra_units: per axis a list of ``(k, eta)``; hysteresis: per
        axis the Bouc-Wen ``(stiffness N/m, yield displacement m)``; drift: per axis ``(fractional rise of the
        actuation force, time constant s, voltage kV that drives it fully[, fractional change of p])``;
        electrode_rc: per axis the time constant s from the amplifier's output to the film's voltage; kappa, kappa_x
        (axes, axes): the fraction of axis j's actuation force and the stiffness of axis j's displacement acting on
        axis i. Zeros (a zero time constant for the drift) switch an effect off.
        """
        n = len(models)
        units = [list(zip(mp.k, mp.eta)) + list(extra_units[i] if extra_units else []) for i, mp in enumerate(models)]
        nz = max(len(u) for u in units)
        k = np.zeros((n, nz))
        eta = np.ones((n, nz))
        for i in range(n):
            for j, (kj, ej) in enumerate(units[i]):
                k[i, j], eta[i, j] = kj, ej
        scal = np.stack(
            [
                plant_row(
                    mp,
                    cubic=cubic[i] if cubic else 0.0,
                    second_mode=second_mode[i] if second_mode else None,
                    hysteresis=hysteresis[i] if hysteresis else None,
                    drift=drift[i] if drift else None,
                    electrode_rc=electrode_rc[i] if electrode_rc else 0.0,
                )
                for i, mp in enumerate(models)
            ]
        )
        kap = np.zeros((n, n, 2))
        for slot, given in enumerate((kappa, kappa_x)):
            if given is not None:
                kap[:, :, slot] = np.asarray(given, dtype=float).reshape(n, n)
        return cls(scal, k, eta, kap)

    def max_rate(self) -> float:
        """Largest |eigenvalue| of the linearized plant, 1/s (sets the RK4 sub-step)."""
        rate = 0.0
        for i in range(self.n_axes):
            m, eta0, p = self.scal[i, PlantSlot.M], self.scal[i, PlantSlot.ETA0], self.scal[i, PlantSlot.P]
            p *= 1.0 + max(0.0, self.scal[i, PlantSlot.DRIFT_P])  # the stiffest the drift makes it (d <= ~1)
            units = [(kk, ee) for kk, ee in zip(self.k[i], self.eta[i]) if kk > 0]
            mp = ModelParameters(m, eta0, p, 0.0, 0.0, 0.0, 0.0, tuple(u[0] for u in units), tuple(u[1] for u in units))
            rate = max(rate, mp.fastest_mode()[0])
            m2, k2, c2 = self.scal[i, PlantSlot.M2 : PlantSlot.C2 + 1]
            if m2 > 0:
                mu = 1.0 / m2 + 1.0 / m
                rate = max(rate, math.sqrt(k2 * mu) + c2 * mu)
            bk, bx = self.scal[i, PlantSlot.BW_K], self.scal[i, PlantSlot.BW_X]
            if bk > 0:  # the hysteretic spring, and h's own rate 2 beta |v| at the fastest stroke
                rate = max(rate, math.sqrt((p + bk) / m), HYSTERESIS_MAX_SPEED / bx)
            if self.scal[i, PlantSlot.DRIFT_TAU] > 0:  # d's own rate
                rate = max(rate, 1.0 / self.scal[i, PlantSlot.DRIFT_TAU])
            if self.scal[i, PlantSlot.RC] > 0:  # the film's voltage is exact at the stages; the force it drives
                rate = max(rate, 1.0 / self.scal[i, PlantSlot.RC])  # changes at 1 / rc, which a sub-step resolves
        return rate


def substeps_for(plant: PlantArrays, Ts: float) -> int:
    """RK4 sub-steps per sample so that h |lambda|max stays below 1.5 (ValueError if the plant overflows)."""
    n = Ts * plant.max_rate() / _RK4_STABLE_MARGIN
    if not math.isfinite(n):
        raise ValueError("the linearized plant is not finite: its parameters overflow")
    return max(1, math.ceil(n))


def _work(n_axes: int, ns: int) -> np.ndarray:
    return np.zeros((6, n_axes, ns))


def simulate_plant(
    plant: PlantArrays,
    u_kv: np.ndarray,
    Ts: float,
    state0: np.ndarray | None = None,
    substeps: int | None = None,
) -> np.ndarray:
    """Integrate the plant over a zero-order-held voltage record.

    Parameters
    ----------
    plant : PlantArrays
        The actuator's axes.
    u_kv : ndarray, (N,) for one axis or (N, axes)
        Voltage, kV; ``u[t]`` is held over ``[t Ts, (t+1) Ts)``.
    Ts : float
        Sample time, s.
    state0 : ndarray, (axes, n_states), optional
        Initial state; rest (all zero) by default.
    substeps : int, optional
        RK4 steps per sample (default: from the stiffest eigenvalue).

    Returns
    -------
    ndarray, (N + 1, axes, n_states)
        States at the sample instants ``0, Ts, ..., N Ts``.
    """
    u = np.ascontiguousarray(u_kv, dtype=float).reshape(len(u_kv), -1)
    if u.shape[1] != plant.n_axes:
        raise ValueError(f"voltage record has {u.shape[1]} columns for {plant.n_axes} axes")
    s0 = np.zeros((plant.n_axes, plant.n_states)) if state0 is None else np.array(state0, dtype=float)
    nsub = substeps_for(plant, Ts) if substeps is None else int(substeps)
    return plant_simulate(
        s0, u, plant.scal, plant.k, plant.eta, plant.kappa, Ts / nsub, nsub, _work(plant.n_axes, plant.n_states)
    )


class Stepper:
    """Sample-by-sample integration of a plant (used by the simulated rig)."""

    def __init__(self, plant: PlantArrays, Ts: float, substeps: int | None = None) -> None:
        self.plant = plant
        self.nsub = substeps_for(plant, Ts) if substeps is None else int(substeps)
        self.h = Ts / self.nsub
        self.state = np.zeros((plant.n_axes, plant.n_states))
        self.work = _work(plant.n_axes, plant.n_states)
        """RK4 work arrays (the layout plant_advance takes)."""
        self._u = np.zeros(plant.n_axes)

    def reset(self) -> None:
        """Back to rest at 0 kV; the drift level (the actuator's slow history) is kept."""
        self.state[:, :-1] = 0.0

    def step(self, u_kv: np.ndarray) -> np.ndarray:
        """Hold ``u_kv`` (axes,) over one sample; return the new state (a view, do not keep)."""
        self._u[:] = u_kv
        p = self.plant
        plant_advance(self.state, self._u, p.scal, p.k, p.eta, p.kappa, self.h, self.nsub, self.work)
        return self.state
