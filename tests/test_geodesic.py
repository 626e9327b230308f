"""Levenberg-Marquardt with geodesic acceleration (identification's last stage) on problems with known minima."""

from __future__ import annotations

import numpy as np

from dea_cli.identify.geodesic import geodesic_lm


def rosenbrock(points: np.ndarray) -> np.ndarray:
    """Rosenbrock's valley as least squares, plus 1000 samples of noise-like residuals that do not depend on the
    point (so the noise variance the stopping rule estimates is 1e-6 per sample)."""
    x, y = points[:, 0], points[:, 1]
    fixed = 1e-3 * np.random.default_rng(0).standard_normal(1000)
    return np.column_stack([10.0 * (y - x**2), 1.0 - x, np.broadcast_to(fixed, (len(points), 1000))])


def jac(point: np.ndarray) -> np.ndarray:
    J = np.zeros((1002, 2))
    J[0] = [-20.0 * point[0], 10.0]
    J[1] = [-1.0, 0.0]
    return J


def test_follows_rosenbrocks_curved_valley_to_the_minimum() -> None:
    res = geodesic_lm(rosenbrock, jac, np.array([-1.2, 1.0]), (np.array([-5.0, -5.0]), np.array([5.0, 5.0])))
    assert res.converged
    np.testing.assert_allclose(res.x, [1.0, 1.0], atol=2e-3)
    assert res.loss == float(rosenbrock(res.x[None])[0] @ rosenbrock(res.x[None])[0])


def test_a_minimum_outside_the_bounds_ends_on_the_bound() -> None:
    # x <= 0.5: the constrained minimum of Rosenbrock is at x = 0.5, y = x^2 = 0.25 (the valley's floor)
    res = geodesic_lm(rosenbrock, jac, np.array([-1.2, 1.0]), (np.array([-5.0, -5.0]), np.array([0.5, 5.0])))
    assert res.converged
    np.testing.assert_allclose(res.x, [0.5, 0.25], atol=1e-3)
    assert np.all(res.x <= [0.5, 5.0])


def test_stops_within_its_budget() -> None:
    res = geodesic_lm(
        rosenbrock, jac, np.array([-1.2, 1.0]), (np.array([-5.0, -5.0]), np.array([5.0, 5.0])), max_nfev=12
    )
    assert res.nfev <= 12 + 4  # a Jacobian (n + 1) and the two evaluations of the step it was taking
    assert not res.converged
