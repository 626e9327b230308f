"""Named reference trajectories for `dea track` (Figs. 12 and 13), registered by name.

A trajectory is a function ``(t, centre, half, f, slope) -> (N, axes)`` in m: ``centre`` and ``half`` are the
centre and half-range per axis, ``f`` = 1 / period (Hz), ``slope`` the triangle slope limit per axis (m/s).
Adding one is adding a decorated function here. `dea track` puts a smooth lead-in from rest before the
trajectory (``lead_in``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..registry import Registry
from . import excitation as signals

__all__ = ["LEAD_IN_S", "ONE_AXIS", "TRAJECTORIES", "TWO_AXES", "TrajectorySpec", "lead_in", "trajectory"]

Builder = Callable[[np.ndarray, np.ndarray, np.ndarray, float, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class TrajectorySpec:
    """A named trajectory: how many axes it needs, what it is, and its builder."""

    name: str
    axes: int
    summary: str
    build: Builder


TRAJECTORIES: Registry[TrajectorySpec] = Registry("trajectory")
"""Every named trajectory."""


def _register(name: str, summary: str, axes: int = 1) -> Callable[[Builder], Builder]:
    def add(fn: Builder) -> Builder:
        TRAJECTORIES.add(name, TrajectorySpec(name, axes, summary, fn))
        return fn

    return add


@_register("sine", "eq. (34) on every axis")
def _sine(t: np.ndarray, c: np.ndarray, h: np.ndarray, f: float, slope: np.ndarray) -> np.ndarray:
    return np.column_stack([signals.sinusoid_reference(t, h[i], c[i], f) for i in range(len(c))])


@_register("triangle", "triangle waves at the slope limit (Fig. 12A)")
def _triangle(t: np.ndarray, c: np.ndarray, h: np.ndarray, f: float, slope: np.ndarray) -> np.ndarray:
    return np.column_stack([signals.triangle(t, c[i] - h[i], c[i] + h[i], slope[i]) for i in range(len(c))])


@_register("chirp", "a sinusoid of changing amplitude and frequency (Fig. 12B)")
def _chirp(t: np.ndarray, c: np.ndarray, h: np.ndarray, f: float, slope: np.ndarray) -> np.ndarray:
    return np.column_stack([signals.changing_sine(t, c[i], (0.5 * h[i], h[i]), (0.1, 1.0)) for i in range(len(c))])


@_register("step", "three set points")
def _step(t: np.ndarray, c: np.ndarray, h: np.ndarray, f: float, slope: np.ndarray) -> np.ndarray:
    d = [len(t) * (t[1] - t[0]) / 3] * 3
    return np.column_stack([signals.steps(t, [c[i] - 0.5 * h[i], c[i] + 0.5 * h[i], c[i]], d) for i in range(len(c))])


def _closed_curve(name: str, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A closed planar curve over theta in [0, 2 pi), each coordinate scaled to [-1, 1]."""
    if name == "circle":
        x, y = np.cos(theta), np.sin(theta)
    elif name == "butterfly":  # Fay's butterfly, its smooth first period
        r = np.exp(np.cos(theta)) - 2 * np.cos(4 * theta)
        x, y = r * np.sin(theta), r * np.cos(theta)
    else:  # flower: a five-petal rose around a small centre
        r = 0.35 + 0.65 * np.abs(np.cos(2.5 * theta))
        x, y = r * np.cos(theta), r * np.sin(theta)
    return x / np.max(np.abs(x)), y / np.max(np.abs(y))


def _drawing(name: str) -> Builder:
    def build(t: np.ndarray, c: np.ndarray, h: np.ndarray, f: float, slope: np.ndarray) -> np.ndarray:
        x, y = _closed_curve(name, 2 * np.pi * f * t)
        return np.column_stack([c[0] + h[0] * x, c[1] + h[1] * y])

    return build


for _name, _what in (("circle", "a circle"), ("butterfly", "Fay's butterfly"), ("flower", "a five-petal rose")):
    _register(_name, f"2-DOF drawing: {_what} (Fig. 13C)", axes=2)(_drawing(_name))


@_register("xsine-ytriangle", "x a sinusoid, y a triangle (Fig. 13A)", axes=2)
def _xsine_ytriangle(t: np.ndarray, c: np.ndarray, h: np.ndarray, f: float, slope: np.ndarray) -> np.ndarray:
    return np.column_stack(
        [signals.sinusoid_reference(t, h[0], c[0], f), signals.triangle(t, c[1] - h[1], c[1] + h[1], slope[1])]
    )


@_register("xstep-ysine", "x steps, y a sinusoid (Fig. 13B)", axes=2)
def _xstep_ysine(t: np.ndarray, c: np.ndarray, h: np.ndarray, f: float, slope: np.ndarray) -> np.ndarray:
    d = [len(t) * (t[1] - t[0]) / 4] * 4
    xs = signals.steps(t, [c[0] - 0.5 * h[0], c[0] + 0.5 * h[0], c[0] - 0.5 * h[0], c[0] + 0.5 * h[0]], d)
    return np.column_stack([xs, signals.sinusoid_reference(t, h[1], c[1], f)])


ONE_AXIS = tuple(s.name for s in TRAJECTORIES if s.axes == 1)
TWO_AXES = tuple(s.name for s in TRAJECTORIES if s.axes == 2)


LEAD_IN_S = 2.0
"""Seconds of the lead-in from rest before a trajectory (at most: see ``lead_in``)."""


def lead_in(x_r: np.ndarray, Ts: float, seconds: float = LEAD_IN_S) -> tuple[np.ndarray, int]:
    """Prepend a lead-in from rest to the trajectory; returns (reference, lead-in samples).

    The lead-in is the quintic from rest (x, v, a = 0) to the trajectory's first position, velocity and acceleration
    (one-sided differences of its first samples), so the reference is continuous up to its second derivative at the
    junction and the model inverse (which takes x_r'') does not jump there. It lasts ``seconds``, or half as long
    (down to an eighth) while it would dip below rest, as it must to arrive fast from a low start; what remains
    below rest the feasibility check reports.
    """
    x_r = np.asarray(x_r, dtype=float)
    x_r = x_r.reshape(len(x_r), -1)
    v0, a0 = np.zeros(x_r.shape[1]), np.zeros(x_r.shape[1])
    if len(x_r) >= 4:
        v0 = (-3 * x_r[0] + 4 * x_r[1] - x_r[2]) / (2 * Ts)
        a0 = (2 * x_r[0] - 5 * x_r[1] + 4 * x_r[2] - x_r[3]) / Ts**2
    n = int(round(seconds / Ts))
    while True:
        ramp = _quintic(n, Ts, x_r[0], v0, a0)
        if np.min(ramp) >= -1e-9 * np.max(np.abs(x_r)) or n <= int(round(seconds / Ts / 8)):
            return np.vstack([ramp, x_r]), n
        n //= 2


def _quintic(n: int, Ts: float, x0: np.ndarray, v0: np.ndarray, a0: np.ndarray) -> np.ndarray:
    """n samples of the quintic from rest at 0 that reaches (x0, v0, a0) at ``n Ts`` (Hermite basis)."""
    s = np.linspace(0.0, 1.0, n, endpoint=False)[:, None]
    T = n * Ts
    h_x = 10 * s**3 - 15 * s**4 + 6 * s**5
    h_v = -4 * s**3 + 7 * s**4 - 3 * s**5
    h_a = 0.5 * s**3 - s**4 + 0.5 * s**5
    return h_x * x0 + h_v * (v0 * T) + h_a * (a0 * T * T)


def trajectory(
    name: str,
    centre: Sequence[float],
    half: Sequence[float],
    Ts: float,
    *,
    period_s: float = 10.0,
    slope: Sequence[float] | None = None,
    cycles: int = 2,
) -> np.ndarray:
    """A named trajectory (Figs. 12, 13) over ``cycles`` periods.

    Parameters
    ----------
    name : str
        One of ``TRAJECTORIES`` (sine, triangle, chirp, step; circle, butterfly, flower,
        xsine-ytriangle, xstep-ysine need two axes).
    centre : sequence of float
        Centre per axis, m.
    half : sequence of float
        Half-range per axis, m.
    Ts : float
        Sample time, s.
    period_s : float
        Period, s.
    slope : sequence of float, optional
        The triangle's slope limit per axis, m/s (default: one up-and-down per period).
    cycles : int
        Periods.

    Returns
    -------
    ndarray, (N, axes)
        The reference, m (no lead-in: see ``lead_in``).

    Examples
    --------
    >>> import dea_cli as dea
    >>> x_r = dea.trajectory("triangle", [1.1e-3], [0.7e-3], 1e-3, period_s=5.0)   # 2 cycles, one axis
    >>> x_r.shape, round(float(x_r.max()) * 1e3, 3)
    ((10000, 1), 1.8)

    See Also
    --------
    [`Reference`][dea_cli.Reference]: samples as a controller's reference; [`run_track`][dea_cli.run_track]: a
    trajectory tracked by a case's controller.
    """
    spec = TRAJECTORIES.get(name)
    c, h = np.asarray(centre, dtype=float), np.asarray(half, dtype=float)
    if len(c) < spec.axes:
        raise ValueError(f"trajectory {name!r} needs two axes")
    f = 1.0 / period_s
    s = np.asarray(slope, dtype=float) if slope is not None else 4 * h * f
    return spec.build(signals.sample_times(cycles * period_s, Ts), c, h, f, s)
