"""Starts that give a fit's rheological units other places in the tau bands (issue 12).

The search space gives each unit its own decade band of relaxation time (:data:`.fitting.DEFAULT_BOUNDS`) to
remove the units' permutation symmetry. The price is a trap: a refinement can end with the units in the wrong
bands, e.g. a weak unit kept where no true unit is while the true units shift up one band each, the last one
pressed against its band's lower bound (seen on the 2-DOF X twin: 24 % above the noise floor, q 264 against 5.9),
or two units crossed (DEA-MES: unit 1 at the top of its band, unit 2 at the bottom of its own, the fastest true
unit lost: 12 % above). No local step leaves such a point, but a start with the same units in other bands does:
sorted by tau and dealt to the bands in order, with one unit dropped and a fresh one put in a band of its own
(weak, so that it changes little until the refinement finds a use for it, or as stiff as the dropped one).
A dropped unit's part of the response goes too, unless it is handed on: a unit much faster than the records acts
as a damper (its eta to eta0), one much slower as a spring (its k to p); each drop is offered all three ways.
"""

from __future__ import annotations

import itertools

import numpy as np

from .fitting import ParameterSpace

__all__ = ["SLACK", "unit_rearrangements"]

SLACK = 1.5
"""A unit may be dealt to a band whose tau bounds it is outside of by at most this factor (it is moved inside)."""


def unit_rearrangements(space: ParameterSpace, values: np.ndarray) -> np.ndarray:
    """Starts (sets, n free) that keep ``values`` but for the units (and eta0, p): (a) the same units sorted by tau
    into the bands; (b) for each unit dropped and each band, the others plus a fresh unit of the dropped one's
    stiffness at the band's middle tau (geometric), sorted into the bands, the dropped unit's eta added to eta0 or
    its k to p or neither. Only arrangements that put each unit within :data:`SLACK` of its band's tau bounds, and
    that differ from ``values``; none when a unit's k or tau is fixed."""
    n = space.n_units
    free = list(space.free)
    names = [f"k{i + 1}" for i in range(n)] + [f"tau{i + 1}" for i in range(n)]
    if n < 2 or any(s not in free for s in names):
        return np.empty((0, len(free)))
    ik, it = [free.index(f"k{i + 1}") for i in range(n)], [free.index(f"tau{i + 1}") for i in range(n)]
    k_lo, k_hi, t_lo, t_hi = space.lower[ik], space.upper[ik], space.lower[it], space.upper[it]
    units = sorted(zip(values[ik], values[it]), key=lambda u: u[1])
    heirs: list[str | None] = [None, *(s for s in ("eta0", "p") if s in free)]  # who takes a dropped unit's part
    arrangements: list[tuple[list[tuple[float, float]], str | None, float]] = [(units, None, 0.0)]
    for d, (k_d, tau_d) in enumerate(units):
        rest = units[:d] + units[d + 1 :]
        for band, heir in itertools.product(range(n), heirs):
            tau = float(np.sqrt(t_lo[band] * t_hi[band]))
            for k in (k_lo[band], np.clip(k_d, k_lo[band], k_hi[band])):
                dealt = sorted([*rest, (float(k), tau)], key=lambda u: u[1])
                arrangements.append((dealt, heir, k_d * tau_d if heir == "eta0" else k_d))
    out: list[np.ndarray] = []
    for arr, heir, part in arrangements:
        taus = np.array([t for _, t in arr])
        if np.any(taus < t_lo / SLACK) or np.any(taus > t_hi * SLACK):
            continue
        w = np.array(values, dtype=float)
        w[ik] = np.clip([k for k, _ in arr], k_lo, k_hi)
        w[it] = np.clip(taus, t_lo, t_hi)
        if heir is not None:
            j = free.index(heir)
            w[j] = np.clip(w[j] + part, space.lower[j], space.upper[j])
        if not any(np.allclose(w, o, rtol=1e-9, atol=0.0) for o in [values, *out]):
            out.append(w)
    return np.array(out).reshape(len(out), len(free))
