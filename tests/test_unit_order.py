"""An identification's rheological units are numbered by relaxation time (dea_cli.identify.unit_order): renumbering
a fit whose units sit out of tau order in overlapping bands changes none of its predictions, and its bounds,
intervals, open directions and combinations follow their units."""

from __future__ import annotations

import numpy as np
import pytest

from dea_cli import signals
from dea_cli.identify.fitting import DEFAULT_BOUNDS, Record, predictions, refine, search_space
from dea_cli.identify.intervals import uncertainty
from dea_cli.identify.search import SearchOptions, identify_records
from dea_cli.identify.unit_order import dealt_to_bands, renumber_combination, renumbered, tau_permutation
from dea_cli.model import ModelParameters
from dea_cli.model.integration import simulate_states

TS = 1e-3
# unit 1 slower than unit 2, each inside its band: bands 1 and 2 overlap at 5-50 ms
TRUE = ModelParameters(0.3, 0.04, 325.0, 0.0, 0.0, 0.0, 0.032, [130.0, 240.0, 15.0], [130.0 * 0.04, 2.4, 15.0 * 13.0])
BOUNDS = {**DEFAULT_BOUNDS, "k": DEFAULT_BOUNDS["k"][:3], "tau": [(1e-4, 0.05), (5e-3, 2.0), (1.0, 50.0)]}


def _records() -> list[Record]:
    rng = np.random.default_rng(3)
    out = []
    for f in (0.2, 1.0, 5.0):
        t = signals.sample_times(max(3 / f, 6.0), TS)
        u = signals.sinusoid_voltage(t, 2.0, 3.0, f)
        x = simulate_states(TRUE, u, TS)[:-1, 0] + rng.normal(0, 0.5e-6, len(u))
        out.append(Record(f"{f:g} Hz", u, x, TS, "fit", "sinusoid", f))
    return out


@pytest.fixture(scope="module")
def fitted() -> tuple:
    space = search_space({"m": 0.3, "q": 0.0, "a": 0.0, "b": 0.0}, BOUNDS)
    recs = _records()
    fit = refine(space, recs, space.free_values_of(TRUE), 60)
    return space, recs, fit, uncertainty(space, recs, fit)


def test_units_out_of_tau_order_are_renumbered_without_changing_a_prediction(fitted: tuple) -> None:
    space, recs, fit, unc = fitted
    old = space.model(fit.free_values)
    taus = np.divide(old.eta, old.k)
    assert taus[0] > taus[1]  # the fit kept unit 1 slower than unit 2
    index = tau_permutation(space, fit.free_values)
    assert index is not None
    new_space, new_fit, _ = renumbered(space, index, fit, unc)
    mp = new_space.model(new_fit.free_values)
    assert np.all(np.diff(np.divide(mp.eta, mp.k)) > 0)
    assert list(mp.k) == pytest.approx([old.k[i] for i in (1, 0, 2)])
    for a, b in zip(predictions(space, recs, fit.free_values), predictions(new_space, recs, new_fit.free_values)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-15)
    assert tau_permutation(new_space, new_fit.free_values) is None  # already in order


def test_a_renumbered_unit_keeps_its_band_and_its_interval(fitted: tuple) -> None:
    space, recs, fit, unc = fitted
    index = tau_permutation(space, fit.free_values)
    new_space, new_fit, new_unc = renumbered(space, index, fit, unc)
    free = list(space.free)
    for s in ("k", "tau"):  # new unit 1 is old unit 2, with old unit 2's bounds and interval
        j_old, j_new = free.index(f"{s}2"), free.index(f"{s}1")
        assert (new_space.lower[j_new], new_space.upper[j_new]) == (space.lower[j_old], space.upper[j_old])
        assert (new_unc.low95[j_new], new_unc.high95[j_new]) == (unc.low95[j_old], unc.high95[j_old])
    again = uncertainty(new_space, recs, new_fit)  # computed afresh on the renumbered fit: the same
    np.testing.assert_allclose(again.value, new_unc.value)
    np.testing.assert_allclose(again.low95, new_unc.low95, rtol=1e-9)
    np.testing.assert_allclose(again.high95, new_unc.high95, rtol=1e-9)
    assert list(again.determined) == list(new_unc.determined)
    assert sorted(c.name for c in again.combinations) == sorted(c.name for c in new_unc.combinations)


def test_combination_names_and_band_dealing() -> None:
    numbers = {"1": "2", "2": "1"}
    assert renumber_combination("eta0 + eta2", numbers) == "eta0 + eta1"
    assert renumber_combination("k1 + k2", numbers) == "k2 + k1"
    assert renumber_combination("p + k3", numbers) == "p + k3"
    bands = {**BOUNDS, "tau": [(1e-4, 0.01), (0.02, 2.0), (1.0, 50.0)]}
    space = search_space({"m": 0.3, "q": 0.0, "a": 0.0, "b": 0.0}, bands)
    by_tau = {"k1": 10.0, "tau1": 0.03, "k2": 20.0, "tau2": 0.005, "k3": 1.0, "tau3": 5.0}  # in no band's order
    dealt = dealt_to_bands(space, by_tau)
    assert (dealt["k1"], dealt["tau1"], dealt["k2"], dealt["tau2"]) == (20.0, 0.005, 10.0, 0.03)
    assert dealt_to_bands(space, dealt) == dealt


@pytest.mark.slow
def test_identification_returns_its_units_by_tau(fitted: tuple) -> None:
    space, recs, _, _ = fitted
    start = dict(zip(space.free, map(float, space.free_values_of(TRUE))))  # the search's best: unit 1 the slower
    ident = identify_records(space, recs, SearchOptions(trials=8, batch=8, refine_starts=1, starts=(start,)))
    taus = np.divide(ident.model.eta, ident.model.k)
    assert np.all(np.diff(taus) > 0)
    assert taus[0] == pytest.approx(0.01, rel=0.05) and taus[1] == pytest.approx(0.04, rel=0.05)
    j = list(ident.space.free).index("tau1")
    assert ident.unc is not None and ident.unc.value[j] == pytest.approx(taus[0])
    assert ident.search_values[j] == pytest.approx(0.01)  # the search's trials renumbered alike
