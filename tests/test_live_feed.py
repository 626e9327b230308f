"""What a live page is sent, without a browser: the decimation keeps every peak and is the same grown sample by
sample as made at once, and a run told through ``LiveFeed.drain`` to a ``Mirror`` is drawn as it was recorded."""

from __future__ import annotations

import base64
from typing import Any

import numpy as np

import dea_cli as dea
from dea_cli.live import Envelope, LiveFeed, Mirror
from dea_cli.live.envelope import Rows
from dea_cli.results import Run, Segment
from dea_cli.subscriber import Subscriber


def _rows(t: np.ndarray, v: np.ndarray) -> Rows:
    return lambda lo, hi: (t[lo:hi], v[lo:hi])


def _f32(s: str) -> np.ndarray:
    return np.frombuffer(base64.b64decode(s), dtype="<f4")


def test_the_envelope_keeps_every_peak_and_grows_as_it_would_be_made_at_once() -> None:
    rng = np.random.default_rng(3)
    N = 100_003
    t = np.arange(N) * 1e-3
    v = np.column_stack([np.sin(t), rng.normal(size=N)])
    v[54_321, 0], v[77_777, 1] = 9.0, -9.0  # one-sample spikes, as a sensor glitch draws them
    grown = Envelope(2)
    for n in (10, 1_600, 1_601, 1_700, 5_000, 20_001, 64_000, N):  # as a page follows a growing record
        tg, vg = grown.points(_rows(t, v), n)
        assert len(tg) <= 2 * grown.cap + 2 * grown.size, n
        assert np.all(np.diff(tg) >= 0) and tg[-1] == t[n - 1]
        assert vg[:, 0].max() == v[:n, 0].max() and vg[:, 1].min() == v[:n, 1].min()  # no peak lost
    once = Envelope(2)
    to, vo = once.points(_rows(t, v), N)
    np.testing.assert_array_equal(tg, to)
    np.testing.assert_array_equal(vg, vo)
    assert grown.size == once.size == 128  # the buckets: a power of two of rows, at most 800 of them
    small = Envelope(2).points(_rows(t, v), 1_600)  # a record that fits twice the buckets is drawn as it is
    np.testing.assert_array_equal(small[1], v[:1_600])


def test_a_run_told_to_the_server_is_drawn_as_recorded() -> None:
    case = dea.load_case(case="2dof")
    feed, mirror = LiveFeed(), Mirror()
    seen: list[dict[str, Any]] = []

    class Polling(Subscriber):
        def segment_end(self, run: Run, seg: Segment) -> None:
            mirror.apply(feed.drain())  # the handing thread, between segments
            seen.append(mirror.state())

    run = dea.run_sinusoid(case, [1.0, 5.0], subscribers=[feed, Polling()])
    mirror.apply(feed.drain())
    assert mirror.finished.is_set() and feed.drain() == []  # all was told, once
    state = mirror.state()
    assert state["run"]["status"] == "complete" and state["run"]["channels"] == ["x", "y"]
    assert [s["name"] for s in state["segments"]] == [s.name for s in run.segments]
    assert all(s["complete"] for s in state["segments"])
    assert seen and seen[0]["run"]["status"] == "running"
    assert mirror.state(since=state["version"]) == {"unchanged": True}

    for i, seg in enumerate(run.segments):
        shown = mirror.state(segment=i)["shown"]
        assert shown["rows"] == seg.n and shown["points"] <= 2 * 800 + 2 * 64
        t = _f32(shown["t"])
        assert t[-1] == np.float32(seg["t"][-1])
        for k, axis in enumerate(shown["axes"]):  # per channel: x in µm, U in kV, with their extremes
            x, u = _f32(axis["x"]), _f32(axis["u"])
            np.testing.assert_allclose(x.max(), 1e6 * seg["x"][:, k].max(), rtol=1e-6)
            np.testing.assert_allclose(u.max(), seg["u"][:, k].max(), rtol=1e-6)
            assert axis["ref"] is None  # a characterization has no reference to draw


def test_an_identifications_search_is_shown_as_best_loss_against_trials() -> None:
    feed, mirror = LiveFeed(), Mirror()
    tell, stage = feed.trials_progress("x"), feed.stage_progress("x")
    for done, best in ((1, 0.9), (2, 0.4), (2, 0.4), (3, 0.4), (5, 0.1)):  # a trial told twice is drawn once
        tell(done, 48, best)
    mirror.apply(feed.drain())
    state = mirror.state()
    assert state["stage"] == "search, axis x: trial 5 of 48, best loss 0.1"
    trials = state["trials"]["x"]
    np.testing.assert_array_equal(_f32(trials["trial"]), [1, 2, 3, 5])
    np.testing.assert_allclose(_f32(trials["best"]), [0.9, 0.4, 0.4, 0.1], rtol=1e-6)
    assert trials["total"] == 48
    stage("refining the search's best with least squares")
    mirror.apply(feed.drain())
    state = mirror.state()
    assert state["trials"]["x"]["stage"] == "refining the search's best with least squares"
    assert state["stage"] == "axis x: refining the search's best with least squares"
