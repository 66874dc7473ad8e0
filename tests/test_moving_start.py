"""The first solve of a run: the input-rate cost has no term for u_0 (docs/motion.md, moving densities).

The rate cost ``sum_l |u_l - u_{l-1}|_Rd^2`` is smoothness against the input applied at the
previous step; before the first solve nothing was applied, so the first solve drops the
l = 0 term (``parameter_layout["u_prev_applied"]`` 0) and every later solve keeps it (1).
Checked on the cost (the two parameter values differ by exactly that term, for any plan),
on the solution (the first solve is a fixed point: with ``u_prev`` its own u_0 and the term
on, the solver returns the same plan) and on the motion (a bicycle at rest facing a far
reference starts at its top speed, while with the term on against rest it starts slower).
"""

import numpy as np
import pytest

import mpcc
from mpcc.control.ocp import motion_weights

SQ = mpcc.ConvexPolygon.box(0, 0, 1, 1)


@pytest.fixture(scope="module")
def mpc():
    return mpcc.TrackingMPC(mpcc.Bicycle().with_region(SQ), options=mpcc.MPCOptions(horizon=10))


def test_the_parameter_says_whether_an_input_was_applied(mpc):
    x0, ref = np.array([0.2, 0.3, 0.0, 0.0]), np.array([0.7, 0.4])
    at = mpc.parameter_layout["u_prev_applied"]
    p0 = mpc.parameters(x0, ref)
    assert p0[at].tolist() == [0.0]
    sol = mpc.solve(x0, ref)
    p1 = mpc.parameters(x0, ref, previous=sol)
    assert p1[at].tolist() == [1.0]
    assert np.array_equal(p1[mpc.parameter_layout["u_prev"]], sol.u0)


def test_the_two_costs_differ_by_the_first_rate_term_for_any_plan(mpc):
    rng = np.random.default_rng(3)
    o, layout = mpc.ocp, mpc.parameter_layout
    Rd = motion_weights(mpc.options, mpc.model)["rate_weight"]
    assert Rd is not None and Rd[0, 0] > 0           # the default: 10 R on the speed
    N = o.idx_u.shape[0]
    for _ in range(5):
        x0 = np.concatenate([rng.uniform(0.1, 0.9, 2), rng.uniform(-1, 1, 2)])
        p = mpc.parameters(x0, rng.uniform(0, 1, 2))
        p[layout["u_prev"]] = u_prev = rng.uniform(-1, 1, 2)
        xs, us, w = rng.normal(size=(N + 1, 4)), rng.normal(size=(N, 2)), rng.normal(size=o.nw)
        z = mpc.warm_starts.pack(xs, us, w, u_prev)
        off, on = p.copy(), p.copy()
        off[layout["u_prev_applied"]], on[layout["u_prev_applied"]] = 0.0, 1.0
        d = us[0] - u_prev
        assert mpc.plan_cost(z, on) - mpc.plan_cost(z, off) == pytest.approx(d @ Rd @ d, rel=1e-10, abs=1e-12)


def test_the_first_solve_is_a_fixed_point_of_the_rate_cost(mpc):
    # with u_prev = u_0^* the term and its gradient vanish at the first solve's plan, so the
    # problem with the term on has the same solution; with u_prev = 0 (the robot at rest,
    # the term on) it has not: the rate term pulls the first speed toward 0
    x0, ref = np.array([0.5, 0.5, 0.0, 0.0]), np.array([0.8, 0.5])
    first = mpc.solve(x0, ref)
    assert first.success
    p = mpc.parameters(x0, ref)
    p[mpc.parameter_layout["u_prev_applied"]] = 1.0
    rest = mpc.exact.solve(x0, ref, None, p)
    p[mpc.parameter_layout["u_prev"]] = first.u0
    again = mpc.exact.solve(x0, ref, None, p)
    assert again.success and rest.success
    np.testing.assert_allclose(again.u_pred, first.u_pred, atol=1e-5)
    assert first.u0[0] > 0.99 * mpc.model.v_max and rest.u0[0] < 0.8 * mpc.model.v_max


def test_a_bicycle_at_rest_starts_at_its_top_speed_and_brakes_smoothly(mpc):
    # 0.3 ahead: three steps at the top speed; against rest (the term on) it started at 0.6 v_max
    x, ref, sol, v = np.array([0.5, 0.5, 0.0, 0.0]), np.array([0.8, 0.5]), None, []
    for _ in range(12):
        sol = mpc.solve(x, ref, warm_start=sol)
        assert sol.success
        v.append(sol.u0[0])
        x = np.asarray(mpc.model.step(x, sol.u0), dtype=float).ravel()
    v = np.array(v)
    assert v[0] > 0.99 * mpc.model.v_max, v
    # the later solves keep the rate cost against the applied input: it brakes step by step,
    # with no reversal (a sign change among the speeds above 10 % of the bound)
    fast = np.abs(v) > 0.1 * mpc.model.v_max
    assert np.all(v[fast] > 0) and np.all(np.diff(v[:fast.sum()]) < 0), v
    assert np.abs(x[:2] - ref).max() < 0.02, x
