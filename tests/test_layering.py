"""The floors hold at run time: loading a case config, and reading its parameters, imports none of the numerics'
heavy libraries (numba, scipy, optuna, h5py, matplotlib); the controllers they name compile on their first step."""

from __future__ import annotations

import json
import subprocess
import sys

HEAVY = ["numba", "scipy", "optuna", "h5py", "matplotlib", "llvmlite"]


def _loaded_after(code: str) -> list[str]:
    probe = f"import sys, json\n{code}\nprint(json.dumps(sorted({{m.split('.')[0] for m in sys.modules}})))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True, timeout=120)
    return [m for m in json.loads(out.stdout.splitlines()[-1]) if m in HEAVY]


def test_loading_a_config_imports_no_numerics_library() -> None:
    code = (
        "import dea_cli as dea\n"
        "case = dea.load_case(case='2dof')\n"
        "mp = case.axes[0].model.parameters()\n"
        "assert case.control is not None and case.identify is not None\n"
    )
    assert _loaded_after(code) == []


def test_a_controller_built_from_a_config_compiles_on_its_first_step() -> None:
    code = (
        "import numpy as np, dea_cli as dea\n"
        "from dea_cli.control.controllers import ControlInput\n"
        "case = dea.load_case(case='conical')\n"
        "ctl = dea.make_controllers(case)[0]\n"
        "u = ctl.make_step(ControlInput(x=1e-4, v=0.0, viscoelastic=0.0, x_r=2e-4))\n"
        "assert np.isfinite(u) and 0 <= u <= 5.0, u\n"
    )
    assert "numba" in _loaded_after(code)
