"""The live view in a real browser (headless Chromium through selenium): a `--live` run's page draws the samples as
they are recorded and its Stop button stops the run as Ctrl-C does; `dea view` shows a run file read-only; a
wrong token is refused.

Chromium and its driver come from Debian's packages (`.ci/run` installs them); without them these tests skip,
unless DEA_REQUIRE_BROWSER is set (as in CI), where a missing browser fails them."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from chromium import CHROMIUM, DRIVER, MISSING, headless_chromium, page_errors, printed_url

import dea_cli as dea
from dea_cli.live import LiveView, view_run

DEA = str(Path(sys.executable).with_name("dea"))


@pytest.fixture
def browser(tmp_path: Path) -> Iterator[Any]:
    """A headless Chromium (from Debian's packages, nothing downloaded), closed after the test."""
    if CHROMIUM is None or DRIVER is None:
        if os.environ.get("DEA_REQUIRE_BROWSER"):
            pytest.fail(MISSING)
        pytest.skip(MISSING)
    driver = headless_chromium(tmp_path / "chromium-profile")
    try:
        yield driver
    finally:
        driver.quit()


def _url_from(proc: subprocess.Popen[str], timeout: float = 60) -> str:
    """The page's URL, as the command printed it on stderr."""
    url = printed_url(proc, timeout)
    if url is None:
        proc.kill()
        raise AssertionError(f"no URL printed within {timeout} s: {proc.communicate()}")
    return url


def _x_drawn(driver: Any) -> list[float]:
    """The times of the points of x drawn on the first axis's chart (what its uPlot chart holds), [] before the
    first draw."""
    script = "const p = window.liveCharts && window.liveCharts[0]; return p ? Array.from(p.charts[0].data[0]) : []"
    return [float(t) for t in driver.execute_script(script)]


def _points(driver: Any) -> int:
    """Points drawn of x on the first axis's chart, 0 before the first draw."""
    return len(_x_drawn(driver))


def _last_t(driver: Any) -> float:
    """The time of the last point drawn on the first axis's chart, s (-1 before the first draw)."""
    return (_x_drawn(driver) or [-1.0])[-1]


def _wait(what: Any, timeout: float, message: str) -> Any:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        got = what()
        if got:
            return got
        time.sleep(0.05)
    raise AssertionError(message)


@pytest.mark.realtime
def test_a_live_run_is_drawn_as_it_records_and_its_stop_button_is_the_safe_stop(browser: Any, tmp_path: Path) -> None:
    out = tmp_path / "sweep.h5"
    args = [DEA, "sweep", "--case", "conical", "--realtime", "--live", "--no-plot", "--out", str(out)]
    args += ["--set", "rig.realtime.max_late_fraction=1"]  # the browser shares the cores: this test is of the stop
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = _url_from(proc)
        browser.get(url)
        _wait(lambda: _points(browser), 30, "the page drew no samples")
        first, t0 = _points(browser), _last_t(browser)
        # the points grow (up to the 1600 of a decimated record; this test sees its first second or two)
        _wait(lambda: _points(browser) > first and _last_t(browser) > t0, 10, f"no points drawn after {first}")
        _wait(lambda: _last_t(browser) > 1.0, 10, "the page did not follow the run's first second")
        assert proc.poll() is None, "the 150 s sweep ended before the page could stop it"
        assert page_errors(browser) == []
        browser.save_screenshot(str(tmp_path / "live.png"))
        browser.find_element("id", "stop").click()
        rc = proc.wait(30)
        message = _wait(
            lambda: "stopped" in (t := browser.find_element("id", "message").text) and t, 10, "no stop on the page"
        )
    finally:
        if proc.poll() is None:
            proc.kill()
    stderr = proc.stderr.read() if proc.stderr else ""
    assert rc == 130, stderr
    assert "stopped from the live page" in message
    assert "stopped from the live page" in stderr
    assert (tmp_path / "live.png").stat().st_size > 10_000

    run = dea.read_run(out)
    assert run.status == "aborted"
    assert run.abort_reason == "stopped from the live page (the voltage was set to 0 kV)"
    seg = run.segments[0]
    assert not seg.complete and 1000 < seg.n < 150_000
    assert seg["u"][-1, 0] == 0.0 and seg["u_sent"][-1, 0] == 0.0  # the final row: the 0 kV the stop set
    assert np.all(seg["u"][:-1, 0] >= 0.0) and seg["u"][-2, 0] > 0.0


def test_dea_view_shows_a_finished_run_read_only(browser: Any, tmp_path: Path) -> None:
    case = dea.load_case(case="2dof")
    path = tmp_path / "sin.h5"
    dea.run_sinusoid(case, [1.0], path=path)
    proc = subprocess.Popen([DEA, "view", str(path)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = _url_from(proc)
        browser.get(url)
        _wait(lambda: _points(browser) > 100, 30, "the page drew none of the run file's samples")
        status = _wait(lambda: browser.find_element("id", "status").text, 10, "no status")
        assert status == "complete"
        assert not browser.find_element("id", "stop").is_displayed()  # read-only: no Stop button
        axes = browser.execute_script("return document.querySelectorAll('.axis').length")
        assert axes == 2  # x and y
        assert page_errors(browser) == []
        browser.save_screenshot(str(tmp_path / "view.png"))
        token = url.split("token=")[1]
        req = urllib.request.Request(url.split("/?")[0] + "/stop", method="POST", headers={"X-Dea-Token": token})
        with pytest.raises(urllib.error.HTTPError) as refused:
            urllib.request.urlopen(req, timeout=10)
        assert refused.value.code == 405
        assert "read-only" in json.loads(refused.value.read())["error"]
        proc.send_signal(signal.SIGINT)  # Ctrl-C closes the view
        assert proc.wait(20) == 0
    finally:
        if proc.poll() is None:
            proc.kill()


def test_a_wrong_token_is_refused_and_stops_nothing(tmp_path: Path) -> None:
    case = dea.load_case(case="conical")
    run = dea.run_sinusoid(case, [2.0])
    with view_run(run) as v:
        base, token = v.url.split("/?token=")
        for path in ("/", "/state", "/events"):
            for given in ("", "?token=" + "x" * len(token), "?token=" + token[:-1]):
                with pytest.raises(urllib.error.HTTPError) as refused:
                    urllib.request.urlopen(base + path + given, timeout=10)
                assert refused.value.code == 403, (path, given)
                assert "token" in json.loads(refused.value.read())["error"]
        with urllib.request.urlopen(f"{base}/state?token={token}", timeout=10) as ok:
            assert json.loads(ok.read())["run"]["status"] == "complete"

    with LiveView() as live:  # a stoppable view: a wrong token never reaches its stop
        base, token = live.url.split("/?token=")
        for headers in ({}, {"X-Dea-Token": "nope"}, {"X-Dea-Token": token.upper() if token.upper() != token else "a"}):
            req = urllib.request.Request(base + "/stop", method="POST", headers=headers)
            with pytest.raises(urllib.error.HTTPError) as refused:
                urllib.request.urlopen(req, timeout=10)
            assert refused.value.code == 403
        time.sleep(0.3)  # the server would have told the run by now (it hands over every 50 ms)
        assert not live.stop_requested
