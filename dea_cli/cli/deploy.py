"""`dea export-controller`: from the simulator to a real-time target."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..config.case import CaseConfig, load_case
from ..errors import DataError
from ..interop.c_export import EXPORTABLE
from .common import app, reports_errors, write_new
from .console import console

__all__ = ["export_controller"]


def _source_case(source: Path, sets: list[str]) -> CaseConfig:
    """The case a config or a run file describes (an identify run: with the models it identified)."""
    if source.suffix != ".h5":
        return load_case(source, overrides=sets)
    import yaml

    from ..config.case import apply_overrides
    from ..io.runfile import read_run
    from ..workflows.identify import case_with_models

    run = read_run(source, with_data=False)
    text = run.attrs.get("config_yaml")
    if not text:
        raise DataError(f"{source}: the run holds no config (config_yaml)")
    case = CaseConfig.from_yaml(str(text), str(source))
    if sets:
        data = apply_overrides(case.model_dump(mode="json"), sets)
        case = CaseConfig.from_yaml(yaml.safe_dump(data), f"{source} with --set")
    return case_with_models(case, source) if run.attrs.get("kind") == "identify" else case


@app.command(
    "export-controller",
    epilog="Example: dea export-controller configs/conical.yaml --out ctl/   |   "
    "dea export-controller runs/identify-conical-….h5 --controller eerlsmc_adaptive --out ctl/",
)
@reports_errors
def export_controller(
    source: Annotated[Path, typer.Argument(help="a config (.yaml) or a run file (.h5; an identify run: its models)")],
    out: Annotated[Path, typer.Option("--out", help="directory for dea_controller.c / .h and the guide")],
    controller: Annotated[str, typer.Option("--controller", help=f"one of {', '.join(EXPORTABLE)}")] = "eerlsmc",
    set_: Annotated[list[str] | None, typer.Option("--set", help="KEY=VALUE config override (repeatable)")] = None,
) -> None:
    """The controller and observer of every axis as dependency-free C99 (init / reset / step, no allocation), with
    the model and the gains as constants, and a guide for a Simulink S-function and a microcontroller loop."""
    from ..errors import DeaError
    from ..interop.c_export import controller_sources

    case = _source_case(source, list(set_ or []))
    try:
        files = controller_sources(case, controller)
    except ValueError as e:
        raise DeaError(f"--controller {controller}: {e}") from None
    existing = [out / name for name in files if (out / name).exists()]
    if existing:
        raise DataError(f"{existing[0]}: exists already; nothing is overwritten (choose another --out)")
    for name, text in files.items():
        write_new(out / name, text)
        console.print(str(out / name))
