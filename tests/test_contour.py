"""The contour error of a 2-D drawing (``dea_cli.signals.contour_errors``): the distance of each measured point
from the reference's path, against a circle whose answer is known and against a brute-force scan of every
segment."""

from __future__ import annotations

import numpy as np
import pytest

from dea_cli.signals import contour_errors


def test_a_circle_traced_late_and_wide_has_the_offset_as_its_contour_error() -> None:
    """A pen 5 µm outside a 1 mm circle and 0.3 rad late: 5 µm from the path at every point, though the error at
    the same instant is 300 µm."""
    t = np.linspace(0, 2 * np.pi, 5001)
    path = 1e-3 * np.column_stack([np.cos(t), np.sin(t)])
    pen = (1e-3 + 5e-6) * np.column_stack([np.cos(t - 0.3), np.sin(t - 0.3)])
    rms, top = contour_errors(path, pen)
    sagitta = 1e-3 * (1 - np.cos(np.pi / 5000))  # a chord's depth below the arc
    assert rms == pytest.approx(5e-6, abs=sagitta) and top == pytest.approx(5e-6, abs=sagitta)
    assert np.sqrt(np.mean(np.sum((pen - path) ** 2, axis=1))) > 2.9e-4


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_distance_is_that_of_the_nearest_segment(seed: int) -> None:
    """A random walk of 300 vertices (segments of very different lengths) and 400 points around it: the same
    distances as measuring every point against every segment."""
    rng = np.random.default_rng(seed)
    path = np.cumsum(rng.normal(size=(300, 2)) * rng.uniform(0.01, 3.0, (300, 1)), axis=0)
    points = rng.normal(size=(400, 2)) * 8 + path.mean(axis=0)
    a, b = path[:-1], path[1:]
    ab = b - a
    t = np.clip(np.einsum("mnk,nk->mn", points[:, None] - a, ab) / np.sum(ab * ab, axis=1), 0, 1)
    brute = np.min(np.linalg.norm(points[:, None] - (a + t[..., None] * ab), axis=2), axis=1)
    rms, top = contour_errors(path, points)
    assert rms == pytest.approx(np.sqrt(np.mean(brute**2)), rel=1e-12)
    assert top == pytest.approx(brute.max(), rel=1e-12)


def test_points_on_the_path_are_at_zero_and_bad_shapes_are_refused() -> None:
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    assert contour_errors(path, np.array([[0.5, 0.0], [1.0, 0.25], [1.0, 1.0]])) == (0.0, 0.0)
    with pytest.raises(ValueError, match="need a path"):
        contour_errors(path[:1], path)
    with pytest.raises(ValueError, match="need a path"):
        contour_errors(path, np.zeros((3, 3)))
