"""The real-time iteration backend (issue 12): fixed SQP steps on HPIPM, safe by rollout.

Tested against mathematics: the rollout is the model's own trajectory (bit for
bit), a KKT point of (4) is a fixed point of the SQP step, a plan whose rollout
breaks a constraint is never applied (the shifted previous plan is), and in
closed loop every applied state and input meets its constraints exactly.
"""

import numpy as np
import pytest

import mpcc
from mpcc.experiments.paper import PAPER_MPC_OPTIONS, paper_setup

N = 20


@pytest.fixture(scope="module")
def setup():
    return paper_setup(horizon=N)


@pytest.fixture(scope="module")
def mpc(setup):
    model = setup.model.with_region(setup.region)
    return mpcc.TrackingMPC(model, horizon=N, backend="rti", **PAPER_MPC_OPTIONS)


@pytest.fixture(scope="module")
def solved(setup, mpc):
    x0 = np.asarray(setup.x0[1], float)
    ref = np.array([0.25, 0.75])
    sol = mpc.solve(x0, ref)  # cold: the NLP backend
    return x0, ref, sol


def test_cold_start_is_the_nlp_solve(mpc, solved):
    _, _, sol = solved
    assert sol.success and not sol.status.startswith("rti")
    assert mpc.nlp_backend in ("fatrop", "ipopt")


def test_rollout_is_the_model_trajectory_bit_for_bit(mpc, solved):
    x0, ref, sol = solved
    rng = np.random.default_rng(1)
    us = sol.u_pred + 0.05 * rng.standard_normal(sol.u_pred.shape)
    o = mpc.ocp
    z = np.zeros(o.lbx.size)
    z[o.idx_u], z[o.idx_w] = us, sol.w
    zr, _, _ = mpc.strategy._verify(z, x0, mpc.parameters(x0, ref))
    np.testing.assert_array_equal(zr[o.idx_x], mpc.model.simulate(x0, us))
    np.testing.assert_array_equal(zr[o.idx_u], us)


def test_a_kkt_point_is_a_fixed_point_of_the_sqp_step(mpc, solved):
    x0, ref, sol = solved
    p = mpc.parameters(x0, ref)
    # the plan with its previous-input states (v_0 = u_prev, v_{l+1} = u_l)
    z = mpc.warm_starts.pack(sol.x_pred, sol.u_pred, sol.w, p[mpc.parameter_layout["u_prev"]])
    step = mpc.strategy._sqp(z, p) - z
    # the NLP solver's tolerance (1e-8) and the back-off margin (1e-7), not the size of a step
    assert np.abs(step).max() < 1e-4, np.abs(step).max()


def test_warm_solves_take_the_fixed_sqp_steps(setup, mpc, solved):
    x0, ref, sol = solved
    x1 = mpc.model.step(x0, sol.u0)
    nxt = mpc.solve(x1, ref, warm_start=sol)
    steps = mpc.strategy.sqp_steps
    assert nxt.status.startswith(f"rti: {steps} SQP step(s)"), nxt.status
    assert nxt.iterations == steps and nxt.success and not nxt.fallback
    # the returned plan is the exact rollout of its inputs from x1
    np.testing.assert_array_equal(nxt.x_pred, mpc.model.simulate(x1, nxt.u_pred))
    assert mpc.model.state_violation(nxt.x_pred[1:-1]).max() == 0.0


def test_a_plan_that_breaks_a_constraint_is_not_applied(mpc, solved, monkeypatch):
    x0, ref, sol = solved
    x1 = mpc.model.step(x0, sol.u0)
    o = mpc.ocp

    def reckless(z, p, lam=None):
        z = z.copy()
        z[o.idx_u[:, 0]] = 1.0  # full speed ahead for the whole horizon: out of the unit square
        return z

    monkeypatch.setattr(mpc.strategy, "_sqp", reckless)
    nxt = mpc.solve(x1, ref, warm_start=sol)
    assert nxt.fallback and not nxt.success
    assert "rejected: rollout violates a state/input constraint" in nxt.status
    np.testing.assert_array_equal(nxt.u_pred[:-1], sol.u_pred[1:])   # the shifted previous plan
    assert mpc.model.state_violation(nxt.x_pred).max() == 0.0


@pytest.mark.parametrize("problem", ["defaults", "paper", "gate"])
def test_closed_loop_reaches_the_paper_optimum_safely(setup, problem):
    opts = dict(PAPER_MPC_OPTIONS, **(mpcc.MPCOptions.PAPER if problem == "paper" else {}))
    rule = "gate" if problem == "gate" else None
    res = mpcc.simulate_mpcc(setup.model, setup.x0, setup.region, iterations=100, horizon=N,
                             backend="rti", progress=False, mpc_options=opts, reference_update=rule)
    m = setup.model.with_region(setup.region)
    assert m.state_violation(res.states).max() == 0.0
    assert m.input_violation(res.inputs).max() == 0.0
    for k in range(res.iterations):
        for i in range(res.n_robots):
            np.testing.assert_array_equal(res.states[k + 1, i], m.step(res.states[k, i], res.inputs[k, i]))
    # the goal of issue 12: H(100) <= 1.002 x 1/24 and, on the paper's cost, every robot within
    # 0.01 of its grid centre (measured 0.0020 and 1.00003 x).  With the motion terms (the
    # defaults) the end game is slower, for the exact solves too: measured 1.0009 x and 0.0104
    # (the exact fatrop run: 1.0004 x and 0.0096), see docs/motion.md
    grid = np.asarray(setup.optimal_positions)
    d = np.linalg.norm(res.positions[-1][:, None] - grid[None], axis=2).min(axis=1)
    assert res.costs[-1] <= 1.002 * setup.optimal_cost
    if problem == "paper":
        assert d.max() <= 0.01
    # most solves are real-time steps; the exact ones are those whose plan lagged behind a
    # reference that jumped: under the paper's gate (measured 39 and 43 of 396), hardly ever
    # under the default rule "fixed-point", whose references stay put (measured 0)
    exact = sum("exact solve" in s for s in res.statuses[1:].ravel())
    assert exact < 0.2 * res.statuses[1:].size
    if rule == "gate":
        assert exact > 0


def test_workers_carry_the_sqp_iterate(setup):
    kw = dict(iterations=4, horizon=10, backend="rti", progress=False, mpc_options=PAPER_MPC_OPTIONS)
    ser = mpcc.simulate_mpcc(setup.model, setup.x0, setup.region, **kw)
    par = mpcc.simulate_mpcc(setup.model, setup.x0, setup.region, workers=2, **kw)
    np.testing.assert_array_equal(par.states, ser.states)
    np.testing.assert_array_equal(par.planned_inputs, ser.planned_inputs)


def test_rti_arguments_are_checked(mpc):
    from mpcc.control.rti import RealTimeIteration

    with pytest.raises(ValueError, match="sqp_steps"):
        RealTimeIteration(mpc, sqp_steps=0)
    with pytest.raises(ValueError, match="damping"):
        RealTimeIteration(mpc, damping=-1.0)
    with pytest.raises(ValueError, match="terminal_tol"):
        RealTimeIteration(mpc, terminal_tol=0.0)
    with pytest.raises(ValueError, match="step_tol"):
        RealTimeIteration(mpc, step_tol=0.0)
    with pytest.raises(ValueError, match="QP solver"):
        RealTimeIteration(mpc, qp_solver="nonexistent")


def test_exact_fallback_reaches_the_exact_end(setup):
    opts = {**PAPER_MPC_OPTIONS,
            "solver_options": {**PAPER_MPC_OPTIONS["solver_options"], "rti.exact_fallback": True,
                               "rti.step_tol": 1e-4}}
    kw = dict(iterations=100, horizon=N, progress=False)
    res = mpcc.simulate_mpcc(setup.model, setup.x0, setup.region, backend="rti", mpc_options=opts, **kw)
    exact = mpcc.simulate_mpcc(setup.model, setup.x0, setup.region, mpc_options=PAPER_MPC_OPTIONS, **kw)
    grid = np.asarray(setup.optimal_positions)
    d = np.linalg.norm(res.positions[-1][:, None] - grid[None], axis=2).min(axis=1)
    # the exact solves' own end (measured 1.00042 x 1/24, this run 1.00040 x and 0.0080)
    assert d.max() <= 0.01 and res.costs[-1] <= (1 + 1e-4) * exact.costs[-1]
    statuses = res.statuses.ravel()
    accepted = sum(s.startswith("rti") and "exact" not in s for s in statuses)
    assert 0 < accepted < statuses.size  # both kinds of solve happened
    assert setup.model.with_region(setup.region).state_violation(res.states).max() == 0.0


def test_the_conic_buffer_solves_every_qp_not_only_the_first(mpc, solved):
    # CasADi 3.8.2: a second evaluation through one FunctionBuffer left the result
    # unwritten; _ConicBuffer re-binds its outputs, so each solve equals a fresh call
    import casadi as ca

    x0, ref, sol = solved
    rti = mpc.strategy
    prep, qp = rti._prep, rti._qp
    x1 = mpc.model.step(x0, sol.u0)
    z = rti._guess(x1, sol)
    prep.inputs["p"][:] = mpc.parameters(x1, ref, previous=sol)
    prep.inputs["mu"][:] = rti._mu
    for _ in range(3):
        prep.inputs["z"][:] = z
        prep.run()
        qp.run()
        fresh = rti._qp_fn(**{k: ca.DM(rti._qp_fn.sparsity_in(k), v) for k, v in prep.outputs.items()})
        np.testing.assert_allclose(qp.x, np.asarray(fresh["x"]).ravel(), rtol=0, atol=1e-12)
        z = z + qp.x


@pytest.fixture(scope="module")
def convexified(setup):
    model = setup.model.with_region(setup.region)
    # the convexified Hessian is tuned on the paper's cost (MPCOptions.PAPER); with the motion
    # terms it does not reach the grid (measured 0.043 from it, H 1.0076 x, 13-29 reversals;
    # no damping in 1-10 with 2-3 steps does: docs/backend_notes.md)
    opts = {**PAPER_MPC_OPTIONS, **mpcc.MPCOptions.PAPER,
            "solver_options": {**PAPER_MPC_OPTIONS["solver_options"], "rti.hessian": "convexified", "rti.damping": 3.0,
                                                    "rti.damping_w": 1.0, "rti.sqp_steps": 2,
                                                    "rti.lag_ratio": 0.0}}
    return mpcc.TrackingMPC(model, horizon=N, backend="rti", **opts), opts


def test_the_multipliers_of_the_dynamics_are_recovered_exactly(setup, convexified, solved):
    # at a KKT point of (4), the QP step is ~0 and its multipliers, dynamics rows
    # recovered by back-substitution, are the NLP's
    _, opts = convexified
    opts = {**opts, **mpcc.MPCOptions.VEHICLE_MOTION}    # with the previous-input states
    mpc = mpcc.TrackingMPC(setup.model.with_region(setup.region), horizon=N, backend="rti", **opts)
    assert mpc.ocp.idx_v.size
    x0, ref, _ = solved
    sol = mpc.solve(x0, ref)
    rti, p = mpc.strategy, mpc.parameters(x0, ref)
    z = mpc.warm_starts.pack(sol.x_pred, sol.u_pred, sol.w, p[mpc.parameter_layout["u_prev"]])
    lam_nlp = rti._sign * sol.lam_g[rti._order]
    step = rti._sqp(z, p, lam_nlp) - z
    assert np.abs(step).max() < 1e-4
    np.testing.assert_allclose(rti._last_lam, lam_nlp, rtol=0, atol=1e-3 * np.abs(lam_nlp).max())


def test_convexified_closed_loop_reaches_the_grid_safely(setup, convexified):
    _, opts = convexified
    res = mpcc.simulate_mpcc(setup.model, setup.x0, setup.region, iterations=100, horizon=N,
                             backend="rti", progress=False, **opts)
    m = setup.model.with_region(setup.region)
    assert m.state_violation(res.states).max() == 0.0
    assert m.input_violation(res.inputs).max() == 0.0
    grid = np.asarray(setup.optimal_positions)
    d = np.linalg.norm(res.positions[-1][:, None] - grid[None], axis=2).min(axis=1)
    # measured 0.0058 and 1.00018 x 1/24 (a narrow point: damping 2 or 4 miss, see mpcc.control.rti)
    assert d.max() <= 0.01 and res.costs[-1] <= 1.002 * setup.optimal_cost


def test_stop_tol_ends_the_steps_early(mpc, solved, monkeypatch):
    x0, ref, sol = solved
    monkeypatch.setattr(mpc.strategy, "stop_tol", 1e9)
    monkeypatch.setattr(mpc.strategy, "sqp_steps", 3)
    nxt = mpc.solve(mpc.model.step(x0, sol.u0), ref, warm_start=sol)
    assert nxt.status.startswith("rti: 1 SQP step(s)") and nxt.iterations == 1


def test_new_rti_arguments_are_checked(mpc):
    from mpcc.control.rti import RealTimeIteration

    with pytest.raises(ValueError, match="hessian"):
        RealTimeIteration(mpc, hessian="exact")
    with pytest.raises(ValueError, match="stop_tol"):
        RealTimeIteration(mpc, stop_tol=-1.0)
    with pytest.raises(ValueError, match="damping_w"):
        RealTimeIteration(mpc, damping_w=-1.0)
    with pytest.raises(ValueError, match="lag_ratio"):
        RealTimeIteration(mpc, lag_ratio=-0.5)


def test_a_plan_that_lags_its_reference_is_replaced_by_an_exact_solve(setup, mpc):
    # a robot parked on its artificial reference with the reference 0.3 away: the
    # stationary point where no input moves a bicycle at rest to first order
    x0 = np.asarray(setup.x0[1], float)
    parked = mpc.solve(x0, mpc.model.C @ x0)
    assert np.linalg.norm(parked.r_bar - mpc.model.C @ x0) < 1e-3
    far = mpc.model.C @ x0 + np.array([0.0, 0.3])
    nxt = mpc.solve(x0, far, warm_start=parked)
    assert nxt.status.startswith("rti: plan lags its reference -> exact solve"), nxt.status
    assert nxt.success and np.linalg.norm(nxt.r_bar - far) < 1e-3
    assert mpc.model.state_violation(nxt.x_pred).max() == 0.0
    # the next real-time step starts from the exact plan
    x1 = mpc.model.step(x0, nxt.u0)
    assert mpc.solve(x1, far, warm_start=nxt).status.startswith("rti: 1 SQP step(s)")


def test_a_lagging_exact_solve_is_retried_from_a_wiggle(setup, mpc, monkeypatch):
    # the warm exact solve can converge back to the parked point (its own stall test
    # is at 1e-6): then the solve from a wiggled start decides
    x0 = np.asarray(setup.x0[1], float)
    parked = mpc.solve(x0, mpc.model.C @ x0)
    far = mpc.model.C @ x0 + np.array([0.0, 0.3])
    stuck = mpc.fallback(x0, far, parked, "parked", 0.0, 0)  # the parked plan, costed for `far`
    stuck.success, stuck.fallback = True, False
    monkeypatch.setattr(mpc.strategy, "_exact", lambda x0, reference, warm_start, p: stuck)
    nxt = mpc.solve(x0, far, warm_start=parked)
    assert nxt.status.startswith("rti: plan lags its reference -> exact solve"), nxt.status
    assert nxt.success and np.linalg.norm(nxt.r_bar - far) < 1e-3
    assert mpc.model.state_violation(nxt.x_pred).max() == 0.0
