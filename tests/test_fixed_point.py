"""The reference rule "fixed-point" (issue 19, the end game): Lloyd's fixed point tracked, the gate on the centroids."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import mpcc
from mpcc.fleet.fixed_point import FixedPointReferences

SQUARE = mpcc.ConvexPolygon.box(0.0, 0.0, 1.0, 1.0)


@pytest.mark.parametrize("region, density", [
    (SQUARE, None),
    (mpcc.ConvexPolygon([[0, 0], [2, 0], [2.5, 1.2], [1, 2], [-0.3, 1]]),
     lambda q: np.exp(-4 * ((q[:, 0] - 1.5) ** 2 + (q[:, 1] - 0.8) ** 2))),
])
def test_the_target_is_a_centroidal_configuration(region, density):
    rng = np.random.default_rng(3)
    p = region.vertices.mean(axis=0) + 0.1 * rng.uniform(-1, 1, (5, 2))
    z = FixedPointReferences(region, density, iterations=400, tol=1e-7).target(p)
    c = mpcc.centroids(z, region, density)
    assert np.max(np.linalg.norm(c - z, axis=1)) <= 1e-5 * region.diameter
    # Lloyd descends: H at z is below H at the start
    assert mpcc.coverage_cost(z, region, density) < mpcc.coverage_cost(p, region, density)


def test_stalled_waits_for_patience_and_a_robot_away():
    fp = FixedPointReferences(SQUARE, None, patience=5)
    p, r = np.zeros((2, 2)), np.array([[0.0, 0.0], [0.1, 0.0]])
    assert [fp.stalled(k, p, r, 0.01) for k in range(11)] == [k in (5, 10) for k in range(11)]
    assert not fp.stalled(5, p, p, 0.01)                    # every robot at its reference: nothing to do
    # ... unless Lloyd was cut short by the iteration cap: its end point is not centroidal yet
    short = FixedPointReferences(SQUARE, None, iterations=2, patience=5)
    z = short.target([[0.1, 0.1], [0.2, 0.1], [0.1, 0.3]])
    assert not short.reached and short.stalled(5, z, z, 0.01) and not short.stalled(4, z, z, 0.01)
    assert fp.target([[0.1, 0.1], [0.2, 0.1], [0.1, 0.3]]) is not None and fp.reached


@pytest.fixture(scope="module")
def paper_run():
    s = mpcc.paper_setup()
    return s, mpcc.simulate_mpcc(s.model, s.x0, s.region, s.density, iterations=100, progress=False,
                                 mpc_options=s.mpc_options)      # the default rule for a static density


def test_the_paper_fleet_drives_to_the_grid_in_one_go(paper_run):
    s, res = paper_run
    assert res.costs[-1] <= 1.002 * s.optimal_cost
    grid = np.asarray(s.optimal_positions)
    d = np.linalg.norm(res.positions[-1][:, None] - grid[None], axis=2).min(axis=1)
    assert d.max() <= 1e-3
    report = mpcc.check_proposition1(res)
    assert report.holds, report.message
    # what the rule's convergence rests on, said in the report: its references are centroidal
    assert "rule 'fixed-point'" in report.message and "centroidal to" in report.message
    m = res.motion_summary()
    # measured: 0 reversals, paths 0.78-1.13 x speed-limited Lloyd's (docs/motion_path.md)
    assert m["max_reversals"] <= 3 and m["max_path_ratio"] <= 1.3
    assert m["cost_ratio_to_fixed_point"] <= 1.005 and m["max_distance_to_centroid"] <= 0.01 * s.region.diameter
    # the references are Lloyd's fixed point, not the centroids of the start
    assert np.max(np.abs(res.references[0] - res.centroids[0])) > 0.05
    assert res.metadata["reference_update"] == "fixed-point"
    assert np.max(res.state_violation) == 0.0 and np.max(res.input_violation) == 0.0


def test_the_gate_still_checks_the_centroids():
    """A gate update under the rule satisfies Proposition 1's conditions on the centroids."""
    s = mpcc.paper_setup()
    x0 = s.x0.copy()
    x0[:, :2] = [[0.3, 0.3], [0.7, 0.3], [0.3, 0.7], [0.7, 0.7]]     # near the grid: the gate opens
    res = mpcc.simulate_mpcc(s.model, x0, s.region, iterations=30, progress=False,
                             mpc_options=s.mpc_options, reference_update="fixed-point")
    assert res.updated.sum() >= 1
    report = mpcc.check_proposition1(res)
    assert report.holds, report.message
    assert np.all(report.dist_T <= report.dist_p + 1e-9)


def test_refused_combinations_say_why():
    s = mpcc.paper_setup()
    moving = mpcc.experiments.hotspot_density("crossing")
    with pytest.raises(ValueError, match="static density"):
        mpcc.simulate_mpcc(s.model, s.x0, s.region, moving, iterations=2, progress=False,
                           reference_update="fixed-point")
    with pytest.raises(ValueError, match="'fixed-point'"):
        mpcc.simulate_mpcc(s.model, s.x0, s.region, iterations=2, progress=False, reference_update="fixedpoint")


def test_a_checkpointed_run_resumes_bit_for_bit(tmp_path):
    # the rule's own state (the gate's centroids, iterations since the last update) is
    # rebuilt from the saved iterates; the end must be the uninterrupted run's
    s = mpcc.paper_setup(horizon=6)
    kw = dict(horizon=6, backend="ipopt", progress=False, mpc_options=s.mpc_options,
              reference_update="fixed-point")
    whole = mpcc.simulate_mpcc(s.model, s.x0, s.region, iterations=30, **kw)
    ck = tmp_path / "ck.npz"
    mpcc.simulate_mpcc(s.model, s.x0, s.region, iterations=23, checkpoint=ck, checkpoint_every=1, **kw)
    resumed = mpcc.simulate_mpcc(s.model, s.x0, s.region, iterations=30, checkpoint=ck, **kw)
    assert resumed.metadata["resumed_from"] == 23
    for name in ("states", "inputs", "references", "errors", "updated", "costs"):
        assert np.array_equal(getattr(whole, name), getattr(resumed, name)), name


def test_a_run_spec_takes_the_rule():
    from mpcc.experiments.spec import SpecError

    def spec(rule):
        return mpcc.RunSpec.from_dict({"region": {"box": [0, 0, 1, 1]},
                                       "fleet": {"model": "Bicycle", "robots": 2, "seed": 0},
                                       "run": {"iterations": 2, "reference_update": rule}})

    assert spec("fixed-point").run_options["reference_update"] == "fixed-point"
    with pytest.raises(SpecError, match="'fixed-point'"):
        spec("lloyd")


@settings(max_examples=15, deadline=None)
@given(n=st.integers(3, 8), radius=st.floats(0.3, 5.0), rotation=st.floats(0, 6.3), robots=st.integers(2, 9),
       seed=st.integers(0, 2 ** 16))
def test_the_target_descends_to_lloyds_end_on_random_regions(n, radius, rotation, robots, seed):
    region = mpcc.ConvexPolygon.regular(n, radius, rotation=rotation)
    p = region.sample(robots, seed=seed)
    fp = FixedPointReferences(region, None)
    z = fp.target(p)
    assert region.contains(z, tol=1e-9).all()
    assert mpcc.coverage_cost(z, region) <= mpcc.coverage_cost(p, region) + 1e-12
    # Lloyd's end: either no robot moves by more than tol D in one more step, or the iteration cap
    ref = mpcc.lloyd(p, region, iterations=fp.iterations, tol=fp.tol)
    np.testing.assert_array_equal(z, ref.positions[-1])
    if ref.iterations < fp.iterations:                     # stopped by the tolerance: centroidal to it
        assert ref.converged
        last = np.linalg.norm(ref.positions[-1] - ref.positions[-2], axis=1).max()
        assert last <= fp.tol * region.diameter


@pytest.mark.parametrize("label, kwargs", [
    ("ipopt", {"backend": "ipopt"}),
    ("rti", {"backend": "rti"}),
    ("safety radius", {"safety_radius": 0.02}),
    ("worker processes", {"execution": mpcc.Execution("processes", workers=2)}),
    ("heterogeneous", {"model": [mpcc.Bicycle(), mpcc.Bicycle(v_max=0.5)] * 2}),
])
def test_the_rule_composes(label, kwargs):
    s = mpcc.paper_setup()
    kwargs = dict(kwargs)
    model = kwargs.pop("model", s.model)
    res = mpcc.simulate_mpcc(model, s.x0, s.region, s.density, iterations=40, progress=False,
                             mpc_options=s.mpc_options, reference_update="fixed-point", **kwargs)
    assert res.success.all() and res.costs[-1] <= 1.002 * s.optimal_cost, label
    assert mpcc.check_proposition1(res).holds
    assert np.min(res.min_separation) >= 2 * kwargs.get("safety_radius", 0.0)
    assert np.max(res.state_violation) == 0.0 and np.max(res.input_violation) == 0.0


def test_the_default_rule_drives_with_the_path_cost():
    from mpcc.control.ocp import motion_weights
    from mpcc.fleet.fixed_point import FIXED_POINT_PATH_WEIGHT

    s = mpcc.paper_setup(horizon=6)

    def run(**kw):
        return mpcc.simulate_mpcc(s.model, s.x0, s.region, iterations=1, horizon=6, progress=False,
                                  mpc_options=s.mpc_options.replace(**kw.pop("options", {})), **kw)

    default = run()
    assert default.metadata["reference_update"] == "fixed-point"
    assert default.metadata["options"]["path_weight"] == s.mpc_options.target_weight * FIXED_POINT_PATH_WEIGHT
    assert default.metadata["robot_options"] == [None] * 4      # still one options object for the fleet
    # references that move every few steps, and the rti backend, get no path cost; a number is kept
    assert run(reference_update="gate").metadata["options"]["path_weight"] == 0.0
    assert run(backend="rti").metadata["options"]["path_weight"] == 0.0
    assert run(options={"path_weight": 3.0}).metadata["options"]["path_weight"] == 3.0
    moving = mpcc.experiments.hotspot_density("crossing")
    res = mpcc.simulate_mpcc(s.model, s.x0, s.region, moving, iterations=1, horizon=6, progress=False)
    assert res.metadata["reference_update"] == "predicted" and res.metadata["options"]["path_weight"] == 0.0
    # a controller built directly has none either
    assert motion_weights(mpcc.MPCOptions(), s.model)["path_weight"] == 0.0
    with pytest.raises(ValueError, match="path_weight"):
        mpcc.MPCOptions(path_weight="on")
