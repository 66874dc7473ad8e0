"""Closed-loop motion properties of the default MPC options (issue 19), over random set-ups.

Hypothesis draws a convex region (a regular polygon of random size, sides and rotation), a
fleet of 4-12 robots (4-6 under MPCC_FAST) at random distinct positions, a static density (a
Gaussian bump at a random point of the region) and the model: every shipped model and two user
models from ``Model.from_continuous`` (a unicycle with inputs (v, omega) that declares its
``speed_input``, so the default input-rate cost weighs it, and a differential drive with
inputs (a, omega), whose turning input omega is found from its dynamics and whose drive input
a the rate cost weighs).  Runs are short (MPCC_FAST: fewer examples, fewer
iterations; ``MPCC_MOTION_EXAMPLES=n`` draws n static cases instead); CI derandomises the
search (tests/conftest.py).

Asserted, as measured: every solve succeeds and the applied states and inputs meet the
constraints (recursive feasibility), at most 3 reversals per robot per run (the target of
issue 19 for static densities), H does not increase over the run and Proposition 1's check
holds, and on the longer runs (not MPCC_FAST) the end game of issue 19: every robot within 1 %
of the region's diameter of its centroid and H within 0.5 % of the Lloyd fixed point reached
from the final positions (with the default rule "fixed-point" and its path cost; measured on
16 derandomised examples of 60 iterations: at most 1 reversal, 0.14 % of D, H 1.00014 x).
The moving densities' bound (at most 5 reversals per 60 steps) is checked on seeded cases below.
"""

import os

import casadi as ca
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mpcc

FAST = os.environ.get("MPCC_FAST") == "1"
K = 12 if FAST else 60            # closed-loop iterations of a static run
M_MAX = 6 if FAST else 12         # fleets of 4-12 robots (4-6 under MPCC_FAST)
EXAMPLES = int(os.environ.get("MPCC_MOTION_EXAMPLES", 4 if FAST else 12))
HORIZON = 8
# the moving runs of 60 iterations use the default horizon: at N = 8 one of five unicycles
# (seed 5) reverses 6 times in 60 steps against the bound of 5 (at N = 20: at most 4)
MOVING_HORIZON = HORIZON if FAST else 20


def user_unicycle():
    """A unicycle written by a user: inputs (v, omega), the speed declared as ``speed_input``."""
    model = mpcc.Model.from_continuous(
        lambda x, u: ca.vertcat(u[0] * ca.cos(x[2]), u[0] * ca.sin(x[2]), u[1]), 3, 2, dt=0.1,
        state_names=["px", "py", "theta"], input_names=["v", "omega"], name="user_unicycle",
        input_bounds={"v": (-0.5, 0.5), "omega": (-2, 2)})
    model.speed_input = 0
    return model


def differential_drive():
    """A differential drive written by a user: inputs (a, omega), no speed input."""
    return mpcc.Model.from_continuous(
        lambda x, u: ca.vertcat(x[3] * ca.cos(x[2]), x[3] * ca.sin(x[2]), u[1], u[0]), 4, 2, dt=0.1,
        state_names=["px", "py", "theta", "v"], input_names=["a", "omega"], name="differential_drive",
        state_bounds={"v": (-0.5, 0.5)}, input_bounds={"a": (-1, 1), "omega": (-2, 2)})


MODELS = {"bicycle": mpcc.Bicycle, "unicycle": mpcc.Unicycle, "drag": mpcc.DragDoubleIntegrator,
          "user_unicycle": user_unicycle, "differential_drive": differential_drive}


def _setup(seed, model_name, M, moving=False):
    """(model, x0 (M, nx), region, density) of one random case."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 8))
    radius = float(rng.uniform(0.6, 1.5))
    region = mpcc.ConvexPolygon.regular(n, radius, rotation=float(rng.uniform(0, np.pi)))
    model = MODELS[model_name]()
    x0 = np.zeros((M, model.nx))
    while True:   # robots not on top of each other
        p = region.sample(M, rng)
        d = np.linalg.norm(p[:, None] - p[None], axis=2) + np.eye(M)
        if d.min() > 0.05 * radius:
            break
    x0[:, :2] = p
    c = region.sample(1, rng)[0]
    if moving:
        d = region.sample(1, rng)[0]     # the hotspot moves between two points of the region
        density = mpcc.MovingGaussianMixture([c, d], 0.1 * radius ** 2 * np.eye(2), period=8.0)
    else:
        density = mpcc.GaussianMixture([c], [0.2 * radius ** 2 * np.eye(2)], [1.0])
    return model, x0, region, density


def _check_run(res, model, region):
    """Every solve succeeded, the applied trajectory is the model's and meets the constraints."""
    assert res.success.all(), res.statuses[~res.success][:3]
    assert res.state_violation.max() <= 1e-6 and res.input_violation.max() <= 1e-6
    m = model.with_region(region)
    for k in range(res.iterations):
        for i in range(res.n_robots):
            assert np.array_equal(res.states[k + 1, i], m.step(res.states[k, i], res.inputs[k, i]))


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2 ** 16), model_name=st.sampled_from(sorted(MODELS)),
       M=st.integers(4, M_MAX))
def test_default_motion_on_random_static_fleets(seed, model_name, M):
    model, x0, region, density = _setup(seed, model_name, M)
    res = mpcc.simulate_mpcc(model, x0, region, density, iterations=K, horizon=HORIZON, progress=False,
                             record_predictions=False)
    _check_run(res, model, region)
    m = res.motion_summary(density)
    rev = [r["reversals"] for r in m["robots"]]
    # the target of issue 19, at most 3 reversals per robot per run (with the paper's gate the
    # long runs broke it for the wheeled models: 6 reversals of one of 8 bicycles in 60 iterations)
    assert max(rev) <= 3, (seed, model_name, M, rev)
    for i, r in enumerate(m["robots"]):   # the metrics' own invariants
        assert r["path_length"] >= np.linalg.norm(res.positions[-1, i] - res.positions[0, i]) - 1e-12
        assert r["input_variation"] >= np.abs(np.diff(res.inputs[:, i, 0])).sum() - 1e-12
    assert res.costs[-1] <= res.costs[0] + 1e-12
    assert mpcc.check_proposition1(res, density=density).holds
    if not FAST:   # long enough to arrive: the end game of issue 19
        assert m["max_distance_to_centroid"] <= 0.01 * region.diameter, (seed, model_name, M, m)
        assert m["cost_ratio_to_fixed_point"] <= 1.005, (seed, model_name, M, m)


MOVING = [(4, "bicycle"), (7, "user_unicycle")] + ([] if FAST else [(5, "unicycle"), (8, "drag")])


@pytest.mark.parametrize("seed,model_name", MOVING)
def test_default_motion_follows_a_moving_hotspot(seed, model_name):
    model, x0, region, density = _setup(seed, model_name, 5, moving=True)
    res = mpcc.simulate_mpcc(model, x0, region, density, iterations=K, horizon=MOVING_HORIZON, progress=False,
                             record_predictions=False)
    _check_run(res, model, region)
    rev = [r["reversals"] for r in res.motion_summary(density)["robots"]]
    assert max(rev) <= (5 if K >= 60 else 2), rev    # at most 5 per 60 steps (2 in a short run)


def test_motion_summary_needs_the_density_of_a_non_uniform_run():
    model, x0, region, density = _setup(0, "drag", 4)
    res = mpcc.simulate_mpcc(model, x0, region, density, iterations=3, horizon=5, progress=False)
    with pytest.raises(ValueError, match="pass it"):
        res.motion_summary()
    assert res.summary()["max_reversals"] is None
    assert res.motion_summary(density)["cost_ratio_to_fixed_point"] >= 1.0 - 1e-9
