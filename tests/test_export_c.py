"""`dea export-controller`: the C99 controller compiled with the system compiler (-std=c99 -Wall -Wextra -Werror)
and driven with the inputs of a closed-loop run recorded in Python: every command within 1e-9 of Python's."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from dea_cli.backends import open_rig
from dea_cli.cli import app
from dea_cli.config import load_case
from dea_cli.control.loop import run_closed_loop
from dea_cli.interop.c_export import controller_sources
from dea_cli.workflows.controllers import make_controllers, make_observers
from dea_cli.workflows.references import tracking_reference

CC = shutil.which("cc") or shutil.which("gcc")
pytestmark = pytest.mark.skipif(CC is None, reason="no system C compiler")
FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-O2"]

HARNESS = r"""
#include <stdio.h>
#include "dea_controller.h"
/* stdin: per sample, per axis: x_meas x_r v_r a_r; stdout: per sample the voltage of every axis. Every axis's
   measurement and last voltage go to each step (what a coupled law sees; the others ignore them). */
int main(void) {
    dea_ctl_state s[DEA_AXES];
    double in[DEA_AXES][4], x_axes[DEA_AXES], u_axes[DEA_AXES], u_next[DEA_AXES];
    long n = 0;
    int i;
    for (i = 0; i < DEA_AXES; i++) u_axes[i] = 0.0;
    for (;;) {
        for (i = 0; i < DEA_AXES; i++) {
            if (scanf("%lf %lf %lf %lf", &in[i][0], &in[i][1], &in[i][2], &in[i][3]) != 4) return 0;
            x_axes[i] = in[i][0];
        }
        for (i = 0; i < DEA_AXES; i++) {
            if (n == 0) { dea_ctl_init(&s[i], i); dea_ctl_reset(&s[i], in[i][0]); }
            u_next[i] = dea_ctl_step_axes(&s[i], in[i][0], in[i][1], in[i][2], in[i][3], x_axes, u_axes);
            printf("%.17g%c", u_next[i], i + 1 < DEA_AXES ? ' ' : '\n');
        }
        for (i = 0; i < DEA_AXES; i++) u_axes[i] = u_next[i];
        n++;
    }
}
"""


def compile_controller(files: dict[str, str], where: Path) -> Path:
    for name, text in files.items():
        (where / name).write_text(text)
    (where / "main.c").write_text(HARNESS)
    exe = where / "ctl"
    cmd = [str(CC), *FLAGS, "main.c", "dea_controller.c", "-lm", "-o", str(exe)]
    res = subprocess.run(cmd, cwd=where, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    return exe


@pytest.mark.parametrize(
    ("case_name", "controller"),
    [
        ("planar", "eerlsmc"),
        ("conical", "eerlsmc"),
        ("mes", "eerlsmc"),
        ("2dof", "eerlsmc"),
        pytest.param("planar", "eerlsmc_adaptive", marks=pytest.mark.slow),
        pytest.param("conical", "eerlsmc_dob_i", marks=pytest.mark.slow),
        pytest.param("2dof", "eerlsmc_dob", marks=pytest.mark.slow),
        ("mes", "eerlsmc_xr"),
        ("conical", "eerlsmc_hyst"),
        ("2dof", "eerlsmc_coupl"),
    ],
)
def test_the_c_controller_gives_the_python_commands(tmp_path: Path, case_name: str, controller: str) -> None:
    hyst = ["axes.0.beyond_eq4={hysteresis: {stiffness: 181.9, yield_m: 3.194e-4}}"] if "hyst" in controller else []
    case = load_case(case=case_name, overrides=hyst)
    ref = tracking_reference(case, 0, 1.0, 3.0)[0]
    with open_rig(case, seed=7) as rig:
        seg = run_closed_loop(rig, make_controllers(case, controller), make_observers(case), ref)
    x = seg["x"]
    table = np.stack([x, ref.x, ref.v, ref.a], axis=2).reshape(len(x), -1)  # per sample: per axis the 4 inputs
    exe = compile_controller(controller_sources(case, controller), tmp_path)
    text = "\n".join(" ".join(repr(float(v)) for v in row) for row in table)
    res = subprocess.run([str(exe)], input=text, capture_output=True, text=True, timeout=120, check=True)
    u_c = np.loadtxt(res.stdout.splitlines(), ndmin=2)
    u_py = seg["u_cmd"]
    assert u_c.shape == u_py.shape
    assert np.any(u_py > 0.5)  # a run that commanded something
    np.testing.assert_allclose(u_c, u_py, rtol=1e-9, atol=1e-12)


def test_export_controller_cli_writes_new_files_only(tmp_path: Path) -> None:
    runner = CliRunner()
    res = runner.invoke(app, ["export-controller", "configs/conical.yaml", "--out", str(tmp_path / "c")])
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in (tmp_path / "c").iterdir()) == ["README.md", "dea_controller.c", "dea_controller.h"]
    assert "S-function" in (tmp_path / "c" / "README.md").read_text()
    res = runner.invoke(app, ["export-controller", "configs/conical.yaml", "--out", str(tmp_path / "c")])
    assert res.exit_code == 2 and "exists already" in res.output
    res = runner.invoke(
        app, ["export-controller", "configs/conical.yaml", "--controller", "pid", "--out", str(tmp_path / "d")]
    )
    assert res.exit_code == 2 and "no C twin" in res.output and not (tmp_path / "d").exists()


AXIS_HARNESS = r"""
#include <stdio.h>
#include "dea_controller.h"
/* init each of argv's axes and step it 100 samples toward 10 mm from rest: print init's result and the last U */
int main(int argc, char **argv) {
    int a, k;
    for (a = 1; a < argc; a++) {
        dea_ctl_state s;
        double u = -1.0;
        int r = dea_ctl_init(&s, atoi(argv[a]));
        dea_ctl_reset(&s, 0.0);
        for (k = 0; k < 100; k++) u = dea_ctl_step(&s, 0.0, 1e-2, 0.0, 0.0);
        printf("%d %.17g\n", r, u);
    }
    return 0;
}
"""


def test_an_axis_the_export_does_not_have_commands_0_kV_and_init_says_so(tmp_path: Path) -> None:
    """A 2-DOF export with a higher limit on x than y: axis 2 or -1 (an off-by-one) is refused by init (-1) and
    every step of it is 0 kV, never axis 0's law and limit; axes 0 and 1 run with their own limits (a reference
    far beyond reach: each at its limit)."""
    case = load_case(case="2dof", overrides=["axes.0.voltage_limit_kv=5.0"])
    for name, text in controller_sources(case, "eerlsmc").items():
        (tmp_path / name).write_text(text)
    (tmp_path / "main.c").write_text("#include <stdlib.h>\n" + AXIS_HARNESS)
    cmd = [str(CC), *FLAGS, "main.c", "dea_controller.c", "-lm", "-o", str(tmp_path / "axes")]
    res = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    out = subprocess.run([str(tmp_path / "axes"), "0", "1", "2", "-1"], capture_output=True, text=True, timeout=30)
    rows = [line.split() for line in out.stdout.splitlines()]
    assert [r[0] for r in rows] == ["0", "0", "-1", "-1"]
    assert [float(r[1]) for r in rows] == [5.0, 4.0, 0.0, 0.0]


@pytest.mark.parametrize("flag", ["-ffast-math", "-Ofast", "-ffinite-math-only"])
def test_the_controller_refuses_to_build_where_nan_and_infinity_are_assumed_away(tmp_path: Path, flag: str) -> None:
    """Those flags fold the clamp's NaN / infinity tests away (a NaN U^2 then reaches the amplifier): an #error."""
    for name, text in controller_sources(load_case(case="conical"), "eerlsmc").items():
        (tmp_path / name).write_text(text)
    cmd = [str(CC), "-std=c99", flag, "-c", "dea_controller.c", "-o", "ctl.o"]
    res = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert res.returncode != 0 and "needs IEEE arithmetic" in res.stderr, res.stderr
