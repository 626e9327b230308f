"""Error paths of the `dea` command line: exit code 2, one message naming the culprit, nothing written.

Messages go through rich, which wraps long lines at the console width (80 columns when not a terminal),
so message contents are compared with all whitespace removed.
"""

from __future__ import annotations

import json
import re
import sys
import textwrap
from collections.abc import Iterator
from importlib import resources
from importlib.metadata import EntryPoint
from pathlib import Path
from typing import Any

import h5py
import pytest
import yaml
from cli_output import flat, stderr_of
from fastcases import SINUSOID_05S, set_options
from typer.testing import CliRunner, Result

import dea_cli.backends
from dea_cli.cli import app

TINY = [*set_options(SINUSOID_05S), "--freq", "2", "--no-plot"]


@pytest.fixture
def runner() -> CliRunner:
    return CliRunner()


def assert_error(result: Result, *fragments: str) -> str:
    """Exit code 2, one `error:` message (no traceback) on stderr that contains each fragment."""
    err = stderr_of(result)
    assert result.exit_code == 2, (result.exit_code, result.output, result.exception)
    assert isinstance(result.exception, SystemExit), repr(result.exception)
    assert "Traceback" not in result.output
    assert len(re.findall(r"^error: ", result.output, re.MULTILINE)) == 1, result.output
    assert re.search(r"^error: ", err, re.MULTILINE), err
    assert "error: " not in getattr(result, "stdout", ""), result.stdout
    for fragment in fragments:
        assert flat(fragment) in flat(err), f"{fragment!r} not in {err!r}"
    return err


def bad_config(tmp_path: Path, case: str = "conical", **changes: Any) -> Path:
    """A packaged case with ``changes`` applied (keys: dotted paths with '__' for '.')."""
    data = yaml.safe_load((resources.files("dea_cli") / "configs" / f"{case}.yaml").read_text())
    for dotted, value in changes.items():
        *parents, leaf = dotted.split("__")
        node = data
        for key in parents:
            node = node[int(key)] if isinstance(node, list) else node[key]
        node[leaf] = value
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def nothing_written(out: Path) -> bool:
    return not out.exists() or not any(out.iterdir())


# ------------------------------------------------------------------------------------------- a good run


def test_tiny_run_writes_a_run_file(runner: CliRunner, tmp_path: Path) -> None:
    # the control for every "nothing written" check below: the same command with a good config writes
    out = tmp_path / "out"
    result = runner.invoke(app, ["sinusoid", "--case", "conical", *TINY, "--out", str(out)])
    assert result.exit_code == 0, (result.output, result.exception)
    files = list(out.glob("*.h5"))
    assert len(files) == 1, list(out.iterdir())
    shown = runner.invoke(app, ["show", str(files[0])])
    assert shown.exit_code == 0, shown.output
    assert "complete" in shown.output


# ------------------------------------------------------------------------------------- bad config files


@pytest.mark.parametrize("command", ["sinusoid", "sweep"])
def test_bad_config_file_exits_2_and_writes_nothing(runner: CliRunner, tmp_path: Path, command: str) -> None:
    path = bad_config(tmp_path, axes__0__model__m=0)
    out = tmp_path / "out"
    args = [command, str(path), "--out", str(out), "--no-plot"]
    err = assert_error(runner.invoke(app, args), str(path), "axes.0.model.m", "greater than 0")
    assert err.count("axes.0.model.m") == 1
    assert nothing_written(out)


def test_bad_config_with_existing_out_dir_leaves_it_empty(runner: CliRunner, tmp_path: Path) -> None:
    path = bad_config(tmp_path, experiments__sweep__f2=0.05)
    out = tmp_path / "out"
    out.mkdir()
    result = runner.invoke(app, ["sweep", str(path), "--out", str(out)])
    assert_error(result, str(path), "experiments.sweep.f2: must be above f1")
    assert nothing_written(out)


def test_cross_field_error_of_a_file(runner: CliRunner, tmp_path: Path) -> None:
    path = bad_config(tmp_path, experiments__sinusoid__B2=3.5)
    out = tmp_path / "out"
    result = runner.invoke(app, ["sinusoid", str(path), "--out", str(out)])
    assert_error(result, str(path), "experiments.sinusoid: B1 + B2 = 5.5 kV", "allowed: <= 5 kV")
    assert nothing_written(out)


def test_config_file_not_found(runner: CliRunner, tmp_path: Path) -> None:
    path = tmp_path / "nope.yaml"
    out = tmp_path / "out"
    assert_error(runner.invoke(app, ["sinusoid", str(path), "--out", str(out)]), f"{path}: no such file")
    assert nothing_written(out)


def test_config_not_yaml(runner: CliRunner, tmp_path: Path) -> None:
    path = tmp_path / "broken.yaml"
    path.write_text("axes: [unclosed\n")
    out = tmp_path / "out"
    assert_error(runner.invoke(app, ["sweep", str(path), "--out", str(out)]), f"{path}: not valid YAML")
    assert nothing_written(out)


def test_no_config_and_no_case_is_the_packaged_conical_dea_said_so(runner: CliRunner) -> None:
    for command in ("sweep", "sinusoid", "identify", "control", "track"):
        err = assert_error(runner.invoke(app, [command, "--set", "rig.Ts=-1"]), "--case conical", "rig.Ts")
        assert flat("no config given: the packaged conical DEA") in flat(err)


@pytest.mark.parametrize(
    ("name", "content", "fragments"),
    [
        ("run.h5", b"\x89HDF\r\n\x1a\n" + bytes(100), ["a run file (HDF5), not a case config", "--data", "--model"]),
        ("records.csv", b"t,u,x\n0,0,0\n", ["a file of records, not a case config", "dea identify --data"]),
        ("x.model.yaml", b"axes:\n- name: x\n  model: {m: 0.1}\n", ["an identified model", "--model"]),
    ],
)
def test_a_file_of_another_kind_given_as_the_config_says_what_it_is(
    runner: CliRunner, tmp_path: Path, name: str, content: bytes, fragments: list[str]
) -> None:
    path = tmp_path / name
    path.write_bytes(content)
    out = tmp_path / "out"
    assert_error(runner.invoke(app, ["identify", str(path), "--out", str(out)]), str(path), *fragments)
    assert nothing_written(out)


# ----------------------------------------------------------------------------------- options and --set

BAD_OPTIONS = [  # (command line, fragments of the one error message); none of them may write anything
    (["sinusoid", "--case", "tubular"], ["--case 'tubular': unknown case", "2dof, conical, mes, planar"]),
    (["sinusoid", "--case", "conicl"], ["--case 'conicl': unknown case (did you mean 'conical'?)"]),
    (
        ["sinusoid", "--case", "conical", "--set", "plant.sensor.noise=0"],
        ["noise: unknown field (did you mean 'noise_std'?)"],
    ),
    (["track", "--case", "conical", "--controller", "eerlsm"], ["unknown controller (did you mean 'eerlsmc'"]),
    (["sinusoid", "--case", "conical", "--set", "plant.sensor.noise=0"], ["--case conical", "noise: unknown field"]),
    (["sweep", "--case", "conical", "--set", "axes.0.model.m"], ["--set 'axes.0.model.m': expected KEY=VALUE"]),
    (
        ["sweep", "--case", "conical", "--set", "axes.3.name=y"],
        ["--set axes.3.name: '3' is not an index of a list of 1"],
    ),
    (["sinusoid", "--case", "conical", "--freq", "600"], ["frequencies_hz.0: 600 Hz must be below Nyquist 500 Hz"]),
    (["sinusoid", "--case", "conical", "--freq", "500"], ["--case conical", "experiments.sinusoid", "Nyquist"]),
    (["sinusoid", "--case", "conical", "--freq", "2", "--freq", "0"], ["frequencies_hz.1", "greater than 0"]),
    (
        ["identify", "--case", "conical", "--set", "identify.bounds.cubic=[5, 1]"],
        ["--case conical", "identify.bounds.cubic: must be [low, high] with low < high, got [5.0, 1.0]"],
    ),
    (["sweep", "--case", "conical", "--profile", "bench"], ["--profile 'bench'", "choose one of twin, lab"]),
    (["sweep", "--case", "conical", "--seed", "-1"], ["plant.seed", "greater than or equal to 0"]),
    (
        ["sinusoid", "--case", "2dof", *TINY, "--axis", "z"],
        ["--axis z: no such axis in case 2dof; its axes are ['x', 'y']"],
    ),
    (["sinusoid", "--case", "2dof", *TINY, "--axis", "x", "--axis", "zz"], ["--axis zz: no such axis"]),  # one bad name
    (
        ["sinusoid", "--case", "conical", *TINY, "--backend", "nosuch"],
        ["--backend 'nosuch': unknown backend; installed: sim"],
    ),
    (["track", "--case", "conical", "--x-unit", "km"], ["--x-unit 'km': choose one of m, mm, um"]),  # a named traj
    (["identify", "--case", "conical", "--u-unit", "mV"], ["--u-unit 'mV': choose one of kV, V"]),  # no --data
    (["reproduce", "--quick", "--seed", "-3"], ["--seed: -3; a seed is an integer from 0 to"]),
    (["control", "--case", "2dof", "--set", "control.hold_m=0.05"], ["control.hold_m = 50 mm: axis x cannot hold it"]),
    (
        ["track", "--case", "conical", "--model", "configs/2dof.yaml"],
        ["--model configs/2dof.yaml: models axes x, y, but case conical has x"],
    ),
    (["control", "--case", "2dof", "--set", "control.hold_m=-0.001"], ["control.hold_m = -1 mm", "static range: 0-"]),
    (  # before the tuning, whose objective scores the other axis holding it
        ["control", "--case", "2dof", "--tune", "--set", "control.hold_m=0.05"],
        ["control.hold_m = 50 mm: axis x cannot hold it"],
    ),
]


@pytest.mark.parametrize(("args", "fragments"), BAD_OPTIONS, ids=lambda v: " ".join(v) if isinstance(v, list) else "")
def test_bad_option_gives_one_error_and_writes_nothing(
    runner: CliRunner, tmp_path: Path, args: list[str], fragments: list[str]
) -> None:
    out = tmp_path / "out"
    assert_error(runner.invoke(app, [*args, "--out", str(out)]), *fragments)
    assert nothing_written(out)


# ------------------------------------------------------------------------------------------- backends


def test_unknown_backend_lists_every_registered_one(
    runner: CliRunner, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(dea_cli.backends._BUILTIN, "bench", "dea_cli.backends.sim:open_sim_rig")
    result = runner.invoke(app, ["sinusoid", "--case", "conical", *TINY, "--backend", "nosuch", "--out", str(tmp_path)])
    assert_error(result, "installed: bench, sim")


@pytest.fixture
def plugin_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """A directory on sys.path holding backend modules written by the test (removed from sys.modules after)."""
    d = tmp_path / "plugins"
    d.mkdir()
    monkeypatch.syspath_prepend(str(d))
    before = set(sys.modules)
    yield d
    for name in set(sys.modules) - before:
        if name.startswith("dea_test_backend"):
            del sys.modules[name]


def write_plugin(plugin_dir: Path, name: str, source: str) -> None:
    (plugin_dir / f"{name}.py").write_text(textwrap.dedent(source))


@pytest.mark.parametrize(
    ("target", "why"),
    [
        ("dea_test_backend_missing:open_rig", "ModuleNotFoundError: No module named 'dea_test_backend_missing'"),
        ("dea_test_backend_importerror:open_rig", "ImportError: needs libdaq.so"),
        ("dea_test_backend_syntax:open_rig", "SyntaxError"),
        ("dea_cli.backends.sim:no_such_factory", "AttributeError"),
    ],
)
def test_backend_failing_to_load(
    runner: CliRunner, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, plugin_dir: Path, target: str, why: str
) -> None:
    write_plugin(plugin_dir, "dea_test_backend_importerror", "raise ImportError('needs libdaq.so')\n")
    write_plugin(plugin_dir, "dea_test_backend_syntax", "def open_rig(case, seed=None)\n    pass\n")
    monkeypatch.setitem(dea_cli.backends._BUILTIN, "daq", target)
    out = tmp_path / "out"
    result = runner.invoke(app, ["sinusoid", "--case", "conical", *TINY, "--backend", "daq", "--out", str(out)])
    assert_error(result, f"backend 'daq' ({target}) failed to load", why)
    assert nothing_written(out)


def test_entry_point_backend_failing_to_load(
    runner: CliRunner, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # registered the way a plugin package registers: an entry point in group dea_cli.backends
    ep = EntryPoint(name="labview", value="dea_test_backend_absent:factory", group=dea_cli.backends.GROUP)
    monkeypatch.setattr(dea_cli.backends, "entry_points", lambda group: [ep] if group == dea_cli.backends.GROUP else [])
    listed = runner.invoke(app, ["backends"])
    assert listed.exit_code == 0
    assert "labview\tdea_test_backend_absent:factory" in listed.output
    out = tmp_path / "out"
    result = runner.invoke(app, ["sweep", "--case", "conical", "--backend", "labview", "--out", str(out), "--no-plot"])
    assert_error(result, "backend 'labview' (dea_test_backend_absent:factory) failed to load", "ModuleNotFoundError")
    assert nothing_written(out)


def test_backend_failing_to_start(
    runner: CliRunner, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, plugin_dir: Path
) -> None:
    write_plugin(
        plugin_dir,
        "dea_test_backend_nohw",
        """
        def open_rig(case, seed=None):
            raise RuntimeError("no DAQ card found")
        """,
    )
    monkeypatch.setitem(dea_cli.backends._BUILTIN, "daq", "dea_test_backend_nohw:open_rig")
    out = tmp_path / "out"
    result = runner.invoke(app, ["sinusoid", "--case", "conical", *TINY, "--backend", "daq", "--out", str(out)])
    assert_error(result, "backend 'daq' failed to start: RuntimeError: no DAQ card found")
    assert nothing_written(out)


def test_backend_returning_something_else(
    runner: CliRunner, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, plugin_dir: Path
) -> None:
    write_plugin(plugin_dir, "dea_test_backend_dict", "def open_rig(case, seed=None):\n    return {}\n")
    monkeypatch.setitem(dea_cli.backends._BUILTIN, "daq", "dea_test_backend_dict:open_rig")
    out = tmp_path / "out"
    result = runner.invoke(app, ["sinusoid", "--case", "conical", *TINY, "--backend", "daq", "--out", str(out)])
    assert_error(result, "backend 'daq' returned dict, not a dea_cli.rig.Rig")
    assert nothing_written(out)


# ------------------------------------------------------------------------------------------ run files


def test_show_missing_file(runner: CliRunner, tmp_path: Path) -> None:
    path = tmp_path / "run.h5"
    assert_error(runner.invoke(app, ["show", str(path)]), f"{path}: no such run file")


def test_show_directory(runner: CliRunner, tmp_path: Path) -> None:
    assert_error(runner.invoke(app, ["show", str(tmp_path)]), f"{tmp_path}: no run files (*.h5) in this directory")


def test_show_non_hdf5_file(runner: CliRunner, tmp_path: Path) -> None:
    path = tmp_path / "run.h5"
    path.write_text("this is not HDF5\n")
    assert_error(runner.invoke(app, ["show", str(path)]), f"{path}: not a readable HDF5 run file")


def test_show_hdf5_that_is_not_a_run(runner: CliRunner, tmp_path: Path) -> None:
    path = tmp_path / "other.h5"
    with h5py.File(path, "w") as f:
        f.create_dataset("x", data=[1.0, 2.0])
    assert_error(runner.invoke(app, ["show", str(path)]), f"{path}: an HDF5 file, but not a dea run")


@pytest.mark.parametrize("command", [["export", "--csv", "csvdir"], ["forces", "--no-plot"]])
def test_other_run_commands_on_missing_file(runner: CliRunner, tmp_path: Path, command: list[str]) -> None:
    path = tmp_path / "run.h5"
    args = [command[0], str(path), *[str(tmp_path / a) if a == "csvdir" else a for a in command[1:]]]
    assert_error(runner.invoke(app, args), f"{path}: no such run file")
    assert not (tmp_path / "csvdir").exists()


# ---------------------------------------------------------------------------------------------- schema


def test_schema_is_json_with_the_config_sections(runner: CliRunner) -> None:
    result = runner.invoke(app, ["schema"])
    assert result.exit_code == 0, result.output
    schema = json.loads(result.stdout)
    assert schema["title"] == "CaseConfig"
    assert {"name", "description", "rig", "axes", "experiments", "plant", "identify", "control"} == set(
        schema["properties"]
    )
    assert schema["additionalProperties"] is False


# ------------------------------------------------------------------------------------------ known bugs


def test_message_with_brackets_is_printed_verbatim(runner: CliRunner, tmp_path: Path) -> None:
    path = tmp_path / "a[/b]" / "c.yaml"
    assert_error(runner.invoke(app, ["sinusoid", str(path)]), f"{path}: no such file")


# ------------------------------------------------------------------------------------------- rig-serve


def test_rig_serve_on_a_port_in_use_or_an_address_not_here_says_which_option(runner: CliRunner) -> None:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        port = taken.getsockname()[1]
        res = runner.invoke(app, ["rig-serve", "--case", "conical", "--port", str(port), "--seconds", "0.1"])
        assert_error(res, f"--port {port}: port {port} is in use on 127.0.0.1")
    res = runner.invoke(app, ["rig-serve", "--case", "conical", "--host", "192.0.2.1", "--seconds", "0.1"])
    assert_error(res, "--host 192.0.2.1: not an address of this machine")
    res = runner.invoke(app, ["rig-serve", "--case", "conical", "--host", "no-such-host.invalid", "--seconds", "0.1"])
    assert_error(res, "--host no-such-host.invalid: no such host or address")


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["rig-serve", "--case", "conical", "--delay-ms", "inf"], "'--delay-ms': must be a finite number, not inf"),
        (["rig-serve", "--case", "conical", "--jitter-ms", "inf"], "'--jitter-ms': must be a finite number, not inf"),
        (["rig-serve", "--case", "conical", "--jitter-ms", "nan"], "'--jitter-ms': must be a finite number, not nan"),
        (["rig-serve", "--case", "conical", "--seconds", "nan"], "'--seconds': must be a finite number, not nan"),
        (["rig-serve", "--case", "conical", "--loss", "1.5"], "'--loss': must be between 0 and 0.99, not 1.5"),
        (["sinusoid", "--case", "conical", "--dpi", "nan"], "'--dpi': must be a finite number, not nan"),
    ],
)
def test_a_number_option_that_is_not_finite_says_so(runner: CliRunner, args: list[str], says: str) -> None:
    res = runner.invoke(app, args)
    assert res.exit_code == 2 and flat(says) in flat(res.output), res.output


def test_export_controller_to_a_file_says_out_must_be_a_directory(runner: CliRunner, tmp_path: Path) -> None:
    (tmp_path / "existing.csv").write_text("t,x\n")
    res = runner.invoke(app, ["export-controller", "--out", str(tmp_path / "existing.csv"), _packaged("conical")])
    assert_error(res, f"--out {tmp_path / 'existing.csv'}: is a file; give a directory")
    assert (tmp_path / "existing.csv").read_text() == "t,x\n"


def _packaged(case: str) -> str:
    return str(resources.files("dea_cli") / "configs" / f"{case}.yaml")


def test_show_on_a_directory_lists_the_good_runs_and_names_the_bad(runner: CliRunner, tmp_path: Path) -> None:
    for _ in range(2):
        assert runner.invoke(app, ["sinusoid", "--case", "conical", *TINY, "--out", str(tmp_path)]).exit_code == 0
    (tmp_path / "broken.h5").write_bytes(b"not hdf5")
    res = runner.invoke(app, ["show", str(tmp_path)])
    assert_error(res, "1 of 3 files are not readable run files", "broken.h5")
    assert res.output.count("sinusoid") >= 2  # both good runs are in the table


def test_the_disk_space_refusal_shows_the_digits_that_tell_the_sizes_apart() -> None:
    from dea_cli.io.runwriter import _mb

    assert (_mb(13.1e6, 12.96e6), _mb(12.96e6, 13.1e6)) == ("13.1", "13.0")
    assert (_mb(13.04e6, 13.0e6), _mb(5e6, 20e6)) == ("13.04", "5")


def test_plot_again_says_how_to_redraw_and_force_does(runner: CliRunner, tmp_path: Path) -> None:
    assert runner.invoke(app, ["sinusoid", "--case", "conical", *TINY, "--out", str(tmp_path)]).exit_code == 0
    (run,) = tmp_path.glob("*.h5")
    assert runner.invoke(app, ["plot", str(run)]).exit_code == 0
    (fig,) = tmp_path.glob("*.png")
    before = fig.stat().st_mtime_ns
    assert_error(runner.invoke(app, ["plot", str(run)]), "exists already", "dea plot --force redraws it")
    assert fig.stat().st_mtime_ns == before
    assert runner.invoke(app, ["plot", str(run), "--force"]).exit_code == 0
    assert fig.stat().st_mtime_ns > before


def test_a_packaged_batch_is_named_and_a_mistyped_one_says_what_there_is(runner: CliRunner, tmp_path: Path) -> None:
    taken = tmp_path / "rep"
    taken.mkdir()
    (taken / "report.md").write_text("an earlier report\n")
    err = assert_error(runner.invoke(app, ["reproduce", "table_iv", "--quick", "--out", str(taken)]), str(taken))
    assert "no such batch" not in err
    assert_error(
        runner.invoke(app, ["reproduce", "table_vi"]), "table_vi: no such batch file", "did you mean 'table_v'"
    )


def test_data_that_cannot_be_identified_is_refused_before_a_run_file_is_written(
    runner: CliRunner, tmp_path: Path
) -> None:
    """`dea identify --data` with no record to fit (a sweep only), a voltage that never left 0 kV, or one file given
    as data and as held out: one error, exit 2, and no identify run file."""
    sweep = tmp_path / "sweep.h5"
    args = ["sweep", "--case", "conical", "--set", "experiments.sweep.T=5", "--no-plot", "--out", str(sweep)]
    assert runner.invoke(app, args).exit_code == 0
    zero = tmp_path / "zero.csv"
    zero.write_text("t,u,x\n" + "".join(f"{k * 1e-3:.3f},0,{1e-4 * (k % 7):g}\n" for k in range(200)))
    out = tmp_path / "out"
    cases = [
        (["--data", str(sweep)], ("--data: only held-out records (a sweep is held out) for axis x",)),
        (["--data", str(zero)], ("zero.csv", "u is 0 kV throughout")),
        (["--data", str(sweep), "--validate", str(sweep)], ("sweep.h5: also given to --data",)),
    ]
    for extra, says in cases:
        res = runner.invoke(app, ["identify", "--case", "conical", "--trials", "3", *extra, "--out", str(out)])
        assert_error(res, *says)
        assert "cut short" not in res.output and not out.exists()


def test_a_run_stopped_before_it_recorded_anything_leaves_no_file(runner: CliRunner, tmp_path: Path) -> None:
    """The udp backend with nothing listening fails at its arm: one error naming the backend, no run file and no
    directory made for it (a file of no sample would say nothing but that it was aborted)."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:  # a port nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    out = tmp_path / "new" / "runs"
    args = ["sinusoid", "--case", "conical", *TINY, "--backend", "udp", "--set", f"rig.udp.port={port}"]
    res = runner.invoke(app, [*args, "--out", str(out)])
    assert_error(res, "backend 'udp' failed in arm", "nothing listens there")
    assert "no run file is kept" in res.output and "cut short" not in res.output
    assert not (tmp_path / "new").exists()


def test_plot_checks_every_input_and_its_out_before_drawing(runner: CliRunner, tmp_path: Path) -> None:
    """`dea plot` of a good run and a file that is not one writes no figure; an --out that is a file is named."""
    good = tmp_path / "good.h5"
    assert runner.invoke(app, ["sinusoid", "--case", "conical", *TINY, "--out", str(good)]).exit_code == 0
    bad = tmp_path / "bad.h5"
    bad.write_text("not a run")
    out = tmp_path / "figs"
    assert_error(runner.invoke(app, ["plot", str(good), str(bad), "--out", str(out)]), "bad.h5", "not a readable")
    assert not out.exists()
    afile = tmp_path / "afile"
    afile.write_text("")
    assert_error(runner.invoke(app, ["plot", str(good), "--out", str(afile)]), f"--out {afile}: is a file")
