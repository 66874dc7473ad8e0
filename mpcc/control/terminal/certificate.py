"""An independent Monte-Carlo certificate of a terminal set (Lemma 4 (2a)-(2c)).

:func:`verify_terminal_set` samples the terminal ellipsoid afresh and checks, with
the model evaluated at every sample, input and state feasibility of the terminal
law, invariance and Lemma 4's decrease; :func:`closed_loop_trajectories`
simulates the terminal law.
"""

from __future__ import annotations

import numpy as np

from .result import TerminalCertificate, check_ingredients

__all__ = ["closed_loop_trajectories", "verify_terminal_set"]


def _sample_ellipsoid(P, alpha, samples, seed):
    """(samples, nx) deviations: half on the surface x'Px = alpha, half uniform inside."""
    nx = P.shape[0]
    rng = np.random.default_rng(seed)
    d = rng.standard_normal((samples, nx))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    r = np.ones(samples)
    half = samples // 2
    r[half:] = rng.random(samples - half) ** (1.0 / nx)
    T = np.linalg.inv(np.linalg.cholesky(P)).T
    return np.sqrt(alpha) * (d * r[:, None]) @ T.T


def verify_terminal_set(ingredients, samples=20000, seed=0, alpha=None, tol=1e-9):
    """Monte-Carlo certificate of Lemma 4(2) for a terminal set.

    Samples the ellipsoid ``(x - x_eq)' P (x - x_eq) <= alpha`` (half on its surface, half
    uniformly inside) and checks at every sample, with f evaluated afresh:
    input feasibility of ``u_eq + K (x - x_eq)``, state feasibility of x, invariance
    (``f(x, u)`` stays in the ellipsoid) and the decrease ``V(f) - V(x) <= -(x-x_eq)'Q*(x-x_eq)``.

    Parameters
    ----------
    ingredients : TerminalIngredients
        With the model they were computed for (``ingredients.model``): ``f`` is
        evaluated afresh with it.
    samples : int
        Number of sampled states.
    seed : int
        Seed of the sampler.
    alpha : float, optional
        Level to check instead of ``ingredients.alpha`` (e.g. to show that a larger set fails).
    tol : float
        Relative tolerance: a margin below ``-tol`` is a violation.

    Returns
    -------
    TerminalCertificate
    """
    ti = check_ingredients(ingredients, need_model=True)
    if not isinstance(samples, (int, np.integer)) or samples < 2:
        raise ValueError(f"samples must be an integer >= 2, got {samples!r}")
    alpha = ingredients.alpha if alpha is None else alpha
    if not (isinstance(alpha, (int, float, np.floating)) and np.isfinite(alpha) and alpha > 0):
        raise ValueError(f"alpha must be a finite positive number, got {alpha!r}")
    F = ti.model.function
    dx = _sample_ellipsoid(ti.P, alpha, samples, seed)
    x = ti.x_eq + dx
    u = ti.terminal_law(x)
    x_next = np.asarray(F(x.T, u.T), dtype=float).T
    if not np.all(np.isfinite(x_next)):
        raise ValueError("f returned non-finite successors on the sampled terminal set")

    def margins(poly, z, z_eq):
        A, b = poly
        if len(b) == 0:
            return np.full(len(z), np.inf)
        return np.min((b - z @ A.T) / (b - A @ z_eq), axis=1)

    m_u = margins(ti.u_polytope, u, ti.u_eq)
    m_x = margins(ti.x_polytope, x, ti.x_eq)
    V = ti.level(x)
    V_next = ti.level(x_next)
    m_inv = 1.0 - V_next / alpha
    m_dec = -(V_next - V + np.einsum("ij,jk,ik->i", dx, ti.Q_star, dx)) / V
    k = int(np.argmin(m_dec))
    return TerminalCertificate(
        samples=int(samples), seed=int(seed), alpha=float(alpha),
        input_violations=int(np.sum(m_u < -tol)), state_violations=int(np.sum(m_x < -tol)),
        invariance_violations=int(np.sum(m_inv < -tol)), decrease_violations=int(np.sum(m_dec < -tol)),
        worst_input_margin=float(np.min(m_u)), worst_state_margin=float(np.min(m_x)),
        worst_invariance_margin=float(np.min(m_inv)), worst_decrease_margin=float(m_dec[k]),
        worst_decrease_point=dx[k].copy(), tol=tol)


def closed_loop_trajectories(ingredients, x0, steps):
    """Simulate ``x+ = f(x, u_eq + K (x - x_eq))`` from several initial states.

    Parameters
    ----------
    ingredients : TerminalIngredients
        With the model they were computed for (``ingredients.model``).
    x0 : (S, nx) array_like
        Initial states (absolute).
    steps : int
        Number of steps.

    Returns
    -------
    (steps + 1, S, nx) ndarray
    """
    ti = check_ingredients(ingredients, need_model=True)
    x0 = np.atleast_2d(np.asarray(x0, dtype=float))
    if x0.ndim != 2 or x0.shape[1] != ti.nx:
        raise ValueError(f"x0 must have shape (S, {ti.nx}), got {x0.shape}")
    if not isinstance(steps, (int, np.integer)) or steps < 0:
        raise ValueError(f"steps must be a non-negative integer, got {steps!r}")
    F = ti.model.function
    out = np.empty((steps + 1,) + x0.shape)
    out[0] = x0
    for k in range(steps):
        u = ti.terminal_law(out[k])
        out[k + 1] = np.asarray(F(out[k].T, u.T), dtype=float).T
    return out
