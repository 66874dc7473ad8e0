"""Lines 8-10 of Algorithm 1: the only central step, the reference gate.

The references move to the centroids ``c_i(p(k))`` of the new Voronoi partition
if and only if no robot increased its distance to its reference and at least one
robot decreased it.  The gate is what makes the closed loop a map satisfying
Proposition 1.
"""

from __future__ import annotations

import numpy as np

from .._validate import check_tol

__all__ = ["GATE_TOL", "reference_gate"]

GATE_TOL = 1e-12
"""Default tolerance of :func:`reference_gate` (see its docstring)."""


def reference_gate(distances, errors, tol=GATE_TOL):
    """Decide whether the references may move to the new centroids.

    Lines 8-10 of Algorithm 1: update iff every robot is not farther from its
    reference than its recorded tracking error, ``||p_i - r_i|| <= e_i`` for
    all i, and at least one robot is strictly closer, ``||p_j - r_j|| < e_j``.

    Parameters
    ----------
    distances : (M,) array_like
        Current distances ``||p_i(k) - r_i||`` of the robots to their references.
    errors : (M,) array_like
        Tracking errors ``e_i`` recorded at the last reference update.
    tol : float, optional
        Absolute tolerance, >= 0, applied in the conservative direction on
        both conditions::

            d_i <= e_i + tol   for all i      (non-increase)
            d_j <  e_j - tol   for some j     (strict decrease)

        The non-increase test gets ``+tol`` so that a robot parked on its
        steady state, whose distance wobbles by a few ulps, does not block the
        whole fleet forever.  The strict test gets ``-tol`` so that the same
        ulp-level noise is never mistaken for progress: an update is only
        accepted when some robot made a genuine decrease of more than ``tol``,
        which keeps condition (2) of Proposition 1 strict.  The relaxation of
        condition (1) is bounded by ``tol`` per update.  The default 1e-12 is
        about 4500 ulps at unit scale: far above the rounding of a distance
        computed from O(1) coordinates, far below any motion that matters.
        For regions much larger than the unit square scale ``tol`` with the
        region's size (:func:`simulate_mpcc` does this).  ``tol=0`` gives the
        exact comparisons of the paper.

    Returns
    -------
    bool
        True iff the references are to be updated.

    Examples
    --------
    >>> reference_gate([0.1, 0.2], [0.1, 0.3])
    True
    >>> reference_gate([0.1, 0.2], [0.1, 0.2])
    False
    >>> reference_gate([0.11, 0.1], [0.1, 0.3])
    False
    """
    d = np.asarray(distances, dtype=float)
    e = np.asarray(errors, dtype=float)
    if d.ndim != 1 or d.size == 0:
        raise ValueError(f"distances must be a non-empty (M,) array, got shape {d.shape}")
    if e.shape != d.shape:
        raise ValueError(f"errors must have the shape of distances {d.shape}, got {e.shape}")
    for name, a in (("distances", d), ("errors", e)):
        bad = np.flatnonzero(~np.isfinite(a) | (a < 0))
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"{name}[{i}] (robot {i}) must be finite and >= 0, got {a[i]!r}")
    tol = check_tol(tol)
    return bool(np.all(d <= e + tol) and np.any(d < e - tol))
