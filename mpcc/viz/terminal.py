"""Plot of a terminal set of Algorithm 2 (Lemma 4) in state or input space."""

from __future__ import annotations

import numpy as np

from ..control.terminal.result import check_ingredients
from ._axes import new_axes

__all__ = ["plot_terminal_set"]


def plot_terminal_set(ingredients, dims=(0, 1), alpha=None, trajectories=None, ax=None, labels=None,
                      space="state", show_bounds=True, **kwargs):
    """Projection of the terminal ellipsoid onto two coordinates, optionally with trajectories.

    In ``space="state"`` the projection of ``{x : (x-x_eq)'P(x-x_eq) <= alpha}`` onto
    coordinates ``dims`` is the ellipse ``y' (E P^-1 E')^-1 y <= alpha`` around ``x_eq[dims]``;
    in ``space="input"`` the image of the set under the terminal law ``u_eq + K (x - x_eq)``
    (``E K P^-1 K' E'`` in place of ``E P^-1 E'``).

    Parameters
    ----------
    ingredients : TerminalIngredients
    dims : (2,) tuple of int
        State (or input) coordinates to plot.
    alpha : float, optional
        Level (default ``ingredients.alpha``).
    trajectories : (T, S, nx) ndarray, optional
        Closed-loop state trajectories (e.g. from :func:`closed_loop_trajectories`); in input
        space their terminal inputs are drawn.
    ax : matplotlib Axes, optional
    labels : (2,) tuple of str, optional
        Axis labels.
    space : {"state", "input"}
    show_bounds : bool
        Draw the constraint rows whose normal lies in the plotted plane (dashed).
    **kwargs
        Passed to the ellipse's ``ax.plot``.

    Returns
    -------
    matplotlib Axes
    """
    ti = check_ingredients(ingredients)
    if space not in ("state", "input"):
        raise ValueError(f"space must be 'state' or 'input', got {space!r}")
    n = ti.nx if space == "state" else ti.nu
    i, j = dims
    if not (0 <= i < n and 0 <= j < n and i != j):
        raise ValueError(f"dims must be two different {space} indices in [0, {n}), got {dims}")
    alpha = ti.alpha if alpha is None else alpha
    if not (np.isfinite(alpha) and alpha > 0):
        raise ValueError(f"alpha must be finite and positive, got {alpha!r}")
    ax = new_axes(ax, (4.5, 4.5))
    Pinv = np.linalg.inv(ti.P)
    S, center, (A, b) = ((Pinv, ti.x_eq, ti.x_polytope) if space == "state"
                         else (ti.K @ Pinv @ ti.K.T, ti.u_eq, ti.u_polytope))
    S2 = S[np.ix_([i, j], [i, j])]
    t = np.linspace(0, 2 * np.pi, 400)
    w, V = np.linalg.eigh(S2)  # eigh, not Cholesky: the image under K may be a degenerate ellipse
    pts = np.sqrt(alpha) * (V @ (np.sqrt(np.clip(w, 0, None))[:, None] * np.vstack([np.cos(t), np.sin(t)])))
    pts += center[[i, j], None]
    kwargs.setdefault("color", "k")
    kwargs.setdefault("label", f"level {alpha:.3g}")
    ax.plot(pts[0], pts[1], **kwargs)
    if trajectories is not None:
        tr = np.asarray(trajectories, dtype=float)
        if tr.ndim != 3 or tr.shape[2] != ti.nx:
            raise ValueError(f"trajectories must have shape (T, S, {ti.nx}), got {tr.shape}")
        if space == "input":
            tr = ti.terminal_law(tr)
        ax.plot(tr[:, :, i], tr[:, :, j], lw=0.7, alpha=0.6)
        ax.plot(tr[0, :, i], tr[0, :, j], ".", ms=3, color="tab:red")
    if show_bounds:
        others = np.delete(np.arange(n), [i, j])
        for a, bj in zip(A, b):
            if np.any(a[others] != 0) or not np.any(a[[i, j]]):
                continue
            ai, aj = a[i], a[j]
            p0 = np.array([ai, aj]) * bj / (ai ** 2 + aj ** 2)  # closest point of the line to 0
            ax.axline(p0, p0 + np.array([-aj, ai]), ls="--", lw=0.8, color="tab:gray")
    ax.set_xlabel(labels[0] if labels else f"{'x' if space == 'state' else 'u'}[{i}]")
    ax.set_ylabel(labels[1] if labels else f"{'x' if space == 'state' else 'u'}[{j}]")
    ax.set_aspect("equal", adjustable="datalim")
    return ax

