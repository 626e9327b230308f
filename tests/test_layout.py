"""The house rules, checked: a docstring on every module and exported name, numpydoc parameters on the public API,
and a clean top-level namespace."""

from __future__ import annotations

import importlib
import inspect
import pkgutil
from pathlib import Path

import pytest

import dea_cli

PACKAGE = Path(dea_cli.__file__).parent


def _modules() -> list[str]:
    names = ["dea_cli"]
    for m in pkgutil.walk_packages([str(PACKAGE)], "dea_cli."):
        if not m.name.startswith(("dea_cli.cli", "dea_cli.interop")) and not m.name.endswith("__main__"):
            names.append(m.name)
    return names


@pytest.mark.parametrize("module", _modules())
def test_every_exported_name_has_a_docstring(module: str) -> None:
    mod = importlib.import_module(module)
    assert (mod.__doc__ or "").strip(), f"{module} has no module docstring"
    for name in getattr(mod, "__all__", []):
        obj = getattr(mod, name)
        if inspect.isclass(obj) or inspect.isfunction(obj):
            assert (obj.__doc__ or "").strip(), f"{module}.{name} has no docstring"


def _api_functions() -> list[str]:
    return [n for n in dea_cli.__all__ if n != "__version__" and inspect.isfunction(getattr(dea_cli, n))]


@pytest.mark.parametrize("name", _api_functions())
def test_the_api_documents_every_parameter(name: str) -> None:
    """numpydoc: a Parameters section naming each parameter, and what the function returns."""
    fn = getattr(dea_cli, name)
    doc = inspect.getdoc(fn) or ""
    first = doc.splitlines()[0] if doc else ""
    assert first and first[0].isupper(), f"dea.{name}: the first line should say what it does"
    params = [p for p in inspect.signature(fn).parameters if p not in ("self", "args")]
    if params:
        assert "Parameters\n----------" in doc, f"dea.{name}: no numpydoc Parameters section"
        section = doc.split("Parameters\n----------", 1)[1].split("\n\n", 1)[0] + doc
        documented = {ln.split(":")[0].strip() for ln in section.splitlines() if " : " in ln or ln.endswith(":")}
        documented |= {
            p.strip(" *") for ln in section.splitlines() if " : " in ln for p in ln.split(" : ")[0].split(",")
        }
        missing = [p for p in params if p not in documented]
        assert not missing, f"dea.{name}: parameters not documented: {missing}"
    if inspect.signature(fn).return_annotation not in ("None", None):
        assert "Returns\n-------" in doc, f"dea.{name}: no Returns section"


def test_importing_the_package_and_its_figures_keeps_the_users_matplotlib_backend() -> None:
    import subprocess
    import sys

    code = (
        "import matplotlib; matplotlib.use('svg'); import dea_cli as dea; dea.load_case; "
        "import dea_cli.report.figures, dea_cli.cli; print(matplotlib.get_backend())"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "svg", out.stdout + out.stderr


def test_the_api_is_loaded_on_first_use_and_lists_its_names() -> None:
    assert set(dea_cli.__all__) == {"__version__", *dea_cli._API}
    for name in dea_cli.__all__:
        assert getattr(dea_cli, name) is not None, name
    assert set(dea_cli.__all__) <= set(dir(dea_cli))
    assert not {"Any", "TYPE_CHECKING", "import_module", "_API"} & set(dir(dea_cli))  # only what a user calls
