"""The recording engine of every workflow: segments of commanded voltage (``SegmentPlan``) played on a rig
through its safety layer and recorded sample by sample in a ``Run`` (``run_segments``, ``record``), the run's
attributes (what ran, on which rig, with which config and seed), and how a workflow records (``Recording``: the
backend, the seed, where the run goes, who follows it).

A segment's commands go to the rig in buffered blocks; a segment cut short (a signal, a safety stop, a run
file that can take no more) ends at the next sample with a row at the 0 kV the stop set.
"""

from __future__ import annotations

import contextlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypedDict

import numpy as np

from ..backends import open_rig
from ..config.case import CaseConfig
from ..credentials import mask_credentials
from ..errors import DataError, DeaError
from ..io.runwriter import RunFileWriter
from ..limits import MAX_RUN_SAMPLES, check_samples
from ..results import BetweenSegments, Run, Segment
from ..rig import Block, Reading, SafeRig
from ..rig.interrupts import HeldSignals
from ..rig.pacing import segment_timing
from ..subscriber import Subscriber
from .pull_in import check_pull_in, plan_peaks

if TYPE_CHECKING:
    from typing_extensions import Unpack

__all__ = [
    "BLOCK_SAMPLES",
    "PACED_BLOCK_SAMPLES",
    "Recording",
    "SegmentPlan",
    "record",
    "recorded_columns",
    "recording_subscribers",
    "rig_attrs",
    "run_attrs",
    "run_segments",
]


class Recording(TypedDict, total=False):
    """The keyword options every recording workflow takes (``run_sweep(case, path="runs/s.h5")``).

    Keys: ``backend`` the rig backend (``sim``, the default, or one registered under ``dea_cli.backends``);
    ``seed`` the seed of the simulated sensor noise (default: the config's ``plant.seed``); ``realtime``
    every sample paced on a monotonic clock (``rig.realtime``), its timing recorded; ``command`` the
    command line recorded in the run; ``path`` an HDF5 run file written as the run is recorded (never
    overwritten); ``subscribers`` more followers of the run (a progress bar, a live table).
    """

    backend: str
    seed: int | None
    realtime: bool
    command: str
    path: str | Path | None
    subscribers: Sequence[Subscriber]


def recording_subscribers(recording: Recording) -> list[Subscriber]:
    """The run's followers: the run-file writer (when ``path`` is given), then the ``subscribers``; with
    ``realtime``, each hears of a segment's rows when it ends (``BetweenSegments``)."""
    path = recording.get("path")
    subs = [*([RunFileWriter(path)] if path is not None else []), *recording.get("subscribers", ())]
    return [BetweenSegments(s) for s in subs] if recording.get("realtime") else subs


BLOCK_SAMPLES = 1000
"""Samples per buffered block of an open-loop record (1 s at 1 kHz): how often a Ctrl-C is seen and rows saved."""

PACED_BLOCK_SAMPLES = 40
"""Samples per block when every sample is paced on the clock (``realtime``): a live page sees the rows of a
paced record every 40 ms at 1 kHz, more often than it refreshes (a block boundary costs the loop tens of
microseconds, not a late sample)."""


@dataclass(frozen=True)
class SegmentPlan:
    """One segment: a name, attributes describing it, and the commanded voltage (N, axes) in kV."""

    name: str
    u_cmd: np.ndarray
    attrs: dict[str, Any] = field(default_factory=dict)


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
    go to the rig in buffered blocks of ``BLOCK_SAMPLES`` (``PACED_BLOCK_SAMPLES`` on a rig paced in real time:
    ``Rig.play_block``), each recorded as it returns.
    A segment cut short (a signal, a safety stop, a run file that can take no more) ends at the next sample
    with a row at the 0 kV the stop set; a signal then goes on to its handler.
    """
    cols, seg = None, None
    block_samples = PACED_BLOCK_SAMPLES if rig.info().get("realtime") else BLOCK_SAMPLES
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
                    cmd, block = plan.u_cmd[k : k + block_samples], Block.of_readings([], len(rig.channels))
                    try:
                        block = rig.play_block(cmd, stop=held.requested)
                    except (DeaError, KeyboardInterrupt) as e:  # a safety stop, a second signal: the rows played,
                        block = getattr(e, "block", None) or block  # then the stop's row (with what a stop refused)
                        if isinstance(e, DeaError):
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


def record(
    case: CaseConfig,
    kind: str,
    plans: Sequence[SegmentPlan],
    *,
    allow_pull_in: bool = False,
    **recording: Unpack[Recording],
) -> Run:
    """Open the rig, play ``plans`` and return the run (also written to ``recording["path"]``, if given, and to
    every subscriber as it is recorded).

    Refused before arming when the peak of the commands comes within ``axes[].pull_in_margin`` of the model's
    pull-in voltage (``dea_cli.workflows.pull_in``), unless ``allow_pull_in``. The run ends complete, or aborted
    with the reason (a safety stop, Ctrl-C), which is re-raised.
    """
    backend, seed = recording.get("backend", "sim"), recording.get("seed")
    planned = sum(len(p.u_cmd) for p in plans)
    check_samples(planned, f"the {kind} of {case.name} ({len(plans)} records)", MAX_RUN_SAMPLES)
    check_pull_in(case, peaks_kv=plan_peaks(plans, len(case.axes)), allow=allow_pull_in)
    subs = recording_subscribers(recording)
    with open_rig(case, backend, seed=seed, realtime=bool(recording.get("realtime"))) as rig:
        attrs = run_attrs(case, kind, backend, recording.get("command", ""), rig, seed)
        attrs["planned_samples"] = planned
        with Run(attrs, subs) as run:
            run_segments(rig, plans, run)
    return run
