"""The parameters of eq. (4) for one axis: mass, spring, damping, actuation and the rheological units (Table I).

Units are SI with the voltage in kV: m in kg, p in N/m, q in N/m^2, eta0 in N s/m, a in N/(kV^2 m^2),
b in N/(kV^2 m), c in N/kV^2, k_i in N/m and eta_i in N s/m.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from ..lazy import lazy_module

_k = lazy_module("dea_cli.model.kernels")  # numba, loaded by the first force computed: a config loads none

__all__ = ["SCALAR_NAMES", "ModelParameters", "parameter_unit"]

SCALAR_NAMES: tuple[str, ...] = ("m", "eta0", "p", "q", "a", "b", "c")
"""Names of the scalar parameters, in the order of ``ModelParameters.scalars``."""

UNITS = {
    **{"m": "kg", "p": "N/m", "q": "N/m^2", "eta0": "N s/m", "a": "N/(kV^2 m^2)", "b": "N/(kV^2 m)", "c": "N/kV^2"},
    **{"k": "N/m", "eta": "N s/m", "tau": "s", "mode_hz": "Hz", "mode_zeta": "-", "mode_mass": "-"},
    **{"cubic": "N/m^3", "hyst_k": "N/m", "hyst_yield": "m"},
}
"""The unit of each parameter of eq. (4) and of the terms beyond it (a unit's ``k3`` as ``k``)."""


def parameter_unit(name: str) -> str:
    """The unit of a parameter of eq. (4) or of a term beyond it (``k3`` as ``k``), or of a sum of them (its
    first term's); "" when unknown."""
    first = name.split(" + ")[0].strip()
    return UNITS.get(first, UNITS.get(re.sub(r"(?<=[a-z])\d+$", "", first), ""))


@dataclass(frozen=True)
class ModelParameters:
    """Parameters of eq. (4) for one axis (Table I layout), SI units with the voltage in kV.

    Parameters
    ----------
    m : float
        Moving mass, kg.
    eta0 : float
        Damping of the frame and the air, N s/m.
    p, q : float
        Elastic force ``p x + q x^2`` of eq. (2): N/m and N/m^2.
    a, b, c : float
        Actuation force ``U^2 (a x^2 + b x + c)`` of eq. (3): N/(kV^2 m^2), N/(kV^2 m), N/kV^2.
    k, eta : sequence of float
        The n rheological units: spring stiffness k_i (N/m) and damper eta_i (N s/m), ``k_i z_i = eta_i (x' - z_i')``.
    second_mode : sequence of float, optional
        Beyond eq. (4), for prediction only (identification's ``second_mode`` term): ``(m2, k2, c2)``, a mass m2
        (kg) on a spring k2 (N/m) and damper c2 (N s/m) attached to the moving mass. Empty: none. Controllers
        and the observer use eq. (4) and ignore it.
    cubic : float, optional
        Beyond eq. (4), for prediction only (identification's ``cubic`` term): cubic stiffening, an extra spring
        force ``cubic x^3``, N/m^3. Controllers and the observer ignore it.
    hysteresis : sequence of float, optional
        Beyond eq. (4), for prediction only (identification's ``hysteresis`` term): ``(stiffness, yield_m)``, a
        Bouc-Wen spring in parallel (n = 1, A = 1, beta = gamma = 1 / (2 yield_m)): force ``stiffness h`` with
        ``h' = x' - (|x'| h + x' |h|) / (2 yield_m)``, so ``|h| <= yield_m``. Empty: none.
    """

    m: float
    eta0: float
    p: float
    q: float
    a: float
    b: float
    c: float
    k: tuple[float, ...] = field(default=())
    eta: tuple[float, ...] = field(default=())
    second_mode: tuple[float, ...] = field(default=())
    cubic: float = 0.0
    hysteresis: tuple[float, ...] = field(default=())

    def __post_init__(self) -> None:
        object.__setattr__(self, "k", tuple(float(v) for v in self.k))
        object.__setattr__(self, "eta", tuple(float(v) for v in self.eta))
        object.__setattr__(self, "second_mode", tuple(float(v) for v in self.second_mode))
        if len(self.k) != len(self.eta):
            raise ValueError(f"k has {len(self.k)} entries but eta has {len(self.eta)}")
        if len(self.second_mode) not in (0, 3):
            raise ValueError(f"second_mode is (m2, k2, c2) or empty, got {len(self.second_mode)} values")
        object.__setattr__(self, "hysteresis", tuple(float(v) for v in self.hysteresis))
        if len(self.hysteresis) not in (0, 2) or any(not v > 0 for v in self.hysteresis):
            raise ValueError(f"hysteresis is (stiffness, yield_m), both positive, or empty, got {self.hysteresis}")

    @property
    def n_states(self) -> int:
        """States of ``linear_matrix``: x, v, the units' z_i, and y2, w2 of a second mode."""
        return 2 + self.rheological_units + (2 if self.second_mode else 0)

    @property
    def rheological_units(self) -> int:
        """Number n of Maxwell rheological units."""
        return len(self.k)

    @property
    def time_constants(self) -> np.ndarray:
        """Relaxation times eta_i / k_i of the rheological units, s."""
        return np.asarray(self.eta) / np.asarray(self.k)

    def actuation_gain(self, x: float | np.ndarray) -> float | np.ndarray:
        """``a x^2 + b x + c``: the actuation force of eq. (3) per U^2 at displacement x, N/kV^2
        (``dea_cli.model.kernels.actuation_gain``)."""
        return _k.actuation_gain(self.a, self.b, self.c, x)

    def unit_coefficients(self, Ts: float) -> tuple[np.ndarray, np.ndarray]:
        """``(decay, gain)`` of each rheological unit over one sample with the velocity held:
        ``z[k+1] = decay z[k] + gain v``, the exact solution of ``z' = v - z / tau`` (tau = eta / k)."""
        tau = self.time_constants
        decay = np.exp(-Ts / tau)
        return decay, tau * (1.0 - decay)

    def scalars(self) -> np.ndarray:
        """``[m, eta0, p, q, a, b, c]`` as an array."""
        return np.array([getattr(self, n) for n in SCALAR_NAMES], dtype=float)

    def to_dict(self) -> dict[str, float | list[float]]:
        d: dict[str, float | list[float]] = {n: float(getattr(self, n)) for n in SCALAR_NAMES}
        d["k"] = list(self.k)
        d["eta"] = list(self.eta)
        return d

    def linear_matrix(self) -> np.ndarray:
        """State matrix of eq. (4) linearized at x = 0, U = 0 (the quadratic terms dropped); with a second mode,
        its mass's displacement and velocity y2, w2 last: ``m2 w2' = k2 (x - y2) + c2 (x' - w2)``, the same force
        taken from the moving mass."""
        n = self.rheological_units
        A = np.zeros((self.n_states, self.n_states))
        A[0, 1] = 1.0
        A[1, 0] = -self.p / self.m
        A[1, 1] = -self.eta0 / self.m
        for i, (ki, ei) in enumerate(zip(self.k, self.eta)):
            A[1, 2 + i] = -ki / self.m
            A[2 + i, 1] = 1.0
            A[2 + i, 2 + i] = -ki / ei
        if self.second_mode:
            m2, k2, c2 = self.second_mode
            y, w = 2 + n, 3 + n
            A[1, 0] -= k2 / self.m
            A[1, 1] -= c2 / self.m
            A[1, y] = k2 / self.m
            A[1, w] = c2 / self.m
            A[y, w] = 1.0
            A[w, 0], A[w, 1], A[w, y], A[w, w] = k2 / m2, c2 / m2, -k2 / m2, -c2 / m2
        return A

    def fastest_mode(self) -> tuple[float, tuple[str, str]]:
        """Largest |eigenvalue| of ``linear_matrix``, 1/s (inf if it overflows), and the two parameters
        that set it (of ``sqrt(p/m)``, ``eta0/m``, ``k_i/eta_i``, ``sqrt(k_i/m)``, the largest)."""
        with np.errstate(all="ignore"):
            A = self.linear_matrix()
            rate = float(np.abs(np.linalg.eigvals(A)).max()) if np.isfinite(A).all() else float("inf")
            cands = {("p", "m"): np.sqrt(abs(self.p) / self.m), ("eta0", "m"): abs(self.eta0) / self.m}
            for i, (ki, ei) in enumerate(zip(self.k, self.eta)):
                cands[(f"eta.{i}", f"k.{i}")] = abs(ki) / ei
                cands[(f"k.{i}", "m")] = np.sqrt(abs(ki) / self.m)
        names = max(cands, key=lambda n: np.nan_to_num(float(cands[n]), nan=np.inf))
        return rate, names
