"""The `dea` command line (Typer): one module per command group, each a thin layer over ``dea_cli``'s API."""

from __future__ import annotations

from . import batch, characterize, deploy, info, lab, live, runs, slope  # noqa: F401  (each module registers its commands)
from .app import app

__all__ = ["app"]
