"""The command line answers before it imports the numerics: `dea --help` and a mistyped option load neither
numba, optuna, scipy nor h5py (each in a fresh process, as a user's shell starts it); a command's help still
lists what the registries hold."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

HEAVY = ("numba", "optuna", "scipy", "h5py", "matplotlib")
PROBE = (
    "import atexit, sys; sys.argv = ['dea', *sys.argv[1:]]\n"
    "atexit.register(lambda: print('LOADED', *sorted(m for m in sys.modules if m.split('.')[0] in "
    f"{HEAVY!r}"
    "), file=sys.stderr))\n"
    "from dea_cli.entry import main\n"
    "main()\n"
)
"""The console script's entry, telling the modules loaded from an exit handler (the entry runs them, then leaves
without the interpreter's teardown)."""


def _answer(*args: str) -> tuple[int, list[str], str]:
    """Exit code, heavy modules loaded and stdout of the command line given ``args``."""
    env = {**os.environ, "COLUMNS": "240"}  # help on one line per option
    p = subprocess.run([sys.executable, "-c", PROBE, *args], capture_output=True, text=True, timeout=120, env=env)
    line = next(ln for ln in p.stderr.splitlines() if ln.startswith("LOADED"))
    return p.returncode, line.split()[1:], p.stdout


@pytest.mark.parametrize("args", [("--help",), ("control", "--bogus"), ("identify", "--trials", "many"), ()])
def test_help_and_bad_options_load_none_of_the_numerics(args: tuple[str, ...]) -> None:
    code, heavy, _ = _answer(*args)
    assert code in (0, 2)
    assert heavy == []


def test_a_commands_help_lists_the_registered_names() -> None:
    code, _, out = _answer("track", "--help")
    assert code == 0
    for name in ("triangle", "butterfly", "eerlsmc_adaptive"):
        assert name in out
    assert "{controllers}" not in out and "{trajectories}" not in out


def _listed(help_text: str) -> list[str]:
    """The first word of each line of a help's boxes (commands, options), box characters or not."""
    words = [re.sub(r"^[^\w-]+", "", line).split(" ", 1)[0] for line in help_text.splitlines()]
    return [w for w in words if w]


@pytest.mark.slow
def test_help_lists_the_commands_in_a_labs_order_and_shows_values_plainly() -> None:
    _, _, top = _answer("--help")
    listed = _listed(top)
    lab = ("sweep", "sinusoid", "identify", "control", "track", "reproduce", "show", "rig-serve")
    assert all(name in listed for name in lab)
    assert [listed.index(name) for name in lab] == sorted(listed.index(name) for name in lab)
    _, _, control = _answer("control", "--help")
    assert "<bool>" not in control and "<str>" not in control and "<list[" not in control
    assert "NUMBER..." in control  # --freq, repeatable


@pytest.mark.parametrize(
    ("words", "expected"),
    [("dea sinusoid --case co", ["conical"]), ("dea sweep --profile ", ["twin", "lab", "paper"])],
)
def test_the_shell_completes_the_declared_choices(words: str, expected: list[str]) -> None:
    env = {**os.environ, "_DEA_COMPLETE": "complete_bash", "COMP_WORDS": words, "COMP_CWORD": str(len(words.split()))}
    if not words.endswith(" "):
        env["COMP_CWORD"] = str(len(words.split()) - 1)
    dea = Path(sys.executable).with_name("dea")  # the console script: completion is keyed to its name
    p = subprocess.run([str(dea)], capture_output=True, text=True, timeout=60, env=env)
    assert p.stdout.split() == expected


def _leave(body: str) -> subprocess.CompletedProcess[str]:
    code = f"import threading, time\nfrom dea_cli.entry import leave\n{body}\n"
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)


def test_the_fast_exit_keeps_what_was_printed_its_code_and_a_running_thread() -> None:
    p = _leave("print('unflushed', end='')\nleave(3)")
    assert (p.returncode, p.stdout) == (3, "unflushed")
    p = _leave("leave('a message')")
    assert (p.returncode, p.stderr) == (1, "a message\n")
    p = _leave("threading.Thread(target=lambda: (time.sleep(0.3), print('thread done'))).start()\nleave(None)")
    assert (p.returncode, p.stdout) == (0, "thread done\n")


def _typer_exit(code: int, cause: BaseException | None) -> None:
    """What Typer raises at the end of ``app()``: ``sys.exit`` while handling its ``Exit``, chained as Typer does."""
    import typer

    try:
        if cause is None:
            raise typer.Exit(code) from None
        raise typer.Exit(code) from cause
    except typer.Exit as e:
        sys.exit(e.exit_code)


@pytest.mark.parametrize(
    ("cause", "said"), [(KeyboardInterrupt(), "interrupted\n"), (None, "")], ids=["while-parsing", "by-a-command"]
)
def test_a_ctrl_c_while_typer_parses_is_reported_once(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], cause: BaseException | None, said: str
) -> None:
    """Typer turns a Ctrl-C during its parsing into a silent exit 130: the entry point says 'interrupted'; a command
    that reported its own stop (its exit chained ``from None``) is not reported twice."""
    import dea_cli.cli
    from dea_cli import entry

    codes: list[object] = []
    monkeypatch.setattr(dea_cli.cli, "app", lambda: _typer_exit(130, cause))
    monkeypatch.setattr(entry, "leave", codes.append)
    entry.main()
    assert codes == [130] and capsys.readouterr().err == said
