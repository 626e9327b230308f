"""The figures and the terminal tables are readable: figure numbers said once, panels titled in words, every
data line named, sizes within about 1800 px and an aspect of at most 3, text of at least 8 pt, the sweep's
frequency axis labelled between the decades and every resonance marked, the hysteresis loop without the start
from rest; the result tables fit 80 columns with no cell wrapped or cut, and the parameter table has units."""

from __future__ import annotations

import re
from collections.abc import Iterator

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest
from fastcases import FIGURES_QUICK
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.text import Text
from rich.console import Console

import dea_cli as dea
from dea_cli.cli import tables as T
from dea_cli.identify.space import parameter_names
from dea_cli.report.figures import (
    TrackingRow,
    identify_figures,
    response_figure,
    run_figures,
    sinusoid_figure,
    sweep_figure,
    track_figures,
    tracking_figure,
)
from dea_cli.report.figures.characterize import loop_span
from dea_cli.signals.analysis import cycle_bounds
from dea_cli.workflows.characterize import sinusoid_summary, sweep_summary
from dea_cli.workflows.control import ControlRow
from dea_cli.workflows.identify import IdentifyReport
from dea_cli.workflows.track import run_track

DPI = 110  # the default of `dea plot` and of save_figure
QUICK = FIGURES_QUICK


@pytest.fixture(scope="module")
def sweep() -> dea.Run:
    """The conical sweep on the lab profile: two resonances (near 3 and 7 Hz)."""
    return dea.run_sweep(dea.load_case(case="conical", overrides=["plant.profile=lab"]))


@pytest.fixture(scope="module")
def sinusoids_2dof() -> dea.Run:
    """The 2-DOF eq. (32) records at the identify frequencies and the held-out 2 Hz (3 cycles at 0.1 Hz)."""
    return dea.run_sinusoid(dea.load_case(case="2dof"), [0.1, 1.0, 2.0, 5.0, 10.0])


@pytest.fixture(scope="module")
def sinusoid_quick() -> dea.Run:
    """Two cycles at 0.1 Hz (the quick reproduction's records), five at 1 Hz."""
    return dea.run_sinusoid(dea.load_case(case="conical", overrides=QUICK), [0.1, 1.0])


@pytest.fixture(scope="module")
def tracks() -> dict[str, dea.Run]:
    """A 1-DOF triangle and a 2-DOF circle tracked with the EERLSMC."""
    one = run_track(dea.load_case(case="conical", overrides=QUICK), "triangle")
    two = run_track(dea.load_case(case="2dof", overrides=QUICK), "circle")
    return {"conical": one.run, "2dof": two.run}


@pytest.fixture(scope="module")
def identified(conical_identification: IdentifyReport) -> IdentifyReport:
    """A short identification of the conical DEA: four fitted sinusoids, 2 Hz and the sweep held out (the
    session's, conftest.py: the QUICK records here, one refined start, 8 trials)."""
    return conical_identification


def _tracking_rows(n: int) -> list[TrackingRow]:
    t = np.arange(3000) * 1e-3
    x_r = 1e-3 * (1 + np.sin(2 * np.pi * t))
    return [TrackingRow(f"{k + 1} Hz", t, x_r, x_r + 1e-6 * np.cos(9 * t), 2 + np.sin(t), 1000) for k in range(n)]


@pytest.fixture(scope="module")
def figures(
    sweep: dea.Run,
    sinusoids_2dof: dea.Run,
    sinusoid_quick: dea.Run,
    tracks: dict[str, dea.Run],
    identified: IdentifyReport,
) -> Iterator[dict[str, Figure]]:
    """Every kind of figure, by a name for the failure messages."""
    one, two = tracks["conical"], tracks["2dof"]
    out = {"fig6": sweep_figure(sweep), "fig7-2dof": sinusoid_figure(sinusoids_2dof)}
    out["fig7-conical"] = sinusoid_figure(sinusoid_quick)
    for f in identify_figures(identified.run):
        out[f"identify-{f.get_label()}"] = f
    out["fig12"] = track_figures(one, None, "conical: EERLSMC, triangle (Fig. 12)")[0]
    fig13 = track_figures(two, None, "2dof: EERLSMC, circle (Fig. 13)")
    out["fig13-tracking"], out["fig13-xy"] = fig13
    out["track-tracking"], out["track-xy"] = run_figures(two)
    out["fig10-4-rows"] = tracking_figure(_tracking_rows(4), "conical axis x: eerlsmc (Figs. 10, 11)")
    t = np.arange(1000) * 1e-3
    out["response"] = response_figure(t, 1e-3 * np.sin(t), 2 + np.sin(t))
    for f in out.values():
        f.tight_layout()
        f.canvas.draw()
    yield out
    plt.close("all")


def _titles(fig: Figure) -> list[str]:
    sup = fig._suptitle.get_text() if fig._suptitle is not None else ""
    return [sup, *(ax.get_title(loc) for ax in fig.axes for loc in ("left", "center", "right"))]


def _data_lines(ax: Axes) -> Iterator[matplotlib.lines.Line2D]:
    """The lines that draw data (not a marker line such as axvline / axhline, of two points)."""
    return (ln for ln in ax.get_lines() if len(np.atleast_1d(ln.get_xdata())) > 2)


@pytest.mark.slow
def test_a_figure_says_its_number_once(figures: dict[str, Figure]) -> None:
    for name, fig in figures.items():
        if name == "response":
            continue
        said = [m for t in _titles(fig) for m in re.findall(r"\(Figs?\. [^)]*\)", t)]
        assert len(said) == 1, f"{name}: {_titles(fig)}"
    assert figures["fig13-xy"]._suptitle.get_text() == "2dof: EERLSMC, circle (Fig. 13)"
    assert figures["track-tracking"]._suptitle.get_text().endswith("(Figs. 10, 11)")
    assert figures["track-xy"]._suptitle.get_text().endswith("(Fig. 13)")


@pytest.mark.slow
def test_fit_panels_are_titled_in_words(figures: dict[str, Figure]) -> None:
    titles = [ax.get_title("right") for ax in figures["identify-fit_x"].axes if ax.get_title("right")]
    assert titles == [
        "axis x, 0.1 Hz, fitted record",
        "axis x, 1 Hz, fitted record",
        "axis x, 5 Hz, fitted record",
        "axis x, 10 Hz, fitted record",
        "axis x, 2 Hz, held out",
        "axis x, eq. (31) sweep, held out",
    ]
    for name, fig in figures.items():
        for t in _titles(fig):
            assert not re.search(r"\d{3}_|_fit_|validation_|sin_", t), f"{name}: a segment id in {t!r}"


@pytest.mark.slow
def test_every_data_line_is_named(figures: dict[str, Figure]) -> None:
    """In a legend, or the one line of its axes not in a legend, with a y label giving its unit."""
    for name, fig in figures.items():
        legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None] + fig.legends
        named = {t.get_text() for lg in legends for t in lg.get_texts()}
        for ax in fig.axes:
            bare = [ln for ln in _data_lines(ax) if ln.get_label() not in named]
            assert len(bare) <= 1, f"{name}: {len(bare)} lines without a legend in one panel"
            if bare:
                assert re.search(r"\(.+\)", ax.get_ylabel()), f"{name}: a line with no unit ({ax.get_ylabel()!r})"
    fit = figures["identify-fit_x"].axes[0].get_legend()
    assert "error (µm, right)" in [t.get_text() for t in fit.get_texts()]


@pytest.mark.slow
def test_figures_are_readable(figures: dict[str, Figure]) -> None:
    for name, fig in figures.items():
        w, h = fig.get_size_inches() * DPI
        assert w <= 1800 and h <= 1800, f"{name}: {w:.0f}x{h:.0f} px"
        assert max(w, h) / min(w, h) <= 3.0, f"{name}: {w:.0f}x{h:.0f} px"
        small = {t.get_text() for t in fig.findobj(Text) if t.get_visible() and t.get_text() and t.get_fontsize() < 8}
        assert not small, f"{name}: text under 8 pt: {sorted(small)[:5]}"
    w, h = figures["fig7-2dof"].get_size_inches() * DPI
    assert (round(w), round(h)) == (1760, 1540)  # was 2226x2970: 5 frequencies, the two axes side by side
    w, h = figures["fig12"].get_size_inches() * DPI
    assert (round(w), round(h)) == (1320, 726)  # was a 2200x363 strip


@pytest.mark.slow
def test_sweep_labels_its_frequencies_and_marks_every_resonance(sweep: dea.Run, figures: dict[str, Figure]) -> None:
    ax = figures["fig6"].axes[0]
    minor = {t.get_text().replace("\N{MINUS SIGN}", "-") for t in ax.xaxis.get_minorticklabels() if t.get_text()}
    assert {"0.5", "2", "3", "5"} <= minor, minor
    found = sweep_summary(sweep)[0]["resonances_hz"]
    assert len(found) == 2 and 2.5 < found[0] < 3.5 and 6 < found[1] < 7.5, found
    marked = [ln.get_xdata()[0] for ln in ax.get_lines() if len(ln.get_xdata()) == 2]
    assert np.allclose(marked, found)
    assert [t.get_text() for t in ax.texts] == [f" {f:.2f} Hz" for f in found]


@pytest.mark.slow
def test_the_loop_leaves_out_the_start_from_rest(
    sinusoid_quick: dea.Run, sinusoids_2dof: dea.Run, figures: dict[str, Figure]
) -> None:
    """The loop panel draws the last two whole cycles, never the first (two cycles: the second alone)."""
    for run, name, cols in ((sinusoid_quick, "fig7-conical", 2), (sinusoids_2dof, "fig7-2dof", 6)):
        axes = np.array(figures[name].axes).reshape(-1, cols)
        freqs = sorted({float(s.attrs["frequency_hz"]) for s in run.segments})
        for s in run.segments:
            f, Ts, i = float(s.attrs["frequency_hz"]), float(s.attrs["Ts"]), run.channels.index(s.attrs["axis"])
            u = s["u"][:, i]
            bounds = cycle_bounds(len(u), f, Ts)
            lo, hi, what = loop_span(len(u), f, Ts)
            assert lo >= bounds[1][0] and hi == bounds[-1][1]  # never the first cycle
            assert lo == (bounds[-2][0] if len(bounds) >= 3 else bounds[-1][0])
            ax = axes[freqs.index(f), 1 + i * 3]
            assert np.array_equal(ax.get_lines()[0].get_xdata(), u[lo:hi])
            assert ax.get_title() == f"hysteresis, {what}"
    assert np.array(figures["fig7-conical"].axes).reshape(-1, 2)[0, 1].get_title() == "hysteresis, last cycle"
    assert figures["fig7-2dof"].axes[1].get_title() == "hysteresis, last two cycles"


def _render(renderable: object, width: int) -> list[str]:
    con = Console(width=width, record=True, color_system=None)
    con.print(renderable)
    return con.export_text().splitlines()


def _on_one_line(lines: list[str], cells: tuple[str, ...]) -> bool:
    pattern = r"\s.*?".join(re.escape(c) for c in cells if c)
    return any(re.search(pattern, ln) for ln in lines)


def _fits(grid: T.Grid, width: int = 80) -> list[str]:
    lines = _render(grid, width)
    assert max(len(ln) for ln in lines) <= width, "\n".join(lines)
    assert "…" not in "\n".join(lines), "\n".join(lines)
    return lines


@pytest.mark.slow
def test_identify_tables_fit_80_columns_with_units(identified: IdentifyReport) -> None:
    errors, params = T.identify_tables(identified)
    lines = _fits(errors)
    assert all(_on_one_line(lines, r) for r in errors.rows), "\n".join(lines)
    assert "held out" in "\n".join(lines) and "000_" not in "\n".join(lines)
    lines = _fits(params)
    narrow = params.narrow
    assert isinstance(narrow, T.Grid) and "note" not in narrow.heads
    assert all(_on_one_line(lines, r) for r in narrow.rows), "\n".join(lines)  # a row a line: nothing wrapped
    text = " ".join(" ".join(lines).split())
    for unit in ("kg", "N/m", "N/m^2", "N s/m", "N/(kV^2 m^2)", "N/(kV^2 m)", "N/kV^2", " s "):
        assert unit in text, unit
    assert "notes: " in text and "fixed (scale of eq. 4): m" in text
    wide = _fits(params, 160)  # wide enough: the notes in their column, each on its row's line
    assert all(_on_one_line(wide, r) for r in params.rows), "\n".join(wide)
    assert any(" note " in ln for ln in wide[:6]) and "notes: " not in "\n".join(wide)


def test_parameter_units() -> None:
    expected = {"m": "kg", "p": "N/m", "q": "N/m^2", "eta0": "N s/m", "a": "N/(kV^2 m^2)", "b": "N/(kV^2 m)"}
    expected |= {"c": "N/kV^2", "k1": "N/m", "k4": "N/m", "eta2": "N s/m", "tau3": "s", "p + k1": "N/m"}
    expected |= {"eta0 + eta1": "N s/m", "cubic": "N/m^3", "mode_hz": "Hz"}
    for name, unit in expected.items():
        assert T.parameter_unit(name) == unit, name
    assert all(T.parameter_unit(n) for n in parameter_names(4, second_mode=True, cubic=True, hysteresis=True))


@pytest.mark.slow
def test_result_tables_fit_80_columns(sweep: dea.Run, sinusoids_2dof: dea.Run, tracks: dict[str, dea.Run]) -> None:
    grids = [T.sweep_table(sweep_summary(sweep), "conical: sweep")]
    grids.append(T.sinusoid_table(sinusoid_summary(sinusoids_2dof), "2dof: sinusoids"))
    grids += [T.track_table(tracks["conical"]), T.track_table(tracks["2dof"])]
    for g in grids:
        lines = _fits(g)
        assert all(_on_one_line(lines, r) for r in g.rows), "\n".join(lines)
    ctl = ("open loop", "eerlsmc:table_iii", "eerlsmc:retuned")
    rows = [
        ControlRow(a, f"2dof_{a}", f, c, 12.345, 6.789, 6.8e-5, 4.0e-5, 0.042, 7.47)
        for a in "xy"
        for f in (0.1, 1.0)
        for c in ctl
    ]
    wide = T.control_table(rows, "2dof")
    lines = _fits(wide)
    for part in wide.narrow.renderables:  # two tables: Table V's errors, then the coupling
        assert all(_on_one_line(lines, r) for r in part.rows), "\n".join(lines)
    one = T.control_table([ControlRow("x", "conical", 1.0, c, 0.44, 0.22, saturation=0.006) for c in ctl], "conical")
    lines = _fits(one)
    assert all(_on_one_line(lines, r) for r in one.rows), "\n".join(lines)
    assert any("paper e_rms" in ln for ln in _render(one, 160))  # wide: the headers on one line, as before
