"""Judging an identified eq. (4) model against a known one by what records can determine.

Parameter by parameter a comparison misleads: two units with near-equal relaxation times are one unit to any
record, a unit faster than the sampling is a damper, a unit slower than the records is a spring. What the records
do determine is compared instead:

- the **static gain** ``c / p`` (displacement per U^2 at rest, small strokes), m/kV^2;
- the **frequency response** of the linearized model, ``x / U^2 = c / (p - m w^2 + i w (eta0 + sum_i k_i tau_i /
  (1 + i w tau_i)))``, over the records' frequencies;
- the **relaxation modulus** ``p + sum_i k_i exp(-t / tau_i)`` (the force per unit of a held stretch after a time
  t), over the times the records span;
- the **units matched after merging**: units whose relaxation times are within a factor ``MERGE`` are one unit
  (stiffness and viscosity summed), then paired by relaxation time; ``matched_values`` gives the known values
  under the identified names that way (what a parameter's interval can be held against).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..model import ModelParameters

__all__ = [
    "MERGE",
    "IdentifiableErrors",
    "frequency_response",
    "identifiable_errors",
    "matched_values",
    "merge_groups",
    "merged_units",
    "relaxation_modulus",
]

MERGE = 1.5
"""Units whose relaxation times are within this factor of each other are one unit to a record."""


def frequency_response(mp: ModelParameters, f_hz: np.ndarray) -> np.ndarray:
    """The linearized model's x / U^2 at the frequencies ``f_hz`` (complex, m/kV^2)."""
    w = 2 * np.pi * np.asarray(f_hz, dtype=float)
    tau = np.divide(mp.eta, mp.k)
    visco = sum(k * t / (1 + 1j * w * t) for k, t in zip(mp.k, tau))
    return mp.c / (mp.p - mp.m * w**2 + 1j * w * (mp.eta0 + visco))


def relaxation_modulus(mp: ModelParameters, t_s: np.ndarray) -> np.ndarray:
    """``p + sum_i k_i exp(-t / tau_i)`` at the times ``t_s``, N/m."""
    t = np.asarray(t_s, dtype=float)
    return mp.p + sum((k * np.exp(-t / (e / k)) for k, e in zip(mp.k, mp.eta)), np.zeros_like(t))


def merge_groups(k: list[float], eta: list[float], merge: float = MERGE) -> list[list[int]]:
    """The indices of the units ordered by tau = eta / k, grouped where each tau is within a factor ``merge`` of
    the group's first."""
    order = sorted(range(len(k)), key=lambda i: eta[i] / k[i])
    groups: list[list[int]] = []
    for i in order:
        if groups and eta[i] / k[i] <= merge * eta[groups[-1][0]] / k[groups[-1][0]]:
            groups[-1].append(i)
        else:
            groups.append([i])
    return groups


def merged_units(mp: ModelParameters, merge: float = MERGE) -> list[tuple[float, float]]:
    """``(k, tau)`` of the units ordered by tau, those within a factor ``merge`` in tau merged into one (stiffness
    and viscosity summed, so tau = sum eta / sum k)."""
    out = []
    for g in merge_groups(list(mp.k), list(mp.eta), merge):
        k, e = sum(mp.k[i] for i in g), sum(mp.eta[i] for i in g)
        out.append((float(k), float(e / k)))
    return out


@dataclass(frozen=True)
class IdentifiableErrors:
    """An identified model against a known one by what records determine (relative errors, %)."""

    static_gain: float
    frequency_response: float  # largest |G_id - G| / |G| over the frequencies
    relaxation_modulus: float  # largest relative difference over the times
    units: list[tuple[float, float, float, float]]  # matched (k, tau) pairs: identified k, tau, known k, tau


def identifiable_errors(
    identified: ModelParameters, known: ModelParameters, f_hz: tuple[float, float], t_s: tuple[float, float]
) -> IdentifiableErrors:
    """Compare over the frequency band ``f_hz`` and the time span ``t_s`` (log-spaced, 200 points each)."""
    f = np.geomspace(*f_hz, 200)
    t = np.geomspace(*t_s, 200)
    g_id, g = frequency_response(identified, f), frequency_response(known, f)
    r_id, r = relaxation_modulus(identified, t), relaxation_modulus(known, t)
    a, b = merged_units(identified), merged_units(known)
    pairs = []
    for k, tau in b:  # each known unit with the identified unit nearest in log tau (if within a decade)
        j = int(np.argmin([abs(np.log10(ta / tau)) for _, ta in a])) if a else -1
        if j >= 0 and abs(np.log10(a[j][1] / tau)) <= 1.0:
            pairs.append((a[j][0], a[j][1], k, tau))
    return IdentifiableErrors(
        100 * abs(identified.c / identified.p / (known.c / known.p) - 1),
        100 * float(np.max(np.abs(g_id - g) / np.abs(g))),
        100 * float(np.max(np.abs(r_id - r) / np.abs(r))),
        pairs,
    )


def _pairs(a: list[float], b: list[float]) -> dict[int, int]:
    """Indices into ``b`` for those of the relaxation times ``a`` that pair with one: least total |log10| ratio,
    a pair more than a decade apart costing no more than none (and left out)."""
    cost = np.minimum(np.abs(np.log10(np.divide.outer(np.asarray(a, float), np.asarray(b, float)))), 1.0 + 1e-9)
    return {int(r): int(c) for r, c in zip(*linear_sum_assignment(cost.reshape(len(a), len(b)))) if cost[r, c] <= 1.0}


def matched_values(identified: ModelParameters, known: ModelParameters, merge: float = MERGE) -> dict[str, float]:
    """The known model's values under the identified model's names (``eta0, p, q, a, b, c, cubic, k1.., tau1..``) for
    judging the identified ones: the units of each model merged into groups (``merge_groups``), the groups
    paired by relaxation time (``_pairs``), then in each pair of groups: at least as many identified units as
    known ones, paired the same way unit by unit; one identified unit for several known ones, the merged known unit
    (k summed, tau = sum eta / sum k); several for more known ones, NaN (nothing to compare each with). An
    identified unit left unpaired has a known k and tau of 0 (so eta 0): a unit the known model does not have."""
    out = {s: float(getattr(known, s)) for s in ("m", "eta0", "p", "q", "a", "b", "c", "cubic")}
    taus = [np.divide(mp.eta, mp.k) for mp in (identified, known)]
    gi, gk = (merge_groups(list(mp.k), list(mp.eta), merge) for mp in (identified, known))

    def tau(mp: ModelParameters, g: list[int]) -> float:
        return sum(mp.eta[i] for i in g) / sum(mp.k[i] for i in g)

    groups = _pairs([tau(identified, g) for g in gi], [tau(known, h) for h in gk])
    for r, g in enumerate(gi):
        h = gk[groups[r]] if r in groups else []
        if len(g) >= len(h):
            units = _pairs([taus[0][i] for i in g], [taus[1][j] for j in h]) if h else {}
            known_of = {
                i: (known.k[h[units[p]]], taus[1][h[units[p]]]) if p in units else (0.0, 0.0) for p, i in enumerate(g)
            }
        else:
            merged = (sum(known.k[j] for j in h), tau(known, h)) if len(g) == 1 else (float("nan"), float("nan"))
            known_of = {i: merged for i in g}
        for i, (k, t) in known_of.items():
            out[f"k{i + 1}"], out[f"tau{i + 1}"] = float(k), float(t)
    return out
