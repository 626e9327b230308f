"""Error measures of the paper: e_m and e_rms, eq. (35); cross-coupling C_m and C_rms, eq. (36); and, beyond it,
the contour error of a 2-D drawing."""

from __future__ import annotations

from itertools import chain

import numpy as np

__all__ = ["chattering", "contour_errors", "cross_coupling_errors", "prediction_errors", "tracking_errors"]


def prediction_errors(y_e: np.ndarray, y_p: np.ndarray) -> tuple[float, float]:
    """Eq. (35): ``(e_m, e_rms)`` in percent of the experimental range ``max(y_E) - min(y_E)``.

    Parameters
    ----------
    y_e : ndarray
        The experimental (measured, or reference) values, any unit.
    y_p : ndarray
        The predicted (or tracked) values, same shape and unit.

    Returns
    -------
    tuple of float
        ``(e_m, e_rms)``, %: the largest and the RMS error over the range of ``y_e``.
    """
    y_e = np.asarray(y_e, dtype=float)
    y_p = np.asarray(y_p, dtype=float)
    if y_e.shape != y_p.shape or y_e.size == 0:
        raise ValueError(f"need two arrays of one shape, got {y_e.shape} and {y_p.shape}")
    span = float(np.max(y_e) - np.min(y_e))
    if span <= 0:
        raise ValueError("the experimental data have no range (max = min)")
    err = y_e - y_p
    return 100.0 * float(np.max(np.abs(err))) / span, 100.0 * float(np.sqrt(np.mean(err**2))) / span


def tracking_errors(x_r: np.ndarray, x: np.ndarray) -> dict[str, float]:
    """The errors of x tracking x_r: e_m and e_rms of eq. (35) in % of the reference's range (NaN when the
    reference holds one position: a set point has no range), and the absolute ones, which always exist.

    Parameters
    ----------
    x_r, x : ndarray
        Reference and measured displacement, m, same shape.

    Returns
    -------
    dict
        ``e_m``, ``e_rms`` (%), ``max_abs_m``, ``rms_abs_m`` (m).
    """
    x_r, x = np.asarray(x_r, dtype=float), np.asarray(x, dtype=float)
    err = x - x_r
    out = {"max_abs_m": float(np.max(np.abs(err))), "rms_abs_m": float(np.sqrt(np.mean(err**2)))}
    span = float(np.max(x_r) - np.min(x_r))
    if span > 0:
        out["e_m"], out["e_rms"] = 100 * out["max_abs_m"] / span, 100 * out["rms_abs_m"] / span
    else:
        out["e_m"] = out["e_rms"] = float("nan")
    return out


def cross_coupling_errors(d_c: np.ndarray, d_r: float | np.ndarray) -> tuple[float, float]:
    """Eq. (36): ``(C_m, C_rms)``, the max and RMS of ``D_c - D_r``, in the units of the inputs."""
    diff = np.asarray(d_c, dtype=float) - np.asarray(d_r, dtype=float)
    return float(np.max(np.abs(diff))), float(np.sqrt(np.mean(diff**2)))


def contour_errors(path: np.ndarray, points: np.ndarray) -> tuple[float, float]:
    """The contour error of a 2-D drawing: ``(RMS, max)`` over ``points`` (M, 2) of their distance from the
    polyline ``path`` (N, 2) through the reference's samples, in the units of the inputs.

    Unlike the per-axis errors, which compare each sample with the reference at the same instant, this is how far
    the pen is from the drawn line, wherever along it: a drawing traced a little late has a small contour error.
    Exact: a point's nearest vertex at ``d0`` bounds its distance, and the nearest segment has an end within
    ``sqrt(d0^2 + (L/2)^2)`` of it (L the longest segment), so only the segments next to those vertices (a k-d
    tree's ball) are measured."""
    from scipy.spatial import cKDTree

    path, points = np.asarray(path, dtype=float), np.asarray(points, dtype=float)
    if path.ndim != 2 or path.shape[1] != 2 or len(path) < 2 or points.ndim != 2 or points.shape[1] != 2:
        raise ValueError(f"need a path (N >= 2, 2) and points (M, 2), got {path.shape} and {points.shape}")
    if len(points) == 0:
        raise ValueError("need at least one point")
    a, b = path[:-1], path[1:]
    half2 = 0.25 * float(np.max(np.sum((b - a) ** 2, axis=1)))
    tree = cKDTree(path)
    d0, _ = tree.query(points)
    near = tree.query_ball_point(points, np.sqrt(d0**2 + half2) * (1 + 1e-12), return_sorted=False)
    counts = np.fromiter(map(len, near), dtype=int, count=len(points))
    owner = np.repeat(np.arange(len(points)), counts)
    vertex = np.fromiter(chain.from_iterable(near), dtype=int, count=int(counts.sum()))
    dist = np.full(len(points), np.inf)
    for seg in (np.maximum(vertex - 1, 0), np.minimum(vertex, len(a) - 1)):  # the segments either side
        np.minimum.at(dist, owner, _segment_distance(points[owner], a[seg], b[seg]))
    return float(np.sqrt(np.mean(dist**2))), float(np.max(dist))


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points ``p`` to the segments ``a``-``b`` (broadcast over leading axes, last axis x, y)."""
    ab = b - a
    length2 = np.sum(ab * ab, axis=-1)
    t = np.clip(np.sum((p - a) * ab, axis=-1) / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
    return np.hypot(*np.moveaxis(p - (a + t[..., None] * ab), -1, 0))


def chattering(u: np.ndarray) -> float:
    """Chattering of a voltage record: RMS of its second difference ``u[k] - 2 u[k-1] + u[k-2]``, in the units of u.

    A smooth command (any frequency well below the sampling rate) scores near 0; switching between two
    levels every sample scores about twice the jump.
    """
    u = np.asarray(u, dtype=float)
    if len(u) < 3:
        return float("nan")
    d2 = u[2:] - 2 * u[1:-1] + u[:-2]
    return float(np.sqrt(np.mean(d2 * d2)))
