"""Model.from_continuous, box bounds by name, model.dt, and the construction-time errors of issue 10."""

import casadi as ca
import numpy as np
import pytest
from scipy.linalg import expm

from mpcc import Bicycle, ConvexPolygon, DragDoubleIntegrator, Model, Unicycle

A_LIN = np.array([[0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0], [0.0, 0.0, -0.3, 0.2], [0.0, 0.0, -0.1, -0.5]])
B_LIN = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])


def linear(x, u):
    return ca.mtimes(ca.DM(A_LIN), x) + ca.mtimes(ca.DM(B_LIN), u)


def exact_step(x, u, dt):
    """Zero-order hold of a linear ODE: the augmented matrix exponential."""
    M = np.zeros((6, 6))
    M[:4, :4], M[:4, 4:] = A_LIN, B_LIN
    E = expm(M * dt)
    return E[:4, :4] @ x + E[:4, 4:] @ u


def test_rk4_is_fourth_order_and_euler_first_order():
    x, u = np.array([0.1, -0.2, 0.5, 0.3]), np.array([0.4, -1.0])
    errs = {}
    for method in ("rk4", "euler"):
        errs[method] = [np.abs(Model.from_continuous(linear, 4, 2, dt, method=method).step(x, u)
                               - exact_step(x, u, dt)).max() for dt in (0.2, 0.1)]
    # halving dt divides the one-step error by 2^(order+1)
    assert 25 < errs["rk4"][0] / errs["rk4"][1] < 40
    assert 3 < errs["euler"][0] / errs["euler"][1] < 5
    euler = Model.from_continuous(linear, 4, 2, 0.1, method="euler")
    np.testing.assert_allclose(euler.step(x, u), x + 0.1 * (A_LIN @ x + B_LIN @ u), rtol=1e-14)


def test_substeps_converge_and_dt_is_kept():
    x, u = np.array([0.1, -0.2, 0.5, 0.3]), np.array([0.4, -1.0])
    one = Model.from_continuous(linear, 4, 2, 0.5)
    ten = Model.from_continuous(linear, 4, 2, 0.5, substeps=10)
    assert one.dt == ten.dt == 0.5
    assert np.abs(ten.step(x, u) - exact_step(x, u, 0.5)).max() < 1e-3 * np.abs(one.step(x, u) - exact_step(x, u, 0.5)).max()
    np.testing.assert_array_equal(one.C, np.eye(2, 4))
    assert Bicycle(Ts=0.05).dt == 0.05 and Unicycle().dt == 0.1 and DragDoubleIntegrator().dt == 0.1
    assert Model(lambda x, u: x + u, 2, 2, np.eye(2)).dt is None


def test_from_continuous_rejects_bad_arguments():
    with pytest.raises(ValueError, match="method"):
        Model.from_continuous(linear, 4, 2, 0.1, method="rk45")
    with pytest.raises(ValueError, match="dt"):
        Model.from_continuous(linear, 4, 2, 0.0)
    with pytest.raises(TypeError, match="dt"):
        Model.from_continuous(linear, 4, 2, "0.1")
    with pytest.raises(TypeError, match="callable"):
        Model.from_continuous(None, 4, 2, 0.1)
    with pytest.raises(ValueError, match="substeps"):
        Model.from_continuous(linear, 4, 2, 0.1, substeps=0)


def test_bounds_by_name_and_by_array_give_the_same_rows():
    names = {"state_names": ["px", "py", "vx", "vy"], "input_names": ["ax", "ay"]}
    by_name = Model.from_continuous(linear, 4, 2, 0.1, **names, state_bounds={"vx": (-0.5, 0.5), "vy": (None, 2)},
                                    input_bounds={"ax": (-1, 1), 1: (-2, 2)})
    inf = np.inf
    by_array = Model.from_continuous(linear, 4, 2, 0.1, **names,
                                     state_bounds=([-inf, -inf, -0.5, -inf], [inf, inf, 0.5, 2]),
                                     input_bounds=([-1, -2], [1, 2]))
    for m in (by_name, by_array):
        assert m.A_x.shape == (3, 4) and m.A_u.shape == (4, 2)
        assert m.state_violation([0, 0, 0.6, 0]) == pytest.approx(0.1)
        assert m.state_violation([0, 0, 0, 2.5]) == pytest.approx(0.5)
        assert m.input_violation([0, -2.5]) == pytest.approx(0.5)
    np.testing.assert_array_equal(by_name.A_x, by_array.A_x)
    np.testing.assert_array_equal(by_name.b_u, by_array.b_u)
    assert "vx <= 0.5" in by_name.state_labels
    with pytest.raises(ValueError, match="vx <= 0.5"):
        by_name.validate_state([0, 0, 0.7, 0])


def test_bounds_errors_name_the_key():
    with pytest.raises(ValueError, match=r"unknown name 'vel'.*did you mean 'vel_x'"):
        Model.from_continuous(linear, 4, 2, 0.1, state_names=["px", "py", "vel_x", "w"], state_bounds={"vel": (0, 1)})
    with pytest.raises(ValueError, match="lower 2.0 > upper 1.0"):
        Model.from_continuous(linear, 4, 2, 0.1, state_bounds={3: (2, 1)})
    with pytest.raises(ValueError, match="pair"):
        Model.from_continuous(linear, 4, 2, 0.1, input_bounds={0: 3})
    with pytest.raises(ValueError, match="index 7"):
        Model.from_continuous(linear, 4, 2, 0.1, input_bounds={7: (0, 1)})


def test_C_must_select_two_positions():
    f = lambda x, u: x[:4] + ca.vertcat(u, u)
    with pytest.raises(ValueError, match=r"C must select the robot's 2 planar position.*got shape \(4, 4\)"):
        Model(f, 4, 2, np.eye(4))
    with pytest.raises(ValueError, match="rank 1"):
        Model(f, 4, 2, [[1, 0, 0, 0], [2, 0, 0, 0]])


def test_empty_polytopes_are_rejected_at_construction():
    f = lambda x, u: x + u
    with pytest.raises(ValueError, match="input constraint set U .* is empty"):
        Model(f, 2, 2, np.eye(2), A_u=[[1, 0], [-1, 0]], b_u=[-1, -1])      # u0 <= -1 and u0 >= 1
    with pytest.raises(ValueError, match="state constraint set X .* is empty"):
        Model(f, 2, 2, np.eye(2), A_x=[[1, 1], [-1, 0], [0, -1]], b_x=[-0.5, 0, 0])
    # a flat but non-empty set (an equality written as two rows) is accepted
    Model(f, 2, 2, np.eye(2), A_u=[[1, 0], [-1, 0]], b_u=[0, 0])


def test_steady_state_without_n_steady_says_so():
    f = lambda x, u: ca.vertcat(x[0] + u[0] * ca.cos(x[2]), x[1] + u[0] * ca.sin(x[2]), x[2] + u[1])
    with pytest.raises(ValueError, match=r"n_steady = 0.*pass n_steady="):
        Model(f, 3, 2, np.eye(2, 3), steady_state=lambda r, s: (ca.vertcat(r, s[0]), ca.vertcat(0, 0)))
    ok = Model(f, 3, 2, np.eye(2, 3), steady_state=lambda r, s: (ca.vertcat(r, s[0]), ca.vertcat(0, 0)), n_steady=1)
    assert ok.n_steady == 1


def test_position_bounds_of_the_region():
    m = Bicycle().with_region(ConvexPolygon.regular(6, 2.0, center=(1, -1)))
    lo, hi = m.position_bounds()
    np.testing.assert_allclose(lo, [-1.0, -1 - np.sqrt(3)], atol=1e-9)
    np.testing.assert_allclose(hi, [3.0, -1 + np.sqrt(3)], atol=1e-9)
    lo, hi = Bicycle().position_bounds()
    assert np.all(np.isinf(lo)) and np.all(np.isinf(hi))


def test_a_model_name_is_free_text():
    import casadi as ca

    for name in ("my robot", "robot-1", "1st", "Ünï", ""):
        m = Model(lambda x, u: x + u, nx=2, nu=2, C=np.eye(2), name=name)
        assert m.name == name
        np.testing.assert_allclose(m.step([0.1, 0.2], [0.3, 0.4]), [0.4, 0.6])
        assert isinstance(m.function, ca.Function)
