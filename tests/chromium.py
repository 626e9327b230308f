"""A headless Chromium on a live page, for the live view's tests, its bench (bench/bench_live.py) and the docs'
screenshot (docs/live_screenshot.py): Debian's chromium and chromium-driver driven by selenium, nothing
downloaded; and the page's URL as a `--live` command prints it."""

from __future__ import annotations

import re
import shutil
import subprocess
import threading
from pathlib import Path
from typing import Any

__all__ = ["CHROMIUM", "DRIVER", "MISSING", "headless_chromium", "page_errors", "printed_url"]

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
DRIVER = shutil.which("chromedriver")
MISSING = "no chromium / chromedriver on this machine (apt-get install chromium chromium-driver)"

URL = re.compile(r"http://127\.0\.0\.1:\d+/\?token=[\w-]+")
"""A live page's address with its token, as `--live` and `dea view` print it."""


def headless_chromium(profile: Path, window: str = "1400,1000") -> Any:
    """A headless Chromium through selenium (``driver.quit()`` closes it), its profile in ``profile``; raises
    RuntimeError without chromium or chromedriver."""
    if CHROMIUM is None or DRIVER is None:
        raise RuntimeError(MISSING)
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for flag in (
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-dev-shm-usage",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--window-size={window}",
        f"--user-data-dir={profile}",
    ):
        opts.add_argument(flag)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})  # the page's console, for page_errors
    driver = webdriver.Chrome(service=Service(executable_path=DRIVER), options=opts)
    driver.set_page_load_timeout(30)
    return driver


def page_errors(driver: Any) -> list[str]:
    """The errors the page's scripts raised or logged since the last call (its console's SEVERE entries)."""
    return [e["message"] for e in driver.get_log("browser") if e["level"] == "SEVERE"]


def printed_url(proc: subprocess.Popen[str], timeout: float = 60) -> str | None:
    """The page's URL as the command ``proc`` printed it on stderr (a pipe), or None when none came within
    ``timeout`` s (or the command ended first)."""
    assert proc.stderr is not None
    stderr = proc.stderr
    found: list[str] = []

    def read() -> None:
        for line in stderr:
            if m := URL.search(line):
                found.append(m.group(0))
                return

    t = threading.Thread(target=read, daemon=True)
    t.start()
    t.join(timeout)
    return found[0] if found else None
