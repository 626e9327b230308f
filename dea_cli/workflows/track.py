"""`dea track`: one controller follows a named trajectory (Figs. 10-13) or one read from CSV."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import yaml

from ..backends import open_rig
from ..config.case import CaseConfig
from ..control.controllers import Controller
from ..control.loop import run_closed_loop
from ..errors import DeaError
from ..io.tables import read_trajectory_csv
from ..limits import check_samples
from ..model import required_voltage
from ..results import Run, Segment
from ..rig import SafeRig
from ..signals.excitation import tabulated
from ..signals.metrics import chattering, contour_errors, tracking_errors
from ..signals.reference import Reference
from ..signals.trajectories import LEAD_IN_S, TRAJECTORIES, lead_in, trajectory
from .control import open_loop_plan, open_loop_range
from .controllers import control_section as _section
from .controllers import make_controller, make_observers
from .pull_in import check_pull_in
from .recording import Recording, recording_subscribers, rig_attrs, run_attrs, run_segments
from .references import model_range, reachable_span, record_duration, reference_amplitude

if TYPE_CHECKING:
    from typing_extensions import Unpack

__all__ = [
    "RangeSource",
    "TrackResult",
    "build_reference",
    "given_ranges",
    "measured_ranges",
    "reachable_span",
    "run_track",
]


@dataclass
class TrackResult:
    """What `dea track` measured: e_m / e_rms per axis after the lead-in, chattering, and the run."""

    run: Run
    name: str
    controller: str
    segment: Segment
    start: int  # first sample after the lead-in
    errors: list[tuple[str, float, float]]  # axis, e_m, e_rms
    chattering_v: list[float]
    closure: float | None  # 2-D drawings: gap between the last period's ends / the drawing's size
    feasibility: list[str]
    ranges_m: dict[str, tuple[float, float]] = field(default_factory=dict)  # axis -> the range used (min, max), m
    contour_m: tuple[float, float] | None = None  # 2-D: (RMS, max) distance of the pen from the drawn path, m

    @property
    def path(self) -> Path | None:
        return self.run.path

    def plot(self) -> list[Any]:
        """Figs. 10, 11 per axis and, for two axes, the x-y drawing (Fig. 13), as matplotlib Figures."""
        return self.run.plot()


def build_reference(
    case: CaseConfig, traj: str, x_unit: str = "m", ranges_m: Sequence[tuple[float, float]] | None = None
) -> tuple[np.ndarray, int, int]:
    """The reference (N, axes) with its lead-in, the lead-in length, and samples per period (0 if none).

    A named trajectory spans ``control.span`` of each axis's range: ``ranges_m`` (min, max of x per axis, m), the
    range the actuator reached in its 0.1 Hz open-loop record, or by default the one the model predicts for it."""
    c = _section(case)
    Ts = case.rig.Ts
    if traj.lower().endswith(".csv"):
        t, values, _ = read_trajectory_csv(Path(traj), x_unit=x_unit, Ts=Ts)
        if values.shape[1] != len(case.axes):
            raise DeaError(f"{traj}: {values.shape[1]} displacement columns for {len(case.axes)} axes")
        check_samples(
            (t[-1] - t[0]) / Ts + 1 + LEAD_IN_S / Ts,
            f"{traj}: t from {t[0]:g} to {t[-1]:g} s at Ts = {Ts:g} s, after a {LEAD_IN_S:g} s lead-in",
        )
        ts = np.arange(int(round((t[-1] - t[0]) / Ts)) + 1) * Ts + t[0]
        x_r = tabulated(ts, t, values).reshape(len(ts), -1)
        period = 0
    else:
        if traj not in TRAJECTORIES:
            raise DeaError(
                f"--traj {traj!r}: unknown trajectory; choose one of {', '.join(TRAJECTORIES.names())}, "
                "or a CSV file (columns t, x[, y])"
            )
        centre, half = [], []
        for i in range(len(case.axes)):
            C1, C2, _ = reference_amplitude(case, i, 1.0 / c.track_period_s, ranges_m[i] if ranges_m else None)
            centre.append(C2)
            half.append(C1)
        try:
            x_r = trajectory(
                traj, centre, half, Ts, period_s=c.track_period_s, slope=[c.triangle_slope_m_per_s] * len(case.axes)
            )
        except ValueError as e:
            raise DeaError(f"--traj {traj}: {e}") from None
        period = int(round(c.track_period_s / Ts))
    x_r, n0 = lead_in(x_r, Ts)
    return x_r, n0, period


RangeSource = Sequence[tuple[float, float]] | Literal["measured", "model"]
"""Where a named trajectory's span and the reach check come from: ranges per axis (min, max of x, m), ``"measured"``
(the 0.1 Hz open-loop record, played in the same run before the trajectory) or ``"model"`` (the record the model
predicts)."""


def run_track(
    case: CaseConfig,
    traj: str,
    *,
    controller: str = "eerlsmc",
    x_unit: str = "m",
    model: CaseConfig | None = None,
    ranges_m: RangeSource = "measured",
    allow_saturation: bool = False,
    allow_pull_in: bool = False,
    **recording: Unpack[Recording],
) -> TrackResult:
    """Track a named or tabulated trajectory with one controller after a 2 s lead-in (`dea track`).

    Parameters
    ----------
    case : CaseConfig
        The rig's case.
    traj : str
        A trajectory of ``TRAJECTORIES`` or a CSV file (columns t in s, x[, y]).
    controller : str
        A registered controller (default: the EERLSMC with the selected gains).
    x_unit : str
        Unit of the displacements in a CSV trajectory whose header names none: m, mm or um.
    model : CaseConfig, optional
        The config whose models the controllers and observers use (default: ``case``).
    ranges_m : sequence of (float, float), "measured" or "model"
        Per axis, the range (min, max of x, m) the actuator can be asked to cover; a named trajectory spans
        ``control.span`` of it. ``"measured"`` (default): what the actuator reached in a 0.1 Hz open-loop
        record (eq. (32)) played first in the same run, as the paper normalizes; ``"model"``: the range the model
        predicts for that record (``model_range``).
    allow_saturation : bool
        Play a trajectory that leaves that range (or the model's static range at the voltage limit) instead of
        refusing it; it then runs saturated there.
    allow_pull_in : bool
        Run even when the controllers' model has its pull-in voltage within ``axes[].pull_in_margin`` of the
        voltage limit (refused before arming otherwise: a closed loop can command the limit).
    **recording : Recording
        How the run is recorded: ``backend``, ``seed``, ``command``, ``path`` (an HDF5 file), ``subscribers``.

    Returns
    -------
    TrackResult
        e_m / e_rms per axis in %, chattering in V, the closure of a drawing, the ranges used, the run;
        ``.plot()`` draws Figs. 10-13.

    Examples
    --------
    >>> import dea_cli as dea
    >>> result = dea.run_track(dea.load_case(case="conical"), "triangle")
    >>> result.controller, result.name, [axis for axis, e_m, e_rms in result.errors]
    ('eerlsmc', 'triangle', ['x'])

    See Also
    --------
    [`trajectory`][dea_cli.trajectory]: the references by name; [`run_control`][dea_cli.run_control]: the eq. (34)
    sinusoids of Tables IV and V.
    """
    mc = model or case
    check_pull_in(case, mc, allow=allow_pull_in)  # before arming: the model's pull-in against the limit
    Ts = case.rig.Ts
    names = [a.name for a in case.axes]
    given = given_ranges(mc, ranges_m)  # None: measured in the run
    x_r, n0, period = build_reference(mc, traj, x_unit, given)  # until measured, on the model's range
    if not allow_saturation:  # before arming: what no voltage within the limit holds, by the model
        _refuse_beyond(x_r, n0, mc, reachable_span(mc), "the model's static range at the voltage limit", traj)
    ctls = [make_controller(mc, i, controller) for i in range(len(names))]
    obs = make_observers(mc)
    backend, seed = recording.get("backend", "sim"), recording.get("seed")
    attrs = {**run_attrs(case, "track", backend, recording.get("command", ""), seed=seed), "trajectory": traj}
    attrs["planned_samples"] = len(x_r) + (_range_samples(case, mc) if given is None else 0)
    seg_attrs = {"kind": "tracking", "controller": controller, "trajectory": traj, "lead_in_samples": n0}
    with (
        open_rig(case, backend, seed=seed, realtime=bool(recording.get("realtime"))) as rig,
        Run({**attrs, **rig_attrs(rig)}, recording_subscribers(recording)) as run,
    ):
        if given is None:
            ranges = measured_ranges(case, mc, rig, run)
            x_r, n0, period = build_reference(mc, traj, x_unit, ranges)
            if not allow_saturation:
                _refuse_beyond(x_r, n0, mc, ranges, "the range it reached in its 0.1 Hz open-loop record", traj)
        else:
            ranges = given
        run.set_attrs(reference_ranges_m_yaml=yaml.safe_dump({n: list(r) for n, r in zip(names, ranges)}))
        ref = Reference.from_samples(x_r, Ts)
        seg = run_closed_loop(rig, ctls, obs, ref, run, f"track_{Path(traj).stem}", seg_attrs)
        errors, chatter, closure, contour = _measured(case, run, seg, n0, period, ctls)
    feas = _feasibility(mc, ref, n0)
    ranges_used = dict(zip(names, ranges))
    return TrackResult(run, traj, controller, seg, n0, errors, chatter, closure, feas, ranges_used, contour)


def _measured(
    case: CaseConfig, run: Run, seg: Segment, n0: int, period: int, ctls: list[Controller]
) -> tuple[list[tuple[str, float, float]], list[float], float | None, tuple[float, float] | None]:
    """e_m / e_rms per axis after the lead-in, chattering, the closure and the contour error of a drawing; stored
    as the run's rows and attributes."""
    names = [a.name for a in case.axes]
    x, xr, u = seg["x"], seg["x_r"], seg["u"]
    measured = [tracking_errors(xr[n0:, i], x[n0:, i]) for i in range(len(names))]
    errors = [(n, m["e_m"], m["e_rms"]) for n, m in zip(names, measured)]
    closure = None
    if len(names) == 2 and period and seg.n >= n0 + 2 * period:
        p0, p1 = x[-period - 1, :2], x[-1, :2]
        size = float(np.max(np.ptp(xr[n0:, :2], axis=0)))
        closure = float(np.linalg.norm(p1 - p0) / size)
    contour = contour_errors(xr[n0:, :2], x[n0:, :2]) if len(names) == 2 and seg.n > n0 + 1 else None
    chatter = [1e3 * chattering(u[n0:, i]) for i in range(len(names))]
    sensor_span = float(np.ptp(case.rig.sensor.range_m))
    rows = [
        {"axis": n, **m, "rms_sensor_pct": 100 * m["rms_abs_m"] / sensor_span, "chattering_v": ch}
        | {"clamped": _clamped_after(seg["u_cmd"][n0:, i], c.u_max)}
        for i, (n, m, ch, c) in enumerate(zip(names, measured, chatter, ctls))
    ]
    run.set_attrs(errors_yaml=yaml.safe_dump(rows, sort_keys=False), closure=closure if closure is not None else -1.0)
    if contour is not None:
        run.set_attrs(contour_rms_m=contour[0], contour_max_m=contour[1])
    return errors, chatter, closure, contour


def _clamped_after(u_cmd: np.ndarray, u_max: float) -> int:
    """The samples of ``u_cmd`` (after the lead-in, where the errors are measured) whose U^2 the controller clamped:
    the command at 0 kV or at its limit (a law asks for exactly either only when clamped)."""
    return int(np.count_nonzero((u_cmd <= 0.0) | (u_cmd >= u_max)))


def _range_samples(case: CaseConfig, mc: CaseConfig) -> int:
    return len(case.axes) * round(record_duration(_section(mc), 0.1) / case.rig.Ts)


def given_ranges(mc: CaseConfig, ranges_m: RangeSource) -> list[tuple[float, float]] | None:
    """The ranges a ``RangeSource`` gives before anything runs: the ranges themselves, the model's (``"model"``), or
    None for ``"measured"`` (``measured_ranges``, in the run)."""
    if not isinstance(ranges_m, str):
        return [(float(lo), float(hi)) for lo, hi in ranges_m]
    if ranges_m == "model":
        return [model_range(mc, i) for i in range(len(mc.axes))]
    return None


def measured_ranges(case: CaseConfig, mc: CaseConfig, rig: SafeRig, run: Run) -> list[tuple[float, float]]:
    """The range per axis measured now: each axis's 0.1 Hz open-loop record (eq. (32)), recorded in ``run``."""
    c = _section(mc)
    run_segments(rig, [open_loop_plan(case, c, i, 0.1) for i in range(len(case.axes))], run)
    return [open_loop_range(s, i, case.rig.Ts) for i, s in enumerate(run.of_kind("open_loop"))]


def _refuse_beyond(
    x_r: np.ndarray, n0: int, mc: CaseConfig, ranges: Sequence[tuple[float, float]], what: str, traj: str
) -> None:
    """Refuse a reference (after its lead-in) that leaves ``ranges`` on any axis, naming the first sample beyond."""
    for i, a in enumerate(mc.axes):
        lo, hi = ranges[i]
        x = x_r[n0:, i]
        beyond = np.flatnonzero((x < lo) | (x > hi))
        if beyond.size:
            k = int(beyond[0])
            raise DeaError(
                f"--traj {traj}: axis {a.name} leaves {what}, {1e3 * lo:.4g}-{1e3 * hi:.4g} mm, at t = "
                f"{k * mc.rig.Ts:.4g} s of the trajectory (x = {1e3 * x[k]:.4g} mm; {beyond.size} of {len(x)} samples "
                "beyond); pass --allow-saturation to play it anyway, saturated there"
            )


def _feasibility(mc: CaseConfig, ref: Reference, n0: int) -> list[str]:
    """Warnings where the model needs a voltage outside [0, limit] to follow the reference."""
    out = []
    for i, a in enumerate(mc.axes):
        u2 = required_voltage(a.model.parameters(), ref.x[n0:, i], ref.v[n0:, i], ref.a[n0:, i], mc.rig.Ts)
        over = np.mean((u2 < 0) | (u2 > a.voltage_limit_kv**2))
        if over > 0:
            out.append(
                f"axis {a.name}: the model needs a voltage outside [0, {a.voltage_limit_kv:g}] kV on "
                f"{int(round(over * len(u2)))} samples ({100 * over:.3g}% of the trajectory); expect saturation there"
            )
    return out
