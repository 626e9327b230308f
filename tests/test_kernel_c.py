"""The translator of the numba kernels to C (``kernel_c``), on its own: every kernel the exported controller
calls, compiled with the system compiler, gives the compiled kernel's values on random inputs; C's precedence
and division are those of Python; a construct outside the subset is refused, naming the kernel."""

from __future__ import annotations

import ast
import shutil
import subprocess
import textwrap
from pathlib import Path

import numpy as np
import pytest

from dea_cli.interop import c_export
from dea_cli.interop.c_export import STEP_KERNELS, kernel_c

CC = shutil.which("cc") or shutil.which("gcc")
FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-O0"]
N = 3  # the length of every array argument
SAMPLES = 200


def _harness(kernel: c_export._Kernel, source: str) -> str:
    """A C main reading each sample's arguments (scalars, then N values per array) from stdin and printing the
    return value, the outputs and the arrays it writes, in that order."""
    decl, read, call = [], [], []
    for p in kernel.params:
        if p in kernel.arrays:
            decl.append(f"double {p}[{N}];")
            read += [f'if (scanf("%lf", &{p}[{i}]) != 1) return 0;' for i in range(N)]
        else:
            decl.append(f"double {p};")
            read.append(f'if (scanf("%lf", &{p}) != 1) return 0;')
        call.append(p)
    call += [str(N)] * kernel.sized
    decl += [f"double out{i};" for i in range(kernel.outs)]
    call += [f"&out{i}" for i in range(kernel.outs)]
    invoke = f"{kernel.fn.name}({', '.join(call)})"
    prints = [f'printf("%.17g ", {invoke});'] if kernel.returns else [f"{invoke};"]
    prints += [f'printf("%.17g ", out{i});' for i in range(kernel.outs)]
    prints += [f'printf("%.17g ", {p}[{i}]);' for p in sorted(kernel.written) for i in range(N)]
    body = "\n        ".join([*read, *prints, 'printf("\\n");'])
    return f"""#include <math.h>
#include <stdio.h>
{source}

int main(void) {{
    {" ".join(decl)}
    for (;;) {{
        {body}
    }}
}}
"""


def _run_c(kernel: c_export._Kernel, source: str, rows: list[list[float]], where: Path) -> np.ndarray:
    (where / "k.c").write_text(_harness(kernel, source))
    exe = where / "k"
    res = subprocess.run([str(CC), *FLAGS, "k.c", "-lm", "-o", str(exe)], cwd=where, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    stdin = "\n".join(" ".join(repr(v) for v in row) for row in rows) + "\n"
    out = subprocess.run([str(exe)], input=stdin, capture_output=True, text=True, timeout=60, check=True).stdout
    return np.array([[float(v) for v in line.split()] for line in out.splitlines()])


def _python(fn: object, kernel: c_export._Kernel, row: list[float]) -> list[float]:
    """The same sample through the Python (or compiled) function: its return value or outputs, then the arrays it
    wrote, as the harness prints them."""
    args, it = [], iter(row)
    for p in kernel.params:
        args.append(np.array([next(it) for _ in range(N)]) if p in kernel.arrays else next(it))
    result = fn(*args)  # type: ignore[operator]
    values = list(result) if kernel.outs else [result] if kernel.returns else []
    for p in sorted(kernel.written):
        values += list(args[kernel.params.index(p)])
    return [float(v) for v in values]


def _rows(kernel: c_export._Kernel, seed: int) -> list[list[float]]:
    width = sum(N if p in kernel.arrays else 1 for p in kernel.params)
    return np.random.default_rng(seed).uniform(-2.0, 2.0, (SAMPLES, width)).tolist()


needs_cc = pytest.mark.skipif(CC is None, reason="no system C compiler")


@needs_cc
@pytest.mark.parametrize("name", STEP_KERNELS)
def test_a_translated_kernel_gives_the_compiled_kernels_values(tmp_path: Path, name: str) -> None:
    import importlib

    kernel = c_export._kernel(name)
    module = next(m for m in c_export.KERNEL_MODULES if hasattr(importlib.import_module(m), name))
    compiled = getattr(importlib.import_module(module), name)
    rows = _rows(kernel, seed=len(name))
    got = _run_c(kernel, kernel_c((name,)), rows, tmp_path)
    want = np.array([_python(compiled, kernel, r) for r in rows])
    assert got.shape == want.shape
    assert np.isfinite(want).mean() > 0.5, "the inputs must exercise the kernel, not only its NaN paths"
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-300, equal_nan=True)


TRICKY = '''
def tricky(a, b, c, w):
    """Expressions whose grouping C would read differently without parentheses."""
    s = 0.0
    for j in range(w.shape[0]):
        s += w[j] * (j / 2) - (j + 1) / (j + 2)
        for k in range(w.shape[0]):
            if k > 0:
                s += j / k
    d = a - (b - c)
    e = a / (b * c)
    f = -(a - b) ** 2 + -a**2
    g = (a if a > b else -b) * c
    h = 1.0 if b < a <= c else 0.0
    r = (a + b) * (c - a) / (b - -c) - a / b / c
    m = 1.0 if not (a > b) or (b > c and c > 0.0) else -1.0
    return d, e, f, g, h, r, m, s
'''


@needs_cc
def test_the_translation_keeps_pythons_precedence_and_division(tmp_path: Path) -> None:
    fn_def = ast.parse(textwrap.dedent(TRICKY)).body[0]
    assert isinstance(fn_def, ast.FunctionDef)
    kernel = c_export._Kernel(fn_def)
    namespace: dict[str, object] = {}
    exec(TRICKY, namespace)  # the same source, run by Python
    rows = _rows(kernel, seed=3)
    got = _run_c(kernel, kernel.text(), rows, tmp_path)
    want = np.array([_python(namespace["tricky"], kernel, r) for r in rows])
    np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-300)


@pytest.mark.parametrize(
    ("body", "construct"),
    [
        ("return a // b", "a // b"),
        ("return a % b", "a % b"),
        ("return min(a, b)", "min(a, b)"),
        ("a, b = b, a\n    return a", "a, b = (b, a)"),
        ("while a > 0.0:\n        a -= 1.0\n    return a", "while a > 0.0:"),
        ("return math.exp(a, out=b)", "math.exp(a, out=b)"),
        ("return 1e400", "1e309"),
        ("return 'a'", "'a'"),
    ],
)
def test_a_construct_outside_the_subset_is_refused(body: str, construct: str) -> None:
    fn_def = ast.parse(f"def odd(a, b):\n    {body}\n").body[0]
    assert isinstance(fn_def, ast.FunctionDef)
    with pytest.raises(ValueError) as err:
        c_export._Kernel(fn_def)
    assert str(err.value).startswith(f"kernel odd: no C for `{construct}"), str(err.value)


def test_a_name_c_would_read_otherwise_is_refused() -> None:
    for src in (
        "def odd(a, w):\n    for j in range(w.shape[0]):\n        a += w[j]\n    j = a\n    return j\n",
        "def odd(n, w):\n    return w[0] * w.shape[0] + n\n",
        "def odd(a):\n    double = a\n    return double\n",
    ):
        fn_def = ast.parse(src).body[0]
        assert isinstance(fn_def, ast.FunctionDef)
        with pytest.raises(ValueError, match="kernel odd"):
            c_export._Kernel(fn_def)
