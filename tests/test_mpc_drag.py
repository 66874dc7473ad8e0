"""Default MPC options on the holonomic DragDoubleIntegrator: every solve converges.

With the 1e-5 smoothing of the norm target cost (the old default) IPOPT stalled at
its iteration limit in this fleet: for a holonomic robot the exact penalty puts
r_bar on the reference, i.e. the optimum sits on the (barely smoothed) kink of
the norm, where the target cost's curvature is w_t / eps.
"""

import itertools

import numpy as np

from mpcc import (
    ConvexPolygon,
    DragDoubleIntegrator,
    TrackingMPC,
    coverage_cost,
    simulate_mpcc,
)

PAPER_POSITIONS = np.array([(0.05, 0.15), (0.1, 0.15), (0.25, 0.35), (0.3, 0.1)])
GRID = np.array([(0.25, 0.25), (0.25, 0.75), (0.75, 0.25), (0.75, 0.75)])


def test_default_norm_epsilon_is_the_documented_one():
    # 1e-3 times the diagonal of the positions' bounding box, whatever the model
    model = DragDoubleIntegrator().with_region(ConvexPolygon.box(0, 0, 1, 1))
    assert TrackingMPC(model).norm_epsilon == 1e-3 * np.sqrt(2)
    big = DragDoubleIntegrator().with_region(ConvexPolygon.box(-3, 1, 1, 4))
    assert TrackingMPC(big).norm_epsilon == np.float64(1e-3 * 5.0)
    assert TrackingMPC(DragDoubleIntegrator()).norm_epsilon == 1e-3   # no region: unbounded


def test_drag_double_integrator_fleet_has_no_solver_failure_and_reaches_the_grid():
    square = ConvexPolygon.box(0.0, 0.0, 1.0, 1.0)
    x0 = np.zeros((4, 4))
    x0[:, :2] = PAPER_POSITIONS
    res = simulate_mpcc(DragDoubleIntegrator(), x0, square, iterations=50, backend="ipopt",
                        progress=False)
    statuses = np.asarray(res.statuses)
    success = np.asarray(res.success)
    assert success.all(), sorted(set(statuses[~success].tolist()))
    final = res.states[-1][:, :2]
    # the 2x2 grid is the centroidal configuration of 4 robots in the unit square
    # (H = 4 * (0.5^4 / 6) = 1/24); match robots to grid points, nearest assignment
    best = min(itertools.permutations(range(4)),
               key=lambda p: np.max(np.linalg.norm(final - GRID[list(p)], axis=1)))
    assert np.max(np.linalg.norm(final - GRID[list(best)], axis=1)) < 0.05
    assert abs(coverage_cost(final, square) - 1 / 24) < 1e-3
    assert np.max(DragDoubleIntegrator().with_region(square).state_violation(res.states)) <= 1e-9
