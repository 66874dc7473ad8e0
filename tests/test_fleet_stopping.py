"""Issue 10: stopping (tol, callback, KeyboardInterrupt, errors), stop_reason, FleetResult
equality, the settle radius and Proposition 1 checked on a run."""

import warnings

import numpy as np
import pytest

import mpcc
from mpcc import Bicycle, ConvexPolygon, FleetResult, check_proposition1, simulate_mpcc

SQUARE = ConvexPolygon.box(0.0, 0.0, 1.0, 1.0)
P0 = np.array([(0.05, 0.15), (0.1, 0.15), (0.25, 0.35), (0.3, 0.1)])
X0 = np.c_[P0, np.zeros((4, 2))]


def run(iterations=15, **kw):
    return simulate_mpcc(Bicycle(), X0, SQUARE, iterations=iterations, backend="fatrop",
                         progress=False, **kw)


@pytest.fixture(scope="module")
def full():
    return run(15, reference_update="gate")   # the paper's gate: the updates Proposition 1 checks


def test_completed_run_says_so(full):
    assert full.stop_reason == "completed" and not full.stopped_early
    assert full.summary()["stop_reason"] == "completed"


def test_tol_stops_once_centroidal():
    res = run(200, tol=0.02)
    assert res.stop_reason == "tol" and res.stopped_early
    assert res.iterations < 200
    D = SQUARE.diameter
    dist = np.linalg.norm(res.positions - res.centroids, axis=2).max(axis=1)
    assert dist[-1] <= 0.02 * D
    assert np.all(dist[1:-1] > 0.02 * D)      # it stopped at the first such iterate


def test_callback_returning_true_stops(full):
    seen = []

    def cb(k, result):
        seen.append(k)
        return k == 4

    res = run(15, callback=cb, reference_update="gate")
    assert res.stop_reason == "callback" and res.iterations == 5 and seen == [0, 1, 2, 3, 4]
    # the same iterations as the uninterrupted run
    np.testing.assert_array_equal(res.states, full.states[:6])


def test_exception_in_callback_carries_the_partial_result():
    def cb(k, result):
        if k == 3:
            raise ValueError("plot failed")

    with pytest.raises(ValueError, match="plot failed") as info:
        run(15, callback=cb)
    partial = info.value.result
    assert isinstance(partial, FleetResult) and partial.iterations == 4
    assert partial.stop_reason.startswith("error: ValueError: plot failed")
    partial.validate()


def test_keyboard_interrupt_returns_the_partial_result():
    def cb(k, result):
        if k == 2:
            raise KeyboardInterrupt

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = run(15, callback=cb)
    assert res.stop_reason == "interrupted" and res.iterations == 3
    assert any("interrupted" in str(w.message) for w in caught)


def test_fleet_result_equality_never_raises(full, tmp_path):
    path = tmp_path / "run.npz"
    full.save(path)
    again = FleetResult.load(path)
    assert again == full
    assert not again != full  # noqa: SIM202 (__ne__ must not raise either)
    assert full != 3 and full != "run"
    assert full != full.truncated(5)
    changed = FleetResult.load(path)
    changed.costs[-1] += 1e-9
    assert changed != full


def test_unknown_option_suggests_the_close_match():
    with pytest.raises(TypeError) as info:
        run(2, horizion=5)
    msg = str(info.value)
    assert "did you mean 'horizon'" in msg
    for name in ("horizon", "backend", "tol", "settle_radius", "target_weight", "callback"):
        assert name in msg, name
    with pytest.raises(TypeError, match="did you mean 'settle_radius'"):
        run(2, settle_radus=0.1)


def test_proposition1_holds_on_runs_and_catches_a_tampered_one(full):
    rep = check_proposition1(full)
    assert rep.holds, rep.violations
    assert rep.dist_T.shape == (int(full.updated.sum()), 4)
    # moving a robot away from its centroid at an update instant breaks condition (1)
    k = int(np.flatnonzero(full.updated)[1]) + 1
    bad = FleetResult(**{**full.__dict__, "positions": full.positions.copy()})
    prev = int(np.flatnonzero(full.updated)[0]) + 1         # the instant before k
    far = SQUARE.vertices[np.argmax(np.linalg.norm(SQUARE.vertices - full.centroids[prev, 0], axis=1))]
    bad.positions[k, 0] = far
    rep = check_proposition1(bad)
    assert not rep.holds and any(v[2] == 1 for v in rep.violations)


def test_settle_radius_is_recorded_and_proposition1_uses_it():
    res = run(15, settle_radius=0.01)
    assert res.metadata["settle_radius"] == 0.01
    assert check_proposition1(res).holds
    with pytest.raises(ValueError, match="settle_radius"):
        run(1, settle_radius=-1.0)
    with pytest.raises(ValueError, match="tol"):
        run(1, tol=-0.1)


def test_heterogeneous_fleet_plot_distinguishes_robot_types():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    x0 = np.c_[P0, np.zeros((4, 2))]
    # a mixed fleet must share nx: two bicycles and two bicycle-sized models of another name
    other = Bicycle(L=0.01)
    other.name = "long_bicycle"
    res = simulate_mpcc([Bicycle(), other, Bicycle(), other], x0, SQUARE, iterations=3,
                        backend="fatrop", progress=False)
    assert res.metadata["models"] == ["bicycle", "long_bicycle", "bicycle", "long_bicycle"]
    fig, ax = plt.subplots()
    assert mpcc.plot_trajectories(res, ax=ax) is ax
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "bicycle (2)" in labels and "long_bicycle (2)" in labels
    assert any("(long_bicycle)" in s for s in labels)
    styles = {line.get_linestyle() for line in ax.lines if line.get_label()[:7] == "robot 1"
              or line.get_label()[:7] == "robot 2"}
    assert len(styles) == 2
    plt.close(fig)
