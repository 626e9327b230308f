"""Closed-loop tracking on a rig (Fig. 3): observer -> controller -> rig, one ``make_step`` of each per sample,
recorded in a :class:`~dea_cli.results.Run`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..errors import DeaError
from ..results import Run, Segment, Subscriber
from ..rig import Reading, SafeRig
from ..rig.pacing import segment_timing
from ..signals.reference import Reference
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
    try:
        for k in range(len(ref.x)):
            for i, (c, o) in enumerate(zip(controllers, observers)):
                o.make_step(float(r.x[i]))
                s = ControlInput(
                    o.x, o.v, o.viscoelastic_force, float(ref.x[k, i]), float(ref.v[k, i]), float(ref.a[k, i])
                )
                u[i] = c.make_step(s)
            stopped: DeaError | None = None
            try:
                nxt = rig.make_step(u)
            except DeaError as e:  # a safety stop: the last row records the 0 kV the layer set instead
                stopped, nxt = e, Reading(r.x, np.zeros_like(r.u), r.in_range, r.extras)
            seg.append(
                t=k * rig.Ts,
                x_r=ref.x[k],
                u_cmd=u,
                u_sent=rig.last_sent,
                u=nxt.u,
                x=r.x,
                v_hat=[o.v for o in observers],
                z_hat=[o.z for o in observers],
                delta=[c.last_delta for c in controllers],
                **r.extras,
            )
            if stopped is not None:
                raise stopped
            r = nxt
        seg.attrs.update(segment_timing(seg, rig.Ts))
        seg.close()
    finally:
        rig.safe_stop()
        run.set_attrs(clamped_samples=rig.clamped.tolist(), voltage_at_stop_kv=rig.last_sent.tolist())
    return seg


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
        The rig, behind its safety layer (:func:`dea_cli.open_rig`).
    controllers : sequence of Controller
        One per axis, in the rig's channel order (:func:`dea_cli.make_controllers`).
    observers : sequence of RheologicalObserver
        One per axis (:func:`dea_cli.make_observers`).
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
    """
    root = {"kind": "track", "channels": [c.name for c in rig.channels], "Ts": rig.Ts, **(attrs or {})}
    with Run(root, subscribers) as run:
        names = ",".join(sorted({c.name for c in controllers}))
        run_closed_loop(
            rig, controllers, observers, reference, run, "tracking", {"kind": "tracking", "controller": names}
        )
    return run
