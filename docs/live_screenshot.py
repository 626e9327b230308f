"""The live view's screenshot of the README and the guide (docs/img/live.png), made as a user would see it.

Run: python docs/live_screenshot.py [--out docs/img/live.png] [--seconds 12]
Starts `dea track --case 2dof --traj xsine-ytriangle --model-range --realtime --live` on the simulated rig, opens
the printed URL in headless Chromium (Debian's chromium and chromium-driver, through selenium), waits
``--seconds`` into the run, saves the screenshot and presses Stop (the run file, in a temporary folder, ends
``aborted``).
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from selenium import webdriver
from selenium.webdriver.chrome.service import Service

DEA = str(Path(sys.executable).with_name("dea"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "img" / "live.png")
    ap.add_argument("--seconds", type=float, default=12.0)
    args = ap.parse_args()
    chromium, driver = shutil.which("chromium"), shutil.which("chromedriver")
    if chromium is None or driver is None:
        sys.exit("needs chromium and chromedriver (apt-get install chromium chromium-driver)")
    with tempfile.TemporaryDirectory() as d:
        opts = webdriver.ChromeOptions()
        opts.binary_location = chromium
        for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1400,900"):
            opts.add_argument(flag)
        opts.add_argument(f"--user-data-dir={Path(d) / 'profile'}")
        browser = webdriver.Chrome(service=Service(executable_path=driver), options=opts)  # before the run starts
        cmd = [DEA, "track", "--case", "2dof", "--traj", "xsine-ytriangle", "--model-range", "--realtime", "--live"]
        cmd += ["--no-plot", "--out", str(Path(d) / "track.h5")]
        cmd += ["--set", "rig.realtime.max_late_fraction=1"]  # the browser shares the machine's cores: a picture
        proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
        assert proc.stderr is not None
        try:
            url = ""
            while not url:
                line = proc.stderr.readline()
                if not line:
                    sys.exit(f"dea track ended before its live view started (exit {proc.wait()})")
                url = m.group(0) if (m := re.search(r"http://127\.0\.0\.1:\d+/\?token=\S+", line)) else ""
            browser.get(url)
            time.sleep(args.seconds)
            args.out.parent.mkdir(parents=True, exist_ok=True)
            browser.save_screenshot(str(args.out))
            browser.find_element("id", "stop").click()
            proc.wait(30)
        finally:
            browser.quit()
            if proc.poll() is None:
                proc.kill()
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
