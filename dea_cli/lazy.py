"""Imports on first use: a package's public names (PEP 562), and a module whose execution waits for its first
attribute (the standard library's ``importlib.util.LazyLoader``). They keep the light parts of a package (a
config's parameters, the names a user picks from) from loading the heavy ones (numba, scipy, optuna)."""

from __future__ import annotations

import importlib
import importlib.util
import sys
from collections.abc import Callable, Mapping
from types import ModuleType
from typing import Any

__all__ = ["lazy_exports", "lazy_module"]


def lazy_module(name: str) -> ModuleType:
    """Module ``name``, executed when one of its attributes is first read (at once if it is loaded already)."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.find_spec(name)
    if spec is None or spec.loader is None:
        raise ModuleNotFoundError(f"No module named {name!r}", name=name)
    loader = importlib.util.LazyLoader(spec.loader)
    spec.loader = loader
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    loader.exec_module(module)
    return module


def lazy_exports(
    package: str, exports: Mapping[str, str], namespace: dict[str, Any]
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """A package's ``__getattr__`` and ``__dir__`` (PEP 562) for ``exports`` (public name -> the submodule of
    ``package`` that defines it, relative): a name is imported from its submodule when first read, then kept in
    ``namespace`` (the package's globals); a submodule's name imports the submodule."""

    def __getattr__(name: str) -> Any:
        if name not in exports:
            if not name.startswith("_") and importlib.util.find_spec(f"{package}.{name}") is not None:
                return importlib.import_module(f"{package}.{name}")  # a submodule, as after an eager import
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f"{package}.{exports[name]}"), name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted({*(n for n in namespace if not n.startswith("_")), *exports} - {"TYPE_CHECKING", "annotations"})

    return __getattr__, __dir__
