"""Collision-free coverage and time-varying densities in the closed loop (short runs).

Invariants checked on random fleets: no applied step brings two robots closer
than 2r (to 1e-9), every applied position lies in the buffered cell computed
from the previous positions, no state or input constraint is violated, and the
applied trajectory follows the model bit for bit.
"""

import casadi as ca
import numpy as np
import pytest

import mpcc

Q = mpcc.ConvexPolygon.box(0, 0, 1, 1)
COV = [[0.02, 0.0], [0.0, 0.02]]


def _fleet(model, M, r, seed, region=Q):
    """M random rest states at least 2r + 0.02 apart, inside the region."""
    rng = np.random.default_rng(seed)
    x0 = region.bounds
    pts = []
    while len(pts) < M:
        q = rng.uniform(x0[:2], x0[2:])
        if region.contains(q, tol=0) and all(np.linalg.norm(q - o) > 2 * r + 0.02 for o in pts):
            pts.append(q)
    x = np.zeros((M, model.nx))
    x[:, :2] = pts
    return x


def _moving():
    return mpcc.MovingGaussianMixture(lambda t: [0.15 + 0.7 * min(t, 1.0), 0.5 + 0.2 * np.sin(3 * t)], COV)


def _check_invariants(res, model, r):
    K, M = res.iterations, res.n_robots
    assert np.all(res.min_separation >= 2 * r - 1e-9), res.min_separation.min()
    assert res.summary()["separation_violations"] == 0
    assert res.state_violation.max() <= 1e-9 and res.input_violation.max() <= 1e-9
    for k in range(K):
        cells = mpcc.buffered_voronoi_cells(res.positions[k], Q, r)
        for i in range(M):
            assert np.array_equal(res.states[k + 1, i], model.step(res.states[k, i], res.inputs[k, i]))
            assert cells[i].contains(res.positions[k + 1, i], tol=1e-12), (k, i)
            if res.fallback[k, i]:
                assert "safety" in res.statuses[k, i] or not res.success[k, i]
    assert not any("CELL EXIT" in s for s in res.statuses.ravel())


@pytest.mark.parametrize("M, seed, moving", [(6, 0, True), (12, 1, False), (20, 2, True)])
def test_bicycle_fleets_stay_2r_apart(M, seed, moving):
    model, r = mpcc.Bicycle(), 0.4 / np.sqrt(M) / 4
    x0 = _fleet(model, M, r, seed)
    res = mpcc.simulate_mpcc(model, x0, Q, density=_moving() if moving else None, iterations=4, horizon=5,
                             progress=False, safety_radius=r)
    _check_invariants(res, model.with_region(Q), r)
    assert res.metadata["safety_radius"] == r


def test_fatrop_fleet_with_cells_stays_2r_apart():
    # fatrop takes the cell rows too (they are laid out stage by stage like every path row)
    model, r = mpcc.Bicycle(), 0.05
    x0 = _fleet(model, 6, r, 9)
    res = mpcc.simulate_mpcc(model, x0, Q, density=_moving(), iterations=4, horizon=5, backend="fatrop",
                             progress=False, safety_radius=r)
    _check_invariants(res, model.with_region(Q), r)
    assert res.metadata["backend"] == "fatrop"
    assert sum("SOLVER_RET_SUCCESS" in s for s in res.statuses.ravel()) >= res.statuses.size // 2


@pytest.mark.parametrize("M, seed, moving", [(6, 3, False), (10, 4, True)])
def test_drag_double_integrator_fleets_stay_2r_apart(M, seed, moving):
    model, r = mpcc.DragDoubleIntegrator(), 0.03
    x0 = _fleet(model, M, r, seed)
    res = mpcc.simulate_mpcc(model, x0, Q, density=_moving() if moving else None, iterations=6, horizon=5,
                             progress=False, safety_radius=r)
    _check_invariants(res, model.with_region(Q), r)


def test_crowded_fleet_with_starved_solvers_falls_back_inside_the_cells():
    # robots packed 2r + 0.02 apart, half of them with a 2-iteration solver cap:
    # failed solves must fall back to plans inside the new cells
    model, M, r = mpcc.Bicycle(), 8, 0.08
    x0 = _fleet(model, M, r, 5)
    opts = [{"max_solver_iterations": 2} if i % 2 else None for i in range(M)]
    res = mpcc.simulate_mpcc(model, x0, Q, iterations=5, horizon=5, progress=False, safety_radius=r,
                             robot_options=opts)
    assert res.fallback.sum() > 0 and (~res.success).sum() > 0
    _check_invariants(res, model.with_region(Q), r)


def test_zero_radius_is_the_problem_without_cells_bit_for_bit():
    model = mpcc.Bicycle()
    x0 = _fleet(model, 4, 0.05, 6)
    a = mpcc.simulate_mpcc(model, x0, Q, iterations=3, horizon=5, progress=False)
    b = mpcc.simulate_mpcc(model, x0, Q, iterations=3, horizon=5, progress=False, safety_radius=0.0)
    for name in ("states", "inputs", "references", "costs", "predictions", "updated"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_time_varying_costs_centroids_and_reference_rules():
    model = mpcc.Bicycle()
    x0 = _fleet(model, 5, 0.05, 7)
    phi = _moving()
    res = mpcc.simulate_mpcc(model, x0, Q, density=phi, iterations=4, horizon=5, progress=False,
                             reference_update="centroids")
    dt = model.Ts
    assert res.metadata["dt"] == dt and res.metadata["reference_update"] == "centroids"
    for k in range(res.iterations + 1):
        assert res.costs[k] == pytest.approx(mpcc.coverage_cost(res.positions[k], Q, phi.at(k * dt)), rel=1e-13)
        assert np.allclose(res.centroids[k], mpcc.centroids(res.positions[k], Q, phi.at(k * dt)), atol=1e-13)
        assert np.array_equal(res.references[k], res.centroids[k])    # references follow the centroids
    assert res.updated.all()
    gate = mpcc.simulate_mpcc(model, x0, Q, density=phi, iterations=2, horizon=5, progress=False,
                              reference_update="gate", dt=0.5)
    assert gate.metadata["dt"] == 0.5
    assert gate.costs[2] == pytest.approx(mpcc.coverage_cost(gate.positions[2], Q, phi.at(1.0)), rel=1e-13)


def test_validation():
    model = mpcc.Bicycle()
    x0 = np.zeros((3, 4))
    x0[:, :2] = [[0.2, 0.2], [0.25, 0.2], [0.8, 0.8]]
    with pytest.raises(ValueError, match=r"robots 0 and 1 \(0.05 apart\) start closer than 2 x safety_radius = 0.1"):
        mpcc.simulate_mpcc(model, x0, Q, iterations=1, progress=False, safety_radius=0.05)
    with pytest.raises(ValueError, match="safety_radius must be finite and >= 0"):
        mpcc.simulate_mpcc(model, x0, Q, iterations=1, progress=False, safety_radius=-1.0)
    with pytest.raises(TypeError, match="safety_radius must be a real number"):
        mpcc.simulate_mpcc(model, x0, Q, iterations=1, progress=False, safety_radius="0.1")
    with pytest.raises(ValueError, match="reference_update must be"):
        mpcc.simulate_mpcc(model, x0, Q, iterations=1, progress=False, reference_update="sometimes")
    with pytest.raises(ValueError, match="dt must be positive"):
        mpcc.simulate_mpcc(model, x0, Q, density=_moving(), iterations=1, progress=False, dt=0.0)
    x = ca.SX.sym("x", 2)
    bare = mpcc.Model(lambda x, u: x + 0.1 * u, 2, 2, np.eye(2))      # no sampling time
    with pytest.raises(ValueError, match="needs dt"):
        mpcc.simulate_mpcc(bare, np.zeros((2, 2)) + [[0.2], [0.7]], Q, density=_moving(), iterations=1,
                           progress=False)
    del x


def test_summary_and_min_separation_of_a_run_without_radius():
    model = mpcc.Bicycle()
    x0 = _fleet(model, 3, 0.05, 8)
    res = mpcc.simulate_mpcc(model, x0, Q, iterations=1, horizon=5, progress=False)
    d = [min(np.linalg.norm(p[i] - p[j]) for i in range(3) for j in range(i)) for p in res.positions]
    assert np.allclose(res.min_separation, d, rtol=0, atol=1e-15)
    s = res.summary()
    assert s["safety_radius"] == 0.0 and s["separation_violations"] == 0
    assert s["min_separation"] == pytest.approx(min(d))


def test_safe_step_chooses_shifted_plan_hold_or_first_step():
    from mpcc.fleet import safety

    model = mpcc.Bicycle().with_region(Q)
    mpc = mpcc.TrackingMPC(model, horizon=5, cell_rows=2)
    x = np.array([0.3, 0.5, 0.0, 0.0])
    sol = mpc.solve(x, [0.8, 0.5])
    x1 = model.step(x, sol.u0)
    failed = mpc.fallback(x1, np.array([0.8, 0.5]), sol, "forced")   # the shifted plan
    assert failed.fallback and np.max(failed.x_pred[:, 0]) > x1[0] + 1e-3

    def cell(xmax):
        b = mpcc.coverage.BufferedCell(np.array([[1.0, 0.0]]), np.array([xmax]), np.array([1]),
                                                np.zeros((0, 2)), 0.0)
        return b.padded(2), b, 1e-12
    # wide cell: the shifted plan is kept
    out, u0, xn = safety.safe_step(mpc, model, x1, failed, *cell(0.9))
    assert out.status.endswith("safety: shifted plan") and np.array_equal(u0, failed.u0)
    assert np.array_equal(xn, model.step(x1, u0))
    # a cell ending just ahead of the robot: the bicycle holds exactly still
    out, u0, xn = safety.safe_step(mpc, model, x1, failed, *cell(x1[0] + 1e-6))
    assert out.status.endswith("safety: hold") and np.array_equal(u0, [0.0, 0.0]) and np.array_equal(xn, x1)
    assert out.fallback and not out.success and out.x_pred.shape == (6, 4)
    # an inertial robot moving toward a close boundary cannot stop in time
    drag = mpcc.DragDoubleIntegrator().with_region(Q)
    dmpc = mpcc.TrackingMPC(drag, horizon=5, cell_rows=2)
    xd = np.array([0.5, 0.5, 0.9, 0.0])
    dsol = dmpc.solve(xd, [0.9, 0.5])
    out, u0, xn = safety.safe_step(dmpc, drag, xd, dataclass_fallback(dsol), *cell(0.5 + 0.09 + 1e-4))
    assert "first step only" in out.status and xn[0] <= 0.5 + 0.09 + 1e-4
    out, u0, xn = safety.safe_step(dmpc, drag, xd, dataclass_fallback(dsol), *cell(0.5 + 0.01))
    assert "CELL EXIT" in out.status


def dataclass_fallback(sol):
    import dataclasses

    return dataclasses.replace(sol, fallback=True, success=False, status="forced")


def test_threads_and_checkpoint_resume_are_bit_identical_with_cells(tmp_path):
    model, r = mpcc.Bicycle(), 0.05
    x0 = _fleet(model, 4, r, 10)
    kw = dict(density=_moving(), horizon=5, progress=False, safety_radius=r)
    serial = mpcc.simulate_mpcc(model, x0, Q, iterations=4, **kw)
    threads = mpcc.simulate_mpcc(model, x0, Q, iterations=4, parallel=2, **kw)
    ck = tmp_path / "ck.npz"
    mpcc.simulate_mpcc(model, x0, Q, iterations=2, checkpoint=ck, checkpoint_every=1, **kw)
    resumed = mpcc.simulate_mpcc(model, x0, Q, iterations=4, checkpoint=ck, **kw)
    for other in (threads, resumed):
        for name in ("states", "inputs", "references", "costs", "fallback"):
            assert np.array_equal(getattr(serial, name), getattr(other, name)), name
    # another radius is another set-up: the checkpoint is refused
    with pytest.raises(ValueError, match="another set-up"):
        mpcc.simulate_mpcc(model, x0, Q, iterations=4, checkpoint=ck, **{**kw, "safety_radius": 0.06})


@pytest.mark.parametrize("problem", ["paper", "defaults"])
def test_paper_reproduction_with_safety_radius_reaches_the_grid(problem):
    setup = mpcc.paper_setup()
    options = setup.mpc_options.replace(**(mpcc.MPCOptions.PAPER if problem == "paper" else {}))
    res = mpcc.simulate_mpcc(setup.model, setup.x0, setup.region, iterations=100, horizon=setup.horizon,
                             backend="fatrop", progress=False, safety_radius=0.02,
                             optimal_cost=setup.optimal_cost, mpc_options=options)
    s = res.summary()
    assert s["separation_violations"] == 0 and s["max_constraint_violation"] == 0.0
    assert np.all(res.min_separation >= 0.04 - 1e-9) and res.success.all()
    assert mpcc.check_proposition1(res).holds
    if problem == "defaults":
        # the motion terms slow the end game (docs/motion.md): measured H(100) = 1.0011 x 1/24
        # and 0.0062 from the centroids; the target of issue 19 is H(100) <= 1.002 x 1/24
        assert s["final_cost"] <= 1.002 * setup.optimal_cost
        return
    assert s["final_cost"] - setup.optimal_cost < 1e-5 * setup.optimal_cost
    assert s["max_distance_to_centroid"] < 2e-3
    grid = np.array([[0.25, 0.25], [0.25, 0.75], [0.75, 0.25], [0.75, 0.75]])
    assert np.allclose(np.sort(res.positions[-1], axis=0), np.sort(grid, axis=0), atol=2e-3)


@pytest.mark.parametrize("model", [mpcc.Bicycle(), mpcc.DragDoubleIntegrator()], ids=lambda m: m.name)
def test_real_time_iteration_keeps_the_cells(model):
    # issue 20: the real-time iteration packs the cell's rows into its parameters like the exact solve
    r = 0.05
    x0 = _fleet(model, 5, r, 11)
    res = mpcc.simulate_mpcc(model, x0, Q, density=_moving(), iterations=5, horizon=6, backend="rti",
                             progress=False, safety_radius=r)
    _check_invariants(res, model.with_region(Q), r)
    assert res.metadata["backend"] == "rti"
    assert any(s.startswith("rti: 1 SQP step") for s in res.statuses.ravel())


def test_worker_processes_keep_the_cells_bit_for_bit():
    # issue 20: worker processes get the cells as plain arrays and choose the safe plan there
    model, r = mpcc.Bicycle(), 0.05
    x0 = _fleet(model, 4, r, 12)
    # the references at the current centroids: with the predicted ones (the default for a moving
    # density) and the motion terms, robot 1's exact fatrop solve at iteration 2 does not return
    # (fatrop 1.1.8's hang, docs/backend_notes.md), and a killed worker takes robot 0's solve with
    # it, so the runs differ by design there; the same happens at iteration 0 with the default
    # turning weight (R = 0.003 on the steering rate), hence R = 0.1 I here
    kw = dict(density=_moving(), iterations=4, horizon=5, progress=False, safety_radius=r, backend="rti",
              reference_update="centroids", mpc_options=mpcc.MPCOptions(R=0.1))
    serial = mpcc.simulate_mpcc(model, x0, Q, **kw)
    procs = mpcc.simulate_mpcc(model, x0, Q, workers=2, **kw)
    _check_invariants(procs, model.with_region(Q), r)
    assert procs.metadata["workers"] == 2 and procs.metadata["backend"] == "rti"
    for name in ("states", "inputs", "references", "costs", "fallback", "statuses", "success"):
        assert np.array_equal(getattr(serial, name), getattr(procs, name)), name
