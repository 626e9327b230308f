"""Characterization experiments (Section IV-B i): the eq. (31) sweep and the eq. (32) sinusoids.

An experiment is a list of segments (``.recording.SegmentPlan``), each a commanded voltage record, which
``.recording.record`` plays on the rig and records in a ``Run``.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ..config.case import CaseConfig
from ..errors import DeaError
from ..results import Run, Segment
from ..signals import analysis
from ..signals import excitation as signals
from .recording import Recording, SegmentPlan, record

if TYPE_CHECKING:
    from typing_extensions import Unpack

__all__ = [
    "run_sinusoid",
    "run_sweep",
    "sinusoid_plan",
    "sinusoid_summary",
    "sweep_plan",
    "sweep_summary",
]


def _excite(case: CaseConfig, axis: int, u: np.ndarray) -> np.ndarray:
    out = np.zeros((len(u), len(case.axes)))
    out[:, axis] = u
    return out


def _check_axes(case: CaseConfig, axes: Sequence[str] | None) -> None:
    names = [a.name for a in case.axes]
    unknown = [a for a in axes or () if a not in names]
    if unknown:
        raise DeaError(f"--axis {', '.join(unknown)}: no such axis in case {case.name}; its axes are {names}")


def sweep_plan(case: CaseConfig, axes: Sequence[str] | None = None) -> list[SegmentPlan]:
    """Eq. (31) on each axis in turn (the others at 0 kV)."""
    _check_axes(case, axes)
    sw = case.experiments.sweep
    t = signals.sample_times(sw.T, case.rig.Ts)
    u = signals.sweep_voltage(t, sw.A1, sw.A2, sw.f1, sw.f2, sw.T)
    return [
        SegmentPlan(
            f"sweep_{a.name}",
            _excite(case, i, u),
            {
                "kind": "sweep",
                "axis": a.name,
                "axis_key": case.axis_key(a),
                "A1": sw.A1,
                "A2": sw.A2,
                "f1": sw.f1,
                "f2": sw.f2,
                "T": sw.T,
            },
        )
        for i, a in enumerate(case.axes)
        if axes is None or a.name in axes
    ]


def sinusoid_plan(
    case: CaseConfig, frequencies: Sequence[float] | None = None, axes: Sequence[str] | None = None
) -> list[SegmentPlan]:
    """Eq. (32) at each frequency on each axis in turn (the others at 0 kV)."""
    _check_axes(case, axes)
    si = case.experiments.sinusoid
    plans = []
    for i, a in enumerate(case.axes):
        if axes is not None and a.name not in axes:
            continue
        for f in frequencies or si.frequencies_hz:
            t = signals.sample_times(si.duration(f), case.rig.Ts)
            u = signals.sinusoid_voltage(t, si.B1, si.B2, f)
            plans.append(
                SegmentPlan(
                    f"sin_{a.name}_{f:g}Hz",
                    _excite(case, i, u),
                    {
                        "kind": "sinusoid",
                        "axis": a.name,
                        "axis_key": case.axis_key(a),
                        "frequency_hz": float(f),
                        "B1": si.B1,
                        "B2": si.B2,
                    },
                )
            )
    return plans


def _others_peak(x: np.ndarray, i: int) -> float:
    """Largest |x| on the axes not excited (cross-coupling), m."""
    others = np.delete(x, i, axis=1)
    return float(np.max(np.abs(others))) if others.size else float("nan")


def _recorded(run: Run, kind: str) -> Iterator[tuple[Segment, int]]:
    """Segments of one kind that hold data, with the index of the excited axis."""
    names = run.channels
    for s in run.of_kind(kind):
        yield s, names.index(s.attrs["axis"])


def sinusoid_summary(run: Run) -> list[dict[str, Any]]:
    """Per segment: stroke, creep drift, hysteresis loop area, peak cross-coupling (SI units)."""
    rows = []
    for s, i in _recorded(run, "sinusoid"):
        f, Ts = s.attrs["frequency_hz"], s.attrs["Ts"]
        x, u = s["x"][:, i], s["u"][:, i]
        rows.append(
            {
                "axis": s.attrs["axis"],
                "frequency_hz": f,
                "stroke_m": analysis.stroke(x),
                "creep_m": analysis.creep_drift(x, f, Ts),
                "loop_area_kv_m": analysis.hysteresis_loop_area(u, x, f, Ts),
                "coupling_peak_m": _others_peak(s["x"], i),
                "u_max_kv": float(np.max(u)),
                "complete": bool(s.attrs.get("complete", False)),
            }
        )
    return rows


def sweep_summary(run: Run) -> list[dict[str, Any]]:
    """Per swept axis: the amplitude-frequency response, its peak and its resonances (SI units)."""
    rows = []
    for s, i in _recorded(run, "sweep"):
        a = s.attrs
        freq, amp = analysis.amplitude_frequency(s["t"], s["x"][:, i], a["f1"], a["f2"], a["T"])
        peak = int(np.argmax(amp)) if len(amp) else 0
        rows.append(
            {
                "axis": a["axis"],
                "freq_hz": freq,
                "amplitude_m": amp,
                "f_range_hz": (float(freq[0]), float(freq[-1])) if len(freq) else (float("nan"),) * 2,
                "peak_amplitude_m": float(amp[peak]) if len(amp) else float("nan"),
                "peak_freq_hz": float(freq[peak]) if len(freq) else float("nan"),
                "resonances_hz": analysis.resonances(freq, amp).tolist(),
                "coupling_peak_m": _others_peak(s["x"], i),
                "complete": bool(s.attrs.get("complete", False)),
            }
        )
    return rows


def run_sweep(
    case: CaseConfig,
    axes: Sequence[str] | None = None,
    *,
    allow_pull_in: bool = False,
    **recording: Unpack[Recording],
) -> Run:
    """The frequency sweep of eq. (31) on each axis in turn, the others at 0 kV (what `dea sweep` runs).

    Parameters
    ----------
    case : CaseConfig
        The case: its rig and ``experiments.sweep`` (A1, A2 in kV; f1, f2 in Hz; T in s).
    axes : sequence of str, optional
        Sweep only these axes.
    allow_pull_in : bool
        Play it even when its peak voltage comes within ``axes[].pull_in_margin`` of the model's pull-in voltage
        (refused before arming otherwise).
    **recording : Recording
        How the run is recorded: ``backend``, ``seed``, ``command``, ``path`` (an HDF5 file), ``subscribers``.

    Returns
    -------
    Run
        One segment per axis; ``.plot()`` draws Fig. 6, ``sweep_summary`` gives the amplitude-frequency
        response and its resonances.

    Examples
    --------
    >>> import dea_cli as dea
    >>> run = dea.run_sweep(dea.load_case(case="conical"))
    >>> [s.name for s in run.segments], run.segments[0]["x"].shape   # 150 s at 1 kHz, one axis
    (['000_sweep_x'], (150000, 1))

    See Also
    --------
    [`run_sinusoid`][dea_cli.run_sinusoid]: the eq. (32) records; [`Run`][dea_cli.Run]: what it returns.
    """
    return record(case, "sweep", sweep_plan(case, axes), allow_pull_in=allow_pull_in, **recording)


def run_sinusoid(
    case: CaseConfig,
    frequencies: Sequence[float] | None = None,
    axes: Sequence[str] | None = None,
    *,
    allow_pull_in: bool = False,
    **recording: Unpack[Recording],
) -> Run:
    """The sinusoidal voltages of eq. (32) at each frequency on each axis in turn (what `dea sinusoid` runs).

    Parameters
    ----------
    case : CaseConfig
        The case: its rig and ``experiments.sinusoid`` (B1, B2 in kV, cycles, shortest record in s).
    frequencies : sequence of float, optional
        Frequencies, Hz (default: the config's).
    axes : sequence of str, optional
        Excite only these axes.
    allow_pull_in : bool
        Play them even when their peak voltage comes within ``axes[].pull_in_margin`` of the model's pull-in
        voltage (refused before arming otherwise).
    **recording : Recording
        How the run is recorded: ``backend``, ``seed``, ``command``, ``path`` (an HDF5 file), ``subscribers``.

    Returns
    -------
    Run
        One segment per axis and frequency; ``.plot()`` draws Fig. 7, ``sinusoid_summary`` gives the
        stroke, creep and hysteresis of each record.

    Examples
    --------
    >>> import dea_cli as dea
    >>> run = dea.run_sinusoid(dea.load_case(case="conical"), [1.0])
    >>> [s.name for s in run.segments], run.segments[0]["u"].shape
    (['000_sin_x_1Hz'], (10000, 1))

    See Also
    --------
    [`run_sweep`][dea_cli.run_sweep]: eq. (31); [`identify_model`][dea_cli.identify_model]: eq. (4) from such
    records; [`read_run`][dea_cli.read_run]: a run written with ``path=`` read back.
    """
    plans = sinusoid_plan(case, frequencies, axes)
    return record(case, "sinusoid", plans, allow_pull_in=allow_pull_in, **recording)
