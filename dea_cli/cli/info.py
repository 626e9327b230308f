"""`dea schema`, `dea backends`, `dea version`: facts about the installation."""

from __future__ import annotations

import typer

from .. import __version__
from .app import app


@app.command(epilog="Example: dea schema > dea-config.schema.json")
def schema() -> None:
    """Print the JSON Schema of a case config (for editor validation and completion)."""
    from ..config.case import case_schema

    typer.echo(case_schema())


@app.command(epilog="Example: dea backends")
def backends() -> None:
    """List the rig backends (built in and registered under the entry-point group dea_cli.backends)."""
    from ..backends import available_backends

    for name, target in sorted(available_backends().items()):
        typer.echo(f"{name}\t{target}")


@app.command(epilog="Example: dea version   (also: dea --version)")
def version() -> None:
    """Print the version."""
    typer.echo(__version__)
