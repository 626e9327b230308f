"""Runs and identifications as pandas DataFrames and xarray trees: the same samples, units and attributes as the
run in memory and its run file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fastcases import SINUSOID_1S

import dea_cli as dea
from dea_cli.workflows.identify import IdentifyReport

pd = pytest.importorskip("pandas", reason="the frames extra")  # installed by the dev extra, so CI runs these
xr = pytest.importorskip("xarray", reason="the frames extra")


@pytest.fixture(scope="module")
def two_axes(tmp_path_factory: pytest.TempPathFactory) -> dea.Run:
    """Sinusoids on both axes of the 2-DOF DEA, written to a run file and read back."""
    path = tmp_path_factory.mktemp("frames") / "sin.h5"
    dea.run_sinusoid(dea.load_case(case="2dof", overrides=SINUSOID_1S), [1.0, 2.0], path=path)
    return dea.read_run(path)


@pytest.fixture(scope="module")
def identified(conical_identification: IdentifyReport) -> IdentifyReport:
    """The session's short identification of the conical DEA (conftest.py), shared with the figure tests."""
    return conical_identification


def test_a_runs_dataframe_holds_every_sample_by_segment_and_time(two_axes: dea.Run) -> None:
    df = two_axes.to_dataframe()
    assert list(df.index.names) == ["segment", "t"]
    assert len(df) == sum(s.n_samples for s in two_axes.segments)
    seg = two_axes.segments[1]
    part = df.loc[seg.name]
    for j, axis in enumerate(two_axes.channels):
        np.testing.assert_array_equal(part[f"x_{axis}"].to_numpy(), seg.column("x", j))
        np.testing.assert_array_equal(part[f"u_{axis}"].to_numpy(), seg.column("u", j))
    Ts = two_axes.attrs["Ts"]
    np.testing.assert_allclose(part.index.to_numpy()[:3], [0.0, Ts, 2 * Ts])
    assert df.attrs["units"]["x_x"] == seg.units["x"] == "m"
    assert df.attrs["kind"] == "sinusoid" and df.attrs["case"] == "2dof"


def test_a_runs_xarray_tree_has_a_node_per_segment_with_units(two_axes: dea.Run) -> None:
    tree = two_axes.to_xarray()
    assert tree.attrs["case"] == "2dof" and tree.attrs["status"] == "complete"
    assert sorted(tree.children) == sorted(s.name for s in two_axes.segments)
    seg = two_axes.segments[0]
    ds = tree[seg.name].to_dataset()
    assert ds["x"].dims == ("t", "channel") and list(ds["channel"].values) == two_axes.channels
    np.testing.assert_array_equal(ds["x"].sel(channel="y").values, seg.column("x", 1))
    assert ds["x"].attrs["units"] == "m" and ds["t"].attrs["units"] == "s"
    assert ds.attrs["frequency_hz"] == seg.attrs["frequency_hz"]


def test_a_tree_is_written_as_netcdf_and_read_back(two_axes: dea.Run, tmp_path: Path) -> None:
    pytest.importorskip("h5netcdf", reason="netCDF through h5py")
    tree = two_axes.to_xarray()
    tree.to_netcdf(tmp_path / "run.nc", engine="h5netcdf")
    back = xr.open_datatree(tmp_path / "run.nc", engine="h5netcdf")
    name = two_axes.segments[0].name
    np.testing.assert_array_equal(back[name]["x"].values, tree[name]["x"].values)


@pytest.mark.slow
def test_an_identifications_parameters_and_trials_as_dataframes(identified: IdentifyReport) -> None:
    ident = identified.results[0]
    params = ident.to_dataframe()
    assert list(params.index) == list(ident.space.free)
    np.testing.assert_array_equal(params["value"].to_numpy(), ident.free_values)
    assert params.loc["p", "unit"] == "N/m" and params.loc["tau1", "unit"] == "s"
    det = params[params["determined"]]
    assert len(det) and (det["low95"] <= det["value"]).all() and (det["value"] <= det["high95"]).all()
    assert params[~params["determined"]]["low95"].isna().all()
    trials = ident.trials_to_dataframe()
    assert list(trials.columns) == [*ident.space.free, "loss"]
    assert len(trials) == len(ident.trial_losses) and trials["loss"].is_monotonic_increasing
    np.testing.assert_array_equal(trials.iloc[0][list(ident.space.free)].to_numpy(), ident.search_values)
