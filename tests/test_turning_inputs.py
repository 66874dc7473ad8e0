"""The turning inputs of a model (mpcc.control.turning) and the default input weight built on them.

A turning input moves the robot only while it drives: held from a state of rest, it displaces
the position by o(h) for an input step h (here: not at all, or O(h^2)), where a drive input
displaces it by O(h).  The default R of (5) weighs turning inputs by ``TURN_WEIGHT``, and the
default input-rate cost weighs a turning model's drive inputs (docs/motion_path.md, the
user-model section).
"""

import pickle

import casadi as ca
import numpy as np
import pytest

import mpcc
from mpcc.control.ocp import (STEADY_STATE_WEIGHT, TURN_WEIGHT, default_input_weight, default_steady_state_weight,
                              motion_weights)
from mpcc.control.turning import drive_inputs, rest_states, turning_inputs


def differential_drive(**kw):
    """The issue's user model: states (px, py, theta, v), inputs (a, omega), implicit steady states."""
    return mpcc.Model.from_continuous(
        lambda x, u: ca.vertcat(x[3] * ca.cos(x[2]), x[3] * ca.sin(x[2]), u[1], u[0]), 4, 2, dt=0.1,
        state_names=["px", "py", "theta", "v"], input_names=["a", "omega"],
        state_bounds={"v": (-0.5, 0.5)}, input_bounds={"a": (-1, 1), "omega": (-2, 2)}, **kw)


def car():
    """A car-like user model: (px, py, theta, v, phi), inputs (a, steering rate), wheelbase 0.3."""
    return mpcc.Model.from_continuous(
        lambda x, u: ca.vertcat(x[3] * ca.cos(x[2]), x[3] * ca.sin(x[2]), x[3] * ca.tan(x[4]) / 0.3, u[0], u[1]),
        5, 2, dt=0.1, state_names=["px", "py", "theta", "v", "phi"], input_names=["a", "phi_rate"],
        state_bounds={"v": (-0.5, 0.5), "phi": (-0.6, 0.6)}, input_bounds={"a": (-1, 1), "phi_rate": (-1, 1)})


def double_integrator_with_pan():
    """A holonomic robot (inputs ax, ay) with a camera pan driven by a third input."""
    return mpcc.Model.from_continuous(lambda x, u: ca.vertcat(x[2], x[3], u[0], u[1], u[2]), 5, 3, dt=0.1,
                                      input_names=["ax", "ay", "pan_rate"])


def _displacement(model, x, u, j, h, steps):
    """Position change after ``steps`` steps of ``u + h e_j`` from ``x``."""
    du = np.zeros(model.nu)
    du[j] = h
    X = model.simulate(x, np.tile(u + du, (steps, 1)))
    return float(np.linalg.norm(model.C @ (X[-1] - X[0])))


@pytest.mark.parametrize("make,expected", [(mpcc.Bicycle, (1,)), (mpcc.Unicycle, (1,)),
                                           (mpcc.DragDoubleIntegrator, ()), (differential_drive, (1,)),
                                           (car, (1,)), (double_integrator_with_pan, ())])
def test_turning_inputs_move_the_robot_only_while_it_drives(make, expected):
    model = make()
    assert model.turning_inputs == turning_inputs(model) == expected
    if model.speed_input is not None:        # the wheeled models: every input but the speed steers
        assert expected == tuple(j for j in range(model.nu) if j != model.speed_input)
    rests = rest_states(model)
    assert rests
    for x, u in rests:
        assert np.abs(model.step(x, u) - x).max() <= 1e-9
        for j in range(model.nu):
            small, large = (_displacement(model, x, u, j, h, model.nx + 1) for h in (1e-7, 1e-6))
            if j in expected:
                assert large <= 1e-3 * 1e-6                 # o(h): at most O(h^2)
            elif model.input_names[j] != "pan_rate":
                assert large > 1e-3 * 1e-6 and large / small == pytest.approx(10, rel=0.01)   # O(h)
            else:                                   # the pan never moves the robot: not a turning input
                assert large <= 1e-12


def test_default_input_weight_is_the_turning_weight_on_turning_inputs():
    assert np.array_equal(default_input_weight(differential_drive()), np.diag([0.1, TURN_WEIGHT]))
    assert np.array_equal(default_input_weight(car()), np.diag([0.1, TURN_WEIGHT]))
    assert np.array_equal(default_input_weight(mpcc.Bicycle()), np.diag([0.1, TURN_WEIGHT]))
    assert np.array_equal(default_input_weight(double_integrator_with_pan()), 0.1 * np.eye(3))
    # declared: by name, by index, or none; the declaration wins over the dynamics
    assert differential_drive(turning_inputs=["a"]).turning_inputs == (0,)
    assert differential_drive(turning_inputs=[1, "omega"]).turning_inputs == (1,)
    model = differential_drive(turning_inputs=())
    assert model.turning_inputs == () and np.array_equal(default_input_weight(model), 0.1 * np.eye(2))


def test_turning_inputs_survive_copies_and_pickling():
    model = differential_drive()
    assert model.turning_inputs == (1,)
    assert model.with_region(mpcc.ConvexPolygon.box(0, 0, 1, 1)).turning_inputs == (1,)
    assert pickle.loads(pickle.dumps(model)).turning_inputs == (1,)
    assert pickle.loads(pickle.dumps(differential_drive(turning_inputs=[0]))).turning_inputs == (0,)


def test_turning_inputs_are_validated():
    with pytest.raises(ValueError, match="not an input name"):
        differential_drive(turning_inputs=["steer"])
    with pytest.raises(ValueError, match="out of range"):
        differential_drive(turning_inputs=[2])
    with pytest.raises(TypeError, match="turning_inputs"):
        differential_drive(turning_inputs=1.5)
    with pytest.raises(TypeError, match="turning_inputs"):
        differential_drive(turning_inputs=[None])


def test_a_model_without_rest_has_no_turning_inputs():
    drift = mpcc.Model.from_continuous(lambda x, u: ca.vertcat(1.0 + 0 * x[0], u[0], u[1]), 3, 2, dt=0.1)
    assert rest_states(drift) == [] and drift.turning_inputs == ()


def test_the_default_rate_cost_weighs_the_drive_inputs_of_a_model_that_turns():
    options = mpcc.MPCOptions()
    for make, drive in [(mpcc.Bicycle, (0,)), (mpcc.Unicycle, (0,)), (differential_drive, (0,)), (car, (0,)),
                        (mpcc.DragDoubleIntegrator, ()), (double_integrator_with_pan, ())]:
        model = make()
        assert drive_inputs(model) == drive
        Rd = motion_weights(options, model)["rate_weight"]
        R = default_input_weight(model)
        if drive:
            expected = np.zeros((model.nu, model.nu))
            expected[drive, drive] = 10 * R[drive, drive]
            assert np.array_equal(Rd, expected)
        else:
            assert Rd is None
    # a declared speed input is the drive input, whatever else the model has
    unicycle = mpcc.Model.from_continuous(lambda x, u: ca.vertcat(u[0] * ca.cos(x[2]), u[0] * ca.sin(x[2]), u[1]),
                                          3, 2, dt=0.1)
    assert drive_inputs(unicycle) == (0,)
    unicycle.speed_input = 1
    assert drive_inputs(unicycle) == (1,)
    assert motion_weights(options.replace(input_rate_weight=0), differential_drive())["rate_weight"] is None


def test_the_default_steady_state_weight_is_off_for_every_model_that_turns():
    for make in (mpcc.Bicycle, mpcc.Unicycle, differential_drive, car):
        assert default_steady_state_weight(make()) == 0.0
    for make in (mpcc.DragDoubleIntegrator, double_integrator_with_pan):
        assert default_steady_state_weight(make()) == STEADY_STATE_WEIGHT
    assert default_steady_state_weight(differential_drive(turning_inputs=())) == STEADY_STATE_WEIGHT
