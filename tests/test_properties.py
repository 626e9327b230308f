"""Property-based tests (hypothesis): random mutations of the packaged configs, of ``--set`` items and of CSV inputs.

Every example must end in a valid config (exit code 0 on the command line) or in one clean error: a
:class:`~dea_cli.errors.ConfigError` / exit code 2 with a single ``error:`` message naming the file or option
and the field (or the line, for YAML syntax), never a traceback (exit code 1, an uncaught exception), and nothing
written for an invalid input (no run file, no ``--out`` directory). The one allowed exception on the command line:
a valid but extreme config may be stopped at run time by the safety layer (e.g. a sensor reading out of range);
then its run file is kept, marked aborted, and says why.

The examples are seeded (``derandomize=True``: the same examples every run) and no example database is written.
Failures found so far are pinned with ``@example`` (marked "found:"), so they are always tried.
"""

from __future__ import annotations

import copy
import math
import re
import tempfile
import traceback
from collections.abc import Iterator
from contextlib import contextmanager
from importlib import resources
from pathlib import Path
from typing import Any

import pytest
import yaml
from cli_output import flat, stderr_of
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner, Result

from dea_cli.backends import open_rig
from dea_cli.cli import app
from dea_cli.config import CaseConfig, load_case
from dea_cli.errors import ConfigError
from dea_cli.io.runfile import read_run

CASE_NAMES = ("planar", "conical", "mes", "2dof")
TEXT = {c: (resources.files("dea_cli") / "configs" / f"{c}.yaml").read_text() for c in CASE_NAMES}
DATA = {c: yaml.safe_load(TEXT[c]) for c in CASE_NAMES}
TOP_FIELDS = frozenset(CaseConfig.model_fields)

FAST = settings(derandomize=True, database=None, deadline=None, print_blob=False)
SLOW = settings(FAST, suppress_health_check=[HealthCheck.too_slow])

# a record of 0.2 s at 5 Hz: a valid config runs in well under a second
SHORT = ["experiments.sinusoid.min_duration_s=0.2", "experiments.sinusoid.cycles=1"]
# the simulated rig integrates with this many RK4 sub-steps per sample (from the stiffest eigenvalue); above a few
# thousand a 0.2 s record takes minutes (a finding of its own, see test_stiff_model_is_refused_or_runs_quickly)
MAX_FAST_SUBSTEPS = 5000

runner = CliRunner()


# ------------------------------------------------------------------------------------------------- helpers


def outcome(result: Result) -> str:
    """What a command did, for an assertion message: exit code, output and the traceback tail of an exception."""
    tail = ""
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        tail = "".join(traceback.format_exception(result.exception)[-4:])
    return f"exit code {result.exit_code}\n--- output:\n{result.output}\n--- exception:\n{tail}"


def one_error(result: Result) -> str:
    """Exit code 2 and one ``error:`` message on stderr, no traceback; returns stderr."""
    assert result.exit_code == 2, outcome(result)
    assert isinstance(result.exception, SystemExit), outcome(result)
    assert "Traceback" not in result.output, outcome(result)
    assert len(re.findall(r"^error: ", result.output, re.MULTILINE)) == 1, outcome(result)
    err = stderr_of(result)
    assert re.search(r"^error: ", err, re.MULTILINE), outcome(result)
    return err


def check_cli(result: Result, out: Path, names: list[str]) -> None:
    """The property of a command writing a run to ``out``: exit 0 with one complete run file, or one clean error
    naming one of ``names`` with nothing written -- or a run stopped by the safety layer, kept as aborted (or, when
    it stopped at the first reading, with nothing recorded, no file)."""
    assert result.exit_code in (0, 2), outcome(result)
    if result.exit_code == 0:
        files = list(out.glob("*.h5"))
        assert len(files) == 1, (sorted(out.iterdir()), outcome(result))
        assert read_run(files[0]).attrs["status"] == "complete", outcome(result)
        return
    err = one_error(result)
    if out.exists():  # only a run cut short at run time keeps a file: one, marked aborted, with the reason
        files = sorted(out.iterdir())
        assert len(files) == 1 and files[0].suffix == ".h5", (files, outcome(result))
        attrs = read_run(files[0]).attrs
        assert attrs["status"] == "aborted", (attrs["status"], outcome(result))
        assert "run cut short" in result.output, outcome(result)
        return
    if "no run file is kept" in result.output:  # stopped by the safety layer at its first reading: nothing recorded
        assert "voltage set to 0 kV" in err, outcome(result)
        return
    assert any(flat(n) in flat(err) for n in names), f"the message names none of {names}:\n{outcome(result)}"


FIELD_LINE = re.compile(r"^  (?P<loc>\S.*?): \S")


def check_config_error(msg: str, source: str, top_keys: set[str]) -> None:
    """A ConfigError of ``source``: the source, then each field path (its first part a top-level key of the
    config or of the input), or a line number for YAML syntax and duplicate keys."""
    assert "Traceback" not in msg, msg
    assert msg.startswith(f"{source}: "), msg
    first, *rest = msg[len(source) + 2 :].partition("\n  (with overrides: ")[0].split("\n")
    if first == "invalid config":
        fields = rest
        assert fields, msg
        for line in fields:
            m = FIELD_LINE.match(line)
            assert m, f"not a 'field: problem' line: {line!r} in\n{msg}"
            loc = m["loc"]
            assert loc == "(top level)" or loc.split(".")[0] in TOP_FIELDS | top_keys, f"no such field {loc!r}:\n{msg}"
    elif first.startswith("a config must be a YAML mapping") or first.startswith("cannot read"):
        pass  # about the file as a whole
    else:  # YAML syntax, a duplicate key: the line
        assert re.search(r"\bline \d+", msg), f"names no field and no line:\n{msg}"


def top_keys_of(text: str) -> set[str]:
    """The top-level keys of YAML text (as the validator sees them), or none if it does not load as a mapping. Read
    with libyaml's parser where PyYAML has it: the pure-Python one takes time quadratic in the nesting of the deep
    mutations."""
    try:
        data = yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    except (yaml.YAMLError, RecursionError, TypeError):
        return set()
    return {str(k) for k in data} if isinstance(data, dict) else set()


@contextmanager
def workdir() -> Iterator[Path]:
    with tempfile.TemporaryDirectory(prefix="dea-prop-") as d:
        yield Path(d)


def rk4_substeps(path: Path, overrides: list[str]) -> int | None:
    """The RK4 sub-steps per sample the simulated rig would take for a config (None if it does not load)."""
    try:
        case = load_case(path, overrides=overrides)
        with open_rig(case, "sim") as rig:
            return int(rig.info()["rk4_substeps"])
    except Exception:
        return None


# ---------------------------------------------------------------------------------------------- strategies


def _node_paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    out: list[tuple[Any, ...]] = []
    for k, v in items:
        out += [(*prefix, k), *_node_paths(v, (*prefix, k))]
    return out


def _get(data: Any, path: tuple[Any, ...]) -> Any:
    for k in path:
        data = data[k]
    return data


NODE_PATHS = {c: _node_paths(DATA[c]) for c in CASE_NAMES}
DICT_PATHS = {c: [(), *(p for p in NODE_PATHS[c] if isinstance(_get(DATA[c], p), dict))] for c in CASE_NAMES}
KEY_LINES = {
    c: [i for i, line in enumerate(TEXT[c].splitlines()) if re.match(r"^ *[A-Za-z_][\w]*:", line)] for c in CASE_NAMES
}
VOCAB = [
    "", " ", "x", "y", "z", "X", "lab", "twin", "table_iii", "retuned", "printed", "delta_rate", "backward",
    "alpha_beta", "tpe", "cmaes", "gp", "m", "k1", "tau9", "1e-3", "5", "-1", "nan", ".inf", "null", "yes", "on",
    "2001-12-14", "0x10", "x y", "conical", "planar", "é", "[1, 2]", "{a: 1}",
]  # fmt: skip
SPECIAL_FLOATS = [
    0.0, -0.0, 5e-324, 1e-320, 1e-300, 1e-12, 1e-9, 1e-6, 1e-3, 0.5, 1.0, 2.0, 5.0, 1e3, 1e9, 1e15, 1e300, 1.7e308,
    -1e-9, -1.0, -1e300, float("nan"), float("inf"), float("-inf"),
]  # fmt: skip
floats = st.one_of(st.floats(), st.sampled_from(SPECIAL_FLOATS))
ints = st.one_of(st.integers(-10, 10_000), st.sampled_from([0, -1, 2**31, 2**32, 2**63, 2**64, 10**30, -(10**30)]))
texts = st.one_of(st.sampled_from(VOCAB), st.text(st.characters(codec="utf-8"), max_size=12))
keys = st.one_of(
    st.sampled_from(["Ts ", "ts", "frequency_hz", "nme", "seed", "k5", "extra", "x", "_"]),
    st.from_regex(r"[A-Za-z_][A-Za-z0-9_ -]{0,10}", fullmatch=True),
)
scalars = st.one_of(floats, ints, texts, st.booleans(), st.none())
values = st.recursive(scalars, lambda c: st.lists(c, max_size=4) | st.dictionaries(keys, c, max_size=3), max_leaves=6)


def _deep(n: int) -> str:
    return "[" * n + "]" * n


SNIPPETS = st.one_of(
    st.sampled_from(
        [
            "? [a, b]\n: 1",  # a complex (list) key
            "? {a: 1}\n: 1",
            "rig: {Ts: 0.001}",  # a top-level key given twice
            "name: [unclosed",
            "\tname: tab",
            "x: &a [*a]",
            "x: *undefined",
            "x: !!python/object/apply:os.system ['true']",
            "1: 2",
            "null: 1",
            "---\nsecond: document",
            "x: 'unterminated",
            'x: "\\q"',
            "  indented: 1",
            "- a list item",
            "x: @reserved",
        ]
    ),
    st.integers(1, 2000).map(lambda n: f"deep: {_deep(n)}"),  # nesting: YAML allows any depth
)


@st.composite
def config_mutations(draw: st.DrawFn) -> tuple[str, str, Any, Any]:
    """(case, kind, where, what): replace / delete a node, add a key, or edit the text (duplicate, truncate,
    insert); applied by :func:`mutated_text`."""
    case = draw(st.sampled_from(CASE_NAMES))
    kind = draw(st.sampled_from(["replace", "replace", "replace", "delete", "add", "duplicate", "truncate", "insert"]))
    if kind == "replace":
        return case, kind, draw(st.sampled_from(NODE_PATHS[case])), draw(values)
    if kind == "delete":
        return case, kind, draw(st.sampled_from(NODE_PATHS[case])), None
    if kind == "add":
        return case, kind, draw(st.sampled_from(DICT_PATHS[case])), (draw(keys), draw(values))
    if kind == "duplicate":
        return case, kind, draw(st.sampled_from(KEY_LINES[case])), None
    if kind == "truncate":
        return case, kind, draw(st.integers(0, len(TEXT[case]))), None
    return case, kind, draw(st.integers(0, TEXT[case].count("\n"))), draw(SNIPPETS)


NUMBER_PATHS = {
    c: [p for p in NODE_PATHS[c] if type(_get(DATA[c], p)) in (int, float) and p[0] != "name"] for c in CASE_NAMES
}


@st.composite
def extreme_mutations(draw: st.DrawFn) -> tuple[str, str, Any, Any]:
    """A number of a packaged config scaled by 10^-300 .. 10^300 or set to an extreme: mostly still valid."""
    case = draw(st.sampled_from(CASE_NAMES))
    path = draw(st.sampled_from(NUMBER_PATHS[case]))
    old = _get(DATA[case], path)
    scaled = st.integers(-300, 300).map(lambda e: (old or 1.0) * 10.0**e)
    return case, "replace", path, draw(st.one_of(scaled, st.sampled_from(SPECIAL_FLOATS), ints))


def mutated_text(mutation: tuple[str, str, Any, Any]) -> str:
    case, kind, where, what = mutation
    text = TEXT[case]
    if kind == "truncate":
        return text[:where]
    if kind in ("duplicate", "insert"):
        lines = text.splitlines()
        added = lines[where] if kind == "duplicate" else what
        return "\n".join([*lines[: where + (kind == "duplicate")], added, *lines[where + (kind == "duplicate") :]])
    data = copy.deepcopy(DATA[case])
    if kind == "add":
        _get(data, where)[what[0]] = what[1]
    else:
        *parent, last = where
        node = _get(data, tuple(parent))
        if kind == "replace":
            node[last] = what
        else:
            del node[last]
    return yaml.safe_dump(data, sort_keys=False, allow_unicode=True)


# ---------------------------------------------------------------------------------- config files, in-process


@pytest.mark.slow
@settings(FAST, max_examples=200)
@given(mutation=config_mutations())
@example(mutation=("conical", "insert", 0, "? [a, b]\n: 1"))  # found: TypeError: unhashable type: 'list'
@example(mutation=("planar", "insert", 0, f"deep: {_deep(1000)}"))  # found: RecursionError
def test_mutated_config_file_validates_or_names_the_field(mutation: tuple[str, str, Any, Any]) -> None:
    text = mutated_text(mutation)
    with workdir() as d:
        path = d / "case.yaml"
        path.write_text(text, encoding="utf-8")
        try:
            case = load_case(path)
        except ConfigError as e:
            check_config_error(str(e), str(path), top_keys_of(text))
        else:
            assert isinstance(case, CaseConfig)


# -------------------------------------------------------------------------------------- --set, in-process

SET_PATHS = [
    "plant.seed", "rig.Ts", "axes.0.model.p", "axes.0.model.m", "axes.0.model.k", "axes.0.model.k.3",
    "axes.0.model.eta.0", "axes.0.voltage_limit_kv", "axes.0.name", "axes.1.name", "control.frequencies_hz",
    "control.track_period_s", "control.gains", "control.eerlsmc.x.lam", "control.pid.x.kp", "control.retuned",
    "identify.trials", "identify.seed", "identify.sampler", "identify.fixed", "identify.bounds.k.0",
    "identify.frequencies_hz", "experiments.sweep.T", "experiments.sweep.f2", "experiments.sinusoid.B1",
    "experiments.sinusoid.frequencies_hz.0", "rig.dac.range_v", "rig.amplifier.gain", "plant.coupling",
    "plant.lab.x.cubic", "plant.profile", "name", "axes", "plant", "identify", "control",
]  # fmt: skip
MALFORMED_SETS = [
    "plant.seed", "", "=1", " =1", "axes.9.name=x", "axes.-1.name=x", "axes.x.name=x", "axes.².name=y",
    "axes.٣.name=y", "name.x=1", "plant.seed.x=1", "a..b=1", "plant.=1", ".=1", "nosuch.x=1", "plant.seed =1",
    "axes.0.model.k.1e3=1", "axes.0.model.k.99999999999999999999=1",
]  # fmt: skip
RAW_VALUES = [
    "", " ", "~", ".nan", "-.inf", "1e999", "0x1F", "0o17", "1_000", "yes", "on", "2001-12-14", "[unclosed", "'",
    "{[1, 2]: 3}", "{a: 1, a: 2}", "*a", "&a [*a]", "!!binary aGk=", "!!python/object:os.system", "? a", "@x",
    "- a\n- b", "a: 1\nb: 2", "--- 1\n--- 2", "\t", "[x, y]", "{x: {lam: 1}}", "[[0, 1], [1, 0]]",
]  # fmt: skip


def _yaml_value(v: Any) -> str:
    return yaml.safe_dump(v, default_flow_style=True, allow_unicode=True, width=1 << 20).removesuffix("\n...\n").strip()


set_values = st.one_of(
    values.map(_yaml_value), st.sampled_from(RAW_VALUES), values.map(_yaml_value), st.integers(1, 2000).map(_deep)
)
set_items = st.one_of(
    st.tuples(st.sampled_from(SET_PATHS), set_values).map("=".join),
    st.sampled_from(MALFORMED_SETS),
    st.tuples(st.from_regex(r"[a-z0-9_.]{0,20}", fullmatch=True), set_values).map("=".join),
)


@pytest.mark.slow
@settings(FAST, max_examples=200)
@given(case=st.sampled_from(CASE_NAMES), items=st.lists(set_items, min_size=1, max_size=3))
@example(case="conical", items=["plant.seed={[1, 2]: 3}"])  # found: TypeError: unhashable type: 'list'
@example(case="conical", items=["axes.².name=y"])  # found: ValueError: invalid literal for int() ... '²'
@example(case="mes", items=[f"plant.seed={_deep(1000)}"])  # found: RecursionError
def test_set_overrides_validate_or_name_the_item(case: str, items: list[str]) -> None:
    try:
        cfg = load_case(case=case, overrides=items)
    except ConfigError as e:
        msg = str(e)
        if msg.startswith("--set "):
            named = [f"--set {i!r}:" for i in items] + [f"--set {i.partition('=')[0].strip()}:" for i in items]
            assert any(msg.startswith(n) for n in named), msg
            assert "Traceback" not in msg
        else:
            tops = {i.partition("=")[0].strip().split(".")[0] for i in items}
            check_config_error(msg, f"--case {case}", tops)
            assert "(with overrides: " in msg, msg
    else:
        assert isinstance(cfg, CaseConfig)


# ------------------------------------------------------------------------------ the command line, end to end


@pytest.mark.slow
@settings(SLOW, max_examples=60)
@given(mutation=st.one_of(config_mutations(), extreme_mutations()))
@example(mutation=("conical", "replace", ("plant", "sensor", "noise_std"), 1.0))  # control: a safety stop, kept
@example(mutation=("conical", "replace", ("axes", 0, "model", "m"), 1e-300))  # found: TypeError (h5py attribute)
@example(mutation=("planar", "replace", ("plant", "seed"), 10**30))  # found: TypeError (h5py attribute)
@example(mutation=("conical", "replace", ("axes", 0, "model", "p"), 1e308))  # found: message names no field
def test_sinusoid_on_mutated_config(mutation: tuple[str, str, Any, Any]) -> None:
    with workdir() as d:
        path = d / "case.yaml"
        path.write_text(mutated_text(mutation), encoding="utf-8")
        nsub = rk4_substeps(path, [*SHORT, "experiments.sinusoid.frequencies_hz=[5.0]"])
        assume(nsub is None or not MAX_FAST_SUBSTEPS < nsub < 2**63)  # would run for minutes (see below)
        out = d / "out"
        args = ["sinusoid", str(path), "--freq", "5", *(a for s in SHORT for a in ("--set", s)), "--no-plot"]
        result = runner.invoke(app, [*args, "--out", str(out)])
        check_cli(result, out, [str(path)])


def test_stiff_model_is_refused_or_runs_quickly() -> None:
    # found: a model with a fast rheological unit (eta1 = 1e-7 N s/m, a valid config) makes the simulated rig take
    # 864467 RK4 sub-steps per sample: a 0.2 s record takes about 100 s, the packaged 150 s sweep about a day.
    # Expected: refused up front (exit 2 naming the field), or a sub-step count that keeps the run short.
    with workdir() as d:
        path = d / "case.yaml"
        path.write_text(mutated_text(("conical", "replace", ("axes", 0, "model", "eta", 0), 1e-7)), encoding="utf-8")
        nsub = rk4_substeps(path, SHORT)
        assert nsub is None or nsub <= MAX_FAST_SUBSTEPS, f"{nsub} RK4 sub-steps per sample"


# ------------------------------------------------------------------------------------------------ CSV files

N_ID = 200  # samples of an identification record: t = k * 1 ms


def _fmt(v: float) -> str:
    return repr(float(v))


def _odd_file(draw: st.DrawFn, header: bytes, rest: bytes) -> bytes | None:
    """One time in about two, a file that is wrong as a whole (empty, a header only, blank rows, junk bytes, a
    cell of 200 000 characters followed by ``rest``); else None (the caller draws a table)."""
    whole = draw(st.sampled_from(["table"] * 6 + ["empty", "header_only", "blank_rows", "junk", "huge_field"]))
    odd = {
        "empty": lambda: b"",
        "header_only": lambda: header,
        "blank_rows": lambda: header + b"\n" * draw(st.integers(1, 3)),
        "junk": lambda: draw(st.binary(min_size=1, max_size=64)),
        "huge_field": lambda: header + b"1" * 200_000 + rest,
    }
    return odd[whole]() if whole in odd else None


@st.composite
def identify_csvs(draw: st.DrawFn) -> bytes:
    """A CSV for ``dea identify --data``: mostly a good table with one or two things wrong, or junk."""
    odd = _odd_file(draw, b"t,u,x\n", b",1,1\n")
    if odd is not None:
        return odd
    n = draw(st.sampled_from([N_ID] * 4 + [1, 5, 9, 10, 11]))
    header = draw(st.sampled_from(["t,u,x"] * 6 + ["", "t,u", "t,U,x", "time,u,x", " t , u , x ", "x,u,t", "t,u,x,e"]))
    t_kind = draw(st.sampled_from(["s"] * 4 + ["ms", "jitter", "decreasing", "offset", "coarse"]))
    u_kind = draw(st.sampled_from(["kV"] * 4 + ["V", "negative", "constant", "huge"]))
    x_kind = draw(st.sampled_from(["m"] * 4 + ["mm", "constant", "negative", "huge"]))
    rows = []
    for k in range(n):
        t = {"s": k * 1e-3, "ms": float(k), "jitter": k * 1e-3 + (k % 3) * 1e-4, "decreasing": (n - k) * 1e-3,
             "offset": 100 + k * 1e-3, "coarse": k * 2e-3}[t_kind]  # fmt: skip
        s = math.sin(2 * math.pi * 5 * k * 1e-3 - math.pi / 2)
        u = {"kV": 2 + 2 * s, "V": 2000 + 2000 * s, "negative": -2 - 2 * s, "constant": 2.0, "huge": 1e6 * (2 + s)}
        x = {"m": 1e-3 * (1 + s), "mm": 1 + s, "constant": 1e-3, "negative": -1e-3 * (1 + s), "huge": 1e9 * s}
        rows.append([_fmt(t), _fmt(u[u_kind]), _fmt(x[x_kind])])
    for _ in range(draw(st.integers(0, 2))):  # corrupt a cell
        if rows:
            r, c = draw(st.integers(0, len(rows) - 1)), draw(st.integers(0, 2))
            rows[r][c] = draw(st.sampled_from(["", "abc", "nan", "inf", "-inf", "1e999", "0x10", "1;2", '"', " 1 "]))
    lines = ([header] if header else []) + [",".join(r) for r in rows]
    return ("\n".join(lines) + "\n").encode()


@pytest.mark.slow
@settings(SLOW, max_examples=30)
@given(
    content=identify_csvs(),
    x_unit=st.sampled_from(["m"] * 5 + ["mm", "in"]),
    u_unit=st.sampled_from(["kV"] * 5 + ["V", "mV"]),
)
@example(content=b"t,u,x\n\n", x_unit="m", u_unit="kV")  # found: IndexError
@example(content=b"t,u,x\n" + b"1" * 200_000 + b",1,1\n", x_unit="m", u_unit="kV")  # found: _csv.Error
def test_identify_on_csv(content: bytes, x_unit: str, u_unit: str) -> None:
    with workdir() as d:
        data = d / "data.csv"
        data.write_bytes(content)
        out = d / "out"
        args = ["identify", "--case", "planar", "--data", str(data), "--x-unit", x_unit, "--u-unit", u_unit]
        args += ["--trials", "2", "--set", "identify.refine_starts=0", "--no-plot", "--out", str(out)]
        result = runner.invoke(app, args)
        check_cli(result, out, [str(data), "--x-unit", "--u-unit"])
        if result.exit_code == 2:  # identification from a file records nothing: no run can be cut short
            assert not out.exists(), (sorted(out.iterdir()), outcome(result))


def _identify_table() -> bytes:
    rows = ["t,u,x"]
    for k in range(N_ID):
        s = math.sin(2 * math.pi * 5 * k * 1e-3 - math.pi / 2)
        rows.append(f"{_fmt(k * 1e-3)},{_fmt(2 + 2 * s)},{_fmt(1e-3 * (1 + s))}")
    return ("\n".join(rows) + "\n").encode()


def _identify_set(key_value: tuple[str, int]) -> str:
    return f"identify.{key_value[0]}={key_value[1]}"


identify_options = st.lists(
    st.one_of(
        st.tuples(st.just("--set"), st.tuples(st.sampled_from(["seed", "batch", "trials"]), ints).map(_identify_set)),
        st.tuples(st.just("--set"), st.sampled_from(["tpe", "cmaes", "random", ""]).map("identify.sampler={}".format)),
        st.tuples(st.just("--sampler-seed"), ints.map(str)),
    ),
    max_size=2,
)


@pytest.mark.slow
@settings(SLOW, max_examples=15)
@given(options=identify_options)
@example(options=[("--set", "identify.seed=4294967296")])  # found: ValueError: Seed must be between 0 and 2**32 - 1
@example(options=[("--sampler-seed", "4294967296")])  # found: the same through the option
@example(options=[("--sampler-seed", "-1")])  # found: the same (the option bypasses identify.seed's ge=0)
def test_identify_settings_on_a_good_csv(options: list[tuple[str, str]]) -> None:
    with workdir() as d:
        data = d / "data.csv"
        data.write_bytes(_identify_table())
        out = d / "out"
        args = ["identify", "--case", "planar", "--data", str(data), "--trials", "2"]
        args += ["--set", "identify.refine_starts=0", *(a for opt in options for a in opt)]
        result = runner.invoke(app, [*args, "--no-plot", "--out", str(out)])
        check_cli(result, out, ["--case planar", "--sampler-seed", "--sampler"])
        if result.exit_code == 2:
            assert not out.exists(), (sorted(out.iterdir()), outcome(result))


@st.composite
def trajectory_csvs(draw: st.DrawFn) -> bytes:
    """A CSV for ``dea track --traj`` (x in mm): a short table with one or two things odd, or junk."""
    odd = _odd_file(draw, b"t,x\n", b",1\n0,1\n")
    if odd is not None:
        return odd
    n = draw(st.sampled_from([2, 3, 10, 30]))
    header = draw(st.sampled_from(["t,x"] * 5 + ["x,t", "t,x,y", "t", "time,x", "t,t", " t , x "]))
    step = draw(st.sampled_from([0.02, 0.1, 1e-5, 1e-320]))
    t0 = draw(st.sampled_from([0.0, 0.0, -5.0, 1e6, 1e15]))
    t_kind = draw(st.sampled_from(["up"] * 4 + ["decreasing", "repeated", "span_1e9"]))
    x_kind = draw(st.sampled_from(["ramp"] * 3 + ["constant", "huge", "negative", "tiny"]))
    ncol = len(header.split(","))
    rows = []
    for k in range(n):
        t = {"up": t0 + k * step, "decreasing": t0 - k * step, "repeated": t0 + (k // 2) * step,
             "span_1e9": k * 1e9 / (n - 1)}[t_kind]  # fmt: skip
        x = {"ramp": 1 + k / n, "constant": 1.0, "huge": 1e6 * (k % 2), "negative": -(1 + k), "tiny": 1e-300 * k}
        cells = [_fmt(t), _fmt(x[x_kind])] + [_fmt(1.0)] * (ncol - 2)
        rows.append(cells[:ncol] if ncol >= 2 else cells[:1])
    for _ in range(draw(st.integers(0, 2))):
        r = draw(st.integers(0, len(rows) - 1))
        c = draw(st.integers(0, len(rows[r]) - 1))
        rows[r][c] = draw(st.sampled_from(["", "nan", "inf", "abc", "1e999", '"', "1,2"]))
    return ("\n".join([header, *(",".join(r) for r in rows)]) + "\n").encode()


@pytest.mark.slow
@settings(SLOW, max_examples=30)
@given(content=trajectory_csvs())
@example(content=b"t,x\n\n\n")  # found: IndexError
@example(content=b"\xff\xfe\x00")  # found: UnicodeDecodeError
@example(content=b"t,x\n" + b"1" * 200_000 + b",1\n0,1\n")  # found: _csv.Error
def test_track_on_csv(content: bytes) -> None:
    with workdir() as d:
        traj = d / "traj.csv"
        traj.write_bytes(content)
        out = d / "out"
        args = ["track", "--traj", str(traj), "--x-unit", "mm", "--set", "control.track_period_s=1", "--no-plot"]
        result = runner.invoke(app, [*args, "--out", str(out)])
        check_cli(result, out, [str(traj)])
