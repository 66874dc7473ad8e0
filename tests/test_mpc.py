"""Tests of the tracking MPC (4)-(5): closed loops, targets, terminal sets, warm starts, faults."""

from types import SimpleNamespace

import numpy as np
import pytest
from reference_models import eq7

import mpcc
from mpcc import Bicycle, ConvexPolygon, DragDoubleIntegrator, TrackingMPC
from mpcc.control import MPCSolution

SQUARE = ConvexPolygon.box(0.0, 0.0, 1.0, 1.0)


@pytest.fixture(scope="module")
def bicycle():
    return Bicycle().with_region(SQUARE)


@pytest.fixture(scope="module")
def mpc(bicycle):
    return TrackingMPC(bicycle)


def closed_loop(mpc, x0, reference, steps):
    """mpcc.closed_loop, unpacked into (states, inputs, solutions)."""
    loop = mpcc.closed_loop(mpc, x0, reference, steps)
    return loop.states, loop.inputs, loop.solutions


# x0 and references: straight ahead, needing turns (behind, sideways, diagonal), a small sideways offset
CASES = [([0.05, 0.15, 0, 0], [0.25, 0.25]),
         ([0.3, 0.1, 0, 0], [0.75, 0.75]),
         ([0.25, 0.35, 0, 0], [0.25, 0.75]),
         ([0.5, 0.5, 3.0, 0], [0.9, 0.9]),
         ([0.9, 0.9, -2.0, 0.5], [0.1, 0.1]),
         ([0.5, 0.5, 0, 0], [0.5, 0.51])]


@pytest.mark.parametrize("x0, reference", CASES)
def test_bicycle_closed_loop_reaches_reference(mpc, bicycle, x0, reference):
    # 60 steps: with the input-rate cost (a default since issue 19) the lateral offset of
    # 0.01 (the last case) is parked without reversing, and takes 47 steps instead of 16
    states, inputs, sols = closed_loop(mpc, x0, reference, 60)
    assert all(s.success and not s.fallback for s in sols), [s.status for s in sols if not s.success]
    assert np.max(bicycle.state_violation(states)) <= 1e-6
    assert np.max(bicycle.input_violation(inputs)) <= 1e-6
    for k in range(len(inputs)):
        # the applied trajectory is eq. (7) itself, and the plan predicted it
        np.testing.assert_allclose(states[k + 1], eq7(states[k], inputs[k]), rtol=0, atol=1e-12)
        np.testing.assert_allclose(sols[k].x_pred[1], states[k + 1], rtol=0, atol=1e-7)
    dist = np.linalg.norm(states[:, :2] - reference, axis=1)
    assert dist[-1] < 1e-3, dist[-1]
    # once there at rest it stays (the steady-state terminal set is invariant under
    # u = u_bar = 0); a robot with the input-rate cost may pass within 1e-3 while braking
    at_rest = np.r_[False, np.abs(inputs[:, 0]) < 1e-3]
    first = int(np.argmax((dist < 1e-3) & at_rest))
    assert first > 0 and np.all(dist[first:] < 1e-3)


def test_solution_shapes_and_terminal_set(mpc):
    sol = mpc.solve([0.2, 0.2, 0.5, 0.0], [0.6, 0.4])
    assert isinstance(sol, MPCSolution)
    assert sol.x_pred.shape == (21, 4) and sol.u_pred.shape == (20, 2)
    assert sol.x_bar.shape == (4,) and sol.u_bar.shape == (2,) and sol.r_bar.shape == (2,)
    np.testing.assert_array_equal(sol.u0, sol.u_pred[0])
    np.testing.assert_array_equal(sol.x_pred[0], [0.2, 0.2, 0.5, 0.0])
    # steady-state terminal set: x_N = x_bar, at rest (u_bar = 0), r_bar = C x_bar
    np.testing.assert_allclose(sol.x_pred[-1], sol.x_bar, atol=1e-8)
    np.testing.assert_array_equal(sol.u_bar, 0.0)
    np.testing.assert_array_equal(sol.r_bar, sol.x_bar[:2])
    assert np.isfinite(sol.cost) and sol.cost >= 0 and sol.solve_time > 0 and sol.iterations > 0


@pytest.mark.parametrize("reference, expected, tol", [([1.5, 0.5], [1.0, None], 1e-5),
                                                      ([1.4, 1.3], [1.0, 1.0], 1e-5),
                                                      ([-0.5, 0.3], [0.0, None], 0.03)])
def test_reference_outside_region_puts_r_bar_on_boundary(mpc, bicycle, reference, expected, tol):
    states, inputs, sols = closed_loop(mpc, [0.5, 0.5, 0.0, 0.0], reference, 40)
    r_bar = sols[-1].r_bar
    assert all(s.success for s in sols)
    assert SQUARE.contains(r_bar, tol=1e-9)
    for i, e in enumerate(expected):
        if e is not None:
            assert abs(r_bar[i] - e) < 1e-6
    # it is the closest admissible point (the projection onto the square); for the
    # third case the bicycle arrives at the wall 0.02 off the projection, and sliding
    # along the wall is a manoeuvre whose cost beats the norm's tangential gradient
    # (|dr| * 0.04 w_t): a local minimum of the nonholonomic problem, kept visible here
    np.testing.assert_allclose(r_bar, np.clip(reference, 0, 1), atol=tol)
    np.testing.assert_allclose(states[-1, :2], r_bar, atol=1e-3)
    assert np.max(bicycle.state_violation(states)) <= 1e-9


def test_warm_start_cuts_iterations(mpc):
    states, _, sols = closed_loop(mpc, [0.1, 0.15, 0, 0], [0.75, 0.25], 20)
    warm = [s.iterations for s in sols[1:]]
    cold = [mpc.solve(x, [0.75, 0.25]).iterations for x in states[1:20]]
    # totals, not medians: with the scale-relative norm smoothing cold solves take
    # ~8 iterations, so the medians (4 vs 8) sit on an integer boundary
    ratio = np.sum(warm) / np.sum(cold)
    assert ratio < 0.5, (np.sum(warm), np.sum(cold))


def test_norm_target_reaches_where_quadratic_parks_short(bicycle):
    # 5 cm straight beside the reference: the quadratic target cost's pull (w_t |d|^2) never
    # pays the manoeuvre; from [0.05, 0.15] (ahead and beside) it parks 0.5 mm short with
    # the default options, 3.5 mm with a steady-state continuity weight of 0.1
    x0, r = [0.25, 0.20, 0, 0], [0.25, 0.25]
    quad = TrackingMPC(bicycle, target_cost="quadratic")
    states_q, _, sols_q = closed_loop(quad, x0, r, 45)
    states_n, _, sols_n = closed_loop(TrackingMPC(bicycle, target_cost="norm"), x0, r, 45)
    assert np.linalg.norm(states_n[-1, :2] - r) < 1e-3
    gap = np.linalg.norm(states_q[-1, :2] - r)
    assert gap > 3e-3, gap
    # parked: at rest on its (short) artificial reference
    assert np.linalg.norm(states_q[-1, :2] - sols_q[-1].r_bar) < 1e-4
    assert np.abs(sols_q[-1].u0).max() < 1e-4


def test_fault_injection_returns_shifted_plan(bicycle, mpc):
    good = mpc.solve([0.2, 0.3, 0.0, 0.0], [0.7, 0.6])
    x1 = bicycle.step(good.x0, good.u0)
    starved = TrackingMPC(bicycle, max_solver_iterations=1)
    sol = starved.solve(x1, [0.7, 0.6], warm_start=good)
    assert not sol.success and sol.fallback
    assert "Maximum_Iterations_Exceeded" in sol.status
    np.testing.assert_array_equal(sol.u_pred[:-1], good.u_pred[1:])
    np.testing.assert_array_equal(sol.u_pred[-1], good.u_bar)     # terminal law kappa = u_bar
    np.testing.assert_array_equal(sol.u0, good.u_pred[1])
    np.testing.assert_array_equal(sol.x_pred, bicycle.simulate(x1, sol.u_pred))
    np.testing.assert_allclose(sol.x_pred[1:], np.vstack([good.x_pred[2:], good.x_pred[-1]]), atol=1e-7)
    # chained failures keep shifting the (feasible) plan and never raise; the plan holds
    # only when its inputs are applied in turn, from the state it was shifted to
    x = bicycle.step(x1, sol.u0)
    for _ in range(25):
        sol = starved.solve(x, [0.7, 0.6], warm_start=sol)
        assert not sol.success and sol.fallback
        assert bicycle.input_violation(sol.u0) <= 1e-6
        x = bicycle.step(x, sol.u0)
        assert bicycle.state_violation(x) <= 1e-9
    # no previous plan: hold the current state with the steady-state input (u = 0 for the bicycle)
    hold = starved.solve([0.4, 0.4, 1.0, 0.2], [0.9, 0.9])
    assert hold.fallback and not hold.success
    np.testing.assert_array_equal(hold.u0, [0.0, 0.0])
    np.testing.assert_array_equal(bicycle.step([0.4, 0.4, 1.0, 0.2], hold.u0), [0.4, 0.4, 1.0, 0.2])


def test_fatrop_matches_ipopt(bicycle):
    # the same transcription: step by step the same plans.  With eps = 1e-5 both
    # solvers land in the same local optimum of the (nonconvex) bicycle problem; with
    # the default smoothing fatrop's first solve finds another, cheaper one (26.38
    # against IPOPT's 26.93), so plan-by-plan equality is checked at 1e-5
    mpc = TrackingMPC(bicycle, norm_epsilon=1e-5)
    fat = TrackingMPC(bicycle, backend="fatrop", norm_epsilon=1e-5)
    x, a, b = np.array([0.3, 0.1, 0.0, 0.0]), None, None
    for _ in range(15):
        a = mpc.solve(x, [0.75, 0.75], warm_start=a)
        b = fat.solve(x, [0.75, 0.75], warm_start=b)
        assert a.success and b.success
        np.testing.assert_allclose(b.u_pred, a.u_pred, atol=1e-5)
        np.testing.assert_allclose(b.r_bar, a.r_bar, atol=1e-6)
        assert b.cost == pytest.approx(a.cost, rel=1e-6, abs=1e-9)
        x = bicycle.step(x, a.u0)


def test_ellipsoid_terminal_set_holonomic_robot():
    model = DragDoubleIntegrator().with_region(SQUARE)
    # LQR terminal ingredients of the double integrator at rest, alpha scaled so the
    # ellipsoid spans 0.1 in position (any sub-level set of a valid terminal set is valid)
    from mpcc import terminal_ingredients

    ing = terminal_ingredients(DragDoubleIntegrator(), np.zeros(4), np.zeros(2), np.eye(4), np.eye(2),
                               verify=False, samples=100)
    Pinv = np.linalg.inv(ing.P)
    with pytest.raises(ValueError, match="terminal ellipsoid does not fit"):
        TrackingMPC(model, terminal="ellipsoid", ingredients=ing)
    small = SimpleNamespace(P=ing.P, K=ing.K, alpha=0.1 ** 2 / Pinv[0, 0])
    mpc = TrackingMPC(model, terminal="ellipsoid", ingredients=small, Q=np.eye(4), R=np.eye(2),
                      target_weight=10.0)
    margins = np.sqrt(small.alpha * np.einsum("ij,jk,ik->i", model.A_x, Pinv, model.A_x))
    np.testing.assert_allclose(mpc.ocp.tightening_x, margins)
    states, inputs, sols = closed_loop(mpc, [0.1, 0.1, 0.0, 0.0], [0.8, 0.6], 100)
    assert all(s.success for s in sols)
    for s in sols:
        d = s.x_pred[-1] - s.x_bar
        assert d @ small.P @ d <= small.alpha * (1 + 1e-6)
        # the tightened steady state keeps the whole ellipsoid inside X
        assert np.all(model.A_x @ s.x_bar <= model.b_x - margins + 1e-9)
    assert np.linalg.norm(states[-1, :2] - [0.8, 0.6]) < 1e-3
    # far outside: r_bar stops where the ellipsoid still fits, 1 - 0.1 from the edge
    _, _, sols = closed_loop(mpc, [0.5, 0.5, 0.0, 0.0], [1.5, 0.5], 60)
    assert sols[-1].r_bar[0] == pytest.approx(1 - margins[-4], abs=1e-6)


def test_none_terminal_runs(bicycle):
    mpc = TrackingMPC(bicycle, terminal="none", horizon=5)
    sol = mpc.solve([0.5, 0.5, 0.0, 0.0], [0.6, 0.5])
    assert sol.success and sol.x_pred.shape == (6, 4)


def test_bad_inputs(bicycle, mpc):
    with pytest.raises(ValueError, match=r"violates state constraint row \d \(region facet"):
        mpc.solve([1.2, 0.5, 0.0, 0.0], [0.5, 0.5])
    with pytest.raises(ValueError, match=r"gamma <= 1.496"):
        mpc.solve([0.5, 0.5, 0.0, 1.6], [0.5, 0.5])
    with pytest.raises(ValueError, match="non-finite"):
        mpc.solve([np.nan, 0.5, 0.0, 0.0], [0.5, 0.5])
    with pytest.raises(ValueError, match="x0 must have shape"):
        mpc.solve([0.5, 0.5, 0.0], [0.5, 0.5])
    with pytest.raises(ValueError, match="reference must have shape"):
        mpc.solve([0.5, 0.5, 0.0, 0.0], [0.5, 0.5, 0.1])
    with pytest.raises(ValueError, match="reference has non-finite"):
        mpc.solve([0.5, 0.5, 0.0, 0.0], [np.inf, 0.5])
    with pytest.raises(ValueError, match="warm_start must be an MPCSolution"):
        mpc.solve([0.5, 0.5, 0.0, 0.0], [0.5, 0.5], warm_start="previous")
    short = TrackingMPC(bicycle, horizon=3)
    with pytest.raises(ValueError, match="another model or horizon"):
        mpc.solve([0.5, 0.5, 0.0, 0.0], [0.5, 0.5], warm_start=short.solve([0.5, 0.5, 0, 0], [0.5, 0.5]))
    for horizon in (0, -3, 2.5, True):
        with pytest.raises(ValueError, match="horizon must be an integer >= 1"):
            TrackingMPC(bicycle, horizon=horizon)
    with pytest.raises(ValueError, match="Q must be positive semidefinite"):
        TrackingMPC(bicycle, Q=[1, 1, -0.1, 0])
    with pytest.raises(ValueError, match="Q must be symmetric"):
        TrackingMPC(bicycle, Q=np.triu(np.ones((4, 4))))
    with pytest.raises(ValueError, match=r"Q must be square of shape \(4, 4\)"):
        TrackingMPC(bicycle, Q=np.eye(3))
    with pytest.raises(ValueError, match="R must be positive definite"):
        TrackingMPC(bicycle, R=[1.0, 0.0])
    with pytest.raises(ValueError, match="target_weight"):
        TrackingMPC(bicycle, target_weight=-1)
    with pytest.raises(ValueError, match="target_cost"):
        TrackingMPC(bicycle, target_cost="huber")
    with pytest.raises(ValueError, match="terminal must be"):
        TrackingMPC(bicycle, terminal="box")
    with pytest.raises(ValueError, match="needs ingredients"):
        TrackingMPC(bicycle, terminal="ellipsoid")
    with pytest.raises(ValueError, match="backend must be"):
        TrackingMPC(bicycle, backend="snopt")
    with pytest.raises(ValueError, match="max_solver_iterations"):
        TrackingMPC(bicycle, max_solver_iterations=0)
    with pytest.raises(ValueError, match="model must be an mpcc.Model"):
        TrackingMPC("bicycle")
    with pytest.raises(TypeError):
        TrackingMPC(bicycle, horizn=10)


def test_user_model_without_steady_state_parametrisation():
    """A user-built model: single integrator, steady states found through (4h) x = f(x, u)."""
    import casadi as ca

    from mpcc import Model
    from mpcc.control.models import box_polytope

    A_u, b_u, labels = box_polytope([-1, -1], [1, 1], ["vx", "vy"])
    model = Model(lambda x, u: ca.vertcat(x[0] + 0.1 * u[0], x[1] + 0.1 * u[1]), 2, 2, np.eye(2),
                  A_u=A_u, b_u=b_u, input_labels=labels, name="integrator").with_region(SQUARE)
    mpc = TrackingMPC(model, horizon=10)
    assert mpc.ocp.nw == 4  # w = (x_bar, u_bar)
    states, inputs, sols = closed_loop(mpc, [0.1, 0.9], [0.7, 0.2], 30)
    assert all(s.success for s in sols)
    np.testing.assert_allclose(states[-1], [0.7, 0.2], atol=1e-6)
    np.testing.assert_allclose(sols[-1].u_bar, 0.0, atol=1e-8)
    assert np.max(model.input_violation(inputs)) <= 1e-9


def test_one_controller_serves_many_robots(mpc):
    """solve() is stateless apart from the explicit warm start."""
    a1 = mpc.solve([0.2, 0.2, 0.0, 0.0], [0.6, 0.7])
    mpc.solve([0.8, 0.1, 2.0, -0.3], [0.1, 0.5])
    a2 = mpc.solve([0.2, 0.2, 0.0, 0.0], [0.6, 0.7])
    np.testing.assert_array_equal(a1.u_pred, a2.u_pred)
    np.testing.assert_array_equal(a1.x_pred, a2.x_pred)


def test_fatrop_fault_injection_falls_back(bicycle, mpc):
    good = mpc.solve([0.2, 0.3, 0.0, 0.0], [0.7, 0.6])
    x1 = bicycle.step(good.x0, good.u0)
    starved = TrackingMPC(bicycle, backend="fatrop", max_solver_iterations=2)
    sol = starved.solve(x1, [0.7, 0.6], warm_start=good)
    assert not sol.success and sol.fallback
    assert "ipopt: Maximum_Iterations_Exceeded" in sol.status  # the IPOPT rescue is capped too
    np.testing.assert_array_equal(sol.u_pred[:-1], good.u_pred[1:])


from hypothesis import given, settings
from hypothesis import strategies as st

unit = st.floats(0.02, 0.98)


@settings(max_examples=8, deadline=None)
@given(px=unit, py=unit, theta=st.floats(-3.1, 3.1), rx=unit, ry=unit)
def test_any_start_and_reference_in_the_square(mpc, bicycle, px, py, theta, rx, ry):
    """Cold solves from anywhere in Q: a feasible plan (or a marked fallback), never an exception."""
    x0 = np.array([px, py, theta, 0.0])
    sol = mpc.solve(x0, [rx, ry])
    assert np.all(np.isfinite(sol.u_pred)) and np.all(np.isfinite(sol.x_pred))
    assert bicycle.input_violation(sol.u_pred).max() <= 1e-6
    assert bicycle.state_violation(sol.x_pred[1:]).max() <= 1e-6
    assert sol.success or sol.fallback
    if sol.success:
        assert SQUARE.contains(sol.r_bar, tol=1e-9)
        np.testing.assert_allclose(sol.x_pred[-1], sol.x_bar, atol=1e-7)


def test_unicycle_reaches_reference():
    from mpcc import Unicycle

    model = Unicycle().with_region(SQUARE)
    states, inputs, sols = closed_loop(TrackingMPC(model), [0.2, 0.8, 0.0], [0.7, 0.3], 50)
    assert all(s.success for s in sols)
    assert np.linalg.norm(states[-1, :2] - [0.7, 0.3]) < 1e-3
    assert model.state_violation(states).max() <= 1e-9 and model.input_violation(inputs).max() <= 1e-9


@pytest.mark.slow
def test_jit_is_optional_and_changes_no_bit(monkeypatch):
    import shutil

    from mpcc.experiments.paper import paper_setup

    s = paper_setup(horizon=5)
    model = s.model.with_region(s.region)
    if shutil.which("gcc") is None and shutil.which("cc") is None:
        pytest.skip("no C compiler here")
    plain = mpcc.TrackingMPC(model, horizon=5)
    compiled = mpcc.TrackingMPC(model, horizon=5, jit=True)
    a = mpcc.closed_loop(plain, s.x0[0], [0.6, 0.3], 5)
    b = mpcc.closed_loop(compiled, s.x0[0], [0.6, 0.3], 5)
    np.testing.assert_array_equal(a.states, b.states)
    monkeypatch.setattr(shutil, "which", lambda name: None)
    with pytest.raises(ValueError, match="C compiler"):
        mpcc.TrackingMPC(model, horizon=5, jit=True)
    with pytest.raises(TypeError, match="jit"):
        mpcc.MPCOptions(jit="yes")
