"""The dead band of the target cost (``MPCOptions.target_tolerance``) and the gate's arrival rule."""

import numpy as np
import pytest
import casadi as ca

import mpcc
from mpcc.control.mpc import arrival_radius, available_backends, closed_loop, default_norm_epsilon
from mpcc.control.ocp import target_profile

SQUARE = mpcc.ConvexPolygon.box(0, 0, 1, 1)
EPS = 1.4e-3


def _profile(t, tau, kind="norm"):
    return float(target_profile(ca.DM(t), kind, EPS, tau))


@pytest.mark.parametrize("kind", ["norm", "quadratic"])
def test_profile_is_zero_in_the_band_and_its_formula_beyond(kind):
    tau = 4e-3
    for dist in (0.0, 1e-4, 2e-3, 3.9e-3):
        assert _profile(dist ** 2, tau, kind) == 0.0
    for dist in (7e-3, 0.02, 0.3):
        z = np.sqrt(dist ** 2 + EPS ** 2) - EPS - tau
        expected = z ** 3 / (z ** 2 + EPS ** 2) if kind == "norm" else z ** 2
        assert _profile(dist ** 2, tau, kind) == pytest.approx(expected, rel=1e-12)
    # far away the norm profile is the distance less the band (up to O(eps))
    assert abs(_profile(0.5 ** 2, tau) - (0.5 - tau)) < 2 * EPS


def test_norm_profile_is_twice_continuously_differentiable_at_the_band():
    tau = 4e-3
    t = ca.SX.sym("t")
    phi = target_profile(t, "norm", EPS, tau)
    g = ca.jacobian(phi, t)
    derivatives = ca.Function("d", [t], [g, ca.jacobian(g, t)])
    edge = (tau + EPS) ** 2 - EPS ** 2          # t = |d|^2 where sqrt(t + eps^2) - eps = tau
    first_out, second_out = (float(v) for v in derivatives(edge * 1.5))
    assert first_out > 0 and second_out > 0
    for side in (1 - 1e-9, 1 + 1e-9):       # both derivatives tend to 0 at the edge, from both sides
        first, second = (float(v) for v in derivatives(edge * side))
        assert abs(first) < 1e-9 * first_out and abs(second) < 1e-6 * second_out


@pytest.mark.parametrize("backend", ["ipopt", "fatrop"])
def test_nlp_target_cost_is_the_dead_band_formula(backend):
    if backend not in available_backends():
        pytest.skip(f"{backend} not in this CasADi build")
    model = mpcc.Bicycle().with_region(SQUARE)
    base = dict(horizon=5, backend=backend, norm_epsilon=EPS)
    plain = mpcc.TrackingMPC(model, mpcc.MPCOptions(target_tolerance=0.0, **base))
    band = mpcc.TrackingMPC(model, mpcc.MPCOptions(target_tolerance=0.01, **base))
    x0 = np.array([0.3, 0.4, 0.1, 0.0])
    r = np.array([0.31, 0.42])
    p = band.parameters(x0, r)
    rng = np.random.default_rng(1)
    for _ in range(5):
        z = rng.uniform(-0.05, 0.05, band.ocp.nlp["x"].shape[0])
        z[band.ocp.idx_x[:, :2].ravel()] += 0.35
        z[band.ocp.idx_w[0][:2]] = r + rng.uniform(-0.03, 0.03, 2)
        d = np.asarray(band.ocp.xbar(z[band.ocp.idx_w[0]])[2]).ravel() - r
        t = float(d @ d)
        expected = band.options.target_weight * (_profile(t, 0.01) - (np.sqrt(t + EPS ** 2) - EPS))
        assert band.plan_cost(z, p) - plain.plan_cost(z, p) == pytest.approx(expected, rel=1e-9, abs=1e-12)


def test_defaults_paper_and_validation():
    model = mpcc.Bicycle().with_region(SQUARE)
    eps = default_norm_epsilon(model)
    from mpcc.control.mpc import TARGET_TOLERANCE_SCALE

    assert mpcc.TrackingMPC(model, mpcc.MPCOptions()).options.target_tolerance == 0.0
    built = mpcc.TrackingMPC(model, mpcc.MPCOptions(target_tolerance=None))
    assert built.options.target_tolerance == pytest.approx(TARGET_TOLERANCE_SCALE * eps)
    assert mpcc.TrackingMPC(model, mpcc.MPCOptions(**mpcc.MPCOptions.PAPER)).options.target_tolerance == 0.0
    assert mpcc.TrackingMPC(model, mpcc.MPCOptions(target_cost="quadratic", target_tolerance=None)
                            ).options.target_tolerance == 0.0
    assert arrival_radius(model, mpcc.MPCOptions(target_tolerance=0.01)) == pytest.approx(0.01 + 2 * eps)
    assert arrival_radius(model, mpcc.MPCOptions(**mpcc.MPCOptions.PAPER)) == 0.0
    with pytest.raises(ValueError, match="target_tolerance"):
        mpcc.MPCOptions(target_tolerance=-1e-3)


@pytest.mark.parametrize("backend", ["fatrop", "rti"])
def test_an_arrived_bicycle_stays_at_rest_when_its_reference_moves_inside_the_band(backend):
    if backend == "fatrop" and "fatrop" not in available_backends():
        pytest.skip("fatrop not in this CasADi build")
    model = mpcc.Bicycle().with_region(SQUARE)
    tau = 0.01
    mpc = mpcc.TrackingMPC(model, mpcc.MPCOptions(horizon=10, backend=backend, target_tolerance=tau))
    r = np.array([0.55, 0.5])
    cl = closed_loop(mpc, np.array([0.4, 0.5, 0.0, 0.0]), r, 40)
    d = np.linalg.norm(cl.states[:, :2] - r, axis=1)
    radius = arrival_radius(model, mpc.options)
    assert d[-1] <= radius                                                    # parked in the band
    assert np.max(np.abs(cl.inputs[-5:, 0])) < 1e-6                           # at rest
    # the reference moves by less than the band: the robot does not move at all
    sol, x = cl.solutions[-1], cl.states[-1]
    shifted = r + np.array([0.0, 0.4 * tau])
    for _ in range(10):
        sol = mpc.solve(x, shifted, warm_start=sol)
        x_next = model.step(x, sol.u0)
        assert np.linalg.norm(x_next[:2] - x[:2]) < 1e-6
        x = x_next


def _arrival_updates(res):
    """Updates after which no robot was strictly closer to its reference (the arrival rule's)."""
    P, R, E, out = res.positions, res.references, res.errors, []
    for k in np.flatnonzero(res.updated):
        d = np.linalg.norm(P[k + 1] - R[k], axis=1)
        if not np.any(d < E[k] - res.metadata["gate_tol"]):
            assert np.all(d <= res.metadata["settle_radius"])
            out.append(int(k))
    return out


def test_the_gate_moves_on_once_every_robot_has_arrived_and_proposition1_holds():
    # four bicycles a few mm from the 2 x 2 grid: they park within the dead band of their first
    # references; the paper's gate then holds those references forever, the arrival rule does not
    grid = np.array([[0.25, 0.25], [0.75, 0.25], [0.25, 0.75], [0.75, 0.75]])
    off = 0.004 * np.array([[1, 0], [0, 1], [-1, 0], [0.6, -0.8]])
    x0 = np.column_stack([grid + off, [0.0, 1.0, -2.0, 3.0], np.zeros(4)])
    # (a continuity weight on the heading keeps every robot parked: with the default S = 0
    # for bicycles some robot still creeps strictly closer, a plain gate update)
    options = mpcc.MPCOptions(horizon=10, target_tolerance=0.01, steady_state_weight=0.1)
    runs = {settle: mpcc.simulate_mpcc(mpcc.Bicycle(), x0, SQUARE, iterations=10, progress=False,
                                       record_predictions=False, mpc_options=options, settle_radius=settle,
                                       reference_update="gate")
            for settle in (None, 0.0)}
    model = mpcc.Bicycle().with_region(SQUARE)
    res = runs[None]
    assert res.metadata["settle_radius"] == pytest.approx(arrival_radius(model, options))
    assert len(_arrival_updates(res)) >= 1 and res.updated.sum() >= 3
    report = mpcc.check_proposition1(res)
    assert report.holds, report.message
    assert not runs[0.0].updated.any()
    with pytest.raises(ValueError, match="settle_radius"):
        mpcc.simulate_mpcc(mpcc.Bicycle(), x0, SQUARE, iterations=2, progress=False, settle_radius=-1.0)
