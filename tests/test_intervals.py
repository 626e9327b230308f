"""What identification says it knows: intervals only for what the records determine, the combinations they
determine instead, bounds flagged (dea_cli.identify.intervals), on records simulated from a known model."""

from __future__ import annotations

import numpy as np
import pytest

from dea_cli import signals
from dea_cli.identify.fitting import DEFAULT_BOUNDS, Record, refine, search_space
from dea_cli.identify.intervals import polish, uncertainty
from dea_cli.model import ModelParameters
from dea_cli.model.integration import simulate_states

TS = 1e-3
NOISE = 0.5e-6  # m, the sensor noise of the simulated rig


def _records(mp: ModelParameters, seed: int) -> list[Record]:
    rng = np.random.default_rng(seed)
    out = []
    for f in (0.2, 1.0, 5.0):
        t = signals.sample_times(max(3 / f, 6.0), TS)
        u = signals.sinusoid_voltage(t, 2.0, 3.0, f)
        x = simulate_states(mp, u, TS)[:-1, 0] + rng.normal(0, NOISE, len(u))
        out.append(Record(f"{f:g} Hz", u, x, TS, "fit", "sinusoid", f))
    return out


# two units with the same relaxation time act as one: only their stiffness sum is in the data
TWINS = ModelParameters(0.3, 0.04, 325.0, 0.0, 0.0, 0.0, 0.032, [130.0, 150.0, 90.0, 15.0], [0.46, 4.5, 2.7, 13.0])


@pytest.mark.slow
def test_units_with_one_relaxation_time_are_reported_as_their_sum() -> None:
    assert TWINS.eta[1] / TWINS.k[1] == pytest.approx(TWINS.eta[2] / TWINS.k[2])  # tau2 = tau3 = 0.03 s
    bounds = {**DEFAULT_BOUNDS, "k": [(1.0, 1e4)] * 4, "tau": [(1e-4, 0.05), (5e-3, 2.0), (5e-3, 2.0), (0.05, 50.0)]}
    space = search_space({"m": 0.3, "q": 0.0, "a": 0.0, "b": 0.0}, bounds)
    recs = _records(TWINS, 0)
    truth = space.free_values_of(TWINS)
    fit = polish(space, recs, refine(space, recs, truth, 60))
    u = uncertainty(space, recs, fit)
    det = dict(zip(u.names, u.determined))
    assert det["p"] and det["c"] and not det["k2"] and not det["k3"]
    combo = {c.name: c for c in u.combinations}
    assert "k2 + k3" in combo
    c = combo["k2 + k3"]
    assert c.low95 < 240.0 < c.high95 and c.high95 / c.low95 < 1.2  # the sum is known to a few percent
    for name, lo, hi, d, t in zip(u.names, u.low95, u.high95, u.determined, truth):
        assert (lo <= t <= hi) if d else (np.isnan(lo) and np.isnan(hi)), name  # no interval for what is open


@pytest.mark.slow
def test_a_parameter_on_a_bound_is_flagged_and_gets_no_interval() -> None:
    mp = ModelParameters(0.3, 0.04, 325.0, 0.0, 0.0, 0.0, 0.032, [130.0, 240.0, 15.0], [0.46, 7.2, 13.4])
    bounds = {**DEFAULT_BOUNDS, "k": DEFAULT_BOUNDS["k"][:3], "tau": [(1e-4, 0.05), (5e-3, 2.0), (1.0, 50.0)]}
    space = search_space({"m": 0.3, "q": 0.0, "a": 0.0, "b": 0.0}, bounds)  # tau3 (0.87 s) below its bound
    recs = _records(mp, 1)
    start = space.free_values_of(mp)
    start[space.free.index("tau3")] = 1.0
    fit = polish(space, recs, refine(space, recs, start, 60))
    u = uncertainty(space, recs, fit)
    j = u.names.index("tau3")
    assert u.at_bound[j] and u.near_bound[j] and not u.determined[j] and np.isnan(u.low95[j])


def test_identifiable_features_against_a_simulation() -> None:
    """The linearized frequency response against the steady-state amplitude of the simulated model; merging of
    units with near-equal relaxation times; a model compared with itself differs by nothing."""
    from dea_cli.identify.compare import frequency_response, identifiable_errors, merged_units, relaxation_modulus

    mp = ModelParameters(0.0164, 0.0038, 431.3, 0.0, 0.0, 0.0, 0.0106, [93.2, 29.75, 68.8], [0.684, 5.68, 12.81])
    f = 2.0
    t = signals.sample_times(6.0, TS)
    u = np.sqrt(9.0 + 4.0 * np.sin(2 * np.pi * f * t))  # U^2 = 9 + 4 sin: linear in U^2 (q = a = b = 0)
    x = simulate_states(mp, u, TS)[1:, 0]
    last = t >= 4.0
    amp = 0.5 * (x[last].max() - x[last].min())
    assert amp == pytest.approx(4.0 * abs(frequency_response(mp, np.array([f]))[0]), rel=5e-3)
    merged = merged_units(mp)  # tau 0.00734, 0.191, 0.186 s: the last two are one unit
    assert len(merged) == 2 and merged[1][0] == pytest.approx(29.75 + 68.8)
    assert relaxation_modulus(mp, np.array([0.0]))[0] == pytest.approx(431.3 + 93.2 + 29.75 + 68.8)
    assert relaxation_modulus(mp, np.array([1e3]))[0] == pytest.approx(431.3)
    same = identifiable_errors(mp, mp, (0.1, 10.0), (1e-3, 30.0))
    assert same.static_gain == same.frequency_response == same.relaxation_modulus == 0.0 and len(same.units) == 2


def test_table_i_merges_units_one_record_cannot_tell_apart() -> None:
    """The planar DEA's units 2 and 3 (tau 0.191 and 0.186 s) are one unit in Table I's comparison, k and eta
    summed, paired with the identified unit nearest in tau; an identified unit far from every true one is shown
    unpaired, not ranked against the wrong true unit."""
    from dea_cli.report.tables import _unit_rows

    true = ([93.22, 29.75, 68.81, 0.115], [0.684, 5.68, 12.81, 702.6])
    ident = ([90.0, 98.0, 0.3], [0.66, 18.4, 0.0003])  # a merged pair found as one unit, and a spurious fast unit
    rows = {r[0]: r for r in _unit_rows(true, true, ident, lambda n: f"CI {n}")}
    k2 = rows["k, unit 2 by tau (k3+k2 / k3+k2 / k2)"]
    assert k2[1:] == ["98.56", "98.56", "98", "CI k2"]
    assert rows["k, identified unit not paired (- / - / k3)"][1:4] == ["-", "-", "0.3"]
    assert rows["k, unit 3 by tau (k4 / k4 / -)"][3] == "-"


@pytest.mark.slow
def test_the_corrected_coarse_refinement_finds_the_optimum_of_the_records_themselves() -> None:
    """At its point the corrected coarse loss is the loss on every sample; refined coarse with the correction, a
    perturbed start ends at the records' own optimum, where the uncorrected coarse optimum lies well above it."""
    from dea_cli.identify.fitting import coarse_corrections, coarsened, predictions, residuals

    mp = ModelParameters(0.3, 0.04, 325.0, 0.0, 0.0, 0.0, 0.032, [130.0, 240.0, 15.0], [0.46, 7.2, 13.4])
    bounds = {**DEFAULT_BOUNDS, "k": DEFAULT_BOUNDS["k"][:3], "tau": DEFAULT_BOUNDS["tau"][:3]}
    space = search_space({"m": 0.3, "q": 0.0, "a": 0.0, "b": 0.0}, bounds)
    recs = _records(mp, 2)
    truth = space.free_values_of(mp)
    coarse = [coarsened(r, 4) for r in recs]
    corr = coarse_corrections(space, recs, coarse, truth)
    fine = predictions(space, recs, truth[None])
    by_hand = np.concatenate(
        [(f[0, : 4 * len(c.x) : 4] - c.x) / (c.span * np.sqrt(len(c.x))) for f, c in zip(fine, coarse)]
    )
    np.testing.assert_allclose(residuals(space, coarse, truth[None], corr)[0], by_hand, rtol=0, atol=1e-12)
    best = refine(space, recs, truth, 60).loss  # the records' optimum
    start = truth * np.where(np.arange(len(truth)) % 2 == 0, 1.15, 0.87)
    corrected = refine(space, recs, start, 600, factor=4, ftol=1e-8)
    plain = refine(space, coarse, start, 600, ftol=1e-8)  # the coarse records alone, as before
    # each then as the pipeline goes on: at most 20 evaluations on every sample
    ends = [refine(space, recs, f.free_values, 20, ftol=1e-6).loss / best for f in (corrected, plain)]
    assert ends[0] < 1 + 1e-4 and ends[1] > 1 + 1e-3


def test_known_values_under_the_identified_names_after_matching_units() -> None:
    """What an identified unit's interval is held against: the planar DEA's units 2 and 3 (tau 0.191, 0.186 s)
    found as one unit give it their merged values; two units found for the pair compare unit by unit, a third
    near them is a unit the truth does not have and compares with k = tau = 0 like the spurious fast damper; the
    true fast unit found as unit 2 is compared with the true unit 1, not ranked against a slow one."""
    from dea_cli.identify.compare import matched_values

    true = ModelParameters(0.0164, 0.0038, 431.27, 184.51, 2.93, 0.0018, 0.0106, [93.22, 29.75, 68.81, 0.115],
                           [0.684, 5.68, 12.81, 702.6])  # fmt: skip
    # unit 1 a spurious damper at 0.1 ms, unit 2 the true unit 1, unit 3 the merged pair, unit 4 the slow unit
    ident = ModelParameters(0.0164, 0.0023, 431.0, 180.0, 2.9, 0.0, 0.0106, [4.0, 93.5, 98.5, 0.1],
                            [4e-4, 0.685, 18.47, 750.0])  # fmt: skip
    v = matched_values(ident, true)
    assert v["k1"] == v["tau1"] == 0.0
    assert (v["k2"], v["tau2"]) == pytest.approx((93.22, 0.684 / 93.22))
    assert (v["k3"], v["tau3"]) == pytest.approx((98.56, 18.49 / 98.56))
    assert (v["k4"], v["tau4"]) == pytest.approx((0.115, 702.6 / 0.115))
    assert (v["eta0"], v["p"], v["c"]) == (0.0038, 431.27, 0.0106)
    split = ModelParameters(*[getattr(true, s) for s in ("m", "eta0", "p", "q", "a", "b", "c")],
                            [93.0, 68.0, 30.0, 0.1], [0.68, 12.7, 5.7, 700.0])  # fmt: skip
    w = matched_values(split, true)  # the pair found as two units (in the other order): unit by unit in tau
    assert (w["k2"], w["k3"]) == pytest.approx((68.81, 29.75))
    three = ModelParameters(*[getattr(true, s) for s in ("m", "eta0", "p", "q", "a", "b", "c")], [90.0, 30.0, 2.0],
                            [16.8, 5.7, 0.5])  # fmt: skip
    u = matched_values(three, true)  # three units found for the pair (tau 0.187, 0.19, 0.25 s): the last is none
    assert (u["k1"], u["k2"], u["k3"], u["tau3"]) == pytest.approx((68.81, 29.75, 0.0, 0.0))
    scalars = [getattr(true, s) for s in ("m", "eta0", "p", "q", "a", "b", "c")]
    two = matched_values(ModelParameters(*scalars, [98.0, 60.0], [18.4, 12.0]),
                         ModelParameters(*scalars, [50.0, 30.0, 18.0], [9.0, 6.0, 4.0]))  # fmt: skip
    assert np.isnan(two["k1"]) and np.isnan(two["tau2"])  # two units for three with tau 0.18-0.22 s: no value


def test_unit_rearrangements_deal_the_units_to_other_bands() -> None:
    """A fit with its units one band too high (a weak unit in band 1, the last true unit pressed on band 4's lower
    bound): among the starts offered, the units sorted into their own bands with the weak one dropped (its eta to
    eta0 or its k to p in some); two neighbours crossed over their bands' edge merged into one; every start inside
    the bounds and different from the fit; none when a unit's tau is fixed."""
    from dea_cli.identify.rearrange import unit_rearrangements

    space = search_space({"m": 0.03}, DEFAULT_BOUNDS)
    d = {"eta0": 2.48, "p": 112.0, "q": 264.0, "a": 0.1, "b": 0.33, "c": 0.017}
    units = [(3.96, 0.037), (322.0, 0.0219), (66.8, 0.549), (35.3, 10.0)]
    d |= {f"k{i + 1}": k for i, (k, _) in enumerate(units)} | {f"tau{i + 1}": t for i, (_, t) in enumerate(units)}
    fit = np.array([d[n] for n in space.free])
    starts = unit_rearrangements(space, fit)
    assert len(starts) > 4 and np.all(starts >= space.lower) and np.all(starts <= space.upper)
    assert not np.any(np.all(np.isclose(starts, fit), axis=1))
    ik = [space.free.index(f"k{i}") for i in (1, 2, 3)]
    it = [space.free.index(f"tau{i}") for i in (1, 2, 3)]
    wanted = [(322.0, 66.8, 35.3), (0.0219, 0.549, 10.0)]
    assert any(np.allclose(s[ik], wanted[0]) and np.allclose(s[it], wanted[1]) for s in starts)
    rest = [i for i, n in enumerate(space.free) if n[0] not in "kt" and n not in ("eta0", "p")]
    assert np.all(starts[:, rest] == fit[rest])  # only the units move, and eta0 or p taking a dropped unit's part
    j = space.free.index("eta0")
    assert np.any(np.isclose(starts[:, j], 2.48 + 3.96 * 0.037)) and np.any(starts[:, space.free.index("p")] > 112)
    crossed = dict(d) | {"k1": 15.9, "tau1": 0.04, "k2": 34.7, "tau2": 1.815, "k3": 96.3, "tau3": 0.05}
    merged = unit_rearrangements(space, np.array([crossed[n] for n in space.free]))
    k2, t2 = merged[:, space.free.index("k2")], merged[:, space.free.index("tau2")]
    # two neighbours (0.04 and 0.05 s) merged into one unit in band 2, band 1 free for a fast unit
    assert np.any(np.isclose(k2, 15.9 + 96.3) & np.isclose(t2, (15.9 * 0.04 + 96.3 * 0.05) / (15.9 + 96.3)))
    fixed = search_space({"m": 0.03, "tau4": 100.0}, DEFAULT_BOUNDS)
    assert unit_rearrangements(fixed, np.delete(fit, space.free.index("tau4"))).shape == (0, len(fixed.free))


def test_a_fast_unit_for_eta0s_damping_merges_two_units_that_act_as_one() -> None:
    """Two units within a factor 1.5 in tau (0.027 / 0.032 s) merged into one (k summed, tau the k-weighted mean),
    the unit so freed put at the fastest band's middle tau with 90% of eta0's damping; nothing else moves; no
    such start without a pair, or with eta0 fixed."""
    from dea_cli.identify.rearrange import DAMPING_SHARE, damping_to_fast_unit

    space = search_space({"m": 0.3}, DEFAULT_BOUNDS)
    d = {"eta0": 0.443, "p": 232.0, "q": 1.0, "a": 0.1, "b": 0.001, "c": 0.032}
    units = [(100.8, 0.0273), (142.5, 0.0321), (15.45, 0.871), (95.3, 3.98e4)]
    d |= {f"k{i + 1}": k for i, (k, _) in enumerate(units)} | {f"tau{i + 1}": t for i, (_, t) in enumerate(units)}
    fit = np.array([d[n] for n in space.free])
    (start,) = damping_to_fast_unit(space, fit)
    got = space.values(start)
    lo, hi = DEFAULT_BOUNDS["tau"][0]
    tau = np.sqrt(lo * hi)
    assert got["tau1"] == pytest.approx(tau) and got["k1"] * got["tau1"] == pytest.approx(DAMPING_SHARE * 0.443)
    assert got["eta0"] == pytest.approx((1 - DAMPING_SHARE) * 0.443)
    assert got["k2"] == pytest.approx(243.3) and got["tau2"] == pytest.approx((100.8 * 0.0273 + 142.5 * 0.0321) / 243.3)
    assert [got[n] for n in ("k3", "tau3", "k4", "tau4", "p", "q", "c")] == [
        15.45,
        0.871,
        95.3,
        3.98e4,
        232.0,
        1.0,
        0.032,
    ]
    apart = dict(d) | {"tau2": 0.05}
    assert damping_to_fast_unit(space, np.array([apart[n] for n in space.free])).shape == (0, len(space.free))
    fixed = search_space({"m": 0.3, "eta0": 0.443}, DEFAULT_BOUNDS)
    assert damping_to_fast_unit(fixed, np.delete(fit, space.free.index("eta0"))).shape == (0, len(fixed.free))


@pytest.mark.slow
def test_a_small_share_in_an_open_direction_does_not_leave_a_parameter_open() -> None:
    """p beside a slow unit (tau4 10 000 s, k4 0.6 N/m against p 325): the records leave k4 and tau4 open, and
    linearized they would move p by more than a factor e; the bounds let k4 move p by less than 100 N/m, so p
    is determined, and its interval holds the truth (three noise seeds)."""
    mp = ModelParameters(0.3, 0.04, 325.0, 0.0, 0.0, 0.0, 0.032, [130.0, 240.0, 15.0, 0.6], [0.46, 7.2, 13.4, 6000.0])
    space = search_space({"m": 0.3, "q": 0.0, "a": 0.0, "b": 0.0}, DEFAULT_BOUNDS)
    truth = space.free_values_of(mp)
    for seed in range(3):
        recs = _records(mp, seed)
        u = uncertainty(space, recs, polish(space, recs, refine(space, recs, truth, 60)))
        j = {n: i for i, n in enumerate(u.names)}
        assert not u.determined[j["k4"]] and not u.determined[j["tau4"]]
        assert u.determined[j["p"]] and u.low95[j["p"]] <= 325.0 <= u.high95[j["p"]]
        assert u.high95[j["p"]] / u.low95[j["p"]] < 1.1
