"""The parameter space of identification: which parameters of eq. (4) (and of the terms beyond it) are searched,
within which bounds, on which scale; the others held. Pure numpy.

Parameters are searched in the paper's terms with one change: each rheological unit is given by its
stiffness ``k_i`` and relaxation time ``tau_i = eta_i / k_i`` (bounds on tau_i in separate decades keep
the units in order, which removes the permutation symmetry of the units). Positive parameters are
searched on a log scale.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..model import SCALAR_NAMES, ModelParameters

__all__ = [
    "CUBIC",
    "DEFAULT_BOUNDS",
    "FORCE_COEFFICIENTS",
    "HYSTERESIS_NAMES",
    "MODE_NAMES",
    "ParameterSpace",
    "parameter_names",
    "search_space",
]

MODE_NAMES = ("mode_hz", "mode_zeta", "mode_mass")
"""The second mode's parameters (a term beyond eq. (4)): frequency (Hz) and damping ratio of the mass on its spring
and damper, and that mass as a fraction of m."""


CUBIC = "cubic"
"""Cubic stiffening (a term beyond eq. (4)): an extra spring force ``cubic x^3``, N/m^3."""


HYSTERESIS_NAMES = ("hyst_k", "hyst_yield")
"""Rate-independent hysteresis (a term beyond eq. (4)): a Bouc-Wen spring's stiffness (N/m) and yield displacement
(m), ``ModelParameters`` ``hysteresis``."""


def parameter_names(
    n_units: int, second_mode: bool = False, cubic: bool = False, hysteresis: bool = False
) -> list[str]:
    """All identifiable names: m, eta0, p, q, a, b, c, k1..kn, tau1..taun (and the second mode's, cubic, and the
    hysteresis term's)."""
    units = [*(f"k{i + 1}" for i in range(n_units)), *(f"tau{i + 1}" for i in range(n_units))]
    extra = [*(MODE_NAMES if second_mode else ()), *((CUBIC,) if cubic else ()), *(HYSTERESIS_NAMES * hysteresis)]
    return [*SCALAR_NAMES, *units, *extra]


@dataclass(frozen=True)
class ParameterSpace:
    """Free parameters with their bounds, and the fixed ones with their values."""

    n_units: int
    free: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    fixed: Mapping[str, float]
    second_mode: bool = False  # a second mechanical mode beyond eq. (4) (MODE_NAMES)
    cubic: bool = False  # cubic stiffening beyond eq. (4) (CUBIC)
    hysteresis: bool = False  # rate-independent hysteresis beyond eq. (4) (HYSTERESIS_NAMES)

    def __post_init__(self) -> None:
        names = parameter_names(self.n_units, self.second_mode, self.cubic, self.hysteresis)
        missing = [n for n in names if n not in self.free and n not in self.fixed]
        if missing:
            raise ValueError(f"parameters neither free nor fixed: {missing}")
        if not np.all(self.lower < self.upper):
            raise ValueError("every lower bound must be below its upper bound")

    @property
    def log(self) -> np.ndarray:
        """Searched on a log scale: the parameters whose lower bound is positive."""
        return self.lower > 0

    def to_theta(self, values: np.ndarray) -> np.ndarray:
        v = np.asarray(values, dtype=float)
        return np.where(self.log, np.log(np.where(self.log, np.maximum(v, 1e-300), 1.0)), v)

    def from_theta(self, theta: np.ndarray) -> np.ndarray:
        t = np.asarray(theta, dtype=float)
        with np.errstate(over="ignore"):  # a wide interval's end beyond float range is +inf, which is what it means
            return np.where(self.log, np.exp(np.where(self.log, t, 0.0)), t)

    @property
    def theta_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.to_theta(self.lower), self.to_theta(self.upper)

    def values(self, free_values: np.ndarray) -> dict[str, float]:
        d = dict(self.fixed)
        d.update({n: float(v) for n, v in zip(self.free, free_values)})
        return d

    def model(self, free_values: np.ndarray) -> ModelParameters:
        d = self.values(free_values)
        n = self.n_units
        k = [d[f"k{i + 1}"] for i in range(n)]
        eta = [d[f"k{i + 1}"] * d[f"tau{i + 1}"] for i in range(n)]
        mode: tuple[float, ...] = ()
        if self.second_mode:
            m2, w = d["mode_mass"] * d["m"], 2 * np.pi * d["mode_hz"]
            mode = (m2, m2 * w * w, 2 * d["mode_zeta"] * m2 * w)
        hyst = tuple(d[h] for h in HYSTERESIS_NAMES) if self.hysteresis else ()
        scalars = {s: d[s] for s in SCALAR_NAMES}
        cubic = d[CUBIC] if self.cubic else 0.0
        return ModelParameters(**scalars, k=tuple(k), eta=tuple(eta), second_mode=mode, cubic=cubic, hysteresis=hyst)

    def free_values_of(self, mp: ModelParameters) -> np.ndarray:
        """The free values of a model (e.g. to start a search from it)."""
        d = {s: getattr(mp, s) for s in SCALAR_NAMES} | {CUBIC: mp.cubic}
        for i, (k, e) in enumerate(zip(mp.k, mp.eta)):
            d[f"k{i + 1}"], d[f"tau{i + 1}"] = k, e / k
        if self.second_mode and mp.second_mode:
            m2, k2, c2 = mp.second_mode
            w = np.sqrt(k2 / m2)
            d["mode_hz"], d["mode_zeta"], d["mode_mass"] = w / (2 * np.pi), c2 / (2 * m2 * w), m2 / mp.m
        if self.hysteresis and mp.hysteresis:
            d.update(zip(HYSTERESIS_NAMES, mp.hysteresis))
        return np.array([d.get(n, np.nan) for n in self.free])  # NaN: a term the model does not have


DEFAULT_BOUNDS: dict[str, Any] = {
    "eta0": (1e-4, 10.0),
    "p": (1.0, 1e4),
    "q": (0.0, 500.0),
    "a": (0.0, 10.0),
    "b": (0.0, 1.0),
    "c": (1e-4, 1.0),
    "k": [(1.0, 1e4), (1.0, 1e4), (0.1, 1e3), (1e-3, 100.0)],
    "tau": [(1e-4, 0.05), (5e-3, 2.0), (0.05, 50.0), (10.0, 1e6)],
}
"""The generic search bounds of the packaged configs, ``[low, high]`` (log scale where low > 0); nothing in them is
taken from Table I. Rheological units by stiffness k (N/m) and relaxation time tau = eta / k (s), in increasing
decades of tau so the units keep their order."""
FORCE_COEFFICIENTS = SCALAR_NAMES  # m x'' + eta0 x' + p x + q x^2 = U^2 (a x^2 + b x + c): all forces
"""Parameters one of which must be fixed: eq. (4) is invariant to scaling them all by one factor."""


def search_space(fixed: Mapping[str, float], bounds: Mapping[str, Any] | None = None) -> ParameterSpace:
    """The parameter space of eq. (4): every parameter not in ``fixed`` is searched within ``bounds``.

    Parameters
    ----------
    fixed : mapping
        Name -> value of the parameters held (e.g. ``{"m": 0.023}``, the measured moving mass, kg); at least
        one force coefficient (m, eta0, p, q, a, b, c, or a k_i) must be fixed.
    bounds : mapping, optional
        ``[low, high]`` per scalar name, and lists ``k`` (N/m), ``tau`` (s) with one range per rheological
        unit (their length is the number n of units); ``DEFAULT_BOUNDS`` when None. With ``second_mode``
        (a mapping of ``frequency_hz``, ``damping_ratio``, ``mass_ratio`` ranges) a second mode is identified too,
        with ``cubic`` (a range, N/m^3) cubic stiffening, with ``hysteresis`` (a mapping of ``stiffness``, N/m,
        and ``yield_m``, m, ranges) rate-independent hysteresis.

    Returns
    -------
    ParameterSpace
        The free parameters with their bounds and the fixed ones with their values.
    """
    b = dict(DEFAULT_BOUNDS if bounds is None else bounds)
    n = len(b.get("k") or [])
    if n == 0 or len(b.get("tau") or []) != n:
        raise ValueError("bounds need lists k and tau with one [low, high] per rheological unit, of one length")
    ranges: dict[str, Any] = {s: b.get(s) for s in SCALAR_NAMES}  # [low, high] as given, or None: no bounds
    ranges.update({f"{name}{i + 1}": r for name in ("k", "tau") for i, r in enumerate(b[name])})
    mode = b.get("second_mode")
    if mode:
        ranges.update(zip(MODE_NAMES, (mode["frequency_hz"], mode["damping_ratio"], mode["mass_ratio"])))
    if b.get(CUBIC) is not None:
        ranges[CUBIC] = b[CUBIC]
    hyst = b.get("hysteresis")
    if hyst:
        ranges.update(zip(HYSTERESIS_NAMES, (hyst["stiffness"], hyst["yield_m"])))
    scale = {*FORCE_COEFFICIENTS, *(f"k{i + 1}" for i in range(n))}
    if not scale & set(fixed):
        raise ValueError(
            "fix one force coefficient (m, the measured moving mass, usually): eq. (4) is invariant to scaling them all"
        )
    unknown = set(fixed) - set(ranges)
    if unknown:
        raise ValueError(f"fixed {sorted(unknown)}: not parameters of eq. (4); allowed: {', '.join(ranges)}")
    free = [name for name in ranges if name not in fixed]
    missing = [name for name in free if ranges[name] is None]
    if missing:
        raise ValueError(f"no bounds for {', '.join(missing)}: give [low, high] or fix them")
    lo = np.array([ranges[name][0] for name in free], dtype=float)
    hi = np.array([ranges[name][1] for name in free], dtype=float)
    fixed_values = {k: float(v) for k, v in fixed.items()}
    return ParameterSpace(n, tuple(free), lo, hi, fixed_values, bool(mode), b.get(CUBIC) is not None, bool(hyst))
