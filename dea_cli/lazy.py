"""Imports on first use: a package's public names (PEP 562), and a module imported when its first attribute is
read. They keep the light parts of a package (a config's parameters, the names a user picks from) from loading
the heavy ones (numba, scipy, optuna). (Not ``importlib.util.LazyLoader``: a load it starts and a Ctrl-C cuts
short stays in ``sys.modules`` half run, and every later import of it fails.)"""

from __future__ import annotations

import importlib
import importlib.util
import pkgutil
import sys
from collections.abc import Callable, Mapping
from types import ModuleType
from typing import Any

__all__ = ["lazy_exports", "lazy_module"]


class _Deferred(ModuleType):
    """Stands for a module until one of its attributes is read: then imports it (an ordinary import, so an import
    cut short, by a Ctrl-C say, leaves nothing half-run behind) and takes on its namespace."""

    def __init__(self, name: str) -> None:
        super().__init__(name)

    def __getattr__(self, attr: str) -> Any:
        module = importlib.import_module(self.__name__)
        self.__dict__.update(vars(module))  # later reads are plain lookups
        return getattr(module, attr)


def lazy_module(name: str) -> ModuleType:
    """Module ``name``, imported when one of its attributes is first read (at once if it is loaded already)."""
    return sys.modules.get(name) or _Deferred(name)


def lazy_exports(
    package: str, exports: Mapping[str, str], namespace: dict[str, Any]
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """A package's ``__getattr__`` and ``__dir__`` (PEP 562) for ``exports`` (public name -> the submodule of
    ``package`` that defines it, relative): a name is imported from its submodule when first read, then kept in
    ``namespace`` (the package's globals); a submodule's name imports the submodule. ``dir()`` lists the public
    names (``__all__``, else the exports) and the submodules imported so far, not the package's own machinery.

    An export may not share its name with a submodule: importing that submodule would bind the name to the module
    in the package (the import system does), and the export would then depend on what was imported before."""
    clash = sorted(set(exports) & {m.name for m in pkgutil.iter_modules(namespace.get("__path__", []))})
    if clash:
        raise ImportError(f"{package}: {', '.join(clash)} is both a public name and a submodule")

    def __getattr__(name: str) -> Any:
        if name not in exports:
            if not name.startswith("_") and importlib.util.find_spec(f"{package}.{name}") is not None:
                return importlib.import_module(f"{package}.{name}")  # a submodule, as after an eager import
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f"{package}.{exports[name]}"), name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        modules = (n for n, v in namespace.items() if isinstance(v, ModuleType) and not n.startswith("_"))
        return sorted({*namespace.get("__all__", exports), *modules})

    return __getattr__, __dir__
