"""fatrop on any convex region and any model: the stage-ordered rows its structure detection needs.

A region's half-planes couple px and py, so they stay general constraint rows (a
box's rows become simple bounds and hid the problem); a model without an explicit
steady-state parametrisation adds the equality (4h).  fatrop must build without a
word on stdout/stderr, solve, and end where IPOPT ends.
"""

import warnings

import casadi as ca
import numpy as np
import pytest

from mpcc import (
    Bicycle,
    ConvexPolygon,
    DragDoubleIntegrator,
    Model,
    TrackingMPC,
    Unicycle,
)
from mpcc.control.mpc import closed_loop


def diff_drive():
    # (px, py, theta, v), (a, omega); no steady_state: the implicit (4h)
    return Model.from_continuous(
        lambda x, u: ca.vertcat(x[3] * ca.cos(x[2]), x[3] * ca.sin(x[2]), u[1], u[0]), 4, 2, dt=0.1,
        state_names=["px", "py", "theta", "v"], input_names=["a", "omega"],
        state_bounds={"v": (-0.5, 0.5)}, input_bounds={"a": (-1, 1), "omega": (-2, 2)})


REGIONS = {"triangle": ConvexPolygon.regular(3, 1.0, rotation=0.4),
           "pentagon": ConvexPolygon.regular(5, 1.0, center=(2.0, -1.0)),
           "rotated_square": ConvexPolygon.regular(4, 1.0, rotation=0.3),
           "trapezoid": ConvexPolygon([[0, 0], [2, 0], [1.5, 1], [0.5, 1]])}
MODELS = {"bicycle": Bicycle, "unicycle": Unicycle, "drag": DragDoubleIntegrator, "diff_drive": diff_drive}


@pytest.mark.parametrize("model_name", sorted(MODELS))
@pytest.mark.parametrize("region_name", sorted(REGIONS))
def test_fatrop_builds_silently_and_ends_where_ipopt_ends(region_name, model_name, capfd):
    region = REGIONS[region_name]
    model = MODELS[model_name]().with_region(region)
    with warnings.catch_warnings():
        warnings.simplefilter("error")       # no fallback warning: fatrop itself took it
        fat = TrackingMPC(model, horizon=10, backend="fatrop")
    assert fat.backend == "fatrop" and fat.backend_fallback is None
    out, err = capfd.readouterr()
    assert out == "" and err == "", (out + err)[:500]
    ipo = TrackingMPC(model, horizon=10, backend="ipopt")
    x0 = np.zeros(model.nx)
    x0[:2] = region.centroid + 0.3 * (region.vertices[0] - region.centroid)
    target = region.centroid + 0.3 * (region.vertices[1] - region.centroid)
    runs = {}
    for name, mpc in (("fatrop", fat), ("ipopt", ipo)):
        cl = closed_loop(mpc, x0, target, 30)
        runs[name] = cl
        assert cl.success.all(), [s.status for s in cl.solutions if not s.success][:3]
        assert np.max(model.state_violation(cl.states)) <= 1e-9
    # fatrop's own solves (not IPOPT's rescue) for the large majority of steps
    rescued = sum("ipopt" in s.status for s in runs["fatrop"].solutions)
    assert rescued <= 4, [s.status for s in runs["fatrop"].solutions]
    for name, cl in runs.items():
        assert cl.distances[-1] < 0.05 * region.diameter, (name, cl.distances[-1])
    np.testing.assert_allclose(runs["fatrop"].states[-1, :2], runs["ipopt"].states[-1, :2],
                               atol=0.02 * region.diameter)


def test_row_order_is_gap_then_path_per_stage():
    """Every stage's rows: the gap x_{l+1} - f(x_l, u_l) first, then rows of stage l only."""
    model = Unicycle().with_region(REGIONS["pentagon"])
    mpc = TrackingMPC(model, horizon=4)
    o = mpc.ocp
    assert o.idx_v.size          # the default input-rate cost carries the previous speed as a state
    J = ca.Function("J", [o.nlp["x"], o.nlp["p"]], [ca.jacobian(o.nlp["g"], o.nlp["x"])])
    sp = J.sparsity_out(0)
    cols = [set() for _ in range(sp.size1())]
    for r, c in zip(*sp.get_triplet()):
        cols[r].add(c)
    stage_of = np.full(o.nlp["x"].numel(), -1)
    for k in range(mpc.horizon + 1):
        stage_of[o.idx_x[k]] = stage_of[o.idx_w[k]] = stage_of[o.idx_v[k]] = k   # v: previous inputs
        if k < mpc.horizon:
            stage_of[o.idx_u[k]] = k
    for k, (a, b) in enumerate(o.g_stage):
        for row in range(a, b):
            stages = {int(stage_of[c]) for c in cols[row]}
            assert stages <= {k, k + 1}, (k, row, stages)


def test_a_backend_that_cannot_take_the_problem_falls_back_with_one_warning(monkeypatch, capfd):
    model = Bicycle().with_region(REGIONS["pentagon"])
    from mpcc.control import backends

    original = backends.solver_options

    def broken(backend, *args):    # equality flags that no OCP structure matches
        opts = original(backend, *args)
        if backend == "fatrop":
            opts["equality"] = [not e for e in opts["equality"]]
        return opts

    monkeypatch.setattr(backends, "solver_options", broken)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        mpc = TrackingMPC(model, horizon=5, backend="fatrop")
    assert len(caught) == 1 and issubclass(caught[0].category, RuntimeWarning)
    msg = str(caught[0].message)
    assert "fatrop" in msg and "IPOPT" in msg and "gap-closing" in msg, msg
    assert mpc.backend == "ipopt" and mpc.backend_fallback == msg
    out, err = capfd.readouterr()
    assert "Structure detection" not in out + err
    c = REGIONS["pentagon"].centroid
    assert mpc.solve([c[0], c[1], 0.0, 0.0], c + [0.2, 0.1]).success


def test_ipopt_cold_starts_of_an_implicit_steady_state_model():
    """(4h) is rank-deficient at rest; IPOPT regularises every step for such models.

    Without it these cold starts (the issue-10 fleet's first iteration) ended in
    Error_In_Step_Computation / Search_Direction_Becomes_Too_Small.
    """
    import math

    import mpcc

    region = ConvexPolygon.regular(5, 5 / (2 * math.sin(math.pi / 5)), rotation=math.pi / 2)
    density = mpcc.GaussianMixture([[-1.5, 1.0], [1.5, -1.0]], [0.5 * np.eye(2)] * 2, [0.5, 0.5])
    corner = region.vertices[np.argmin(region.vertices.sum(axis=1))]
    inward = (region.centroid - corner) / np.linalg.norm(region.centroid - corner)
    across = np.array([-inward[1], inward[0]])
    p0 = np.array([corner + inward * 0.35 * (1.4 + j // 3) + across * 0.35 * (j % 3 - 1) for j in range(8)])
    c = mpcc.centroids(p0, region, density)
    mpc = TrackingMPC(diff_drive().with_region(region), backend="ipopt")
    for i in (0, 4):
        sol = mpc.solve(np.r_[p0[i], 0.0, 0.0], c[i])
        assert sol.success, sol.status
