"""The tutorials of the user guide run as written: each page's ``sh`` and ``python`` blocks, in order, in a fresh
directory, with the `dea` of this environment on the PATH; a block that fails fails the page."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

TUTORIALS = sorted((Path(__file__).resolve().parent.parent / "docs" / "tutorials").glob("*.md"))
BLOCK = re.compile(r"^```(sh|python)\n(.*?)^```", re.S | re.M)


def blocks(page: Path) -> list[tuple[str, str]]:
    """The (language, code) of each runnable block of a page, in order."""
    return [(m.group(1), m.group(2)) for m in BLOCK.finditer(page.read_text())]


def _marks(page: Path) -> list[pytest.MarkDecorator]:
    """A page that paces a run to the wall clock or serves the real-time target runs alone (conftest)."""
    text = page.read_text()
    return [pytest.mark.realtime] if "--realtime" in text or "rig-serve" in text else []


@pytest.mark.slow
@pytest.mark.parametrize("page", [pytest.param(p, id=p.stem, marks=_marks(p)) for p in TUTORIALS])
def test_the_tutorial_runs_as_written(page: Path, tmp_path: Path) -> None:
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}
    env["COLUMNS"] = "120"
    assert blocks(page), f"{page.name}: no runnable blocks"
    for i, (lang, code) in enumerate(blocks(page)):
        argv = ["bash", "-euo", "pipefail", "-c", code] if lang == "sh" else [sys.executable, "-c", code]
        p = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
        assert p.returncode == 0, (
            f"{page.name}, block {i + 1} ({lang}):\n{code}\n--- stdout\n{p.stdout}\n--- stderr\n{p.stderr}"
        )
