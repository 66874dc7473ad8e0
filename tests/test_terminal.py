"""Tests of mpcc.terminal: Lemma 4 and Algorithm 2, checked against mathematics."""

import casadi as ca
import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

import mpcc
from mpcc.control.terminal import closed_loop_trajectories, verify_terminal_set

TS = 0.1


def drag_f(drag, Ts=TS):
    """Planar double integrator with per-axis quadratic drag, explicit Euler (local copy)."""

    def f(x, u):
        return ca.vertcat(x[0] + Ts * x[2], x[1] + Ts * x[3],
                          x[2] + Ts * (u[0] - drag * x[2] * ca.fabs(x[2])),
                          x[3] + Ts * (u[1] - drag * x[3] * ca.fabs(x[3])))

    return f


def bicycle_f(Ts=0.1, L=0.005):
    """Eq. (7) of the paper."""

    def f(x, u):
        return ca.vertcat(x[0] + Ts * ca.cos(x[2]) * u[0], x[1] + Ts * ca.sin(x[2]) * u[0],
                          x[2] + Ts * ca.tan(x[3]) * u[0] / L, x[3] + Ts * u[1])

    return f


def casadi_function(f, nx, nu):
    """f traced on SX symbols, for evaluating it outside the package."""
    x, u = ca.SX.sym("x", nx), ca.SX.sym("u", nu)
    return ca.Function("F", [x, u], [f(x, u)])


X0, U0 = np.zeros(4), np.zeros(2)
Q4, R2 = np.eye(4), 0.1 * np.eye(2)
UBOX = (-np.ones(2), np.ones(2))


@pytest.fixture(scope="module")
def robot():
    """The holonomic robot of mpcc.models with its own bounds (|a| <= 1, |v| <= 1)."""
    model = mpcc.DragDoubleIntegrator()
    return model, mpcc.terminal_ingredients(model, X0, U0, Q4, R2)


@pytest.fixture(scope="module")
def nonlinear_limited():
    """Wide input bounds, strong drag: step 4 (the nonlinearity), not step 3, fixes alpha."""
    f = drag_f(2.0)
    return f, mpcc.terminal_ingredients(f, X0, U0, Q4, np.eye(2), u_bounds=(-10 * np.ones(2), 10 * np.ones(2)))


# ------------------------------------------------------------------ steps 1 and 2

def test_linearisation_is_the_double_integrator(robot):
    _, ti = robot
    A = np.block([[np.eye(2), TS * np.eye(2)], [np.zeros((2, 2)), np.eye(2)]])
    B = np.vstack([np.zeros((2, 2)), TS * np.eye(2)])
    np.testing.assert_array_equal(ti.A, A)
    np.testing.assert_array_equal(ti.B, B)
    np.testing.assert_allclose(ti.A_K, ti.A + ti.B @ ti.K, rtol=0, atol=1e-15)


def test_dlqr_agrees_with_scipy_dare(robot):
    _, ti = robot
    X = scipy.linalg.solve_discrete_are(ti.A, ti.B, ti.Q, ti.R)
    K_dare = -np.linalg.solve(ti.R + ti.B.T @ X @ ti.B, ti.B.T @ X @ ti.A)  # u = K x convention
    np.testing.assert_allclose(ti.K, K_dare, rtol=1e-9, atol=1e-12)
    # the sign convention: A + B K is the stable closed loop
    assert np.max(np.abs(np.linalg.eigvals(ti.A + ti.B @ ti.K))) < 1
    assert np.max(np.abs(np.linalg.eigvals(ti.A - ti.B @ ti.K))) > 1


def eq6_residual(ti):
    Abar = ti.A_K / np.sqrt(1 - ti.c)
    return np.max(np.abs(Abar.T @ ti.P @ Abar - ti.P + ti.Q_star)) / np.max(np.abs(ti.P))


@pytest.mark.parametrize("fraction", [0.05, 0.5, 0.95])
def test_eq6_residual_is_zero(fraction):
    f = drag_f(0.5)
    ti0 = mpcc.terminal_ingredients(f, X0, U0, Q4, R2, u_bounds=UBOX, verify=False)
    ti = mpcc.terminal_ingredients(f, X0, U0, Q4, R2, u_bounds=UBOX, c=fraction * ti0.c_max, verify=False)
    assert eq6_residual(ti) < 1e-12
    np.testing.assert_array_equal(ti.P, ti.P.T)
    assert np.linalg.eigvalsh(ti.P)[0] > 0
    np.testing.assert_allclose(ti.Q_star, ti.Q + ti.K.T @ ti.R @ ti.K, rtol=1e-14, atol=1e-14)


def test_default_c_is_half_the_admissible_range(robot):
    _, ti = robot
    rho = np.max(np.abs(np.linalg.eigvals(ti.A_K)))
    assert ti.c_max == pytest.approx(1 - rho ** 2, rel=1e-14)
    assert ti.c == pytest.approx(0.5 * ti.c_max, rel=1e-14)


def test_P_grows_with_c():
    f = drag_f(0.5)
    base = mpcc.terminal_ingredients(f, X0, U0, Q4, R2, verify=False, u_bounds=UBOX)
    norms = [np.linalg.norm(mpcc.terminal_ingredients(f, X0, U0, Q4, R2, u_bounds=UBOX, verify=False,
                                                      c=s * base.c_max).P, 2) for s in (0.1, 0.5, 0.9)]
    assert norms[0] < norms[1] < norms[2]


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.05, 0.95))
@pytest.mark.slow
def test_eq6_residual_random_linear_systems(seed, fraction):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(3, 3))
    B = rng.normal(size=(3, 2))
    M = rng.normal(size=(3, 3))
    Q = M @ M.T + 0.1 * np.eye(3)

    def f(x, u):
        return ca.mtimes(ca.DM(A), x) + ca.mtimes(ca.DM(B), u)

    probe = mpcc.terminal_ingredients(f, np.zeros(3), np.zeros(2), Q, np.eye(2), u_bounds=(-np.ones(2), np.ones(2)),
                                      verify=False, samples=30)
    ti = mpcc.terminal_ingredients(f, np.zeros(3), np.zeros(2), Q, np.eye(2), u_bounds=(-np.ones(2), np.ones(2)),
                                   c=fraction * probe.c_max, verify=False, samples=30)
    assert eq6_residual(ti) < 1e-9
    # a linear model has Phi = 0: step 4 cannot shrink the set below alpha_1; c1 and c2 are
    # sampled bounds of Phi weighted by P, so their rounding grows with |P| (seed=1370,
    # fraction=0.5: |P| = 691, c1 = 3.6e-11)
    assert ti.alpha == min(ti.alpha_input, ti.alpha_input_closed_form)
    scale = 1e-12 * max(1.0, np.linalg.norm(ti.P, 2))
    assert abs(ti.c1) < scale and abs(ti.c2) < scale


# ------------------------------------------------------------------ step 3

def test_scalar_system_by_hand():
    """x+ = a x + b u, |u| <= 1: every ingredient has a closed form."""
    a, b, q, r, c = 1.2, 0.5, 1.0, 2.0, 0.1
    X = scipy.linalg.solve_discrete_are(np.array([[a]]), np.array([[b]]), np.array([[q]]), np.array([[r]]))[0, 0]
    k = -(b * X * a) / (r + b * X * b)
    aK = a + b * k
    P = (q + r * k ** 2) / (1 - aK ** 2 / (1 - c))  # eq. (6) in one dimension
    alpha1 = P / k ** 2  # sup |k x| over P x^2 <= alpha is |k| sqrt(alpha / P)

    ti = mpcc.terminal_ingredients(lambda x, u: a * x + b * u, [0.0], [0.0], [[q]], [[r]],
                                   u_bounds=([-1.0], [1.0]), c=c)
    assert ti.K[0, 0] == pytest.approx(k, rel=1e-12)
    assert ti.c_max == pytest.approx(1 - aK ** 2, rel=1e-12)
    assert ti.P[0, 0] == pytest.approx(P, rel=1e-12)
    assert ti.alpha_input_closed_form == pytest.approx(alpha1, rel=1e-12)
    assert ti.alpha_input == pytest.approx(alpha1, rel=1e-8)
    assert ti.alpha == min(ti.alpha_input, ti.alpha_input_closed_form)  # linear: step 4 keeps alpha_1
    assert ti.certificate.holds


def _random_polytope(rng, n, m, center):
    A = rng.normal(size=(m, n))
    b = A @ center + rng.uniform(0.2, 2.0, m)
    return A, b


@pytest.mark.parametrize("seed", range(4))
def test_alpha1_cvxpy_equals_closed_form_on_random_polytopes(seed):
    rng = np.random.default_rng(seed)
    f = drag_f(0.5)
    u_eq = np.zeros(2)
    u_poly = _random_polytope(rng, 2, 5, u_eq)
    x_poly = _random_polytope(rng, 4, 6, X0) if seed % 2 else None
    ti = mpcc.terminal_ingredients(f, X0, u_eq, Q4, R2, u_bounds=u_poly, x_bounds=x_poly, verify=False)
    G = u_poly[0] @ ti.K
    h = u_poly[1] - u_poly[0] @ u_eq
    if x_poly is not None:
        G, h = np.vstack([G, x_poly[0]]), np.concatenate([h, x_poly[1]])
    Pinv = np.linalg.inv(ti.P)
    by_hand = np.min(h ** 2 / np.einsum("ij,jk,ik->i", G, Pinv, G))  # sqrt(alpha g'P^-1 g) <= h
    assert ti.alpha_input_closed_form == pytest.approx(by_hand, rel=1e-12)
    assert ti.alpha_input == pytest.approx(by_hand, rel=1e-8)
    assert ti.alpha <= by_hand * (1 + 1e-14)
    # the tightest row is touched exactly at the maximiser of g'x on the ellipsoid
    j = int(np.argmin(h ** 2 / np.einsum("ij,jk,ik->i", G, Pinv, G)))
    x_star = np.sqrt(by_hand) * Pinv @ G[j] / np.sqrt(G[j] @ Pinv @ G[j])
    assert x_star @ ti.P @ x_star == pytest.approx(by_hand, rel=1e-12)
    assert G[j] @ x_star == pytest.approx(h[j], rel=1e-12)
    assert np.all(G @ x_star <= h * (1 + 1e-12))


def test_box_and_polytope_forms_agree():
    f = drag_f(0.5)
    box = (-np.array([1.0, 2.0]), np.array([3.0, 0.5]))
    poly = (np.vstack([np.eye(2), -np.eye(2)]), np.array([3.0, 0.5, 1.0, 2.0]))
    t1 = mpcc.terminal_ingredients(f, X0, U0, Q4, R2, u_bounds=box, verify=False)
    t2 = mpcc.terminal_ingredients(f, X0, U0, Q4, R2, u_bounds=poly, verify=False)
    assert t1.alpha_input_closed_form == t2.alpha_input_closed_form
    assert t1.alpha == pytest.approx(t2.alpha, rel=1e-7)


def test_model_bounds_are_used(robot):
    model, ti = robot
    f = drag_f(model.drag)
    explicit = mpcc.terminal_ingredients(f, X0, U0, Q4, R2, u_bounds=UBOX,
                                         x_bounds=([-np.inf, -np.inf, -1, -1], [np.inf, np.inf, 1, 1]), verify=False)
    assert ti.alpha_input_closed_form == pytest.approx(explicit.alpha_input_closed_form, rel=1e-14)
    assert ti.alpha == pytest.approx(explicit.alpha, rel=1e-7)  # alpha_1 from two SDP solves


def test_bounds_on_absolute_input_around_nonzero_u_eq():
    """An offset equilibrium: x_eq = 0 for x+ = x + u - u_eq... bounds are on u, not u - u_eq."""
    u_eq = np.array([0.4, -0.2])

    def f(x, u):
        return drag_f(0.5)(x, u - ca.DM(u_eq))

    ti = mpcc.terminal_ingredients(f, X0, u_eq, Q4, R2, u_bounds=UBOX)
    Pinv = np.linalg.inv(ti.P)
    G = np.vstack([ti.K, -ti.K])
    h = np.concatenate([1 - u_eq, 1 + u_eq])
    assert ti.alpha_input_closed_form == pytest.approx(np.min(h ** 2 / np.einsum("ij,jk,ik->i", G, Pinv, G)),
                                                       rel=1e-12)
    assert ti.certificate.holds
    assert ti.certificate.worst_input_margin < 1e-2  # the set touches the bound


# ------------------------------------------------------------------ step 4

def test_decrease_identity_of_the_derivation(nonlinear_limited):
    """V(F) - V + x'Q*x = -c x'(P-Q*)x - 2 x'A_K'P Phi + Phi'P Phi (module docstring)."""
    f, ti = nonlinear_limited
    rng = np.random.default_rng(3)
    F = casadi_function(f, 4, 2)
    for x in rng.normal(scale=0.7, size=(50, 4)):
        Fx = np.asarray(F(x, ti.K @ x)).ravel()
        Phi = ti.A_K @ x - Fx
        lhs = Fx @ ti.P @ Fx - x @ ti.P @ x + x @ ti.Q_star @ x
        rhs = -ti.c * x @ (ti.P - ti.Q_star) @ x - 2 * x @ ti.A_K.T @ ti.P @ Phi + Phi @ ti.P @ Phi
        assert lhs == pytest.approx(rhs, rel=1e-9, abs=1e-12 * (x @ ti.P @ x))


def test_nonlinearity_limits_alpha_and_split_bound_holds(nonlinear_limited):
    _, ti = nonlinear_limited
    assert ti.limited_by == "nonlinearity"
    assert ti.alpha < ti.alpha_input
    assert 2 * ti.c1 + ti.c2 <= ti.c
    # bisection stopped within rtol of the level where the split bound becomes active
    assert 2 * ti.c1 + ti.c2 > 0.9 * ti.c
    assert ti.certificate.holds


@pytest.mark.slow
def test_alpha_scales_as_one_over_drag_squared():
    """Phi(x; d) = d phi(x), phi homogeneous of degree 2: the step-4 condition depends on d^2 alpha only."""
    alphas = []
    for d in (1.0, 2.0, 4.0):
        ti = mpcc.terminal_ingredients(drag_f(d), X0, U0, Q4, np.eye(2), verify=False)  # no bounds
        assert ti.limited_by == "nonlinearity"
        alphas.append(ti.alpha * d ** 2)
    np.testing.assert_allclose(alphas, alphas[0], rtol=5e-3)


def test_exact_condition_gives_a_larger_set_that_still_holds():
    f = drag_f(2.0)
    split = mpcc.terminal_ingredients(f, X0, U0, Q4, np.eye(2), verify=False)
    exact = mpcc.terminal_ingredients(f, X0, U0, Q4, np.eye(2), condition="exact")
    assert exact.alpha > split.alpha
    assert exact.exact_ratio <= exact.c
    assert exact.certificate.holds


def test_certificate_holds_on_the_holonomic_robot(robot):
    model, ti = robot
    cert = ti.certificate
    assert cert is not None and cert.holds
    assert cert.samples == 20000
    assert cert.worst_decrease_margin > 0 and cert.worst_invariance_margin > 0
    again = verify_terminal_set(ti, samples=5000, seed=7)
    assert again.holds


def test_certificate_fails_when_alpha_is_too_large(robot):
    model, ti = robot
    cert = verify_terminal_set(ti, samples=5000, seed=2, alpha=2 * ti.alpha_input)
    assert not cert.holds
    assert cert.input_violations > 0 and cert.worst_input_margin < 0


def test_decrease_fails_beyond_the_exact_level():
    f = drag_f(2.0)
    ti = mpcc.terminal_ingredients(f, X0, U0, Q4, np.eye(2), condition="exact", verify=False)
    inside = verify_terminal_set(ti, samples=20000, seed=4)
    outside = verify_terminal_set(ti, samples=20000, seed=4, alpha=1.5 * ti.alpha)
    assert inside.holds
    assert not outside.holds and outside.decrease_violations > 0 and outside.worst_decrease_margin < 0


def test_closed_loop_stays_in_the_terminal_set(nonlinear_limited):
    f, ti = nonlinear_limited
    rng = np.random.default_rng(5)
    d = rng.normal(size=(40, 4))
    x0 = ti.x_eq + np.sqrt(ti.alpha) * d / np.sqrt(np.einsum("ij,jk,ik->i", d, ti.P, d))[:, None]
    traj = closed_loop_trajectories(ti, x0, 30)
    levels = ti.level(traj)
    assert np.all(levels <= ti.alpha * (1 + 1e-12))
    assert np.all(np.diff(levels, axis=0) < 0)
    # the infinite-horizon cost is bounded by V(x0) (Lemma 4(2c)), truncated here at 30 steps
    u = ti.terminal_law(traj[:-1])
    cost = np.einsum("tsi,ij,tsj->s", traj[:-1], ti.Q, traj[:-1]) + np.einsum("tsi,ij,tsj->s", u, ti.R, u)
    assert np.all(cost <= levels[0])


# ------------------------------------------------------------------ the bicycle

@pytest.mark.parametrize("f", [bicycle_f(), mpcc.Bicycle()], ids=["local", "mpcc.Bicycle"])
def test_bicycle_at_rest_is_not_stabilisable(f):
    x_eq = np.array([0.5, 0.5, 0.3, 0.1])
    with pytest.raises(mpcc.NotStabilizableError) as info:
        mpcc.terminal_ingredients(f, x_eq, np.zeros(2), np.eye(4), np.eye(2))
    err = info.value
    assert isinstance(err, ValueError)
    msg = str(err)
    assert "eigenvalue 1" in msg and "rank [A - lambda I, B] = 2 < nx = 4" in msg and "rank B = 2" in msg
    assert err.eigenvalues == [1.0]
    W = err.directions[0]
    assert W.shape == (2, 4)
    # the directions are the left null space of B (A = I): w'B = 0, two independent ones
    Ts, L = 0.1, 0.005
    B = np.array([[Ts * np.cos(0.3), 0], [Ts * np.sin(0.3), 0], [Ts * np.tan(0.1) / L, 0], [0, Ts]])
    np.testing.assert_allclose(W @ B, 0, atol=1e-12)
    assert np.linalg.matrix_rank(W) == 2


def test_bicycle_message_uses_state_names():
    with pytest.raises(mpcc.NotStabilizableError, match="py"):
        mpcc.terminal_ingredients(mpcc.Bicycle(), np.zeros(4), np.zeros(2), np.eye(4), np.eye(2))


# ------------------------------------------------------------------ bad input

def call(**overrides):
    kw = dict(f=drag_f(0.5), x_eq=X0, u_eq=U0, Q=Q4, R=R2, u_bounds=UBOX, verify=False)
    kw.update(overrides)
    return mpcc.terminal_ingredients(**kw)


@pytest.mark.parametrize("overrides, match", [
    (dict(Q=np.eye(3)), r"Q must be square of shape \(4, 4\)"),
    (dict(Q=np.ones((4, 3))), r"Q must be square"),
    (dict(Q=np.eye(4) + np.triu(np.ones((4, 4)), 1)), "Q must be symmetric"),
    (dict(Q=np.diag([1.0, 1.0, -1.0, 1.0])), "Q must be positive semidefinite"),
    (dict(Q=np.diag([1.0, np.nan, 1.0, 1.0])), "Q has non-finite"),
    (dict(R=np.zeros((2, 2))), "R must be positive definite"),
    (dict(R=np.array([[1.0, 0.5], [0.0, 1.0]])), "R must be symmetric"),
    (dict(R=np.eye(3)), r"R must be square of shape \(2, 2\)"),
    (dict(x_eq=np.zeros(3)), "nx=3 \\(from x_eq\\)"),
    (dict(u_eq=np.zeros(3)), r"R must be square of shape \(3, 3\) \(the size of u_eq\)"),
    (dict(x_eq=[0, 0, np.inf, 0]), "x_eq has non-finite"),
    (dict(x_eq=[0, 0, 0.3, 0]), "not an equilibrium"),
    (dict(c=0.0), r"c must lie in the admissible range \(0, "),
    (dict(c=-0.1), "admissible range"),
    (dict(c=0.9), "admissible range"),
    (dict(c=float("nan")), "admissible range"),
    (dict(c="0.1"), "admissible range"),
    (dict(c=True), "admissible range"),
    (dict(c=np.array([0.05])), "admissible range"),
    (dict(u_bounds=(np.zeros(2), np.ones(2))), "u_eq must satisfy u_bounds strictly: row 2"),
    (dict(u_bounds=(np.ones(2), -np.ones(2))), "box is empty"),
    (dict(u_bounds=(np.eye(2), np.ones(3))), "polytope"),
    (dict(u_bounds=np.ones(2)), "box \\(lower, upper\\) or a polytope"),
    (dict(x_bounds=(np.ones(4), 2 * np.ones(4))), "x_eq must satisfy x_bounds strictly"),
    (dict(condition="tight"), "condition must be one of"),
    (dict(samples=3), "samples must be"),
    (dict(f=lambda x, u: np.asarray(x) + 1.0 * np.asarray(u).sum()), "CasADi"),
    (dict(f=lambda x, u: x[:2]), "must return nx = 4"),
    (dict(f=42), "f must be a callable"),
], ids=lambda v: v if isinstance(v, str) else None)
def test_bad_input_raises_value_error(overrides, match):
    with pytest.raises(ValueError, match=match):
        call(**overrides)


def test_c_accepts_numpy_scalars():
    good = call()
    for c in (np.float32(0.5 * good.c_max), np.array(0.5 * good.c_max)):
        assert call(c=c).c == pytest.approx(0.5 * good.c_max, rel=1e-6)


def test_c_error_names_the_range():
    good = call()
    with pytest.raises(ValueError) as info:
        call(c=good.c_max)
    assert f"{good.c_max:.6g}" in str(info.value)


def test_nonsmooth_jacobian_is_reported():
    def f(x, u):  # ||v|| v has derivative 0 at rest, but CasADi's AD of sqrt at 0 gives NaN
        s = ca.sqrt(x[2] ** 2 + x[3] ** 2)
        return ca.vertcat(x[0] + TS * x[2], x[1] + TS * x[3], x[2] + TS * (u[0] - s * x[2]), x[3] + TS * (u[1] - s * x[3]))

    with pytest.raises(ValueError, match="Jacobian .* not finite"):
        call(f=f)


def test_undetectable_weights_are_rejected():
    with pytest.raises(ValueError, match="not stable"):
        call(Q=np.zeros((4, 4)))
    with pytest.raises(ValueError, match="detectable"):
        call(Q=np.diag([1.0, 0.0, 0.0, 0.0]))  # the py axis is invisible to Q


def test_unknown_keyword_is_type_error():
    with pytest.raises(TypeError):
        call(colour="red")
    with pytest.raises(TypeError):
        verify_terminal_set(drag_f(0.5), call(), sample=10)


def test_verify_rejects_bad_arguments(robot):
    model, ti = robot
    with pytest.raises(ValueError, match="alpha must be"):
        verify_terminal_set(ti, alpha=-1.0)
    with pytest.raises(ValueError, match="alpha must be"):
        verify_terminal_set(ti, alpha=np.inf)
    with pytest.raises(ValueError, match="TerminalIngredients"):
        verify_terminal_set({"P": ti.P})
    with pytest.raises(ValueError, match="samples"):
        verify_terminal_set(ti, samples=0)


# ------------------------------------------------------------------ PBH on small systems

def _linear(A, B):
    A, B = np.asarray(A, float), np.asarray(B, float)
    return lambda x, u: ca.mtimes(ca.DM(A), x) + ca.mtimes(ca.DM(B), u)


def test_uncontrollable_unstable_mode_is_named():
    f = _linear(np.diag([0.5, 1.2]), [[1.0], [0.0]])
    with pytest.raises(mpcc.NotStabilizableError, match="eigenvalue 1.2") as info:
        mpcc.terminal_ingredients(f, [0.0, 0.0], [0.0], np.eye(2), [[1.0]], state_names=["a", "b"])
    assert info.value.eigenvalues == [1.2]
    np.testing.assert_allclose(np.abs(info.value.directions[0]), [[0.0, 1.0]], atol=1e-15)
    assert "[1*b]" in str(info.value)


def test_uncontrollable_rotation_on_the_unit_circle_is_not_stabilisable():
    th = 0.3
    A = np.zeros((3, 3))
    A[:2, :2] = [[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]]
    A[2, 2] = 0.9
    with pytest.raises(mpcc.NotStabilizableError) as info:
        mpcc.terminal_ingredients(_linear(A, [[0.0], [0.0], [1.0]]), np.zeros(3), [0.0], np.eye(3), [[1.0]])
    eigs = sorted(info.value.eigenvalues, key=lambda z: z.imag)
    np.testing.assert_allclose(eigs, [np.exp(-1j * th), np.exp(1j * th)], atol=1e-12)


def test_uncontrollable_stable_mode_is_accepted():
    """Stabilisable but not controllable: the PBH test only concerns |lambda| >= 1."""
    f = _linear(np.diag([1.2, 0.5]), [[1.0], [0.0]])
    ti = mpcc.terminal_ingredients(f, [0.0, 0.0], [0.0], np.eye(2), [[1.0]], u_bounds=([-1.0], [1.0]))
    assert np.max(np.abs(np.linalg.eigvals(ti.A_K))) < 1
    assert ti.certificate.holds


# ------------------------------------------------------------------ helpers

def test_linearise_matches_finite_differences():
    f = bicycle_f()
    x, u = np.array([0.2, 0.4, 0.7, 0.2]), np.zeros(2)
    A, B = mpcc.control.linearise(f, x, u)
    F = casadi_function(f, 4, 2)
    h = 1e-6
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        fd = (np.asarray(F(x, u + e)).ravel() - np.asarray(F(x, u - e)).ravel()) / (2 * h)
        np.testing.assert_allclose(B[:, j], fd, rtol=1e-7, atol=1e-9)
    np.testing.assert_array_equal(A, np.eye(4))  # v = 0: no state derivative survives
    with pytest.raises(ValueError, match="not an equilibrium"):
        mpcc.control.linearise(f, x, np.array([0.1, 0.0]))


def test_remainder_bound_estimate_beats_dense_sampling(nonlinear_limited):
    """IPOPT from few samples reaches the sup that 100 000 fresh samples approach from below."""
    f, ti = nonlinear_limited
    est = mpcc.control.remainder_bounds(ti, [ti.alpha], samples=30, seed=11)[0]
    F = casadi_function(f, 4, 2)
    rng = np.random.default_rng(12)
    d = rng.standard_normal((100_000, 4))
    d /= np.sqrt(np.einsum("ij,jk,ik->i", d, ti.P, d))[:, None]
    x = np.sqrt(ti.alpha) * d * rng.random((len(d), 1)) ** 0.25
    Fx = np.asarray(F(x.T, (x @ ti.K.T).T)).T
    Phi = x @ ti.A_K.T - Fx
    xWx = np.einsum("ij,jk,ik->i", x, ti.P - ti.Q_star, x)
    cross = -np.einsum("ij,jk,ik->i", x, ti.A_K.T @ ti.P, Phi) / xWx
    quad = np.einsum("ij,jk,ik->i", Phi, ti.P, Phi) / xWx
    dense = [cross.max(), quad.max(), (2 * cross + quad).max()]
    assert np.all(est >= np.array(dense) * (1 - 1e-9))
    assert np.all(est <= np.array(dense) * 1.05)  # and not absurdly above: the sup is attained
    # the estimate bisection used at the final alpha is the same quantity
    np.testing.assert_allclose([ti.c1, ti.c2, ti.exact_ratio], est, rtol=1e-6)


def test_remainder_bounds_rejects_bad_levels(nonlinear_limited):
    f, ti = nonlinear_limited
    with pytest.raises(ValueError, match="alphas"):
        mpcc.control.remainder_bounds(ti, [1.0, -1.0])


def test_closed_loop_trajectories_validation(nonlinear_limited):
    f, ti = nonlinear_limited
    with pytest.raises(ValueError, match=r"x0 must have shape \(S, 4\)"):
        closed_loop_trajectories(ti, np.zeros((2, 3)), 5)
    with pytest.raises(ValueError, match="steps"):
        closed_loop_trajectories(ti, np.zeros((2, 4)), -1)
    assert closed_loop_trajectories(ti, np.zeros((2, 4)), 3).shape == (4, 2, 4)


def test_plot_terminal_set_returns_axes(nonlinear_limited):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    f, ti = nonlinear_limited
    traj = closed_loop_trajectories(ti, ti.x_eq + 0.1, 5)
    ax = mpcc.plot_terminal_set(ti, dims=(2, 3), trajectories=traj)
    assert ax.lines  # the ellipse and the trajectories
    _, ax2 = plt.subplots()
    assert mpcc.plot_terminal_set(ti, dims=(0, 1), space="input", ax=ax2) is ax2
    # the drawn ellipse is the projection: its extreme vx is sqrt(alpha (P^-1)_22)
    xs = ax.lines[0].get_xdata()
    assert xs.max() == pytest.approx(np.sqrt(ti.alpha * np.linalg.inv(ti.P)[2, 2]), rel=1e-4)
    with pytest.raises(ValueError, match="dims"):
        mpcc.plot_terminal_set(ti, dims=(0, 0))
    with pytest.raises(ValueError, match="space"):
        mpcc.plot_terminal_set(ti, space="output")
    plt.close("all")


def test_position_invariance_translates_the_ingredients():
    """Assumption 1: at another position the same K, P and alpha, the set shifted (no position bound)."""
    model = mpcc.DragDoubleIntegrator(drag=2.0, a_max=5.0, v_max=5.0)
    here = mpcc.terminal_ingredients(model, X0, U0, Q4, np.eye(2), verify=False)
    there = mpcc.terminal_ingredients(model, [0.3, -0.7, 0.0, 0.0], U0, Q4, np.eye(2), verify_samples=2000)
    np.testing.assert_allclose(there.K, here.K, rtol=0, atol=1e-14)
    np.testing.assert_allclose(there.P, here.P, rtol=1e-12)
    assert there.alpha == pytest.approx(here.alpha, rel=1e-9)
    assert there.limited_by == "nonlinearity" and there.certificate.holds
    # a position bound (the region) now enters alpha_1 through the state rows
    boxed = mpcc.terminal_ingredients(model, [0.3, -0.7, 0.0, 0.0], U0, Q4, np.eye(2),
                                      x_bounds=([0.0, -1.0, -5.0, -5.0], [1.0, 0.0, 5.0, 5.0]), verify_samples=2000)
    Pinv = np.linalg.inv(boxed.P)
    KPK = boxed.K @ Pinv @ boxed.K.T
    # nearest walls 0.3 away in px and py; |v| <= 5, |a| <= 5 from the model
    expected = min(0.3 ** 2 / Pinv[0, 0], 0.3 ** 2 / Pinv[1, 1], 25 / Pinv[2, 2], 25 / Pinv[3, 3],
                   25 / KPK[0, 0], 25 / KPK[1, 1])
    assert boxed.alpha_input_closed_form == pytest.approx(expected, rel=1e-12)
    assert boxed.alpha <= expected * (1 + 1e-12)
    assert boxed.certificate.holds and boxed.certificate.worst_state_margin >= 0


@pytest.mark.parametrize("change, match", [
    (dict(P=np.ones((4, 3))), r"P must have shape \(4, 4\)"),
    (dict(P=np.triu(np.ones((4, 4)))), "P must be symmetric"),
    (dict(P=-np.eye(4)), "P must be positive definite"),
    (dict(K=np.zeros((4, 2))), r"K must have shape \(2, 4\)"),
    (dict(c=1.0), "admissible range"),
    (dict(alpha=0.0), "alpha must be positive"),
    (dict(alpha=float("nan")), "alpha must be positive"),
    (dict(x_eq=np.zeros(3)), "x_eq must have shape"),
])
def test_edited_ingredients_are_validated(robot, change, match):
    import dataclasses

    _, ti = robot
    with pytest.raises(ValueError, match=match):
        dataclasses.replace(ti, **change)


def test_docstring_example_runs():
    import doctest

    import mpcc.control.terminal

    result = doctest.testmod(mpcc.control.terminal.ingredients, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0


def _random_nonlinear_system(seed):
    """Quadratic + sine remainder on a random linear part (3 states, 1-2 inputs)."""
    rng = np.random.default_rng(seed)
    n, m = 3, int(rng.integers(1, 3))
    A = rng.normal(size=(n, n)) * 0.6
    B = rng.normal(size=(n, m))
    C = rng.normal(size=(n, n, n)) * rng.uniform(0.05, 1)
    D = rng.normal(size=(n, n))

    def f(x, u):
        quad = ca.vertcat(*[ca.mtimes([x.T, ca.DM(C[i]), x]) for i in range(n)])
        return ca.mtimes(ca.DM(A), x) + ca.mtimes(ca.DM(B), u) + quad + ca.mtimes(ca.DM(D), ca.sin(x) - x)

    return f, n, m


def _certificate_on_random_system(seed, condition, verify_samples):
    f, n, m = _random_nonlinear_system(seed)
    try:
        ti = mpcc.terminal_ingredients(f, np.zeros(n), np.zeros(m), np.eye(n), np.eye(m),
                                       u_bounds=(-np.ones(m), np.ones(m)), condition=condition,
                                       verify_samples=verify_samples)
    except mpcc.NotStabilizableError:
        return None  # a random (A, B) may be unstabilisable; that path is tested above
    return ti.certificate


@settings(max_examples=4, deadline=None)
@given(st.integers(0, 2 ** 31 - 1), st.sampled_from(["split", "exact"]))
@pytest.mark.slow
def test_certificate_holds_on_random_nonlinear_systems(seed, condition):
    cert = _certificate_on_random_system(seed, condition, 20000)
    assert cert is None or cert.holds, cert.summary()


@pytest.mark.parametrize("seed, condition", [(1, "split"), (1, "exact"), (11, "exact")])
@pytest.mark.slow
def test_near_singular_closed_loop_regressions(seed, condition):
    """A_K close to singular makes the step-4 ratios peak sharply along the small eigenvectors of
    P - Q*; before the sampler seeded those directions these sets failed at 1 in 50 000 samples."""
    cert = _certificate_on_random_system(seed, condition, 50000)
    assert cert is not None and cert.holds, cert.summary()


def test_linear_model_without_bounds_has_the_whole_space():
    f = _linear([[1.0, 0.1], [0.0, 1.0]], [[0.0], [0.1]])
    ti = mpcc.terminal_ingredients(f, [0.0, 0.0], [0.0], np.eye(2), [[1.0]])
    assert ti.alpha == np.inf and ti.alpha_input == np.inf
    assert ti.certificate is None and ti.limited_by.startswith("nothing")
    assert eq6_residual(ti) < 1e-12
