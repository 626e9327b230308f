"""Stability of the sampled closed loop: the actuator linearized at rest under any controller that can be
linearized there, with the observer of Proposition 3 and its velocity estimator, the sensor's lag, and one
command held per sample (ZOH).

Continuous-time reasoning says the surface of eq. (5) with a positive reaching gain is stable for any gains; on a
1 ms loop it is not: the velocity estimator's lag, the sensor's and the sample hold can make the loop ring. The
check here is the spectral radius of the one-sample map of the linearized loop (the plant's states, the sensor's
filter, the estimator's, the observer's units and the controller's own states), below 1 for a loop that settles.

A controller takes part through ``linearized``: given the rows of
what it sees at a sample (``LinearSignals``, each a row over the loop's state), it returns the row of the
U^2 it commands and those of its own states at the next sample. Laws with a discontinuity at rest (the sign
function, super-twisting) have no linearization: they chatter by design, and the check says so.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..model import ModelParameters
from ..model.integration import zero_order_hold
from .observer import AlphaBetaVelocity, BackwardDifference, RheologicalObserver

if TYPE_CHECKING:
    from .controllers.base import Controller

__all__ = [
    "BANDWIDTH_MARGIN",
    "LAG_CHECKED_S",
    "LinearSignals",
    "NotLinearizable",
    "eso_bandwidth",
    "lag_margin",
    "sampled_loop_map",
    "sampled_loop_radius",
]


class NotLinearizable(ValueError):
    """The controller's law has no linearization at rest (a discontinuous reaching law)."""


@dataclass(frozen=True)
class LinearSignals:
    """What a controller sees at sample k of the loop linearized at rest, each a row over the loop's state at k:
    the sensor's reading, the estimator's displacement and velocity, the observer's ``sum_i k_i z_i``, and the
    controller's own states (``own``, one row each). The reference is at rest (x_r = 0)."""

    x_meas: np.ndarray
    x: np.ndarray
    v: np.ndarray
    viscoelastic: np.ndarray
    own: np.ndarray


def sampled_loop_map(
    plant: ModelParameters, controller: Controller, observer: RheologicalObserver, sensor_lag_s: float = 0.0
) -> np.ndarray:
    """The one-sample map of ``controller`` (with ``observer``) on ``plant``, linearized at x = x_r = 0 and
    U^2 g(x) = the commanded force (the clamp at U = 0 ignored, as for a loop about rest): the loop's state at k+1
    from that at k, ordered as the plant's states (``linear_matrix``), the
    sensor's filter, the estimator's last displacement and velocity, the observer's units, the controller's own.

    The plant is integrated exactly over the sample, with its second mode where it has one and its hysteresis
    term at its initial slope (a spring of the term's stiffness: the small-signal limit, below the yield), and
    read through the sensor's first-order lag of ``sensor_lag_s`` as the simulated rig's sensor has it
    (``f += b (x - f)``, ``b = 1 - exp(-Ts / lag)``). The plant need not be the controller's model: give the
    identified one (``prediction_parameters``) to check a controller built on eq. (4) against what identification
    found. The EERLSMC's reaching law is taken at its secant gain across the boundary layer. Raises
    ``NotLinearizable`` for a discontinuous law.
    """
    Ts = controller.Ts
    A = plant.linear_matrix()
    if plant.hysteresis:
        A[1, 0] -= plant.hysteresis[0] / plant.m
    n, nz, no = A.shape[0], len(observer.k), controller.linear_states
    B = np.zeros(n)
    B[1] = 1.0 / plant.m
    Ad, Bd = zero_order_hold(A, B, Ts)
    N = n + 3 + nz + no  # the plant, the sensor's filter, the estimator's last displacement and velocity, ...
    eye = np.eye(N)
    f_last, x_last, v_last = eye[n], eye[n + 1], eye[n + 2]
    b = 1.0 - np.exp(-Ts / sensor_lag_s) if sensor_lag_s > 0 else 1.0
    x_meas = f_last + b * (eye[0] - f_last)
    velocity = observer.velocity
    if isinstance(velocity, AlphaBetaVelocity):
        r = x_meas - (x_last + Ts * v_last)
        x_hat, v_hat = x_last + Ts * v_last + velocity.alpha * r, v_last + velocity.beta / Ts * r
    elif isinstance(velocity, BackwardDifference):
        x_hat, v_hat = x_meas, (x_meas - x_last) / Ts
    else:
        raise ValueError(f"velocity estimator {type(velocity).__name__}: allowed are alpha_beta, backward")
    z_hat = eye[n + 3 : n + 3 + nz] * observer.decay[:, None] + np.outer(observer.gain, v_hat)
    signals = LinearSignals(x_meas, x_hat, v_hat, observer.k @ z_hat, eye[n + 3 + nz :])
    lin = controller.linearized(signals)
    if lin is None:
        raise NotLinearizable(f"{controller.name}: its reaching law is discontinuous at rest (it chatters by design)")
    u2, own_next = lin
    T = np.zeros((N, N))
    T[:n, :n] = Ad
    T[:n] += np.outer(Bd, plant.c * u2)
    T[n], T[n + 1], T[n + 2], T[n + 3 : n + 3 + nz], T[n + 3 + nz :] = x_meas, x_hat, v_hat, z_hat, own_next
    return T


def sampled_loop_radius(
    plant: ModelParameters, controller: Controller, observer: RheologicalObserver, sensor_lag_s: float = 0.0
) -> float:
    """Largest |eigenvalue| of ``sampled_loop_map``: below 1 the loop settles. A slow rheological unit (a
    creep time of minutes) puts it just below 1 for any controller, since neither the loop nor the observer
    speeds that unit up; ``lag_margin`` says how far a loop is from ringing."""
    return float(np.max(np.abs(np.linalg.eigvals(sampled_loop_map(plant, controller, observer, sensor_lag_s)))))


LAG_CHECKED_S = 0.02
"""The longest sensor lag ``lag_margin`` looks at, s (20 loop samples at 1 kHz)."""


def lag_margin(
    plant: ModelParameters, controller: Controller, observer: RheologicalObserver, up_to_s: float = LAG_CHECKED_S
) -> float:
    """The sensor lag, s, from which the loop rings (``sampled_loop_radius`` at least 1), to 2 % or 20 us;
    ``up_to_s`` when it settles with every lag up to there, 0 when it rings without one. With the conical DEA's
    Table III gains it is about 3 ms (radius 0.9945 at 2 ms, 1.0020 at 3.4 ms)."""

    def settles(lag: float) -> bool:
        return sampled_loop_radius(plant, controller, observer, lag) < 1.0

    edge = _edge(settles, [0.0, *np.geomspace(1e-4, up_to_s, 24)], lambda lo, hi: hi - lo <= max(0.02 * hi, 2e-5))
    if edge is None:
        return up_to_s
    return 0.0 if edge[0] is None else edge[1]


def _edge(
    settles: Callable[[float], bool], grid: Sequence[float], narrow: Callable[[float, float], bool]
) -> tuple[float | None, float] | None:
    """Where ``settles`` first turns False along the increasing ``grid``, bisected until ``narrow(lo, hi)``: the
    last value that settles (None when the first grid value rings already) and the first that rings; None when
    every grid value settles."""
    first = next((i for i, v in enumerate(grid) if not settles(float(v))), None)
    if first is None:
        return None
    if first == 0:
        return None, float(grid[0])
    lo, hi = float(grid[first - 1]), float(grid[first])
    while not narrow(lo, hi):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if settles(mid) else (lo, mid)
    return lo, hi


BANDWIDTH_MARGIN = 2.0
"""An observer's bandwidth is the highest at which the sampled loop settles divided by this (a gain margin of 2)."""


def eso_bandwidth(
    plant: ModelParameters,
    controller_at: Callable[[float], Controller],
    observer: RheologicalObserver,
    sensor_lag_s: float,
    Ts: float,
    margin: float = BANDWIDTH_MARGIN,
) -> float:
    """An extended-state observer's bandwidth omega_o, rad/s, from the sampled-loop check: the highest at which
    the loop of ``controller_at(omega_o)`` on ``plant`` settles with the sensor's lag (searched up to the Euler
    bound ``omega_o Ts < 1``, to 1 %), divided by ``margin``. Raises ValueError when it rings at every bandwidth
    down to 1 % of that bound. On the `paper` profiles' DEAs with the selected EERLSMC gains the highest is
    700-950 rad/s (DEA-MES and 2-DOF ring at 800 with no lag)."""

    def settles(omega_o: float) -> bool:
        return sampled_loop_radius(plant, controller_at(omega_o), observer, sensor_lag_s) < 1.0

    grid = np.geomspace(0.01, 0.99, 30) / Ts
    edge = _edge(settles, list(grid), lambda lo, hi: hi - lo <= 0.01 * lo)
    if edge is None:
        return float(grid[-1]) / margin
    if edge[0] is None:
        raise ValueError(
            f"the sampled loop rings at every observer bandwidth from {grid[0]:.3g} to {grid[-1]:.3g} rad/s "
            f"with a {1e3 * sensor_lag_s:.3g} ms sensor lag"
        )
    return edge[0] / margin
