"""`dea control`: eq. (34) tracking at the config's frequencies, open loop against the controllers (Tables IV, V).

Open loop ("No controller", as the paper computes it): eq. (32) on the axis, the displacement normalized by the
min/max of the 0.1 Hz record, the voltage by its own min/max, and e_m / e_rms of eq. (35) of the normalized
displacement against the normalized voltage (in % of full scale). Closed loop: eq. (34) on the axis while the
other axes hold ``control.hold_m``; e_m / e_rms of x against x_r, and C_m / C_rms of eq. (36) on the other axes.
Every metric leaves out the first cycle (the start from rest). At each frequency every controller runs in turn
before the next frequency (an actuator that changes with use meets them in about the same state). The references
are centred in the range the actuator reached in its 0.1 Hz open-loop record (measured in the same run, as the
paper normalizes), and the amplitude at each frequency is the largest (up to ``control.span`` of that range)
whose model inverse needs at most ``u_margin`` of the voltage limit and never a negative U^2.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..backends import open_rig
from ..config.case import CaseConfig
from ..config.control import ControlSection
from ..control.controllers import Controller
from ..control.loop import run_closed_loop
from ..limits import MAX_RUN_SAMPLES, check_samples
from ..results import Run, Segment
from ..rig import SafeRig
from ..signals import excitation as signals
from ..signals.metrics import chattering, cross_coupling_errors, prediction_errors
from .controllers import control_section, default_controllers, make_controller, make_observers
from .pull_in import check_pull_in
from .recording import Recording, SegmentPlan, recording_subscribers, rig_attrs, run_attrs, run_segments
from .references import after_first_cycle, check_hold, record_duration, tracking_reference

if TYPE_CHECKING:
    from typing_extensions import Unpack

__all__ = ["ControlResult", "ControlRow", "open_loop_plan", "open_loop_range", "result_controller", "run_control"]


@dataclass
class ControlRow:
    axis: str
    key: str
    frequency_hz: float
    controller: str
    e_m: float
    e_rms: float
    c_m: float = float("nan")
    c_rms: float = float("nan")
    saturation: float = float("nan")
    chattering_v: float = float("nan")
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass
class ControlResult:
    """What `dea control` measured: the rows of Tables IV / V, the open-loop range each axis's references were
    built in (axis name -> (min, max) of x in m, the 0.1 Hz record after its first cycle) and the run."""

    rows: list[ControlRow]
    run: Run
    ranges_m: dict[str, tuple[float, float]] = field(default_factory=dict)

    def plot(self) -> list[Any]:
        """Figs. 10, 11: per axis and controller, one row per tracking frequency (matplotlib Figures)."""
        return self.run.plot()


def open_loop_plan(case: CaseConfig, c: ControlSection, i: int, f: float) -> SegmentPlan:
    """Eq. (32) on axis ``i`` at ``f`` for one record of ``record_duration``, the other axes at 0 kV."""
    a, si = case.axes[i], case.experiments.sinusoid
    t = signals.sample_times(record_duration(c, f), case.rig.Ts)
    u = np.zeros((len(t), len(case.axes)))
    u[:, i] = signals.sinusoid_voltage(t, si.B1, si.B2, f)
    return SegmentPlan(f"open_{a.name}_{f:g}Hz", u, {"kind": "open_loop", "axis": a.name, "frequency_hz": f})


def open_loop_range(seg: Segment, i: int, Ts: float) -> tuple[float, float]:
    """(min, max) of x on axis ``i`` in an open-loop record, after its first cycle: the range the paper normalizes
    by (at 0.1 Hz) and the references are built in."""
    x = seg["x"][after_first_cycle(seg.n, seg.attrs["frequency_hz"], Ts), i]
    return float(x.min()), float(x.max())


def _open_loop_rows(
    case: CaseConfig, c: ControlSection, rig: SafeRig, run: Run, i: int, freqs: list[float]
) -> tuple[list[ControlRow], tuple[float, float]]:
    """Eq. (32) on axis ``i`` at 0.1 Hz (the normalization) and every frequency: the paper's 'No controller',
    and the range x covered at 0.1 Hz.

    x is normalized by its range at 0.1 Hz and U by its own range, both after the first cycle (the start from
    rest is not part of the steady response the paper normalizes by), then compared by eq. (35)."""
    a, Ts = case.axes[i], case.rig.Ts
    run_segments(rig, [open_loop_plan(case, c, i, f) for f in sorted({0.1, *freqs})], run)
    data = {s.attrs["frequency_hz"]: s for s in run.of_kind("open_loop", a.name)}
    x_lo, x_hi = open_loop_range(data[0.1], i, Ts)
    rows = []
    for f in freqs:
        s = data[f]
        keep = after_first_cycle(s.n, f, Ts)
        x, u = s["x"][keep, i], s["u"][keep, i]
        xn = (x - x_lo) / (x_hi - x_lo)
        un = (u - u.min()) / (u.max() - u.min())
        e_m, e_rms = prediction_errors(un, xn)
        row = ControlRow(a.name, case.axis_key(a), f, "open loop", e_m, e_rms, chattering_v=1e3 * chattering(u))
        if len(case.axes) > 1:
            row.c_m, row.c_rms = cross_coupling_errors(np.delete(s["x"][keep], i, axis=1), 0.0)
        rows.append(row)
    return rows, (x_lo, x_hi)


def _tracking_row(
    case: CaseConfig,
    mc: CaseConfig,
    rig: SafeRig,
    run: Run,
    i: int,
    f: float,
    name: str,
    per_axis: list[Controller],
    range_m: tuple[float, float],
) -> ControlRow:
    """Eq. (34) at ``f`` on axis ``i`` with one controller (the other axes hold ``hold_m``), in ``range_m``."""
    c, a, Ts = control_section(mc), case.axes[i], case.rig.Ts
    ref, C1, C2, u_need = tracking_reference(mc, i, f, record_duration(c, f), range_m)
    attrs = {"kind": "tracking", "axis": a.name, "controller": name, "frequency_hz": f, "C1": C1, "C2": C2}
    seg = run_closed_loop(
        rig, per_axis, make_observers(mc), ref, run, f"{name}_{a.name}_{f:g}Hz", {**attrs, "u_needed_kv": u_need}
    )
    keep = after_first_cycle(seg.n, f, Ts)
    xs, xrs = seg["x"][keep], seg["x_r"][keep]
    e_m, e_rms = prediction_errors(xrs[:, i], xs[:, i])
    row = ControlRow(
        a.name,
        case.axis_key(a),
        f,
        name,
        e_m,
        e_rms,
        saturation=per_axis[i].saturation_fraction,
        chattering_v=1e3 * chattering(seg["u"][keep, i]),
        extra={"C1": C1, "C2": C2},
    )
    if len(case.axes) > 1:
        row.c_m, row.c_rms = cross_coupling_errors(np.delete(xs, i, axis=1), c.hold_m)
    return row


def run_control(
    case: CaseConfig,
    *,
    controllers: Sequence[str] | None = None,
    frequencies: Sequence[float] | None = None,
    model: CaseConfig | None = None,
    allow_pull_in: bool = False,
    **recording: Unpack[Recording],
) -> ControlResult:
    """Open loop and each controller at each frequency on each axis: the rows of Tables IV / V (`dea control`).

    Parameters
    ----------
    case : CaseConfig
        The rig's case (for the simulated rig, its plant is the actuator).
    controllers : sequence of str, optional
        Registered controllers (default: the EERLSMC with each shipped gain set; none: the open loop only).
    frequencies : sequence of float, optional
        Eq. (34) frequencies, Hz (default: ``control.frequencies_hz``).
    model : CaseConfig, optional
        The config whose models the controllers, observers and references use (an identified one).
    allow_pull_in : bool
        Run even when that model's pull-in voltage lies within ``axes[].pull_in_margin`` of the voltage limit
        (refused before arming otherwise: a closed loop can command the limit).
    **recording : Recording
        How the run is recorded: ``backend``, ``seed``, ``command``, ``path`` (an HDF5 file), ``subscribers``.

    Returns
    -------
    ControlResult
        ``rows`` (e_m, e_rms in %, C_m, C_rms in m, clamping, chattering), the measured open-loop range the
        references were built in (``ranges_m``) and the ``run``; ``.plot()`` draws Figs. 10, 11.

    Examples
    --------
    >>> import dea_cli as dea
    >>> result = dea.run_control(dea.load_case(case="conical"), controllers=["eerlsmc"], frequencies=[1.0])
    >>> [row.controller for row in result.rows]
    ['open loop', 'eerlsmc']
    >>> bool(result.rows[1].e_rms < result.rows[0].e_rms)   # eq. (35), % of the reference's range
    True

    See Also
    --------
    [`run_track`][dea_cli.run_track]: other references; [`closed_loop`][dea_cli.closed_loop]: the loop itself.
    """
    mc = model or case
    c = control_section(mc)
    controllers = list(default_controllers(mc) if controllers is None else controllers)
    freqs = list(frequencies or c.frequencies_hz)
    ctls = [[make_controller(mc, i, n) for i in range(len(case.axes))] for n in controllers]  # fail early
    check_pull_in(case, mc, allow=allow_pull_in)
    check_hold(mc)  # before arming: a 2-DOF hold the other axis can reach
    rows: list[ControlRow] = []
    ranges: dict[str, tuple[float, float]] = {}
    backend, seed = recording.get("backend", "sim"), recording.get("seed")
    attrs = {**run_attrs(case, "control", backend, recording.get("command", ""), seed=seed), "controllers": controllers}
    per_axis_samples = [round(record_duration(c, f) / case.rig.Ts) for f in freqs]
    open_samples = sum(round(record_duration(c, f) / case.rig.Ts) for f in sorted({0.1, *freqs}))
    attrs["planned_samples"] = len(case.axes) * (open_samples + len(controllers) * sum(per_axis_samples))
    check_samples(attrs["planned_samples"], f"the control run of {case.name}", MAX_RUN_SAMPLES)
    with (
        open_rig(case, backend, seed=seed, realtime=bool(recording.get("realtime"))) as rig,
        Run({**attrs, **rig_attrs(rig)}, recording_subscribers(recording)) as run,
    ):
        for i, a in enumerate(case.axes):
            open_rows, ranges[a.name] = _open_loop_rows(case, c, rig, run, i, freqs)
            rows += open_rows
            tracking = {  # each frequency in turn, every controller at it: an actuator that drifts with use
                (name, f): _tracking_row(case, mc, rig, run, i, f, name, per_axis, ranges[a.name])  # meets each
                for f in freqs  # controller in about the same state
                for name, per_axis in zip(controllers, ctls)
            }
            rows += [tracking[name, f] for name in controllers for f in freqs]
        run.set_attrs(rows_yaml=_rows_yaml(rows), reference_ranges_m_yaml=_ranges_yaml(ranges))
    return ControlResult(rows, run, ranges)


def result_controller(rows: Sequence[ControlRow]) -> str:
    """The EERLSMC set a run's result stands on: the retuned one when it ran, else Table III's."""
    names = {r.controller for r in rows}
    return next((n for n in ("eerlsmc:retuned", "eerlsmc:table_iii") if n in names), "eerlsmc")


def _ranges_yaml(ranges: dict[str, tuple[float, float]]) -> str:
    import yaml

    return yaml.safe_dump({k: [float(lo), float(hi)] for k, (lo, hi) in ranges.items()}, sort_keys=False)


def _rows_yaml(rows: list[ControlRow]) -> str:
    import yaml

    return yaml.safe_dump([{k: v for k, v in r.__dict__.items() if k != "extra"} for r in rows], sort_keys=False)
