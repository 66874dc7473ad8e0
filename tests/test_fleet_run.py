"""Algorithm 1 closed loop: shapes, meanings and invariants of a short fleet run."""

import numpy as np
import pytest
from lloyd_fleet import assert_same_run

import mpcc
from mpcc import (
    Bicycle,
    ConvexPolygon,
    FleetResult,
    coverage_cost,
    simulate_mpcc,
)
from mpcc.experiments.paper import paper_setup
from mpcc.fleet import reference_gate

# 8 iterations: with the motion terms (the defaults since issue 19) robot 0, 0.035 from its
# first reference and facing away from it, swings out before it comes in, so the paper's gate
# first updates at iteration 6 (without them, at iteration 0)
K, N = 8, 8


def bicycle_step(x, u, Ts=0.1, L=0.005):
    """Eq. (7) in plain numpy, independent of the package."""
    px, py, th, ga = x
    v, de = u
    return np.array([px + Ts * np.cos(th) * v, py + Ts * np.sin(th) * v,
                     th + Ts * np.tan(ga) * v / L, ga + Ts * de])


@pytest.fixture(scope="module")
def setup():
    return paper_setup(horizon=N)


@pytest.fixture(scope="module")
def run(setup):
    # Algorithm 1 as the paper states it: the gate's references are the centroids
    return simulate_mpcc(setup.model, setup.x0, setup.region, iterations=K, horizon=N,
                         backend="ipopt", progress=False, mpc_options=setup.mpc_options,
                         reference_update="gate")


def test_shapes(run):
    M, nx, nu = 4, 4, 2
    assert run.states.shape == (K + 1, M, nx)
    assert run.inputs.shape == (K, M, nu)
    assert run.references.shape == (K + 1, M, 2)
    assert run.costs.shape == (K + 1,)
    assert run.updated.shape == (K,) and run.updated.dtype == bool
    assert run.solve_times.shape == (K, M)
    assert run.success.shape == (K, M) and run.success.dtype == bool
    assert run.statuses.shape == (K, M) and run.statuses.dtype.kind == "U"
    assert run.predictions.shape == (K, M, N + 1, nx)
    assert run.planned_inputs.shape == (K, M, N, nu)
    assert run.metadata["horizon"] == N and run.metadata["backend"] == "ipopt"


def test_applied_trajectory_follows_the_model_exactly(run, setup):
    model = setup.model
    for k in range(K):
        for i in range(4):
            x, u = run.states[k, i], run.inputs[k, i]
            # the very function the package integrates with: bit for bit
            assert np.array_equal(run.states[k + 1, i], model.step(x, u))
            # eq. (7) written independently: to rounding
            np.testing.assert_allclose(run.states[k + 1, i], bicycle_step(x, u), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(run.states[0], setup.x0)
    np.testing.assert_array_equal(run.positions, run.states[:, :, :2])


def test_applied_input_is_first_planned_input(run):
    np.testing.assert_array_equal(run.inputs, run.planned_inputs[:, :, 0])
    # x_pred[0] = x0 is an equality of the NLP, met to the solver tolerance
    np.testing.assert_allclose(run.predictions[:, :, 0], run.states[:-1], rtol=0, atol=1e-9)


def test_costs_are_the_exact_coverage_cost(run, setup):
    for k in range(K + 1):
        assert run.costs[k] == coverage_cost(run.positions[k], setup.region)
        np.testing.assert_array_equal(run.centroids[k], mpcc.centroids(run.positions[k], setup.region))


def test_initialisation_is_line_1(run):
    c0 = mpcc.centroids(run.positions[0], run.region_polygon())
    np.testing.assert_array_equal(run.references[0], c0)
    np.testing.assert_array_equal(run.errors[0], np.linalg.norm(run.positions[0] - c0, axis=1))


def test_references_change_only_at_gate_updates(run):
    assert run.updated.any(), "the first iterations of the paper's run do update"
    for k in range(K):
        d = np.linalg.norm(run.positions[k + 1] - run.references[k], axis=1)
        assert run.updated[k] == reference_gate(d, run.errors[k], tol=run.metadata["gate_tol"])
        if run.updated[k]:
            np.testing.assert_array_equal(run.references[k + 1], run.centroids[k + 1])
            np.testing.assert_array_equal(
                run.errors[k + 1], np.linalg.norm(run.positions[k + 1] - run.centroids[k + 1], axis=1))
        else:
            np.testing.assert_array_equal(run.references[k + 1], run.references[k])
            np.testing.assert_array_equal(run.errors[k + 1], run.errors[k])


def test_nominal_solves_succeed_and_respect_constraints(run, setup):
    assert run.success.all(), run.statuses
    assert not run.fallback.any()
    assert (run.solve_times > 0).all()
    m = setup.model.with_region(setup.region)
    assert m.state_violation(run.states).max() <= 1e-9
    assert m.input_violation(run.inputs).max() <= 1e-9
    np.testing.assert_array_equal(run.state_violation, m.state_violation(run.states))


def test_summary_matches_arrays(run):
    s = run.summary()
    assert s["iterations"] == K and s["updates"] == int(run.updated.sum())
    assert s["final_cost"] == run.costs[-1]
    assert s["solver_failures"] == 0


def test_save_load_real_run(run, tmp_path):
    path = run.save(tmp_path / "run.npz")
    back = FleetResult.load(path)
    assert_same_run(run, back)
    assert back.summary() == pytest.approx(run.summary()) or back.summary() == run.summary()


def test_heterogeneous_fleet_shares_controllers(setup, monkeypatch):
    import mpcc.control.mpc as mpc_module

    built = []
    original = mpc_module.TrackingMPC

    class Counting(original):
        def __init__(self, *a, **kw):
            built.append(1)
            super().__init__(*a, **kw)

    monkeypatch.setattr(mpc_module, "TrackingMPC", Counting)
    a, b = Bicycle(), Bicycle()
    res = simulate_mpcc([a, a, b, b], setup.x0, setup.region, iterations=2, horizon=N,
                        backend="ipopt", progress=False, mpc_options=setup.mpc_options)
    assert len(built) == 2  # one TrackingMPC per distinct model object
    ref = simulate_mpcc(setup.model, setup.x0, setup.region, iterations=2, horizon=N,
                        backend="ipopt", progress=False, mpc_options=setup.mpc_options)
    # same dynamics, same data: the same trajectory
    np.testing.assert_array_equal(res.states, ref.states)


def test_parallel_map_gives_the_serial_result(run, setup):
    par = simulate_mpcc(setup.model, setup.x0, setup.region, iterations=K, horizon=N,
                        backend="ipopt", progress=False, parallel=2, mpc_options=setup.mpc_options,
                        reference_update="gate")
    np.testing.assert_array_equal(par.states, run.states)
    np.testing.assert_array_equal(par.references, run.references)


def test_region_other_than_the_paper(setup):
    # a triangle, three robots, a non-uniform density: Algorithm 1 still runs and is consistent
    region = ConvexPolygon([[0, 0], [2, 0], [0, 2]])
    x0 = np.array([[0.2, 0.2, 0, 0], [0.5, 0.3, 0, 0], [0.3, 0.9, 0, 0]])
    density = mpcc.GaussianMixture([[0.5, 0.5]], [np.eye(2) * 0.2], [1.0])
    res = simulate_mpcc(Bicycle(), x0, region, density=density, iterations=3, horizon=6,
                        backend="ipopt", progress=False, mpc_options=setup.mpc_options)
    for k in range(4):
        assert res.costs[k] == coverage_cost(res.positions[k], region, density)
    assert res.state_violation.max() <= 1e-9


# ---------------------------------------------------------------- bad input
def test_x0_outside_region_names_the_robot(setup):
    x0 = setup.x0.copy()
    x0[2, 0] = 1.5
    with pytest.raises(ValueError, match="robot 2"):
        simulate_mpcc(setup.model, x0, setup.region, iterations=1, horizon=N, progress=False)


def test_x0_steering_outside_bounds(setup):
    x0 = setup.x0.copy()
    x0[1, 3] = 1.6
    with pytest.raises(ValueError, match="robot 1.*gamma"):
        simulate_mpcc(setup.model, x0, setup.region, iterations=1, horizon=N, progress=False)


def test_unknown_option_is_type_error(setup):
    with pytest.raises(TypeError, match="wobble"):
        simulate_mpcc(setup.model, setup.x0, setup.region, iterations=1, wobble=3)
    with pytest.raises(TypeError, match="robot_options"):
        simulate_mpcc(setup.model, setup.x0, setup.region, iterations=1,
                      robot_options=[None, {"wobble": 1}, None, None])


@pytest.mark.parametrize(
    "change, match",
    [
        ({"x0": np.zeros((4, 3))}, "columns"),
        ({"x0": np.zeros(4)}, r"\(M, nx\)"),
        ({"x0": np.zeros((0, 4))}, r"M >= 1"),
        ({"iterations": -1}, "iterations"),
        ({"iterations": 2.5}, "iterations"),
        ({"horizon": 0}, "horizon"),
        ({"checkpoint_every": 0}, "checkpoint_every"),
        ({"model": "bicycle"}, "not an mpcc Model"),
        ({"robot_options": [None]}, "one entry per robot"),
        ({"parallel": -2}, "parallel"),
    ],
)
def test_bad_arguments(setup, change, match):
    kw = {"model": setup.model, "x0": setup.x0, "region": setup.region, "iterations": 1, "horizon": N,
              "progress": False}
    kw.update(change)
    with pytest.raises(ValueError, match=match):
        simulate_mpcc(**kw)


def test_model_count_mismatch(setup):
    with pytest.raises(ValueError, match="3 models for 4 robots"):
        simulate_mpcc([setup.model] * 3, setup.x0, setup.region, iterations=1, progress=False)


def test_x0_with_nan(setup):
    x0 = setup.x0.copy()
    x0[3, 1] = np.nan
    with pytest.raises(ValueError, match="robot 3"):
        simulate_mpcc(setup.model, x0, setup.region, iterations=1, horizon=N, progress=False)
