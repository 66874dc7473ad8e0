"""The reference rule ``"predicted"`` of :func:`mpcc.simulate_mpcc` (moving densities, issue 19).

At iterate k every robot's reference is the centroid it would chase ``L`` steps
ahead: the fleet is rolled out from its current positions by speed-limited
Lloyd on ``Φ(·, t_k + l dt)``, l = 0..L (each robot's step bounded by its own
top speed times dt, :func:`mpcc.fleet.motion.motion_limits`), and robot i gets
the centroid of its cell of the predicted configuration under ``Φ(·, t_k + L dt)``
(:func:`mpcc.coverage.time_varying.predicted_centroids`, last row).  The MPC's
closed loop lags a reference that moves; aiming at where the centroids will be
makes up for that lag.  ``L = 0`` is the rule ``"centroids"``.

The references enter the MPC only through its target cost, so the constraints,
recursive feasibility and the separation of the safety layer do not depend on
them; Proposition 1 (a fixed Φ, the gate) gives no guarantee for this rule.
docs/motion.md (moving densities) has the measurements behind the default ``L``.
"""

from __future__ import annotations

import numpy as np

from .._validate import check_int

__all__ = ["PREDICTION_STEPS", "PredictedReferences"]

PREDICTION_STEPS = 5
"""Default look-ahead ``L`` (steps) of the rule ``"predicted"``: the best of L = 0..10 on the
moving hotspot for horizons 10 and 20 (docs/motion.md)."""


class PredictedReferences:
    """References ``c_i(p(L), t + L dt)`` of a speed-limited Lloyd fleet rolled out from p.

    Parameters
    ----------
    region : ConvexPolygon
    density : TimeVaryingDensity, static density or None
    dt : float
        Seconds per iteration (> 0).
    models : sequence of M Model
        The robots' models: each one's top speed times ``dt`` bounds its
        predicted steps (a model without a known top speed: unbounded steps).
    steps : int, optional
        The look-ahead L >= 0 (default :data:`PREDICTION_STEPS`).

    Raises
    ------
    ValueError
        ``steps`` negative, ``dt`` not positive.
    TypeError
        ``steps`` not an integer.

    Examples
    --------
    >>> import mpcc
    >>> sq = mpcc.ConvexPolygon.box(0, 0, 1, 1)
    >>> phi = mpcc.MovingGaussianMixture(lambda t: [0.4 + 0.1 * t, 0.5], [[0.0025, 0], [0, 0.0025]])
    >>> rule = PredictedReferences(sq, phi, 1.0, [mpcc.Bicycle(v_max=10.0)], steps=2)
    >>> rule(0, [[0.5, 0.5]]).round(3).tolist()
    [[0.6, 0.5]]
    """

    def __init__(self, region, density, dt, models, steps=None):
        from .motion import motion_limits

        self.steps = PREDICTION_STEPS if steps is None else check_int(steps, "lookahead", 0)
        dt = float(dt)
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be positive and finite, got {dt!r}")
        self.region, self.density, self.dt = region, density, dt
        speeds = [motion_limits(m)["max_speed"] for m in models]
        self.max_step = np.array([np.inf if s is None else s * dt for s in speeds])

    def trajectory(self, k, positions):
        """(L+1, M, 2): the centroids chased at ``t_k + l dt``, l = 0..L (row L: the references).

        Parameters
        ----------
        k : int
            Iterate (``t_k = k dt``).
        positions : (M, 2) array_like
        """
        from ..coverage.time_varying import predicted_centroids

        return predicted_centroids(positions, self.region, self.density, k * self.dt, self.dt, self.steps,
                                   max_step=self.max_step)

    def __call__(self, k, positions):
        """(M, 2) references at iterate k.

        Parameters
        ----------
        k : int
        positions : (M, 2) array_like
            The robots' positions p(k).
        """
        return self.trajectory(k, positions)[-1]

    def __repr__(self):
        return f"PredictedReferences(steps={self.steps}, dt={self.dt:g})"
