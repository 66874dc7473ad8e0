"""The motion metrics (mpcc.fleet.motion) against hand-computed values, and the baseline."""

import numpy as np
import pytest

from mpcc import Bicycle, ConvexPolygon, DragDoubleIntegrator, Unicycle
from mpcc.coverage.time_varying import tracking_lloyd
from mpcc.coverage.cost import centroids_and_cost
from mpcc.fleet.motion import (
    direction_reversals,
    input_variation,
    iterations_to_within,
    motion_limits,
    path_length,
    reversals,
)

SQUARE = ConvexPolygon.box(0, 0, 1, 1)


def test_reversals_count_sign_changes_above_the_threshold():
    # |u| <= 0.1 is ignored: the signs of the rest are + - - + -> 2 changes
    assert reversals([0.5, 0.1, -0.09, -0.5, -0.6, 0.0, 0.7], bound=1.0) == 2
    assert reversals([0.5, -0.05, 0.5], bound=1.0) == 0
    assert reversals([0.5, -0.5, 0.5, -0.5], bound=2.0, fraction=0.3) == 0
    assert reversals([0.5, -0.5, 0.5, -0.5], bound=2.0) == 3
    assert reversals([], bound=1.0) == 0
    with pytest.raises(ValueError, match="bound"):
        reversals([1.0], bound=0.0)
    with pytest.raises(ValueError, match="non-finite"):
        reversals([np.nan], bound=1.0)


def test_path_length_and_input_variation_by_hand():
    assert path_length([[0, 0], [3, 4], [3, 0]]) == 9.0
    assert path_length([[1, 1]]) == 0.0
    assert input_variation([[0, 0], [1, -1], [0.5, -1]]) == 2.5
    with pytest.raises(ValueError, match="dimension"):
        path_length([0, 1])


def test_iterations_to_within():
    assert iterations_to_within([4.0, 2.0, 1.005, 1.02, 1.0]) == 4
    assert iterations_to_within([4.0, 2.0, 1.005, 1.008, 1.0]) == 2
    assert iterations_to_within([1.0]) == 0
    assert iterations_to_within([3.0, 1.5, 1.0], fraction=0.5) == 1


def test_motion_limits_of_the_shipped_models():
    assert motion_limits(Bicycle(v_max=0.7)) == {"input_bound": 0.7, "max_speed": 0.7, "dt": 0.1, "speed_input": 0}
    assert motion_limits(Unicycle(Ts=0.2, v_max=2.0)) == {"input_bound": 2.0, "max_speed": 2.0, "dt": 0.2,
                                                          "speed_input": 0}
    lim = motion_limits(DragDoubleIntegrator(v_max=0.5, a_max=3.0))
    assert lim == {"input_bound": 3.0, "max_speed": 0.5, "dt": 0.1, "speed_input": None}


def test_tracking_lloyd_steps_by_at_most_max_step_toward_the_centroid():
    p0 = np.array([[0.05, 0.05], [0.1, 0.9], [0.9, 0.5]])
    res = tracking_lloyd(p0, SQUARE, None, 30, 0.1, max_step=0.02)
    steps = np.linalg.norm(np.diff(res.positions, axis=0), axis=2)
    assert steps.max() <= 0.02 + 1e-12
    # each step is min(1, d / |c - p|) (c - p), recomputed here
    for k in range(5):
        c, h = centroids_and_cost(res.positions[k], SQUARE, None)
        assert res.costs[k] == pytest.approx(h, rel=1e-12)
        g = c - res.positions[k]
        n = np.linalg.norm(g, axis=1)
        expect = res.positions[k] + np.minimum(1, 0.02 / n)[:, None] * g
        np.testing.assert_allclose(res.positions[k + 1], expect, atol=1e-14)
    assert np.all(np.diff(res.costs) <= 1e-15)     # H never increases (Proposition 1)


def test_tracking_lloyd_one_robot_by_hand():
    # one robot in the unit square: its centroid is (0.5, 0.5); it walks the diagonal
    res = tracking_lloyd([[0.1, 0.1]], SQUARE, None, 10, 0.1, max_step=0.1)
    d = np.linalg.norm(res.positions[:, 0] - 0.5, axis=1)
    np.testing.assert_allclose(d[:6], np.sqrt(2) * 0.4 - 0.1 * np.arange(6), atol=1e-12)
    np.testing.assert_allclose(res.positions[-1, 0], [0.5, 0.5], atol=1e-12)
    assert path_length(res.positions[:, 0]) == pytest.approx(np.sqrt(2) * 0.4)


def test_tracking_lloyd_per_robot_steps_and_validation():
    res = tracking_lloyd([[0.1, 0.1], [0.9, 0.9]], SQUARE, None, 3, 0.1, max_step=[0.01, 0.05])
    steps = np.linalg.norm(np.diff(res.positions, axis=0), axis=2)
    np.testing.assert_allclose(steps.max(axis=0), [0.01, 0.05], rtol=1e-12)
    with pytest.raises(ValueError, match="max_step"):
        tracking_lloyd([[0.1, 0.1]], SQUARE, None, 3, 0.1, max_step=[-1.0])


def test_direction_reversals_count_turn_backs_of_the_path():
    # steps (1,0), (1,0), (-0.5,0.1), (0,0.005) ignored, (1,-0.105): two turn-backs
    p = [[0, 0], [1, 0], [2, 0], [1.5, 0.1], [1.5, 0.105], [2.5, 0]]
    assert direction_reversals(p, max_step=1.0) == 2
    # a right-angle turn is not a reversal; a circle traversed at constant speed has none
    assert direction_reversals([[0, 0], [1, 0], [1, 1], [0, 1]], max_step=1.0) == 2 - 2
    t = np.linspace(0, 2 * np.pi, 50)
    assert direction_reversals(np.c_[np.cos(t), np.sin(t)], max_step=0.2) == 0
    # back and forth along a line: every step but the first
    assert direction_reversals([[0, 0], [1, 0], [0, 0], [1, 0], [0, 0]], max_step=1.0) == 3
    with pytest.raises(ValueError, match="max_step"):
        direction_reversals(p, max_step=0.0)


def test_reversals_of_a_model_without_speed_input_are_counted_on_its_path():
    import dataclasses

    from lloyd_fleet import lloyd_fleet_result
    from mpcc.fleet.motion import motion_summary

    model = DragDoubleIntegrator()
    assert motion_limits(model)["speed_input"] is None
    assert motion_limits(Bicycle())["speed_input"] == 0
    # one robot shuttling along x; its acceleration input changes sign at every step,
    # its direction of travel turns back every second step
    K = 8
    xs = 0.3 + 0.05 * np.array([0, 1, 2, 1, 0, 1, 2, 1, 0])
    pos = np.c_[xs, np.full(K + 1, 0.5)][:, None, :]
    u = np.zeros((K, 1, 2))
    u[:, 0, 0] = [1, -1, -1, 1, 1, -1, -1, 1]
    res = dataclasses.replace(lloyd_fleet_result(M=1, K=K), positions=pos, inputs=u,
                              metadata={"dt": 0.1, "motion_limits": [motion_limits(model)]})
    assert motion_summary(res)["robots"][0]["reversals"] == 3
    # a bicycle's record counts the sign changes of its speed input instead
    bike = dataclasses.replace(res, metadata={"dt": 0.1, "motion_limits": [motion_limits(Bicycle())]})
    assert motion_summary(bike)["robots"][0]["reversals"] == 4


def test_lloyd_iterations_to_fixed_point_tell_a_saddle_from_stopping_short():
    import dataclasses

    from lloyd_fleet import lloyd_fleet_result
    from mpcc.fleet.motion import motion_summary

    res = lloyd_fleet_result(M=2, K=4)

    def ending_at(p):
        P = res.positions.copy()
        P[-1] = p
        return motion_summary(dataclasses.replace(res, positions=P))

    # two robots in the unit square: the halves are the CVT (H = 2 (0.5 (1 + 0.25) / 12) = 5/48)
    halves = ending_at([[0.25, 0.5], [0.75, 0.5]])
    assert halves["lloyd_iterations_to_fixed_point"] == 0
    assert halves["cost_ratio_to_fixed_point"] == pytest.approx(1.0, abs=1e-12)
    # stopped short: half-way to the halves, one Lloyd step lands on them
    short = ending_at([[0.375, 0.5], [0.625, 0.5]])
    assert short["lloyd_iterations_to_fixed_point"] == 1
    # next to the diagonal split, a saddle (two triangles, H = 2 (0.5 (1 + 1 + 2) / 36) = 1/9):
    # centroidal to 1e-6, yet Lloyd itself needs many iterations to leave it for the halves
    eps = 1e-6
    saddle = ending_at([[1 / 3 + eps, 2 / 3], [2 / 3 - eps, 1 / 3]])
    assert saddle["max_distance_to_centroid"] < 1e-5
    assert saddle["cost_ratio_to_fixed_point"] == pytest.approx((1 / 9) / (5 / 48), rel=1e-4)
    assert saddle["lloyd_iterations_to_fixed_point"] > 10
