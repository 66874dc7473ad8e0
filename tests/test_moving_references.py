"""References predicted along a moving density (issue 19, item 4; docs/motion.md, moving densities).

Exact checks of :func:`mpcc.coverage.predicted_centroids` (row 0 the current centroids, row l
the centroids of the speed-limited Lloyd rollout under Φ(·, t + l dt), computed here step by
step; a translated density gives translated centroids), of the rule
``reference_update="predicted"`` of :func:`mpcc.simulate_mpcc` (its references are the last row
of that prediction at every iterate; ``lookahead=0`` is ``"centroids"`` bit for bit), its
composition with every backend, the safety radius, worker processes and a heterogeneous
fleet, its validation, and one short closed loop on the hotspot where it beats the rule
``"centroids"``.
"""

import numpy as np
import pytest

import mpcc
from mpcc.coverage import predicted_centroids, tracking_lloyd
from mpcc.fleet.prediction import PREDICTION_STEPS, PredictedReferences

SQ = mpcc.ConvexPolygon.box(0, 0, 1, 1)
COV = [[0.02, 0.0], [0.0, 0.02]]
PHI = mpcc.MovingGaussianMixture(lambda t: [0.2 + 0.3 * t, 0.4 + 0.1 * np.sin(2 * t)], COV)
P0 = np.array([[0.1, 0.2], [0.7, 0.3], [0.4, 0.8], [0.85, 0.85]])


def _saturated(step, d):
    n = np.linalg.norm(step, axis=1)
    return step * np.minimum(1.0, d / np.where(n > 0, n, 1.0))[:, None]


def test_row0_is_the_current_centroids_and_rows_follow_the_rollout():
    t, dt, L, d = 0.7, 0.1, 4, np.array([0.05, 0.02, np.inf, 0.1])
    rows = predicted_centroids(P0, SQ, PHI, t, dt, L, max_step=d)
    assert rows.shape == (L + 1, 4, 2)
    q = P0.copy()
    for l in range(L + 1):
        c = mpcc.centroids(q, SQ, PHI.at(t + l * dt))
        assert np.allclose(rows[l], c, atol=1e-14, rtol=0), l
        q = q + _saturated(c - q, d)
    assert np.array_equal(predicted_centroids(P0, SQ, PHI, t, dt, 0)[0], mpcc.centroids(P0, SQ, PHI.at(t)))


def test_static_density_rows_are_the_centroids_of_lloyd_iterates():
    phi = mpcc.GaussianMixture([[0.3, 0.6]], [COV], [1.0])
    rows = predicted_centroids(P0, SQ, phi, 5.0, 0.1, 6)
    lloyd = mpcc.lloyd(P0, SQ, phi, iterations=6, tol=0.0)
    for l in range(7):       # unbounded steps: p(l+1) = c(p(l)), the Lloyd iterates
        assert np.allclose(rows[l], mpcc.centroids(lloyd.positions[l], SQ, phi), atol=1e-13), l


def test_translated_density_gives_translated_predictions():
    # one robot (its cell is the square) and a narrow hotspot moving at constant velocity w far
    # from the walls: the centroid is the hotspot's mean, l dt later at row l (to the quadrature)
    w, mu0 = np.array([0.1, -0.05]), np.array([0.4, 0.6])
    phi = mpcc.MovingGaussianMixture(lambda t: mu0 + w * t, [[0.0016, 0.0], [0.0, 0.0016]])
    rows = predicted_centroids([[0.5, 0.5]], SQ, phi, 1.0, 0.5, 3)
    expected = np.array([mu0 + w * (1.0 + 0.5 * l) for l in range(4)])[:, None, :]
    assert np.allclose(rows, expected, atol=1e-6, rtol=0)


def test_tracking_lloyd_t0_and_unbounded_steps():
    a = tracking_lloyd(P0, SQ, PHI, 3, 0.1, max_step=0.05, t0=0.4)
    shifted = mpcc.TimeVaryingDensity(lambda q, t: PHI(q, t + 0.4))
    b = tracking_lloyd(P0, SQ, shifted, 3, 0.1, max_step=0.05)
    assert np.allclose(a.positions, b.positions, atol=1e-14) and np.allclose(a.costs, b.costs, rtol=1e-13)
    plain = tracking_lloyd(P0, SQ, PHI, 3, 0.1)
    assert np.array_equal(tracking_lloyd(P0, SQ, PHI, 3, 0.1, max_step=np.inf).positions, plain.positions)
    with pytest.raises(ValueError, match="max_step"):
        predicted_centroids(P0, SQ, PHI, 0.0, 0.1, 2, max_step=[0.1, 0.1])
    with pytest.raises(ValueError, match="steps"):
        predicted_centroids(P0, SQ, PHI, 0.0, 0.1, -1)
    with pytest.raises(ValueError, match="dt"):
        predicted_centroids(P0, SQ, PHI, 0.0, 0.0, 1)


def test_rule_bounds_each_robot_by_its_own_top_speed():
    models = [mpcc.Bicycle(v_max=0.5), mpcc.Bicycle(v_max=2.0)]
    rule = PredictedReferences(SQ, PHI, 0.1, models, steps=3)
    assert np.allclose(rule.max_step, [0.05, 0.2]) and rule.steps == 3
    assert PredictedReferences(SQ, PHI, 0.1, models).steps == PREDICTION_STEPS
    p = P0[:2]
    assert np.array_equal(rule(4, p), predicted_centroids(p, SQ, PHI, 0.4, 0.1, 3, max_step=[0.05, 0.2])[-1])


def _x0(models, starts):
    x0 = np.zeros((len(starts), models[0].nx))
    x0[:, :2] = starts
    return x0


STARTS = np.array([[0.2, 0.2], [0.7, 0.25], [0.45, 0.7]])


def test_simulate_references_are_the_predictions_and_lookahead_0_is_centroids():
    model = mpcc.Bicycle()
    x0 = _x0([model], STARTS)
    opts = mpcc.MPCOptions(horizon=5, backend="ipopt")
    res = mpcc.simulate_mpcc(model, x0, SQ, PHI, iterations=4, progress=False, mpc_options=opts)
    assert res.metadata["reference_update"] == "predicted" and res.metadata["lookahead"] == PREDICTION_STEPS
    for k in range(5):
        pred = predicted_centroids(res.positions[k], SQ, PHI, k * model.Ts, model.Ts, PREDICTION_STEPS,
                                   max_step=model.v_max * model.Ts)
        assert np.allclose(res.references[k], pred[-1], atol=1e-13, rtol=0), k
        assert np.allclose(res.centroids[k], pred[0], atol=1e-13, rtol=0), k
    assert res.updated.all()
    zero = mpcc.simulate_mpcc(model, x0, SQ, PHI, iterations=3, progress=False, mpc_options=opts,
                              reference_update="predicted", lookahead=0)
    cen = mpcc.simulate_mpcc(model, x0, SQ, PHI, iterations=3, progress=False, mpc_options=opts,
                             reference_update="centroids")
    for name in ("states", "inputs", "references", "costs"):
        assert np.array_equal(getattr(zero, name), getattr(cen, name)), name


def test_validation():
    model = mpcc.Bicycle()
    x0 = _x0([model], STARTS)
    with pytest.raises(ValueError, match="lookahead is the prediction of reference_update='predicted'"):
        mpcc.simulate_mpcc(model, x0, SQ, PHI, iterations=1, progress=False, reference_update="centroids",
                           lookahead=3)
    with pytest.raises(ValueError, match="lookahead is the prediction"):
        mpcc.simulate_mpcc(model, x0, SQ, iterations=1, progress=False, lookahead=3)   # static: the gate
    with pytest.raises(ValueError, match="lookahead"):
        mpcc.simulate_mpcc(model, x0, SQ, PHI, iterations=1, progress=False, lookahead=-1)
    with pytest.raises(TypeError, match="lookahead"):
        mpcc.simulate_mpcc(model, x0, SQ, PHI, iterations=1, progress=False, lookahead=2.5)
    with pytest.raises(ValueError, match="reference_update must be one of 'gate', 'centroids', 'predicted'"):
        mpcc.simulate_mpcc(model, x0, SQ, PHI, iterations=1, progress=False, reference_update="ahead")
    with pytest.raises(ValueError, match="learning= sets the references itself"):
        mpcc.simulate_mpcc(model, x0, SQ, iterations=1, progress=False, reference_update="predicted",
                           learning=mpcc.fleet.learning.ActiveLearning(lambda q: np.ones(len(q))))


BACKENDS = [b for b in ("ipopt", "fatrop") if b in mpcc.control.available_backends()] + ["rti"]


@pytest.mark.parametrize("backend", BACKENDS)
def test_composes_with_backends_safety_workers_and_mixed_fleets(backend):
    models = [mpcc.Bicycle(), mpcc.DragDoubleIntegrator(), mpcc.Bicycle(L=0.01, v_max=0.5)]
    x0 = _x0(models, STARTS)
    kw = dict(iterations=3, progress=False, safety_radius=0.05, record_predictions=False,
              mpc_options=mpcc.MPCOptions(horizon=5, backend=backend, **mpcc.MPCOptions.VEHICLE_MOTION))
    serial = mpcc.simulate_mpcc(models, x0, SQ, PHI, execution="serial", **kw)
    procs = mpcc.simulate_mpcc(models, x0, SQ, PHI, execution=mpcc.Execution("processes", workers=2), **kw)
    assert serial.metadata["reference_update"] == "predicted"
    for name in ("states", "inputs", "references"):
        assert np.array_equal(getattr(serial, name), getattr(procs, name)), name
    for k in range(3):
        for i, m in enumerate(models):
            assert np.array_equal(serial.states[k + 1, i], m.step(serial.states[k, i], serial.inputs[k, i]))
    assert np.all(serial.min_separation >= 0.1 - 1e-9)
    assert serial.state_violation.max() <= 0.0 and serial.input_violation.max() <= 0.0
    # each robot's prediction is bounded by its own top speed (the drag model: from its limits)
    speeds = [mpcc.fleet.motion.motion_limits(m)["max_speed"] for m in models]
    pred = predicted_centroids(serial.positions[2], SQ, PHI, 0.2, 0.1, PREDICTION_STEPS,
                               max_step=[np.inf if s is None else 0.1 * s for s in speeds])
    assert np.allclose(serial.references[2], pred[-1], atol=1e-13, rtol=0)


def test_hotspot_predicted_references_track_closer_than_centroids():
    """The hotspot case, shortened: the rule lowers the time-averaged cost and does not chatter."""
    from mpcc.experiments.hotspot import hotspot_density, hotspot_fleet

    phi, x0, K = hotspot_density("crossing"), hotspot_fleet(6, 0), 20
    opts = mpcc.MPCOptions(horizon=10, backend="ipopt", **mpcc.MPCOptions.VEHICLE_MOTION)
    runs = {rule: mpcc.simulate_mpcc(mpcc.Bicycle(), x0, SQ, phi, iterations=K, progress=False,
                                     record_predictions=False, mpc_options=opts, reference_update=rule)
            for rule in ("centroids", "predicted")}
    base = tracking_lloyd(x0[:, :2], SQ, phi, K, 0.1, max_step=0.1)
    ratio = {rule: res.costs.mean() / base.costs.mean() for rule, res in runs.items()}
    assert ratio["predicted"] < ratio["centroids"] - 0.05, ratio
    lag = {rule: np.linalg.norm(res.positions[10:] - res.centroids[10:], axis=2).mean()
           for rule, res in runs.items()}
    assert lag["predicted"] < 0.5 * lag["centroids"], lag
    assert max(r["reversals"] for r in runs["predicted"].motion_summary(phi)["robots"]) <= 5
