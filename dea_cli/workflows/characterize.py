"""Characterization experiments (Section IV-B i): the eq. (31) sweep and the eq. (32) sinusoids.

An experiment is a list of segments, each a commanded voltage record; ``run_segments`` plays them on
a rig (through the safety layer) and records every sample in a ``Run``, which its
subscribers (the run-file writer, a progress bar) follow as it is recorded.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..backends import open_rig
from ..config.case import CaseConfig
from ..credentials import mask_credentials
from ..errors import DataError, DeaError
from ..limits import MAX_RUN_SAMPLES, check_samples
from ..results import Run, Segment
from ..rig import Block, Reading, SafeRig
from ..rig.interrupts import HeldSignals
from ..rig.pacing import segment_timing
from ..signals import analysis
from ..signals import excitation as signals
from .recording import Recording, recording_subscribers

BLOCK_SAMPLES = 1000
"""Samples per buffered block of an open-loop record (1 s at 1 kHz): how often a Ctrl-C is seen and rows saved."""

if TYPE_CHECKING:
    from typing_extensions import Unpack

__all__ = [
    "SegmentPlan",
    "record",
    "recorded_columns",
    "rig_attrs",
    "run_attrs",
    "run_segments",
    "run_sinusoid",
    "run_sweep",
    "sinusoid_plan",
    "sinusoid_summary",
    "sweep_plan",
    "sweep_summary",
]


@dataclass(frozen=True)
class SegmentPlan:
    """One segment: a name, attributes describing it, and the commanded voltage (N, axes) in kV."""

    name: str
    u_cmd: np.ndarray
    attrs: dict[str, Any] = field(default_factory=dict)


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


def recorded_columns(rig: SafeRig, first: Reading) -> dict[str, tuple[tuple[int, ...], str]]:
    """Datasets of a recorded segment: t, the commands, the applied voltage, x and the backend's extras."""
    per = (len(rig.channels),)
    cols = {"t": ((), "s"), "u_cmd": (per, "kV"), "u_sent": (per, "kV"), "u": (per, "kV"), "x": (per, "m")}
    for k, v in first.extras.items():
        cols[k] = (np.shape(v), rig.extra_units.get(k, ""))
    return cols


def run_attrs(
    case: CaseConfig, kind: str, backend: str, command: str, rig: SafeRig | None = None, seed: int | None = None
) -> dict[str, Any]:
    """The root attributes of a run of ``case``: what ran, on which rig, with which config and noise seed."""
    attrs: dict[str, Any] = {
        "command": mask_credentials(command),
        "config_yaml": case.to_yaml(),
        "backend": backend,
        "seed": case.plant.seed if seed is None else int(seed),
        "kind": kind,
        "case": case.name,
        "channels": [a.name for a in case.axes],
        "Ts": case.rig.Ts,
    }
    if rig is not None:
        attrs.update(rig_attrs(rig))
    return attrs


def rig_attrs(rig: SafeRig) -> dict[str, Any]:
    """What a run records of its rig: the channel limits the safety layer enforces and the backend's facts."""
    return {"voltage_limits_kv": rig.limits_kv, **{f"backend_{k}": v for k, v in rig.info().items()}}


def run_segments(rig: SafeRig, plans: Sequence[SegmentPlan], run: Run) -> None:
    """Play each segment from rest and record it in ``run``; the rig is stopped safely however this ends.

    Row k of a segment holds t_k, the command and the applied voltage over [t_k, t_k + Ts), and the
    reading at t_k, so the model replays a record as ``x[k+1] = step(x[k], u[k])`` from rest. The commands
    go to the rig in buffered blocks of ``BLOCK_SAMPLES`` (``Rig.play_block``), each recorded as it returns.
    A segment cut short (a signal, a safety stop, a run file that can take no more) ends at the next sample
    with a row at the 0 kV the stop set; a signal then goes on to its handler.
    """
    cols, seg = None, None
    with HeldSignals() as held:
        try:
            for plan in plans:
                if held.pending:
                    break
                r = rig.arm()
                cols = cols or recorded_columns(rig, r)
                attrs = {**plan.attrs, "Ts": rig.Ts, "planned_samples": len(plan.u_cmd)}
                seg, k, asked = run.begin_segment(plan.name, attrs, cols, len(plan.u_cmd)), 0, None
                while k < len(plan.u_cmd) and not held.pending:
                    cmd, block = plan.u_cmd[k : k + BLOCK_SAMPLES], Block.of_readings([], len(rig.channels))
                    try:
                        block = rig.play_block(cmd, stop=held.requested)
                    except DeaError as e:  # a safety stop: the rows played, then the stop's row
                        block = getattr(e, "block", None) or block
                        asked = plan.u_cmd[min(k + block.rows, len(plan.u_cmd) - 1)]
                        raise
                    finally:
                        if block.rows:  # what the actuator played is recorded before anything else
                            k0, k, before, r = k, k + block.rows, r, block.reading(block.rows - 1)
                            _record_block(seg, k0, cmd, block, before, rig)
                if held.pending:
                    break
                rig.safe_stop()
                seg.attrs.update(segment_timing(seg, rig.Ts))
                seg.close()
                seg = None
        finally:
            if seg is not None:  # cut short at sample k: its row holds the 0 kV the stop set
                _stop_row(seg, k, asked, rig, r)
            rig.safe_stop()
            run.set_attrs(**rig.tally())


def _stop_row(seg: Segment, j: int, asked: np.ndarray | None, rig: SafeRig, r: Reading) -> None:
    """Row ``j`` of a segment cut short: what was asked (a command the layer refused, else 0) and the 0 kV the
    stop set, over the last reading. A run file that can take no more is said in the run's status."""
    rig.safe_stop()
    u0 = np.zeros_like(r.u)
    with contextlib.suppress(DataError):
        seg.append(t=j * rig.Ts, u_cmd=u0 if asked is None else asked, u_sent=rig.last_sent, u=u0, x=r.x, **r.extras)


def _record_block(seg: Segment, k: int, cmd: np.ndarray, block: Block, before: Reading, rig: SafeRig) -> None:
    """Rows k.. of a segment from a played block (each row: the reading at its start, ``before`` for the first)."""
    n = block.rows
    x = np.concatenate([np.asarray(before.x)[None], block.x[: n - 1]])
    extras = {k_: np.concatenate([np.asarray(v)[None], block.extras[k_][: n - 1]]) for k_, v in before.extras.items()}
    seg.extend(t=(k + np.arange(n)) * rig.Ts, u_cmd=cmd[:n], u_sent=rig.limited(cmd[:n]), u=block.u, x=x, **extras)


def record(case: CaseConfig, kind: str, plans: Sequence[SegmentPlan], **recording: Unpack[Recording]) -> Run:
    """Open the rig, play ``plans`` and return the run (also written to ``recording["path"]``, if given, and to
    every subscriber as it is recorded).

    The run ends complete, or aborted with the reason (a safety stop, Ctrl-C), which is re-raised.
    """
    backend, seed = recording.get("backend", "sim"), recording.get("seed")
    planned = sum(len(p.u_cmd) for p in plans)
    check_samples(planned, f"the {kind} of {case.name} ({len(plans)} records)", MAX_RUN_SAMPLES)
    subs = recording_subscribers(recording)
    with open_rig(case, backend, seed=seed, realtime=bool(recording.get("realtime"))) as rig:
        attrs = run_attrs(case, kind, backend, recording.get("command", ""), rig, seed)
        attrs["planned_samples"] = planned
        with Run(attrs, subs) as run:
            run_segments(rig, plans, run)
    return run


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


def run_sweep(case: CaseConfig, axes: Sequence[str] | None = None, **recording: Unpack[Recording]) -> Run:
    """The frequency sweep of eq. (31) on each axis in turn, the others at 0 kV (what `dea sweep` runs).

    Parameters
    ----------
    case : CaseConfig
        The case: its rig and ``experiments.sweep`` (A1, A2 in kV; f1, f2 in Hz; T in s).
    axes : sequence of str, optional
        Sweep only these axes.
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
    return record(case, "sweep", sweep_plan(case, axes), **recording)


def run_sinusoid(
    case: CaseConfig,
    frequencies: Sequence[float] | None = None,
    axes: Sequence[str] | None = None,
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
    return record(case, "sinusoid", sinusoid_plan(case, frequencies, axes), **recording)
