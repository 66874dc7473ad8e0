"""Solver faults are data: a starved solver, and failures injected into one robot only."""

import numpy as np
import pytest

from mpcc import simulate_mpcc
from mpcc.experiments.paper import paper_setup, reproduce_paper


def check_faults_handled(res, setup):
    """Every failure recorded, fallback applied, constraints met, model followed exactly."""
    model = setup.model.with_region(setup.region)
    K = res.iterations
    # recorded: a failure is exactly a fallback, with the solver's word kept
    np.testing.assert_array_equal(res.fallback, ~res.success)
    assert all(s and s != "Solve_Succeeded" for s in res.statuses[~res.success])
    for k in range(K):
        for i in range(res.n_robots):
            assert np.array_equal(res.states[k + 1, i], model.step(res.states[k, i], res.inputs[k, i]))
            if res.fallback[k, i]:
                if k == 0:
                    # no previous plan: hold the steady state at the current position (u = 0)
                    np.testing.assert_array_equal(res.inputs[k, i], 0.0)
                else:
                    # the shifted previous plan: its second input is applied now
                    np.testing.assert_array_equal(res.inputs[k, i], res.planned_inputs[k - 1, i, 1])
                    np.testing.assert_array_equal(res.planned_inputs[k, i, :-1],
                                                  res.planned_inputs[k - 1, i, 1:])
    assert model.state_violation(res.states).max() <= 1e-9
    assert model.input_violation(res.inputs).max() <= 1e-9
    assert res.summary()["solver_failures"] == int((~res.success).sum())


@pytest.fixture(scope="module")
def setup():
    return paper_setup()


@pytest.mark.slow
def test_starved_solver_run_completes(setup):
    res = reproduce_paper(iterations=30, backend="ipopt", max_solver_iterations=3, progress=False)
    assert res.iterations == 30
    assert (~res.success).sum() > 0
    assert set(res.statuses[~res.success]) == {"Maximum_Iterations_Exceeded"}
    check_faults_handled(res, setup)


@pytest.mark.slow
def test_partly_starved_solver_applies_shifted_plans(setup):
    # 30 solver iterations: cold starts fail, warm starts mostly succeed, so some robots
    # fall back on the shifted plan of a successful solve (not only the hold plan)
    res = reproduce_paper(iterations=30, backend="ipopt", max_solver_iterations=30, progress=False)
    assert res.success.any() and (~res.success).any()
    after_success = [(k, i) for k in range(1, 30) for i in range(4)
                     if res.fallback[k, i] and res.success[k - 1, i]]
    assert after_success, "this set-up is meant to produce a fallback right after a success"
    check_faults_handled(res, setup)


def test_failures_in_one_robot_leave_the_others_alone(setup):
    kw = dict(iterations=12, horizon=10, backend="ipopt", progress=False, mpc_options=setup.mpc_options,
              reference_update="gate")
    nominal = simulate_mpcc(setup.model, setup.x0, setup.region, **kw)
    injected = simulate_mpcc(setup.model, setup.x0, setup.region,
                             robot_options=[None, None, None, {"max_solver_iterations": 2}], **kw)
    assert nominal.success.all()
    assert not injected.success[:, 3].any()  # robot 3 fails at every iteration ...
    assert injected.success[:, :3].all()     # ... and nobody else does
    check_faults_handled(injected, setup)
    # Robot i's computation (lines 4-6) depends on its own state, warm start and reference
    # only; the gate couples robots solely through the references it hands out.  So each
    # healthy robot's trajectory is bit-identical to the nominal one for as long as its
    # own reference history is.
    diverged = False
    for i in range(3):
        same_ref = np.all(injected.references[:, i] == nominal.references[:, i], axis=1)
        k_i = int(np.argmin(same_ref)) if not same_ref.all() else nominal.iterations + 1
        assert k_i >= 1  # line 1 depends on p(0) only
        np.testing.assert_array_equal(injected.inputs[:k_i, i], nominal.inputs[:k_i, i])
        np.testing.assert_array_equal(injected.states[:k_i + 1, i], nominal.states[:k_i + 1, i])
        diverged |= k_i <= nominal.iterations
    # and the coupling is real: a robot that never moves changes the others' centroids
    assert diverged
