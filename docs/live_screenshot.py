"""The live view's screenshot of the README and the guide (docs/img/live.png), made as a user would see it.

Run: python docs/live_screenshot.py [--out docs/img/live.png] [--seconds 12]
Starts `dea track --case 2dof --traj xsine-ytriangle --model-range --realtime --live` on the simulated rig, opens
the printed URL in headless Chromium (Debian's chromium and chromium-driver, through selenium), waits
``--seconds`` into the run, saves the screenshot and presses Stop (the run file, in a temporary folder, ends
``aborted``).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from chromium import CHROMIUM, DRIVER, MISSING, headless_chromium, printed_url

DEA = str(Path(sys.executable).with_name("dea"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "img" / "live.png")
    ap.add_argument("--seconds", type=float, default=12.0)
    args = ap.parse_args()
    if CHROMIUM is None or DRIVER is None:
        sys.exit(MISSING)
    with tempfile.TemporaryDirectory() as d:
        browser = headless_chromium(Path(d) / "profile", window="1400,900")  # before the run starts
        cmd = [DEA, "track", "--case", "2dof", "--traj", "xsine-ytriangle", "--model-range", "--realtime", "--live"]
        cmd += ["--no-plot", "--out", str(Path(d) / "track.h5")]
        cmd += ["--set", "rig.realtime.max_late_fraction=1"]  # the browser shares the machine's cores: a picture
        proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
        try:
            url = printed_url(proc)
            if url is None:
                sys.exit(f"dea track printed no live view's URL (exit {proc.poll()})")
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
