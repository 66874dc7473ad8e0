"""Which inputs of a robot steer: the turning inputs behind the default input weight R of (5).

A *turning input* changes the robot's position only while it moves: at every state of rest
(a steady state ``x = f(x, u)``) its first-order effect on the position vanishes,

    C [B_j, A B_j, ..., A^{nx-1} B_j] = 0,      A = df/dx, B = df/du at (x_bar, u_bar),

although it does reach the position through the nonlinear dynamics (the sparsity of f links
it to a position state).  The Bicycle's steering rate, the Unicycle's yaw rate and the
yaw rate of a differential drive with inputs (a, omega) are turning inputs; the inputs of a
(drag) double integrator, and a speed or acceleration along the heading, are not.

A turn of O(1) radians is needed whatever the distance to go, so a quadratic input weight
balanced for the drive makes turning the dearest part of every short manoeuvre
(docs/motion_path.md); :func:`mpcc.control.ocp.default_input_weight` therefore weighs turning
inputs less.  :func:`turning_inputs` decides from the model alone (its dynamics, position
selector and steady states), so a user model from :meth:`mpcc.Model.from_continuous` needs
no declaration; ``Model(..., turning_inputs=...)`` overrides it.  The other inputs of a model
that turns are its *drive inputs* (:func:`drive_inputs`: a speed, a speed command or an
acceleration along the heading), which the default input-rate cost of
:class:`mpcc.MPCOptions` weighs.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = ["REST_SAMPLES", "drive_inputs", "rest_states", "turning_inputs"]

REST_SAMPLES = 5
"""Steady states at which :func:`turning_inputs` linearises the model."""


def _box(A, b, n, scale=1.0):
    """Finite parts of the bounding box of the rows ``A z <= b`` that are plain bounds, else +-scale."""
    lo, hi = np.full(n, -scale), np.full(n, scale)
    for a, c in zip(np.asarray(A, float), np.asarray(b, float)):
        nz = np.flatnonzero(a)
        if nz.size == 1 and np.isfinite(c):
            j = int(nz[0])
            if a[j] > 0:
                hi[j] = min(hi[j], c / a[j])
            else:
                lo[j] = max(lo[j], c / a[j])
    return lo, np.maximum(hi, lo)


def rest_states(model, samples=REST_SAMPLES, seed=0, tol=1e-9):
    """Steady states ``(x_bar, u_bar)`` of ``model`` at random positions, for linearising at rest.

    With an explicit parametrisation (``model.steady_state``) ``r`` and ``s`` are drawn in
    ``[-1, 1]`` and the finite parts of ``s``'s box.  Without one, ``x = f(x, u)`` is solved
    by minimum-norm Newton steps on ``(x, u)`` with the position held, from a random start in
    the finite parts of the state and input boxes (the first start at zero); a start that does
    not converge to ``tol`` is dropped.

    Parameters
    ----------
    model : Model
    samples : int
        Number of starts (>= 1).
    seed : int
    tol : float
        Residual ``max |f(x, u) - x|`` a steady state must meet.

    Returns
    -------
    list of ((nx,) ndarray, (nu,) ndarray)
        The steady states found (possibly none).
    """
    nx, nu = model.nx, model.nu
    rng = np.random.default_rng(seed)
    out = []
    if model.steady_function is not None:
        lo = np.where(np.isfinite(model.steady_lower), model.steady_lower, -1.0)
        hi = np.where(np.isfinite(model.steady_upper), model.steady_upper, 1.0)
        for _ in range(int(samples)):
            xb, ub = model.steady_state(rng.uniform(-1.0, 1.0, model.n_pos), rng.uniform(lo, hi))
            out.append((xb, ub))
        return out
    pos = np.flatnonzero(np.abs(np.asarray(model.C)).sum(axis=0))
    free = np.setdiff1d(np.arange(nx), pos)
    xs, us = ca.SX.sym("x", nx), ca.SX.sym("u", nu)
    g = model.function(xs, us) - xs
    z = ca.vertcat(xs[free.tolist()], us)
    G = ca.Function("rest_residual", [xs, us], [g, ca.jacobian(g, z)])
    xlo, xhi = _box(model.A_x, model.b_x, nx)
    ulo, uhi = _box(model.A_u, model.b_u, nu)
    for k in range(int(samples)):
        x = np.zeros(nx) if k == 0 else rng.uniform(xlo, xhi)
        u = np.zeros(nu) if k == 0 else rng.uniform(ulo, uhi)
        x[pos] = 0.0 if k == 0 else rng.uniform(-1.0, 1.0, pos.size)
        for _ in range(50):
            r, J = (np.asarray(v, float) for v in G(x, u))
            r = r.ravel()
            if not np.all(np.isfinite(r)) or np.abs(r).max() <= tol:
                break
            step = np.linalg.lstsq(J, -r, rcond=None)[0]
            x[free] += step[:free.size]
            u += step[free.size:]
        r = np.asarray(G(x, u)[0], float).ravel()
        if np.all(np.isfinite(r)) and np.abs(r).max() <= tol:
            out.append((x.copy(), u.copy()))
    return out


def _reaches(dep, start, n):
    """States reachable from ``start`` (a bool (n,) vector) along ``dep[i, s]`` (x_i+ depends on x_s)."""
    seen = start.copy()
    for _ in range(n):
        new = seen | (dep[:, seen].any(axis=1))
        if np.array_equal(new, seen):
            break
        seen = new
    return seen


def turning_inputs(model, samples=REST_SAMPLES, rtol=1e-9):
    """Indices of the inputs of ``model`` that steer: no first-order effect on the position at rest.

    Input j is a turning input when (i) it reaches a position state through the sparsity of
    the dynamics (u_j -> some state -> ... -> p; an input that never moves the robot is not
    one) and (ii) at every steady state of :func:`rest_states`,
    ``|C [B_j, A B_j, ..., A^{nx-1} B_j]| <= rtol (1 + max_i |[B_i, ..., A^{nx-1} B_i]|)``.
    A model without position, or without a steady state found, has none.

    Parameters
    ----------
    model : Model
    samples : int
        Steady states to linearise at (>= 1).
    rtol : float
        Relative tolerance of "no first-order effect".

    Returns
    -------
    tuple of int
        Sorted input indices.

    Examples
    --------
    >>> from mpcc import Bicycle, DragDoubleIntegrator, Unicycle
    >>> turning_inputs(Bicycle()), turning_inputs(Unicycle()), turning_inputs(DragDoubleIntegrator())
    ((1,), (1,), ())
    """
    nx, nu = model.nx, model.nu
    if model.n_pos == 0:
        return ()
    C = np.asarray(model.C, float)
    xs, us = ca.SX.sym("x", nx), ca.SX.sym("u", nu)
    fx = model.function(xs, us)
    Ax, Bu = ca.jacobian(fx, xs), ca.jacobian(fx, us)
    dep_x = np.array(ca.DM(Ax.sparsity(), 1)) != 0       # (nx, nx): x_i+ depends on x_s
    dep_u = np.array(ca.DM(Bu.sparsity(), 1)) != 0       # (nx, nu)
    pos = np.abs(C).sum(axis=0) > 0
    relevant = [bool(_reaches(dep_x, dep_u[:, j], nx)[pos].any()) for j in range(nu)]
    if not any(relevant):
        return ()
    lin = ca.Function("linearisation", [xs, us], [Ax, Bu])
    still = np.array(relevant)
    rests = rest_states(model, samples)
    if not rests:
        return ()
    for xb, ub in rests:
        A, B = (np.asarray(v, float) for v in lin(xb, ub))
        reach = [B]
        for _ in range(nx - 1):
            reach.append(A @ reach[-1])
        reach = np.stack(reach)                              # (nx, nx, nu): A^k B
        scale = 1.0 + np.abs(reach).max()
        moved = np.abs(np.einsum("pi,kij->kpj", C, reach)).max(axis=(0, 1)) > rtol * scale
        still &= ~moved
    return tuple(int(j) for j in np.flatnonzero(still))


def drive_inputs(model):
    """Indices of the inputs that drive a model that turns: ``speed_input``, else all but the turning ones.

    A model with turning inputs (a wheeled robot) drives by its other inputs: a declared
    ``model.speed_input`` (the Bicycle's and the Unicycle's v), else every input that is not
    a turning input (a user differential drive's acceleration, a speed command).  A model
    without turning inputs (a double integrator) has none: it moves in every direction.

    Parameters
    ----------
    model : Model

    Returns
    -------
    tuple of int

    Examples
    --------
    >>> from mpcc import Bicycle, DragDoubleIntegrator
    >>> drive_inputs(Bicycle()), drive_inputs(DragDoubleIntegrator())
    ((0,), ())
    """
    turning = tuple(getattr(model, "turning_inputs", ()))
    if not turning:
        return ()
    j = getattr(model, "speed_input", None)
    if j is not None:
        return (int(j),)
    return tuple(i for i in range(model.nu) if i not in turning)
