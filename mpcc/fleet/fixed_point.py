"""The reference rule ``"fixed-point"``, :func:`mpcc.simulate_mpcc`'s default for a static density.

The paper's gate (lines 8-10 of Algorithm 1) still decides, on the centroids, when the fleet
has made progress, and it records the same tracking errors; what changes is what each robot's
MPC tracks.  Instead of the centroid of its cell, ``c_i(p)``, which moves at every update and
makes a vehicle park anew for every few millimetres of Lloyd's descent, a robot tracks where
Lloyd's algorithm ends from the fleet's current positions: ``z = L^n(p)``, ``L(p) = c(p)``,
iterated until no robot moves by more than ``tol * D`` (a centroidal Voronoi configuration
to that tolerance).  ``z`` is computed at the start, at every gate update and, while the gate
stays closed, every ``patience`` iterations in which a robot is still away from its reference
or the last computation stopped at the iteration cap (its end point is not centroidal yet).
Under this rule the MPC's path cost is on (:func:`resolve_path_weight`): with a reference that
stays put, driving the short way there is what the cost rewards.

What guarantees convergence: the updates the gate grants satisfy conditions (1) and (2) of
Proposition 1 on the centroids, as :func:`mpcc.check_proposition1` checks, but the gate rarely
opens (a robot driving straight to ``z_i`` soon moves away from the centroid it is compared
with), so the argument is the tracking MPC's: with a constant reference the robots converge to
it, and ``z`` is centroidal.  The references recorded in the result are the tracked ``z``, not
the centroids (docs/motion_path.md, docs/theory.md).
"""

from __future__ import annotations

import numpy as np

from .._validate import check_count, check_int, check_tol

__all__ = ["FIXED_POINT_ITERATIONS", "FIXED_POINT_PATH_WEIGHT", "FIXED_POINT_PATIENCE", "FIXED_POINT_TOL",
           "FixedPointReferences", "resolve_path_weight"]

FIXED_POINT_ITERATIONS = 100
"""Lloyd iterations at most per computation of the fixed point."""

FIXED_POINT_TOL = 1e-5
"""Lloyd stops once no robot moves by more than this times the region's diameter in a step."""

FIXED_POINT_PATIENCE = 20
"""Iterations without a gate update after which the fixed point is computed anew."""

FIXED_POINT_PATH_WEIGHT = 0.1
"""``MPCOptions(path_weight="auto")`` under this rule: the path cost's weight over ``target_weight``."""


def resolve_path_weight(options, rule):
    """``options`` with ``path_weight="auto"`` replaced by its value under the reference rule ``rule``.

    ``target_weight * FIXED_POINT_PATH_WEIGHT`` for the rule ``"fixed-point"`` (a reference
    that stays put until reached: the path cost makes the robots drive the short way to it)
    unless the backend is ``"rti"`` (whose fixed SQP steps do not reach the optimum with
    it), else 0 (references that move every few steps, which the path cost's damping would
    make the robots crawl after).  Other values are kept.

    Parameters
    ----------
    options : MPCOptions
    rule : str or callable
        The run's resolved ``reference_update``.

    Returns
    -------
    MPCOptions
    """
    if not (isinstance(options.path_weight, str) and options.path_weight == "auto"):
        return options
    on = rule == "fixed-point" and options.backend != "rti"
    return options.replace(path_weight=float(options.target_weight) * FIXED_POINT_PATH_WEIGHT if on else 0.0)


class FixedPointReferences:
    """Lloyd's fixed point from the current positions, the references of the rule ``"fixed-point"``.

    Parameters
    ----------
    region : ConvexPolygon
    density : callable or None
        A static density (None: uniform).
    iterations : int, optional
        Lloyd iterations at most per computation (:data:`FIXED_POINT_ITERATIONS`).
    tol : float, optional
        Lloyd's stopping tolerance relative to the diameter (:data:`FIXED_POINT_TOL`).
    patience : int, optional
        Iterations without a gate update before the next computation
        (:data:`FIXED_POINT_PATIENCE`).

    Examples
    --------
    >>> import mpcc
    >>> fp = FixedPointReferences(mpcc.ConvexPolygon.box(0, 0, 1, 1), None)
    >>> z = fp.target([[0.2, 0.2], [0.3, 0.3], [0.7, 0.2], [0.8, 0.7]])
    >>> z.shape, bool(np.allclose(mpcc.centroids(z, mpcc.ConvexPolygon.box(0, 0, 1, 1)), z, atol=1e-4))
    ((4, 2), True)
    """

    def __init__(self, region, density, iterations=FIXED_POINT_ITERATIONS, tol=FIXED_POINT_TOL,
                 patience=FIXED_POINT_PATIENCE):
        self.region, self.density = region, density
        self.iterations = check_count(iterations, "iterations", "iterations", 1)
        self.tol = check_tol(tol)
        self.patience = check_int(patience, "patience", 1)
        self.reached = True
        """Whether the last :meth:`target` stopped at the tolerance (not at the iteration cap)."""

    def target(self, positions):
        """``z``: Lloyd from ``positions`` ((M, 2)) to its fixed point, (M, 2) ndarray."""
        from ..coverage.cost import lloyd

        run = lloyd(positions, self.region, self.density, iterations=self.iterations, tol=self.tol)
        self.reached = bool(run.converged)
        return np.array(run.positions[-1], dtype=float)

    def stalled(self, since, positions, references, radius):
        """Whether to compute ``z`` anew: ``patience`` iterations without an update, and a robot
        away from ``z`` or the last computation cut short by the iteration cap."""
        away = np.linalg.norm(np.asarray(positions) - np.asarray(references), axis=1) > radius
        return since > 0 and since % self.patience == 0 and (bool(np.any(away)) or not self.reached)
