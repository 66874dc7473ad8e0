"""Active-learning coverage in the closed loop: exact dynamics, constraints, separation, the end of
exploration, the final true H against the known-density run, the narrow peak pure exploitation
misses, and the learning records through save/load."""

import numpy as np
import pytest

import mpcc
from mpcc.fleet.learning import learned_density, regret_curve

Q = mpcc.ConvexPolygon.box(0, 0, 1, 1)
# a broad mode near the start and a narrow peak (std 0.055) in the far corner
PEAK = mpcc.GaussianMixture([[0.3, 0.3], [0.8, 0.75]], [np.eye(2) * 0.02, np.eye(2) * 0.003], [0.7, 0.3])
K, N = 60, 8
SENSING = {"sensing_radius": 0.1, "sensing_samples": 3}


def _x0(model):
    x0 = np.zeros((4, model.nx))
    x0[:, :2] = [[0.1, 0.1], [0.3, 0.15], [0.15, 0.35], [0.35, 0.35]]
    return x0


def _run(learning=None, density=None, iterations=K, **kw):
    # the paper's cost (no motion terms): the bounds below were measured on it.  With the motion
    # terms (the defaults since issue 19) the fleet travels to the peak more slowly after the
    # exploration: the final true H is 1.040 x the oracle's at K = 60, 1.016 x at K = 100
    # (docs/motion.md)
    model = mpcc.Bicycle()
    kw.setdefault("mpc_options", mpcc.MPCOptions(**mpcc.MPCOptions.PAPER))
    return mpcc.simulate_mpcc(model, _x0(model), Q, density=density, iterations=iterations, horizon=N,
                              progress=False, learning=learning, **kw)


@pytest.fixture(scope="module")
def runs():
    oracle = _run(density=PEAK)
    out = {"oracle": oracle}
    for strategy in ("probabilistic", "exploit"):
        out[strategy] = _run(mpcc.ActiveLearning(PEAK, strategy=strategy, seed=1, oracle=oracle, **SENSING))
    return out


def _exact_and_feasible(res):
    model = mpcc.Bicycle().with_region(Q)
    for k in range(res.iterations):
        for i in range(res.n_robots):
            assert np.array_equal(res.states[k + 1, i], model.step(res.states[k, i], res.inputs[k, i]))
    assert res.state_violation.max() <= 1e-9 and res.input_violation.max() <= 1e-9


@pytest.mark.slow
def test_probabilistic_exploration_ends_and_matches_the_known_density_run(runs):
    res, oracle = runs["probabilistic"], runs["oracle"]
    _exact_and_feasible(res)
    L = res.learning
    threshold = 0.05 * np.abs(L["sample_values"]).max()
    frozen = int(L["frozen_at"])
    assert 0 <= frozen < K and L["max_std"][frozen] <= threshold       # exploration ended
    assert np.all(L["reasons"][frozen + 1:] == "exploit") and (L["reasons"] == "explore").any()
    assert res.true_costs[-1] <= 1.02 * oracle.costs[-1]               # within 2 % of the oracle
    # after freezing the references move only under the paper's gate, to the model's centroids
    assert res.updated[:frozen - 1].all()
    np.testing.assert_allclose(res.regret, np.cumsum(res.true_costs - oracle.costs))
    # every reference lies in its robot's cell (the cell of the positions it was computed from)
    for k in range(K + 1):
        cells = mpcc.voronoi_cells(res.positions[k], Q)
        if k == 0 or res.updated[k - 1]:
            assert all(cells[i].contains(res.references[k, i], tol=1e-9) for i in range(4)), k


def test_pure_exploitation_misses_the_narrow_peak(runs):
    res, good, oracle = runs["exploit"], runs["probabilistic"], runs["oracle"]
    _exact_and_feasible(res)
    assert not (res.learning["reasons"] == "explore").any()
    assert int(res.learning["frozen_at"]) == -1                       # the std never falls below the threshold
    near_peak = np.linalg.norm(res.samples - [0.8, 0.75], axis=1) < 0.15
    assert not near_peak.any()
    assert res.true_costs[-1] > 2.0 * oracle.costs[-1]
    assert res.regret[-1] > good.regret[-1]


def test_learning_records_survive_save_and_load(runs, tmp_path):
    res = runs["probabilistic"]
    path = res.save(tmp_path / "learning.npz")
    back = mpcc.FleetResult.load(path)
    assert back == res
    assert set(back.learning) >= {"sample_points", "sample_values", "sample_steps", "theta", "max_std",
                                  "reasons", "true_costs", "regret", "frozen_at", "oracle_costs"}
    np.testing.assert_array_equal(back.true_costs, res.true_costs)
    short = back.truncated(10)
    assert short.learning["max_std"].shape == (11,) and short.learning["sample_steps"].max() == 10
    with np.load(path, allow_pickle=False) as data:                    # plain arrays, no pickles
        assert all(data[n].dtype.kind != "O" for n in data.files)


def test_the_model_snapshots_are_redrawn_from_the_records(runs):
    res = runs["probabilistic"]
    L = res.learning
    k = 12
    model = learned_density(res, k)
    assert model.n_samples == int(np.sum(L["sample_steps"] <= k))
    np.testing.assert_allclose(model.theta, L["theta"][k])
    grid = mpcc.fleet.learning.region_grid(Q, 30)
    assert model.std(grid).max() == pytest.approx(L["max_std"][k], rel=1e-6)
    final = learned_density(res)                                        # the frozen model
    assert final.n_samples == int(np.sum(L["sample_steps"] <= int(L["frozen_at"])))
    # the model's centroids at the end are the run's recorded centroids
    np.testing.assert_allclose(mpcc.centroids(res.positions[-1], Q, final), res.centroids[-1], atol=1e-9)


def test_learning_with_a_safety_radius_keeps_the_robots_apart():
    r = 0.03
    res = _run(mpcc.ActiveLearning(PEAK, noise_std=0.05, strategy="ucb", beta=1.0, seed=2), iterations=15,
               safety_radius=r, backend="ipopt")   # fatrop 1.1.8 hangs in this case's first solve
    _exact_and_feasible(res)
    assert np.all(res.min_separation >= 2 * r - 1e-9)
    assert res.learning["sample_values"].shape == (4 * 16,)       # one noisy measurement per robot and step
    assert not np.allclose(res.learning["sample_values"], PEAK(res.samples))


def test_regret_curve_and_known_density_results():
    h = np.array([3.0, 2.0, 1.0, 1.0])
    np.testing.assert_allclose(regret_curve(h), [2.0, 3.0, 3.0, 3.0])
    np.testing.assert_allclose(regret_curve(h, [2.0, 1.0]), [1.0, 2.0, 2.0, 2.0])   # padded with its last value
    res = _short_known()
    np.testing.assert_array_equal(res.true_costs, res.costs)
    np.testing.assert_allclose(res.regret, regret_curve(res.costs))
    with pytest.raises(AttributeError, match="not a learning run"):
        res.samples


def _short_known():
    model = mpcc.Bicycle()
    return mpcc.simulate_mpcc(model, _x0(model), Q, density=PEAK, iterations=2, horizon=N, progress=False)


def test_validation():
    with pytest.raises(ValueError, match="strategy"):
        mpcc.ActiveLearning(PEAK, strategy="greedy")
    with pytest.raises(ValueError, match="noise_std"):
        mpcc.ActiveLearning(PEAK, noise_std=-1.0)
    with pytest.raises(TypeError, match="true_density"):
        mpcc.ActiveLearning(None)
    with pytest.raises(ValueError, match="sensing_radius"):
        mpcc.ActiveLearning(PEAK, sensing_samples=3)
    with pytest.raises(ValueError, match="exploration_rate"):
        mpcc.ActiveLearning(PEAK, exploration_rate=1.5)
    model = mpcc.Bicycle()
    with pytest.raises(ValueError, match="not both"):
        mpcc.simulate_mpcc(model, _x0(model), Q, density=PEAK, iterations=1, progress=False,
                           learning=mpcc.ActiveLearning(PEAK))
    with pytest.raises(TypeError, match="ActiveLearning"):
        mpcc.simulate_mpcc(model, _x0(model), Q, iterations=1, progress=False, learning="ucb")


def test_run_spec_learning_table(tmp_path):
    spec = {"region": {"box": [0, 0, 1, 1]},
            "density": {"kind": "gaussian_mixture", "means": [[0.3, 0.3], [0.8, 0.75]],
                        "covariances": [[[0.02, 0], [0, 0.02]], [[0.003, 0], [0, 0.003]]], "weights": [0.7, 0.3]},
            "fleet": {"model": "Bicycle", "positions": [[0.1, 0.1], [0.3, 0.15], [0.15, 0.35], [0.35, 0.35]]},
            "run": {"iterations": 3, "horizon": N},
            "learning": {"strategy": "ucb", "beta": 1.0, "noise_std": 0.01, "seed": 0, "oracle": True}}
    res = mpcc.RunSpec.from_dict(spec).run(progress=False)
    assert res.metadata["learning"]["strategy"] == "ucb" and res.metadata["density"] is None
    np.testing.assert_allclose(res.regret, np.cumsum(res.true_costs - res.learning["oracle_costs"]))
    s = res.summary()
    assert s["true_final_cost"] == res.true_costs[-1] and s["regret"] == res.regret[-1]
    for bad, key in (({"strategy": "greedy"}, "learning.strategy"), ({"betta": 1.0}, "learning.betta"),
                     ({"oracle": 1}, "learning.oracle"), ({"kernel": "cubic"}, "learning.kernel")):
        with pytest.raises(ValueError, match=key.replace(".", "\\.")):
            mpcc.RunSpec.from_dict({**spec, "learning": bad})
    assert "[learning]" in mpcc.experiments.schema.help_text("run")


def test_learning_plots_return_their_axes(runs):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    res = runs["probabilistic"]
    ax = mpcc.viz.plot_learning_snapshot(res, 5, "std")
    assert ax.get_title().startswith("k = 5")
    assert mpcc.viz.plot_posterior(learned_density(res, 5), what="mean") is not None
    assert mpcc.viz.plot_regret({"p": res, "oracle": runs["oracle"]}).get_ylabel().startswith("cumulative")
    mpcc.viz.plot_max_std({"p": res}, threshold=0.5)
    panel = mpcc.viz.learning_explorer(res)
    panel.update()
    assert panel.message.value == ""
    with pytest.raises(ValueError, match="not a learning run"):
        mpcc.viz.plot_learning_snapshot(runs["oracle"], 1)
    plt.close("all")
