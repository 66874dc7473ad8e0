"""The path cost of ``MPCOptions.path_weight`` against its formula, on the NLP itself."""

import numpy as np
import pytest

import mpcc

SQUARE = mpcc.ConvexPolygon.box(0, 0, 1, 1)


def _controllers(model, **options):
    base = dict(horizon=6, backend="ipopt", input_rate_weight=0.0, steady_state_weight=0.0, **options)
    return (mpcc.TrackingMPC(model, mpcc.MPCOptions(path_weight=0.0, **base)),
            mpcc.TrackingMPC(model, mpcc.MPCOptions(path_weight=3.0, **base)))


@pytest.mark.parametrize("model", [mpcc.Bicycle(), mpcc.DragDoubleIntegrator()], ids=["bicycle", "drag"])
def test_path_cost_is_the_smoothed_distance_of_the_plan(model):
    model = model.with_region(SQUARE)
    off, on = _controllers(model)
    rng = np.random.default_rng(0)
    x0 = np.zeros(model.nx)
    x0[:2] = [0.3, 0.4]
    p = on.parameters(x0, np.array([0.6, 0.5]))
    z = rng.uniform(-0.2, 0.2, on.ocp.nlp["x"].shape[0])
    z[on.ocp.idx_x[:, :2].ravel()] += 0.5
    X = z[on.ocp.idx_x[:-1]]                                     # (N, nx) the plan's states
    U = z[on.ocp.idx_u]                                          # (N, nu)
    eps = on.options.norm_epsilon
    steps = np.array([np.asarray(model.function(x, u)).ravel()[:2] - x[:2] for x, u in zip(X, U)])
    expected = 3.0 * np.sum(np.sqrt(np.sum(steps ** 2, axis=1) + eps ** 2) - eps)
    assert on.plan_cost(z, p) - off.plan_cost(z, p) == pytest.approx(expected, rel=1e-10)


def test_path_cost_vanishes_at_rest_and_none_is_a_hundredth_of_the_target_weight():
    model = mpcc.Bicycle().with_region(SQUARE)
    off, on = _controllers(model)
    x0 = np.array([0.3, 0.4, 0.2, 0.0])
    p = on.parameters(x0, np.array([0.3, 0.4]))
    z, _, _ = on.initial_guess(x0)           # at rest on the reference: every step is zero
    assert on.plan_cost(z, p) == pytest.approx(off.plan_cost(z, p), abs=1e-14)
    from mpcc.control.ocp import motion_weights

    assert motion_weights(mpcc.MPCOptions(target_weight=40.0, path_weight=None), model)["path_weight"] == 0.4
    assert motion_weights(mpcc.MPCOptions(path_weight=0.5), model)["path_weight"] == 0.5
    with pytest.raises(ValueError, match="path_weight"):
        mpcc.MPCOptions(path_weight=-1.0)
