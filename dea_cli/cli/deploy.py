"""`dea export-controller`, `dea rig-serve`: from the simulator to a real-time target."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from ..errors import DataError
from ..names import EXPORTABLE
from .app import app
from .common import CaseOpt, _case, number, reports_errors, write_new
from .console import console

if TYPE_CHECKING:
    from ..config.case import CaseConfig

__all__ = ["export_controller", "rig_serve"]


def _source_case(source: Path | None, case: str | None, sets: list[str]) -> CaseConfig:
    """The case a config or a run file describes (an identify run: with the models it identified), or a packaged
    case (the one rule of the experiment commands: neither given, the packaged default)."""
    from ..config.case import CaseConfig

    if source is None or source.suffix != ".h5":
        return _case(source, case, sets, None, None)
    if case is not None:
        raise DataError(f"{source}: a run file describes its own case; leave out --case {case}")
    import yaml

    from ..config.case import apply_overrides
    from ..io.runfile import read_run
    from ..workflows.forces import run_case
    from ..workflows.models import case_with_models

    run = read_run(source, with_data=False)
    described = run_case(run)
    if sets:
        data = apply_overrides(described.model_dump(mode="json"), sets)
        described = CaseConfig.from_yaml(yaml.safe_dump(data), f"{source} with --set")
    return case_with_models(described, source) if run.attrs.get("kind") == "identify" else described


@app.command(
    "export-controller",
    epilog="Example: dea export-controller configs/conical.yaml --out ctl/   |   "
    "dea export-controller runs/identify-conical-….h5 --controller eerlsmc_adaptive --out ctl/",
)
@reports_errors
def export_controller(
    source: Annotated[
        Path | None,
        typer.Argument(help="a config (.yaml) or a run file (.h5; an identify run: its models); or use --case"),
    ] = None,
    case: CaseOpt = None,
    out: Annotated[Path, typer.Option("--out", help="directory for dea_controller.c / .h and the guide")] = Path("ctl"),
    controller: Annotated[str, typer.Option("--controller", help=f"one of {', '.join(EXPORTABLE)}")] = "eerlsmc",
    set_: Annotated[list[str] | None, typer.Option("--set", help="KEY=VALUE config override (repeatable)")] = None,
) -> None:
    """The controller and observer of every axis as dependency-free C99 (init / reset / step, no allocation), with
    the model and the gains as constants, and a guide for a Simulink S-function and a microcontroller loop."""
    from ..errors import DeaError
    from ..interop.c_export import controller_sources

    if out.exists() and not out.is_dir():
        raise DataError(f"--out {out}: is a file; give a directory for dea_controller.c / .h (made if missing)")
    c = _source_case(source, case, list(set_ or []))
    try:
        files = controller_sources(c, controller)
    except ValueError as e:
        raise DeaError(f"--controller {controller}: {e}") from None
    existing = [out / name for name in files if (out / name).exists()]
    if existing:
        raise DataError(f"{existing[0]}: exists already; nothing is overwritten (choose another --out)")
    for name, text in files.items():
        write_new(out / name, text)
        console.print(str(out / name))


@app.command(
    "rig-serve",
    epilog="Example: dea rig-serve configs/conical.yaml --port 47800   |   then, elsewhere: "
    "dea track configs/conical.yaml --traj sine --backend udp",
)
@reports_errors
def rig_serve(
    config: Annotated[Path | None, typer.Argument(help="the case config whose simulated rig is served")] = None,
    case: Annotated[str | None, typer.Option("--case", help="a packaged case instead of a config")] = None,
    host: Annotated[str, typer.Option("--host", help="address to listen on")] = "127.0.0.1",
    port: Annotated[int, typer.Option("--port", min=0, max=65535, help="UDP port (0: any free one)")] = 47800,
    watchdog: Annotated[
        int, typer.Option("--watchdog-samples", min=1, help="0 kV after this many samples without a valid command")
    ] = 20,
    loss: Annotated[
        float, typer.Option("--loss", callback=number(0.0, 0.99), help="injected packet loss, 0-0.99")
    ] = 0.0,
    delay_ms: Annotated[
        float, typer.Option("--delay-ms", callback=number(0.0, 1e4), help="injected delay of readings, 0-10000 ms")
    ] = 0.0,
    jitter_ms: Annotated[
        float, typer.Option("--jitter-ms", callback=number(0.0, 1e4), help="injected jitter (uniform), 0-10000 ms")
    ] = 0.0,
    seconds: Annotated[
        float | None, typer.Option("--seconds", callback=number(0.0), help="stop after this long, s")
    ] = None,
    seed: Annotated[int | None, typer.Option("--seed", help="seed of the sensor noise and the injections")] = None,
) -> None:
    """Serve the simulated rig of a case over UDP in real time (dea-udp v1, dea_cli/rig/UDP_PROTOCOL.md): the reference
    real-time I/O target of the `udp` backend, with its watchdog and optional injected loss, delay and jitter."""
    import json

    from ..backends.udp_target import RigServer
    from ..config.case import load_case

    c = load_case(config, case=case)
    server = RigServer(
        c, host, port, watchdog_samples=watchdog, loss=loss, delay_s=delay_ms / 1e3, jitter_s=jitter_ms / 1e3, seed=seed
    )
    where = f"udp://{host}:{server.port}"
    console.print(f"serving {c.name} on {where} at Ts = {c.rig.Ts:g} s (Ctrl-C stops)", soft_wrap=True)
    try:
        counters = server.serve(seconds)
    finally:
        server.close()
    console.print(json.dumps(counters), markup=False, highlight=False, soft_wrap=True)
