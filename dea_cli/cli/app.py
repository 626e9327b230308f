"""The `dea` app (Typer): its commands' help, with values shown as TEXT / PATH / N / NUMBER, and the names the
registries hold read only when a help is shown (the registries import numba and optuna; `dea --help` and a
mistyped option answer without them)."""

from __future__ import annotations

import inspect
from typing import Annotated, Any

import typer
from typer.core import TyperArgument, TyperCommand, TyperGroup

from .. import __version__

__all__ = ["DeaCommand", "DeaGroup", "DeaTyper", "app", "registered_names"]


def registered_names(which: str) -> list[str]:
    """The names a registry holds (``controllers``, ``samplers``, ``trajectories``: one-axis ones,
    ``trajectories_2dof``), read when asked: the registries import numba and optuna."""
    if which == "controllers":
        from ..workflows.controllers import controller_choices

        return list(controller_choices())
    if which == "samplers":
        from ..names import SAMPLER_NAMES

        return list(SAMPLER_NAMES)
    from ..signals.trajectories import TRAJECTORIES

    axes = 2 if which == "trajectories_2dof" else 1
    return [s.name for s in TRAJECTORIES if s.axes == axes]


def _registered(which: str) -> str:
    return ", ".join(registered_names(which))


REGISTERED = ("controllers", "samplers", "trajectories", "trajectories_2dof")
"""The ``{name}`` fields an option's help may hold, filled in with a registry's names when help is shown."""


METAVARS = {"str": "TEXT", "path": "PATH", "int": "N", "int range": "N", "float": "NUMBER", "float range": "NUMBER"}
"""What a value is shown as in help, by the type Typer names (a flag shows none)."""


def _metavar(param: Any, ctx: Any) -> str | None:
    if getattr(param, "is_flag", False):
        return ""
    shown = (param.display_type(ctx) or "").strip("<>").lower()
    many = shown.startswith("list[")
    name = METAVARS.get(shown.removeprefix("list[").removesuffix("]"))
    if name is None:
        return None
    return f"{name}..." if many else name


def _tidy(params: list[Any], ctx: Any) -> None:
    """Fill in the registered names of each option's help and its shown value, before its help is drawn."""
    for p in params:
        if p is None:
            continue
        text = getattr(p, "help", None)
        if text and any(f"{{{r}}}" in text for r in REGISTERED):
            p.help = text.format_map({r: _registered(r) for r in REGISTERED if f"{{{r}}}" in text})
        if isinstance(p, TyperArgument):  # its metavar would rename it: only the shown type changes
            shown = _metavar(p, ctx)
            if shown:
                setattr(p, "display_type_rich", lambda ctx, shown=shown: shown)  # noqa: B010  (this instance's)
        elif p.metavar is None:
            p.metavar = _metavar(p, ctx)


class _TidyHelp:
    """Help drawn after ``_tidy``: the params' registered names filled in, their values shown plainly."""

    def format_help(self, ctx: Any, formatter: Any) -> None:
        _tidy([*self.params, self.get_help_option(ctx)], ctx)  # type: ignore[attr-defined]
        super().format_help(ctx, formatter)  # type: ignore[misc]


OPTIONAL_VALUES = {"--live": "0"}
"""Options whose value may be left out (``--live`` alone, ``--live 8050``): given without a number, the value here."""


def with_optional_values(args: list[str]) -> list[str]:
    """``args`` with each option of ``OPTIONAL_VALUES`` not followed by a number given its default value (Typer's
    parser has no options with an optional value); a config path after ``--live`` stays the config."""
    out: list[str] = []
    i = 0
    while i < len(args):
        a = args[i]
        if a == "--":
            return out + args[i:]
        nxt = args[i + 1] if i + 1 < len(args) else ""
        out.append(f"{a}={OPTIONAL_VALUES[a]}" if a in OPTIONAL_VALUES and not nxt.isdigit() else a)
        i += 1
    return out


class DeaCommand(_TidyHelp, TyperCommand):
    """A `dea` command, its help tidied, its options with optional values completed (``--live``)."""

    def parse_args(self, ctx: Any, args: list[str]) -> list[str]:
        return super().parse_args(ctx, with_optional_values(list(args)))


LAB_ORDER = (
    *("sweep", "sinusoid", "identify", "control", "track", "analyze-slope", "reproduce"),
    *("show", "view", "plot", "export", "forces", "export-controller", "rig-serve", "schema", "backends", "version"),
)
"""The commands as `dea --help` lists them: in a lab's order, then the run files, the real rig, the facts."""


class DeaGroup(_TidyHelp, TyperGroup):
    """The `dea` group: its commands in ``LAB_ORDER`` (any other after them), its help tidied."""

    def list_commands(self, ctx: Any) -> list[str]:
        names = super().list_commands(ctx)
        rank = {n: i for i, n in enumerate(LAB_ORDER)}
        return sorted(names, key=lambda n: rank.get(n, len(rank)))


class DeaTyper(typer.Typer):
    """The `dea` app: every command a ``DeaCommand``."""

    def command(self, *args: Any, **kwargs: Any) -> Any:
        kwargs.setdefault("cls", DeaCommand)
        if "short_help" in kwargs:
            return super().command(*args, **kwargs)

        def register(f: Any) -> Any:  # the short help: the docstring's first paragraph whole (click cuts at "eq.")
            first = (inspect.getdoc(f) or "").split("\n\n")[0]
            return super(DeaTyper, self).command(*args, short_help=" ".join(first.split()), **kwargs)(f)

        return register


app = DeaTyper(
    cls=DeaGroup,
    add_completion=True,
    rich_markup_mode="markdown",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="Model, identify and control dielectric elastomer actuators on a simulated or real rig.",
    epilog="Start with: dea reproduce --quick (the whole framework on the simulated rig); dea COMMAND --help.",
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"dea {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="print the version and exit")
    ] = False,
) -> None:
    """Model, identify and control dielectric elastomer actuators on a simulated or real rig."""
