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


def test_a_public_name_is_the_same_object_whatever_was_imported_first() -> None:
    """Every package's public names, read after all of its submodules were imported (as a user's script may do
    first), are the objects their defining modules hold: none is shadowed by a submodule of the same name."""
    code = (
        "import importlib, pkgutil\n"
        "import dea_cli\n"
        "for pkg in ('dea_cli', 'dea_cli.model', 'dea_cli.control', 'dea_cli.identify'):\n"
        "    p = importlib.import_module(pkg)\n"
        "    for m in pkgutil.iter_modules(p.__path__):\n"
        "        importlib.import_module(f'{pkg}.{m.name}')\n"
        "    for name in p.__all__:\n"
        "        obj = getattr(p, name)\n"
        "        assert not (type(obj).__name__ == 'module' and obj.__name__ == f'{pkg}.{name}'), (pkg, name)\n"
        "from dea_cli.model import simulate\n"
        "assert callable(simulate), simulate\n"
    )
    _loaded_after(code)


def test_a_public_name_that_is_also_a_submodule_is_refused() -> None:
    import pytest

    import dea_cli.model
    from dea_cli.lazy import lazy_exports

    namespace = {"__path__": list(dea_cli.model.__path__)}
    with pytest.raises(ImportError, match="integration is both a public name and a submodule"):
        lazy_exports("dea_cli.model", {"integration": "response"}, namespace)
