"""Widgets: build, update, every slider value; invalid input shows a message, never raises."""

import numpy as np
import pytest

from mpcc.experiments.paper import applied_demands, bicycle_demands, reproduce_paper
from mpcc.viz.widgets import fleet_explorer, parse_positions, rerun_panel


@pytest.fixture(scope="module")
def result():
    return reproduce_paper(iterations=4, backend="ipopt", progress=False)


def test_explorer_every_iteration(result):
    panel = fleet_explorer(result)
    panel.update()
    assert panel.message.value == ""
    for k in (0, 1, result.iterations - 1, result.iterations):  # first, last, around them
        panel.controls["k"].value = k
        assert panel.message.value == "", (k, panel.message.value)
    panel.controls["predictions"].value = False
    panel.controls["references"].value = False
    assert panel.message.value == ""


def test_explorer_slider_is_bounded(result):
    panel = fleet_explorer(result)
    panel.controls["k"].value = 10 ** 6  # ipywidgets clamps to max
    assert panel.controls["k"].value == result.iterations
    assert panel.message.value == ""


def test_rerun_panel_runs_and_reports_bad_input():
    panel = rerun_panel(positions=[[0.1, 0.2], [0.6, 0.7]], iterations=2, horizon=6)
    panel.update()
    assert panel.message.value == "" and panel.state["result"].n_robots == 2
    c = panel.controls
    bad = [
        ("positions", "0.1, 0.2; 3, 4", "robot 1"),
        ("positions", "0.1, abc", "not numeric"),
        ("positions", "0.1 0.2 0.3", "two numbers"),
        ("positions", "0.5, 0.5; 0.5, 0.5", "robot"),  # coincident robots
        ("horizon", 0, "horizon"),
        ("iterations", -1, "iterations"),
    ]
    for name, value, match in bad:
        old = c[name].value
        c[name].value = value
        panel.update()
        assert match in panel.message.value, (name, value, panel.message.value)
        c[name].value = old
    c["positions"].value = ""
    c["robots"].value = 0
    panel.update()
    assert "robots" in panel.message.value
    c["robots"].value = 3
    c["density"].value = "bump at (0.7, 0.7)"
    panel.update()
    assert panel.message.value == "" and panel.state["result"].n_robots == 3


def test_parse_positions():
    np.testing.assert_array_equal(parse_positions("0.1, 0.2; 0.3 0.4\n0.5,0.6"),
                                  [[0.1, 0.2], [0.3, 0.4], [0.5, 0.6]])
    for text in ("", "1, nan", "1, 2, 3"):
        with pytest.raises(ValueError):
            parse_positions(text)


def test_bicycle_demands_of_a_straight_line():
    # one robot moving along +x at 0.05 per step: speed 0.5, no turning
    p = np.stack([np.array([[0.05 * k, 0.3]]) for k in range(5)])
    d = bicycle_demands(p)
    np.testing.assert_allclose(d.speed, 0.5)
    assert d.turn_rate.max() == 0 and d.steering.max() == 0


def test_bicycle_demands_of_a_corner():
    # +x then +y: a quarter turn between two steps of speed 1
    p = np.array([[[0.0, 0.0]], [[0.1, 0.0]], [[0.1, 0.1]]])
    d = bicycle_demands(p)
    np.testing.assert_allclose(d.speed, 1.0)
    np.testing.assert_allclose(d.turn_rate[1], (np.pi / 2) / 0.1)
    np.testing.assert_allclose(d.steering[1], np.arctan((np.pi / 2) * 0.005 / (0.1 * 1.0)))
    # the MPCC run never exceeds Section 6's limits
    res = reproduce_paper(iterations=3, backend="ipopt", progress=False)
    a = applied_demands(res)
    assert a["speed"] <= 1 + 1e-9 and a["steering_rate"] <= 1 + 1e-9
    assert a["steering"] <= np.pi / 2.1 + 1e-9
