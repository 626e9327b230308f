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
