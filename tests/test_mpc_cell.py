"""The position cell of the tracking MPC: parameters of one built problem (issue 13)."""

from types import SimpleNamespace

import numpy as np
import pytest

import mpcc

SQUARE = mpcc.ConvexPolygon.box(0, 0, 1, 1)


@pytest.fixture(scope="module")
def bicycle():
    return mpcc.Bicycle().with_region(SQUARE)


def test_padded_cell_is_the_problem_without_cell(bicycle):
    plain = mpcc.TrackingMPC(bicycle, horizon=8)
    padded = mpcc.TrackingMPC(bicycle, horizon=8, cell_rows=3)
    assert padded.ocp.nlp["p"].numel() == 4 + 2 + 2 + 4 + 1 + 3 * 3   # x0, r, u_prev, w_prev, applied, cell
    x = np.array([0.2, 0.3, 0.4, 0.0])
    a, b = plain.solve(x, [0.7, 0.6]), padded.solve(x, [0.7, 0.6])
    assert a.success and b.success
    assert b.cost == pytest.approx(a.cost, rel=1e-9)
    np.testing.assert_allclose(b.u_pred, a.u_pred, atol=1e-7)


@pytest.mark.parametrize("make", ["bicycle", "drag"])
def test_plan_and_artificial_reference_stay_in_a_changing_cell(bicycle, make):
    model = bicycle if make == "bicycle" else mpcc.DragDoubleIntegrator().with_region(SQUARE)
    mpc = mpcc.TrackingMPC(model, horizon=8, cell_rows=3)
    x = np.zeros(model.nx)
    x[:2] = [0.2, 0.2]
    sol = None
    for k in range(25):
        # a cell that tightens and turns over time (for the bicycle, which can stop at
        # once; the drag robot's cell is fixed), the reference outside it
        a = 0.3 * np.sin(0.2 * k) if make == "bicycle" else 0.1
        k = k if make == "bicycle" else 0
        A = np.array([[1.0, 0.0], [np.sin(a), np.cos(a)], [-1.0, -1.0]])
        A /= np.linalg.norm(A, axis=1, keepdims=True)
        b = np.array([0.55 - 0.003 * k, 0.5, -0.1])
        b[:2] = np.maximum(b[:2], A[:2] @ x[:2] + 1e-3)   # keep the robot inside
        sol = mpc.solve(x, [0.9, 0.9], warm_start=sol, cell=(A, b))
        assert sol.success, sol.status
        pos = sol.x_pred[1:, :2]
        assert np.all(pos @ A.T - b <= 1e-9), k
        assert np.all(A @ sol.r_bar - b <= 1e-9), k
        x = model.step(x, sol.u0)
    # the artificial reference sits on the cell boundary nearest the reference
    assert np.max(A @ sol.r_bar - b) == pytest.approx(-1e-7, abs=1e-6)


def test_ellipsoid_terminal_set_lies_in_the_cell():
    model = mpcc.DragDoubleIntegrator().with_region(SQUARE)
    ing = mpcc.terminal_ingredients(mpcc.DragDoubleIntegrator(), np.zeros(4), np.zeros(2), np.eye(4), np.eye(2),
                                    verify=False, samples=100)
    Pinv = np.linalg.inv(ing.P)
    small = SimpleNamespace(P=ing.P, K=ing.K, alpha=0.1 ** 2 / Pinv[0, 0])
    mpc = mpcc.TrackingMPC(model, terminal="ellipsoid", ingredients=small, Q=np.eye(4), R=np.eye(2),
                           target_weight=10.0, cell_rows=1, horizon=10)
    A, b = np.array([[1.0, 0.0]]), np.array([0.6])
    x = np.array([0.2, 0.5, 0.0, 0.0])
    sol = None
    for _ in range(40):
        sol = mpc.solve(x, [0.9, 0.5], warm_start=sol, cell=(A, b))
        assert sol.success
        x = model.step(x, sol.u0)
    # r_bar stops where the whole terminal ellipsoid (projected on the position) fits in the cell
    margin = np.sqrt(small.alpha * Pinv[0, 0])
    assert sol.r_bar[0] == pytest.approx(0.6 - margin, abs=1e-6)


def test_cell_validation(bicycle):
    mpc = mpcc.TrackingMPC(bicycle, horizon=4, cell_rows=2)
    x = [0.2, 0.2, 0, 0]
    with pytest.raises(ValueError, match="3 half-planes, the MPC was built for cell_rows=2"):
        mpc.solve(x, [0.5, 0.5], cell=(np.ones((3, 2)), np.ones(3)))
    with pytest.raises(ValueError, match="cell must be"):
        mpc.solve(x, [0.5, 0.5], cell=(np.ones(2), np.ones(1)))
    with pytest.raises(ValueError, match="non-finite"):
        mpc.solve(x, [0.5, 0.5], cell=(np.array([[np.nan, 0]]), np.ones(1)))
    with pytest.raises(ValueError, match="cell_rows > 0"):
        mpcc.TrackingMPC(bicycle, horizon=4).solve(x, [0.5, 0.5], cell=(np.ones((1, 2)), np.ones(1)))
    with pytest.raises(ValueError, match="cell_rows must be an integer >= 0"):
        mpcc.TrackingMPC(bicycle, horizon=4, cell_rows=-1)
