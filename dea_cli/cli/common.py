"""Shared pieces of the `dea` command line: the Typer app, option types (their choices read from the
registries), error reporting, config loading and saving figures."""

from __future__ import annotations

import contextlib
import functools
import math
import shlex
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, TypeVar

import typer
from rich.markup import escape

from ..errors import DataError, DeaError, Terminated
from ..names import CASES, DEFAULT_CASE, FORMATS, PROFILES
from .console import console, err_console

if TYPE_CHECKING:
    from ..config.case import CaseConfig

F = TypeVar("F", bound=Callable[..., Any])


def number(lo: float | None = None, hi: float | None = None) -> Callable[[float | None], float | None]:
    """The callback of a float option: a finite number (NaN and infinity refused as such), within [lo, hi]."""

    def check(value: float | None) -> float | None:
        if value is None:
            return value
        if not math.isfinite(value):
            raise typer.BadParameter(f"must be a finite number, not {value}")
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            if lo is not None and hi is not None:
                span = f"between {lo:g} and {hi:g}"
            else:
                span = f"at least {lo:g}" if lo is not None else f"at most {hi:g}"
            raise typer.BadParameter(f"must be {span}, not {value:g}")
        return value

    return check


ConfigArg = Annotated[
    Path | None,
    typer.Argument(help=f"case config YAML (or --case; neither: the packaged {DEFAULT_CASE} DEA)", show_default=False),
]


def completes(names: Callable[[], Sequence[str]]) -> Callable[[str], list[str]]:
    """The shell completion of an option: the names it takes that start with what was typed (read when asked)."""
    return lambda incomplete: [n for n in names() if n.startswith(incomplete)]


def _backend_names() -> list[str]:
    from ..backends import available_backends

    return sorted(available_backends())


CaseOpt = Annotated[
    str | None,
    typer.Option("--case", help=f"packaged case: {', '.join(CASES)}", autocompletion=completes(lambda: CASES)),
]
SetOpt = Annotated[list[str] | None, typer.Option("--set", help="override a config field: KEY.PATH=VALUE")]
ProfileOpt = Annotated[
    str | None,
    typer.Option(
        "--profile",
        help=f"simulated plant profile: {', '.join(PROFILES)} (twin: the model)",
        autocompletion=completes(lambda: PROFILES),
    ),
]
BackendOpt = Annotated[
    str,
    typer.Option("--backend", help="rig backend (`dea backends` lists them)", autocompletion=completes(_backend_names)),
]
SeedOpt = Annotated[int | None, typer.Option("--seed", help="seed of the simulated sensor noise")]
RealtimeOpt = Annotated[
    bool, typer.Option("--realtime", help="pace every sample on the clock (rig.realtime), record its timing")
]
OutOpt = Annotated[Path, typer.Option("--out", help="directory for the run file and figures (or a .h5 path)")]
AxisOpt = Annotated[list[str] | None, typer.Option("--axis", help="excite only this axis (repeatable)")]
PlotOpt = Annotated[bool, typer.Option("--plot/--no-plot", help="write the figures beside the run file")]
FormatOpt = Annotated[
    str,
    typer.Option(
        "--format", help=f"figure file format: {', '.join(FORMATS)}", autocompletion=completes(lambda: FORMATS)
    ),
]
DpiOpt = Annotated[
    float, typer.Option("--dpi", callback=number(20, 1200), help="figure resolution (raster formats), 20-1200")
]
AllowPullInOpt = Annotated[
    bool,
    typer.Option(
        "--allow-pull-in",
        help="run even when the model's pull-in (electromechanical instability) voltage is within "
        "axes[].pull_in_margin of what the run can command (refused otherwise)",
    ),
]
ModelOpt = Annotated[
    Path | None, typer.Option("--model", help="build the controller on an identified model (identify run .h5 or YAML)")
]


@contextlib.contextmanager
def termination_as_interrupt() -> Iterator[list[int]]:
    """While a command runs, SIGTERM and SIGHUP raise ``Terminated`` (a KeyboardInterrupt), so they take
    the one shutdown path of Ctrl-C: voltage to 0 through the safety layer, the run file closed as aborted
    with the reason, then the exit code. Yields the list of signals received.

    An interrupt that lands inside a finalizer (a weakref callback of h5py, say) is printed and dropped by
    Python ("Exception ignored in ..."); ``_redeliver_lost`` raises it again a moment later, in ordinary
    code, so no signal is lost."""
    received: list[int] = []

    def handler(signum: int, _frame: object) -> None:
        if not received:  # the first one stops the run; a second one while it closes is not lost
            received.append(signum)
            raise Terminated(signum)
        received.append(signum)

    if threading.current_thread() is not threading.main_thread():
        yield received
        return
    previous = {s: signal.signal(s, handler) for s in (signal.SIGTERM, signal.SIGHUP)}
    try:
        with _redeliver_lost():
            yield received
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


@contextlib.contextmanager
def _redeliver_lost() -> Iterator[None]:
    """Catch a KeyboardInterrupt (Ctrl-C, or Terminated) that Python swallowed in a finalizer and raise it
    again 1 ms later from the main thread's ordinary code (SIGALRM)."""
    lost: list[BaseException] = []
    hook = sys.unraisablehook

    def on_unraisable(u: Any) -> None:
        if u.exc_type is not None and issubclass(u.exc_type, KeyboardInterrupt):
            lost.append(u.exc_value if u.exc_value is not None else u.exc_type())
            signal.setitimer(signal.ITIMER_REAL, 0.001)
            return
        hook(u)

    def on_alarm(_signum: int, _frame: object) -> None:
        if lost:
            raise lost.pop()

    alarm = signal.signal(signal.SIGALRM, on_alarm)
    sys.unraisablehook = on_unraisable
    try:
        yield
    finally:
        sys.unraisablehook = hook
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, alarm)


def reports_errors(fn: F) -> F:
    """Turn a DeaError into one message on stderr and exit code 2; Ctrl-C into exit code 130, SIGTERM into 143
    and SIGHUP into 129 (128 + the signal), each after the run was stopped safely."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with termination_as_interrupt() as received:
            try:
                out = fn(*args, **kwargs)
            except DeaError as e:
                err_console.print(f"[red]error:[/red] {escape(str(e))}", highlight=False, soft_wrap=True)
                raise typer.Exit(e.exit_code) from None
            except KeyboardInterrupt as e:
                err_console.print(f"[yellow]{escape(str(e)) or 'interrupted'}[/yellow]")
                raise typer.Exit(128 + received[0] if received else 130) from None
            except typer.Exit as e:  # a command that ended on an interruption it caught (identify keeps its best)
                raise typer.Exit(128 + received[0] if received and e.exit_code == 130 else e.exit_code) from None
        if received:  # caught inside (a search keeps its best result): still report the signal
            raise typer.Exit(128 + received[0])
        return out

    return wrapper  # type: ignore[return-value]


def choice(option: str, value: str, allowed: tuple[str, ...] | list[str]) -> str:
    """``value`` if it is one of ``allowed``, else a clear error naming the option and the choices."""
    if value not in allowed:
        raise DeaError(f"{option} {value!r}: choose one of {', '.join(allowed)}")
    return value


def expand_paths(paths: list[Path], pattern: str, what: str, skip: tuple[str, ...] = ()) -> list[Path]:
    """Files given, with each directory replaced by the files in it matching ``pattern`` (sorted); a directory
    with none is a clear error."""
    out: list[Path] = []
    for p in paths:
        if not p.is_dir():
            out.append(p)
            continue
        found = [f for f in sorted(p.glob(pattern)) if f.name not in skip]
        if not found:
            raise DataError(f"{p}: no {what} ({pattern}) in this directory")
        out += found
    return out


def _case(
    config: Path | None,
    case: str | None,
    sets: list[str] | None,
    profile: str | None,
    seed: int | None,
    extra: list[str] | None = None,
) -> CaseConfig:
    """The case of an experiment command: the config, or --case, or (neither given) the packaged DEFAULT_CASE,
    said on stderr; every command follows this one rule."""
    from ..config.case import load_case

    if config is None and case is None:
        case = DEFAULT_CASE
        err_console.print(f"no config given: the packaged {DEFAULT_CASE} DEA (--case {DEFAULT_CASE})", highlight=False)
    overrides = list(sets or [])
    if profile is not None:
        overrides.append(f"plant.profile={choice('--profile', profile, PROFILES)}")
    if seed is not None:
        overrides.append(f"plant.seed={seed}")
    return load_case(config, case=case, overrides=overrides + list(extra or []))


def _model_case(case: CaseConfig, model: Path | None) -> CaseConfig:
    if model is None:
        return case
    from ..workflows.models import case_with_models

    return case_with_models(case, model)


def run_writer(out: Path, kind: str, case: CaseConfig, *, plot: bool, fmt: str, model_yaml: bool = False) -> Any:
    """The run file of a command, checked before any work: its directory writable, never over a file, and none
    of the files written beside it (figures, the identified model) there already. A default name (``--out``
    a directory) is taken exclusively: two commands started together get two files."""
    from ..io.runfile import new_run_path
    from ..io.runwriter import RunFileWriter

    path = new_run_path(out, kind, case.name)
    writer = RunFileWriter(path, unique=out.suffix != ".h5")
    stem = path.with_suffix("")
    beside = [*([stem.with_suffix(".model.yaml")] if model_yaml else [])]
    if plot:
        fmt = choice("--format", fmt, FORMATS)
        beside += [stem.with_name(f"{stem.name}.{fmt}"), *stem.parent.glob(f"{stem.name}_*.{fmt}")]
    for p in beside:
        if p.exists():
            raise DataError(f"{p}: exists already beside the run file; nothing is overwritten (choose another --out)")
    return writer


@contextlib.contextmanager
def cut_short_kept(writer: Any) -> Iterator[None]:
    """On an error or Ctrl-C during a run, say that what was recorded is kept (when this run created a file),
    then re-raise; a run stopped before it recorded anything (a backend that did not answer its arm) leaves no
    file."""
    try:
        yield
    except (DeaError, KeyboardInterrupt):
        if writer.created and not writer.recorded:
            writer.discard()
            err_console.print("run stopped before anything was recorded: no run file is kept", soft_wrap=True)
        elif writer.created:
            where = escape(str(writer.path))
            err_console.print(f"run cut short: what was recorded is kept in {where} (marked aborted)", soft_wrap=True)
        raise


def _command() -> str:
    """The command line, recorded in the run (with any password in a URL masked)."""
    from ..credentials import mask_credentials

    return mask_credentials("dea " + shlex.join(sys.argv[1:]))


def save_figures(
    figures: list[Any] | Callable[[], list[Any]], path: Path, fmt: str, dpi: float, overwrite: bool = False
) -> None:
    """Save a run's figures (or those a call draws) beside its file (``<stem>[_<label>].<fmt>``, over a file only
    with ``overwrite``) and say where; interrupted, say that the run file is kept and how to draw them."""
    from ..report.figures import save_figures as save

    try:
        drawn = figures() if callable(figures) else figures
        for f in save(drawn, path.with_suffix(""), fmt=choice("--format", fmt, FORMATS), dpi=dpi, overwrite=overwrite):
            console.print(f"figure:   {f}")
    except KeyboardInterrupt:
        where = escape(str(path))
        err_console.print(
            f"interrupted while drawing the figures: the run file {where} is kept as it was (dea plot {where} "
            "draws them)",
            soft_wrap=True,
        )
        raise
    except OSError as e:
        raise DataError(str(e) if isinstance(e, FileExistsError) else f"cannot write a figure: {e}") from None


def write_new(path: Path, text: str) -> None:
    """Write ``text`` to a new file (never over one; the directory made when missing)."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "x") as fh:
            fh.write(text)
    except FileExistsError:
        raise DataError(f"{path}: exists already; nothing is overwritten") from None
    except OSError as e:
        raise DataError(f"{path}: cannot write ({e.strerror or e})") from None
