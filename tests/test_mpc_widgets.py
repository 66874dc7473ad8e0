"""The tuning panel and plots of notebook 04: build, update, never raise on bad settings."""

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

from mpcc import Bicycle, ConvexPolygon, TrackingMPC
from mpcc.control.mpc import ClosedLoop, closed_loop
from mpcc.viz.mpc import (
    MPCTuningPanel,
    plot_closed_loop,
    plot_margins,
    plot_solve_times,
)

BIKE = Bicycle().with_region(ConvexPolygon.box(0, 0, 1, 1))


def test_panel_updates_and_reports_bad_values():
    panel = MPCTuningPanel(BIKE, [0.1, 0.15, 0, 0], [0.3, 0.2], steps=6)
    res = panel.update()
    assert isinstance(res, ClosedLoop) and "6/6 solves succeeded" in panel.message.value
    for bad in ("abc", "0.5", "nan, 0.5", "0.1, 0.2, 0.3", ""):
        panel.reference.value = bad
        assert panel.update() is None
        assert "Invalid setting" in panel.message.value
    panel.reference.value = "0.3, 0.2"
    panel.horizon.value = panel.horizon.min
    panel.target_weight.value = panel.target_weight.min
    panel.backend.value = "fatrop"
    panel.target_cost.value = "quadratic"
    panel.terminal.value = "none"
    assert panel.update() is not None


def test_closed_loop_helper_and_plots():
    run = closed_loop(TrackingMPC(BIKE, horizon=8), [0.2, 0.2, 0, 0], [0.4, 0.3], 5)
    assert run.states.shape == (6, 4) and run.inputs.shape == (5, 2) and len(run.solutions) == 5
    np.testing.assert_array_equal(run.states, BIKE.simulate(run.states[0], run.inputs))
    xs, us = run.margins(BIKE)
    assert xs.shape == (6,) and us.shape == (5,) and xs.min() >= 0 and us.min() >= 0
    # what is drawn is the data: the applied path, the margins and the solve times
    ax = plot_closed_loop(run, BIKE)
    applied = [ln for ln in ax.get_lines() if ln.get_label() == "applied"]
    assert len(applied) == 1
    np.testing.assert_array_equal(np.c_[applied[0].get_xdata(), applied[0].get_ydata()], run.states[:, :2])
    ax = plot_margins(run, BIKE)
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    np.testing.assert_array_equal(lines["state margin"].get_ydata(), xs)
    np.testing.assert_array_equal(lines["input margin"].get_ydata(), us)
    ax = plot_solve_times({"ipopt": run})
    (line,) = ax.get_lines()
    np.testing.assert_allclose(line.get_ydata(), 1e3 * run.solve_times)
    assert ax.get_yscale() == "log"
    with pytest.raises(ValueError, match="steps must be a positive integer"):
        closed_loop(TrackingMPC(BIKE, horizon=3), [0.2, 0.2, 0, 0], [0.4, 0.3], 0)
    with pytest.raises(ValueError, match="ClosedLoop"):
        plot_closed_loop("run", BIKE)
