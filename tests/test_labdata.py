"""A lab's own data for `dea identify --data`: delimited text in its dialects (``,`` ``;`` tab, decimal comma, a
units header), roles found by name or mapped by ``--columns``, MATLAB .mat (v5, v7.3, the dSPACE layout), LabVIEW
.tdms, and records at their own uniform rate identified at that rate; every bad file one clear error."""

from __future__ import annotations

import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pytest
import scipy.io
import yaml
from typer.testing import CliRunner

from dea_cli.cli import app
from dea_cli.config import CaseConfig, load_case
from dea_cli.errors import DataError
from dea_cli.identify.fitting import Record, loss, predictions, search_space
from dea_cli.identify.search import SearchOptions, identify_records
from dea_cli.io.sources import experiments_from_lab_file
from dea_cli.model.integration import simulate_states
from dea_cli.signals.excitation import sinusoid_voltage
from dea_cli.workflows.identify import parameter_space

TS = 1e-3
CONICAL = load_case(case="conical")
runner = CliRunner()


def _record(
    case: CaseConfig = CONICAL, Ts: float = TS, plan: tuple[tuple[float, float], ...] = ((2.0, 1.0),), axis: int = 0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """t (s), u (kV) and x (m) of eq. (32) at (frequency, seconds) each, simulated from the case's model at ``Ts``
    with 0.5 um of sensor noise (seeded)."""
    si = case.experiments.sinusoid
    u = np.concatenate([sinusoid_voltage(np.arange(round(d / Ts)) * Ts, si.B1, si.B2, f) for f, d in plan])
    x = simulate_states(case.axes[axis].model.parameters(), u, Ts)[:-1, 0]
    x = x + np.random.default_rng(axis).normal(0.0, 5e-7, len(u))
    return np.arange(len(u)) * Ts, u, x


T, U, X = _record()


def _table(
    path: Path, header: list[str], cols: list[np.ndarray], *, sep: str = ",", decimal: str = ".", **kw: Any
) -> Path:
    """A text table in a dialect: ``sep``, ``decimal``, ``encoding``, ``bom``, lines ``before`` the header."""
    rows = [sep.join(f"{v:.9g}".replace(".", decimal) for v in row) for row in zip(*cols)]
    text = kw.get("before", "") + "\n".join([sep.join(header), *rows]) + "\n"
    path.write_bytes((b"\xef\xbb\xbf" if kw.get("bom") else b"") + text.encode(kw.get("encoding", "utf-8")))
    return path


def _read(path: Path, case: CaseConfig = CONICAL, **kw: Any) -> dict[str, list[Record]]:
    return experiments_from_lab_file(path, case, **kw)


def _same(rec: Record, u: np.ndarray = U, x: np.ndarray = X, Ts: float = TS) -> None:
    assert rec.Ts == Ts
    np.testing.assert_allclose(rec.u, u, rtol=1e-7)
    np.testing.assert_allclose(rec.x, x, rtol=1e-7, atol=1e-12)


def _error(result: Any, *fragments: str) -> str:
    """Exit code 2 and one `error:` message (no traceback) holding each fragment (whitespace ignored)."""
    out = result.output
    assert result.exit_code == 2, (result.exit_code, out)
    assert "Traceback" not in out and out.count("error: ") == 1, out
    for f in fragments:
        assert "".join(f.split()) in "".join(out.split()), (f, out)
    return out


# ---------------------------------------------------------------------------------------------- delimited text


@pytest.mark.parametrize(
    ("header", "scales", "dialect"),
    [
        (["t", "u", "x"], (1, 1, 1), {}),
        (
            ["Time (s)", "Voltage (kV)", "Laser displacement (mm)"],
            (1, 1, 1e3),
            {"sep": ";", "decimal": ",", "bom": True},
        ),
        (
            ["Zeit [ms]", "Spannung [V]", "Weg [µm]"],
            (1e3, 1e3, 1e6),
            {"sep": "\t", "decimal": ",", "encoding": "cp1252"},
        ),
        (["t [ms]", "U [V]", "x [mm]"], (1e3, 1e3, 1e3), {"sep": ", "}),
        (["t_s", "u_kV", "x_mm"], (1, 1, 1e3), {"sep": ";", "before": "sep=;\n"}),
        (["time", "U", "position"], (1, 1, 1), {"sep": "\t"}),
    ],
    ids=["plain", "semicolon-decimal-comma-units", "tab-cp1252-um", "comma-space-brackets", "excel-sep-line", "tab"],
)
def test_text_dialects_and_units_headers_are_read(
    tmp_path: Path, header: list[str], scales: tuple[float, float, float], dialect: dict[str, Any]
) -> None:
    p = _table(tmp_path / "lab.csv", header, [T * scales[0], U * scales[1], X * scales[2]], **dialect)
    _same(_read(p)["x"][0])


def test_columns_map_roles_by_index_or_name_and_ambiguity_says_so(tmp_path: Path) -> None:
    header = ["Time (s)", "Voltage command (kV)", "Voltage measured (kV)", "Laser (mm)"]
    p = _table(tmp_path / "two_u.csv", header, [T, U + 0.5, U, X * 1e3], sep=";", decimal=",")
    with pytest.raises(DataError, match=re.escape("2 columns could be u (voltage): 1 'Voltage command (kV)', 2 'Vol")):
        _read(p)
    _same(_read(p, columns="u=2")["x"][0])
    _same(_read(p, columns="t=0,u=Voltage measured (kV),x='Laser (mm)'")["x"][0])
    _same(_read(p, columns="u=voltage measured")["x"][0])  # any case, without the unit
    odd = _table(tmp_path / "odd.csv", ["Zeitstempel", "Kanal 1 (V)", "Kanal 2 (mm)"], [T, U * 1e3, X * 1e3])
    with pytest.raises(
        DataError, match=r"missing column\(s\) t, u, x; .* the columns are 0 'Zeitstempel', 1 'Kanal 1 \(V\)'"
    ):
        _read(odd)
    _same(_read(odd, columns="t=0,u=1,x=2")["x"][0])


@pytest.mark.parametrize(
    ("columns", "message"),
    [
        ("q=1", "--columns 'q=1': no role 'q'; the roles are t, u, x; give ROLE=NAME or ROLE=INDEX"),
        ("x", "--columns 'x': 'x' is not ROLE=NAME or ROLE=INDEX"),
        ("x=1,x=2", "--columns 'x=1,x=2': x is given twice"),
        ("x=7", "two_u.csv: --columns x=7: the file has 4 columns (indices 0 to 3): 0 'Time (s)'"),
        ("x=Nope", "two_u.csv: --columns x=Nope: no column named 'Nope'; the columns are 0 'Time (s)'"),
        ("u=2,x=2", "two_u.csv: column 2 'Voltage measured (kV)' is given for u and x; one each"),
    ],
    ids=["unknown-role", "no-equals", "twice", "index-beyond", "unknown-name", "one-column-for-two"],
)
def test_bad_mappings_name_the_file_the_option_and_what_is_allowed(tmp_path: Path, columns: str, message: str) -> None:
    header = ["Time (s)", "Voltage command (kV)", "Voltage measured (kV)", "Laser (mm)"]
    p = _table(tmp_path / "two_u.csv", header, [T, U + 0.5, U, X * 1e3])
    with pytest.raises(DataError, match=re.escape(message)):
        _read(p, columns=columns)


def test_a_table_without_a_header_is_read_by_index_and_units_are_checked(tmp_path: Path) -> None:
    p = tmp_path / "bare.csv"
    p.write_text("".join(f"{a:.9g};{b:.9g};{c:.9g}\n".replace(".", ",") for a, b, c in zip(T, U, X * 1e3)))
    with pytest.raises(
        DataError, match=re.escape("has no header row; give every column by index: --columns t=0,u=1,x=2")
    ):
        _read(p)
    _same(_read(p, columns="t=0,u=1,x=2", x_unit="mm")["x"][0])
    volts = _table(tmp_path / "v.csv", ["t", "u", "Laser (V)"], [T, U, X * 1e3])
    with pytest.raises(
        DataError, match=re.escape("'Laser (V)' (x, displacement) is in 'V'; x may be in m, mm, um; conv")
    ):
        _read(volts)
    keyence = _table(tmp_path / "k.csv", ["t", "u", "Laser (Keyence)"], [T, U, X * 1e3])
    _same(_read(keyence, x_unit="mm")["x"][0])  # a word in brackets that is no unit: the name of the sensor
    pct = _table(tmp_path / "p.csv", ["t", "Voltage [%]", "x"], [T, U, X])
    with pytest.raises(DataError, match=re.escape("'Voltage [%]' (u, voltage) is in '%'; u may be in kV, V")):
        _read(pct)


def test_two_axes_follow_the_per_axis_names(tmp_path: Path) -> None:
    case = load_case(case="2dof")
    (t, ux, xx), (_, uy, xy) = (_record(case, axis=i) for i in (0, 1))
    export = _table(
        tmp_path / "e.csv", ["t_s", "u_x_kV", "x_x_mm", "u_y_kV", "x_y_mm"], [t, ux, xx * 1e3, uy, xy * 1e3]
    )
    lab = _table(
        tmp_path / "l.csv",
        ["Time (s)", "Voltage X (kV)", "Laser X (mm)", "Voltage Y (kV)", "Laser Y (mm)"],
        [t, ux, xx * 1e3, uy, xy * 1e3],
        sep=";",
        decimal=",",
    )
    for p in (export, lab):
        got = _read(p, case)
        _same(got["x"][0], ux, xx)
        _same(got["y"][0], uy, xy)
    swapped = _read(lab, case, columns="u_x=3,x_x=4,u_y=1,x_y=2")
    _same(swapped["x"][0], uy, xy)
    with pytest.raises(DataError, match=re.escape("no role 'u'; the roles are t, u_x, x_x, u_y, x_y")):
        _read(lab, case, columns="u=1")


# --------------------------------------------------------------------------------------------------- MATLAB


def _dspace_struct(t: np.ndarray, u: np.ndarray, x_mm: np.ndarray) -> dict[str, Any]:
    """A ControlDesk export: X the time, Y(i) the signals (an extra one), as scipy.io.savemat writes structs."""
    y = np.zeros((1, 3), dtype=[("Name", "O"), ("Type", "O"), ("Data", "O"), ("Unit", "O"), ("XIndex", "O")])
    y[0, 0] = ("Model Root/Controller/u_ref", "Signal", U[None, :] * 0.9, "", 1)
    y[0, 1] = ("Model Root/Amplifier/HV voltage", "Signal", u[None, :], "kV", 1)
    y[0, 2] = ("Model Root/Keyence/Laser displacement", "Signal", x_mm[None, :], "mm", 1)
    x = np.zeros((1, 1), dtype=[("Name", "O"), ("Type", "O"), ("Data", "O"), ("Unit", "O")])
    x[0, 0] = ("Time", "Time", t[None, :], "s")
    return {"X": x, "Y": y, "Description": "capture of the conical DEA"}


def test_mat_v5_variables_matrices_and_the_dspace_layout(tmp_path: Path) -> None:
    plain = tmp_path / "plain.mat"
    scipy.io.savemat(plain, {"t": T[:, None], "u": U[None, :], "x": X * 1e3, "Ts": TS})
    _same(_read(plain, x_unit="mm")["x"][0])
    matrix = tmp_path / "matrix.mat"
    scipy.io.savemat(matrix, {"data": np.column_stack([T, U, X]), "note": "t, u, x"})
    _same(_read(matrix, columns="t=data(:,1),u=data(:,2),x=2")["x"][0])
    dspace = tmp_path / "capture.mat"
    scipy.io.savemat(dspace, {"exp1": _dspace_struct(T, U, X * 1e3)})
    _same(_read(dspace)["x"][0])  # t: X named Time; u, x by their names' role words, x in its Unit
    _same(_read(dspace, columns="u=Y(2),x=Model Root/Keyence/Laser displacement")["x"][0])
    with pytest.raises(DataError, match=re.escape("variable 1 'Model Root/Controller/u_ref' is given for u and x")):
        _read(dspace, columns="u=Y(1),x=Y(1)")


def _mat73(path: Path, build: Callable[[h5py.File], None]) -> Path:
    """A MATLAB v7.3 file: HDF5 after a 512-byte MATLAB header, arrays transposed as MATLAB stores them."""
    with h5py.File(path, "w", userblock_size=512) as f:
        build(f)
    head = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Mon Jan  1 00:00:00 2024 HDF5 schema 1.00 ."
    with open(path, "r+b") as fh:
        fh.write(head.ljust(116, b" ") + b"\x00" * 8 + b"\x00\x02IM")
    return path


def _h5(parent: h5py.Group, name: str, value: np.ndarray | str) -> h5py.Dataset:
    """One MATLAB value: a double array (MATLAB's shape, stored transposed) or a 1 x n char."""
    if isinstance(value, str):
        d = parent.create_dataset(name, data=np.array([[ord(c)] for c in value], dtype=np.uint16))
        d.attrs["MATLAB_class"], d.attrs["MATLAB_int_decode"] = np.bytes_("char"), 2
        return d
    d = parent.create_dataset(name, data=np.asarray(value, dtype=float).T)
    d.attrs["MATLAB_class"] = np.bytes_("double")
    return d


def _dspace_v73(f: h5py.File) -> None:
    exp = f.create_group("exp1")
    exp.attrs["MATLAB_class"] = np.bytes_("struct")
    x = exp.create_group("X")
    x.attrs["MATLAB_class"] = np.bytes_("struct")
    _h5(x, "Name", "Time")
    _h5(x, "Data", T[None, :])
    refs = f.create_group("#refs#")
    signals = [("Model Root/Amplifier/HV voltage", U), ("Model Root/Keyence/Laser displacement", X * 1e3)]
    fields = {"Name": [_h5(refs, f"n{i}", n).ref for i, (n, _) in enumerate(signals)]}
    fields["Data"] = [_h5(refs, f"d{i}", s[None, :]).ref for i, (_, s) in enumerate(signals)]
    fields["Unit"] = [_h5(refs, f"u{i}", unit).ref for i, unit in enumerate(["kV", "mm"])]
    y = exp.create_group("Y")
    y.attrs["MATLAB_class"] = np.bytes_("struct")
    for k, r in fields.items():
        y.create_dataset(k, data=np.array(r, dtype=h5py.ref_dtype)[:, None])  # 1 x 2, stored transposed


def test_mat_v73_by_h5py_transposed_as_matlab_stores_it(tmp_path: Path) -> None:
    _same(_read(_mat73(tmp_path / "capture.mat", _dspace_v73))["x"][0])

    def matrix(f: h5py.File) -> None:
        _h5(f, "data", np.column_stack([T, U, X]))  # N x 3 in MATLAB: (3, N) in the file

    p = _mat73(tmp_path / "matrix.mat", matrix)
    with h5py.File(p) as f:
        assert f["data"].shape == (3, len(T))
    _same(_read(p, columns="t=0,u=1,x=2")["x"][0])
    bad = tmp_path / "bad.mat"
    bad.write_bytes(b"not a mat file at all" * 10)
    with pytest.raises(DataError, match=re.escape("bad.mat: not a MATLAB .mat file")):
        _read(bad)


# ------------------------------------------------------------------------------------------------- LabVIEW


def _tdms(path: Path, channels: list[tuple[str, str, np.ndarray, dict[str, Any]]]) -> Path:
    from nptdms import ChannelObject, GroupObject, TdmsWriter

    with TdmsWriter(str(path)) as w:
        groups = [GroupObject(g) for g in dict.fromkeys(c[0] for c in channels)]
        w.write_segment([*groups, *(ChannelObject(g, n, d, properties=p) for g, n, d, p in channels)])
    return path


def test_tdms_channels_by_name_with_the_waveform_time_or_a_time_channel(tmp_path: Path) -> None:
    pytest.importorskip("nptdms")
    wf = {"wf_increment": TS, "wf_start_offset": 0.0}
    waveform = _tdms(
        tmp_path / "wf.tdms",
        [
            ("Measurement", "HV Voltage", U, {"unit_string": "kV", **wf}),
            ("Measurement", "Laser", X * 1e3, {"unit_string": "mm", **wf}),
        ],
    )
    _same(_read(waveform)["x"][0])
    timed = _tdms(
        tmp_path / "timed.tdms",
        [("Data", "Time", T, {"unit_string": "s"}), ("Data", "AI0", U * 1e3, {}), ("Data", "AI1", X * 1e3, {})],
    )
    with pytest.raises(DataError, match=re.escape("missing channel(s) u, x; needs t, u, x")):
        _read(timed)
    _same(_read(timed, columns="u=Data/AI0,x=AI1", u_unit="V", x_unit="mm")["x"][0])


def test_tdms_without_nptdms_says_how_to_install_it(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    p = tmp_path / "lab.tdms"
    p.write_bytes(b"TDSm")
    monkeypatch.setitem(sys.modules, "nptdms", None)
    res = runner.invoke(app, ["identify", "--case", "conical", "--data", str(p), "--out", str(tmp_path / "o")])
    _error(res, 'lab.tdms: reading LabVIEW .tdms files needs npTDMS: pip install "dea-cli[tdms]"')
    assert not (tmp_path / "o").exists()


# ------------------------------------------------------------------------------------------------ sample times


def _writers() -> dict[str, Callable[[Path, np.ndarray], Path]]:
    def csv(d: Path, t: np.ndarray) -> Path:
        return _table(d / "r.csv", ["Time (s)", "Voltage (kV)", "x (mm)"], [t, U, X * 1e3], sep=";", decimal=",")

    def mat(d: Path, t: np.ndarray) -> Path:
        scipy.io.savemat(d / "r.mat", {"exp1": _dspace_struct(t, U, X * 1e3)})
        return d / "r.mat"

    def tdms(d: Path, t: np.ndarray) -> Path:
        return _tdms(d / "r.tdms", [("g", "Time", t, {}), ("g", "Voltage", U, {}), ("g", "Laser", X, {})])

    return {"csv": csv, "mat": mat, "tdms": tdms}


@pytest.mark.parametrize("fmt", ["csv", "mat", "tdms"])
def test_times_not_uniform_or_going_back_are_refused_naming_the_row(tmp_path: Path, fmt: str) -> None:
    if fmt == "tdms":
        pytest.importorskip("nptdms")
    write = _writers()[fmt]
    jitter = T.copy()
    jitter[50] += 0.3 * TS
    with pytest.raises(
        DataError, match=r"sample times are not uniform: t steps by 0\.0013 s at row 51 \(0\.049 s, then"
    ):
        _read(write(tmp_path, jitter))
    back = T.copy()
    back[50] = back[48]
    with pytest.raises(DataError, match=re.escape("t decreases at row 51 (0.049 s, then 0.048 s); t must increase")):
        _read(write(tmp_path, back))
    _same(_read(write(tmp_path, T + 12.5))["x"][0])  # a clock that started earlier is fine


@pytest.mark.parametrize(
    ("step", "message"),
    [
        (1.0, "t steps by 1 s, 1000 times the config's rig.Ts = 0.001 s (at most 10 times); t looks like millisec"),
        (0.05, "t steps by 0.05 s, 50 times the config's rig.Ts = 0.001 s (at most 10 times); record faster, or give "
         "--set rig.Ts=0.05 to fit at this step anyway"),
    ],
    ids=["ms-as-s", "coarse"],
)  # fmt: skip
def test_records_far_slower_than_the_config_say_what_to_do(tmp_path: Path, step: float, message: str) -> None:
    p = _table(tmp_path / "slow.csv", ["t", "u", "x"], [np.arange(len(U)) * step, U, X])
    with pytest.raises(DataError, match=re.escape(message)):
        _read(p)


def test_a_record_at_its_own_rate_is_identified_at_that_rate(tmp_path: Path) -> None:
    """A 2 kHz record of the conical model, read with the config's Ts of 1 ms, keeps its 0.5 ms: the model
    simulated at it explains the record to the noise (at 1 ms it would not), and a search finds p and c."""
    t, u, x = _record(Ts=5e-4, plan=((1.0, 2.0), (5.0, 1.0)))
    p = _table(tmp_path / "fast.csv", ["Time (ms)", "Voltage (kV)", "x (mm)"], [t * 1e3, u, x * 1e3], sep="\t")
    (rec,) = _read(p)["x"]
    assert rec.Ts == 5e-4 and len(rec.u) == 6000
    full = parameter_space(CONICAL, 0)
    truth = dict(zip(full.free, full.free_values_of(CONICAL.axes[0].model.parameters())))
    fixed = {**full.fixed, **{k: v for k, v in truth.items() if k not in ("p", "c")}}
    space = search_space(fixed, CONICAL.identify.bounds.model_dump())
    at_truth = np.array([[truth[k] for k in space.free]])
    floor = (5e-7 / rec.span) ** 2  # eq. (33) of a model without error: the noise over the range, squared
    assert loss(space, [rec], at_truth)[0] < 1.5 * floor
    assert loss(space, [Record("as if 1 ms", u, x, TS)], at_truth)[0] > 100 * floor
    res = identify_records(space, [rec], SearchOptions(trials=16, batch=8, refine_starts=1, refine_max_nfev=40))
    got = dict(zip(space.free, res.free_values))
    assert got["p"] == pytest.approx(truth["p"], rel=0.01) and got["c"] == pytest.approx(truth["c"], rel=0.01)
    slow = Record("1 kHz", U, X, TS)  # records at two rates in one call: each simulated at its own
    both = predictions(space, [rec, slow], at_truth)
    for r, p_ in zip([rec, slow], both):
        np.testing.assert_array_equal(p_, predictions(space, [r], at_truth)[0])


# ----------------------------------------------------------------------------------------------- the command


@pytest.mark.slow
def test_cli_identifies_a_semicolon_decimal_comma_csv_at_its_own_rate(tmp_path: Path) -> None:
    t, u, x = _record(Ts=5e-4, plan=((1.0, 3.0), (5.0, 1.0)))
    header = ["Time (s)", "Voltage (kV)", "Laser displacement (mm)"]
    p = _table(tmp_path / "lab.csv", header, [t, u, x * 1e3], sep=";", decimal=",", bom=True)
    out = tmp_path / "out"
    args = ["identify", "--case", "conical", "--data", str(p), "--trials", "8", "--no-plot", "--out", str(out)]
    res = runner.invoke(app, [*args, "--set", "identify.refine_starts=1", "--set", "identify.refine_max_nfev=60"])
    assert res.exit_code == 0, res.output
    assert (
        "axis x: records at 2000 Hz (Ts = 0.0005 s), the model simulated at that rate (rig.Ts is 0.001 s)"
        in " ".join(res.output.split())
    )
    model = yaml.safe_load(next(out.glob("*.model.yaml")).read_text())["axes"][0]["model"]
    truth = CONICAL.axes[0].model
    assert model["p"] == pytest.approx(truth.p, rel=0.02) and model["c"] == pytest.approx(truth.c, rel=0.02)
    bad = runner.invoke(app, [*args[:5], "--columns", "t=0,u=1,x=5", "--out", str(tmp_path / "o2")])
    _error(bad, "lab.csv: --columns x=5: the file has 3 columns (indices 0 to 2): 0 'Time (s)'")
    assert not (tmp_path / "o2").exists()
