"""Closed-loop tracking on a rig (Fig. 3): observer -> controller -> rig, one ``make_step`` of each per sample,
recorded in a ``Run``."""

from __future__ import annotations

import contextlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import DataError
from ..results import Run, Segment
from ..rig import Reading, SafeRig
from ..rig.interrupts import HeldSignals
from ..rig.pacing import segment_timing
from ..signals.reference import Reference
from ..subscriber import Subscriber
from .controllers import ControlInput, Controller
from .observer import RheologicalObserver

__all__ = ["closed_loop", "run_closed_loop"]


def _columns(n_axes: int, nz: int) -> dict[str, tuple[tuple[int, ...], str]]:
    """Datasets of a tracking segment: per sample the reference, commands, voltages, measurement, estimates."""
    per = (n_axes,)
    return {
        "t": ((), "s"),
        "x_r": (per, "m"),
        "u_cmd": (per, "kV"),
        "u_sent": (per, "kV"),
        "u": (per, "kV"),
        "x": (per, "m"),
        "v_hat": (per, "m/s"),
        "z_hat": ((n_axes, nz), "m"),
        "delta": (per, "controller units"),
    }


def run_closed_loop(
    rig: SafeRig,
    controllers: Sequence[Controller],
    observers: Sequence[RheologicalObserver],
    ref: Reference,
    run: Run | None = None,
    name: str = "tracking",
    attrs: Mapping[str, object] | None = None,
) -> Segment:
    """Track ``ref`` on every axis, one segment of ``run`` (a new run when None): the reference, the command,
    the voltage sent and applied, the measurement, the estimates and the sliding variable, per sample.
    The rig is stopped safely however this ends."""
    n_axes = len(rig.channels)
    cols = _columns(n_axes, len(observers[0].z))
    run = run if run is not None else Run({"kind": "tracking", "channels": [c.name for c in rig.channels]})
    u = np.zeros(n_axes)
    r = rig.arm()
    for c, o, x0 in zip(controllers, observers, r.x):
        c.reset()
        o.reset(float(x0))
    extra = {k: (np.shape(v), rig.extra_units.get(k, "")) for k, v in r.extras.items()}
    seg = run.begin_segment(
        name, {**(attrs or {}), "Ts": rig.Ts, "planned_samples": len(ref.x)}, {**cols, **extra}, len(ref.x)
    )

    loop = _Tracking(rig, controllers, observers, ref, seg)
    asked: np.ndarray | None = None  # a command the safety layer refused
    with HeldSignals() as held:
        try:
            while seg.n < len(ref.x) and not held.pending:
                k = seg.n
                asked = loop.commands(k, r, u)
                nxt = rig.make_step(u)
                asked, before, r = None, r, nxt
                loop.row(k, before, u, nxt.u)
            if not held.pending:
                seg.attrs.update(segment_timing(seg, rig.Ts))
                seg.close()
        finally:
            if not seg.closed:  # cut short (a signal, a safety stop, a full disk): a row at the 0 kV the stop set
                rig.safe_stop()
                with contextlib.suppress(DataError):  # a run file that takes no more says so in its status
                    loop.row(seg.n, r, asked if asked is not None else np.zeros_like(u), np.zeros_like(u))
            rig.safe_stop()
            run.set_attrs(**rig.tally())
    return seg


@dataclass(frozen=True)
class _Tracking:
    """A tracking segment as it is recorded: one controller and observer per axis, the reference, the rig."""

    rig: SafeRig
    controllers: Sequence[Controller]
    observers: Sequence[RheologicalObserver]
    ref: Reference
    seg: Segment

    def commands(self, k: int, r: Reading, u: np.ndarray) -> np.ndarray:
        """Sample k's commands into ``u`` from the reading ``r`` at t_k (each observer, then its controller)."""
        ref = self.ref
        x_axes, u_last = np.array(r.x, dtype=float), u.copy()  # what a coupled law sees of every axis
        for i, (c, o) in enumerate(zip(self.controllers, self.observers)):
            o.make_step(float(r.x[i]))
            s = ControlInput(
                o.x,
                o.v,
                o.viscoelastic_force,
                float(ref.x[k, i]),
                float(ref.v[k, i]),
                float(ref.a[k, i]),
                x_axes,
                u_last,
            )
            u[i] = c.make_step(s)
        return u

    def row(self, k: int, r: Reading, u_cmd: np.ndarray, u_applied: np.ndarray) -> None:
        """Row k: the reference, the command and the voltage over [t_k, t_k + Ts), the reading at t_k."""
        self.seg.append(
            t=k * self.rig.Ts,
            x_r=self.ref.x[min(k, len(self.ref.x) - 1)],
            u_cmd=u_cmd,
            u_sent=self.rig.last_sent,
            u=u_applied,
            x=r.x,
            v_hat=[o.v for o in self.observers],
            z_hat=[o.z for o in self.observers],
            delta=[c.last_delta for c in self.controllers],
            **r.extras,
        )


def closed_loop(
    rig: SafeRig,
    controllers: Sequence[Controller],
    observers: Sequence[RheologicalObserver],
    reference: Reference,
    *,
    subscribers: Sequence[Subscriber] = (),
    attrs: Mapping[str, object] | None = None,
    lead_in_samples: int = 0,
) -> Run:
    """Track ``reference`` on ``rig`` with one controller and one observer per axis (Fig. 3).

    Parameters
    ----------
    rig : SafeRig
        The rig, behind its safety layer (``dea_cli.open_rig``).
    controllers : sequence of Controller
        One per axis, in the rig's channel order (``dea_cli.make_controllers``).
    observers : sequence of RheologicalObserver
        One per axis (``dea_cli.make_observers``).
    reference : Reference
        The reference per axis with its derivatives, (N, axes) in m, m/s, m/s^2.
    subscribers : sequence of Subscriber
        Followers of the run as it is recorded (a run-file writer, a progress bar).
    attrs : mapping, optional
        Attributes of the run (e.g. ``case``, ``trajectory``).
    lead_in_samples : int
        Samples of a lead-in that the figures leave out.

    Returns
    -------
    Run
        One ``tracking`` segment: ``x_r``, ``u_cmd``, ``u_sent``, ``u``, ``x``, ``v_hat``, ``z_hat``, ``delta``
        per sample, (N, axes); ``.plot()`` draws Figs. 10, 11 (and the x-y drawing for two axes).

    Examples
    --------
    >>> import dea_cli as dea
    >>> case = dea.load_case(case="conical")
    >>> x_r = dea.trajectory("sine", [1.1e-3], [0.7e-3], case.rig.Ts, period_s=5.0)
    >>> with dea.open_rig(case, seed=0) as rig:
    ...     run = dea.closed_loop(rig, dea.make_controllers(case), dea.make_observers(case),
    ...                           dea.Reference.from_samples(x_r, case.rig.Ts))
    >>> e_m, e_rms = dea.prediction_errors(x_r[:, 0], run.segments[0]["x"][:, 0])
    >>> bool(e_rms < 5.0)   # % of the reference's range
    True

    See Also
    --------
    [`run_control`][dea_cli.run_control], [`run_track`][dea_cli.run_track]: the same from a case, with the
    references of eq. (34) or a trajectory, and the metrics.
    """
    root = {"kind": "track", "channels": [c.name for c in rig.channels], "Ts": rig.Ts, **(attrs or {})}
    with Run(root, subscribers) as run:
        names = ",".join(sorted({c.name for c in controllers}))
        run_closed_loop(
            rig, controllers, observers, reference, run, "tracking", {"kind": "tracking", "controller": names}
        )
    return run
