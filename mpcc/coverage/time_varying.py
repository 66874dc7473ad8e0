"""Time-varying densities Φ(q, t) (after Eberhard, Köhler, Hüsser, Zeilinger & Carron, 2025).

The paper's Φ is fixed. A :class:`TimeVaryingDensity` wraps a function
``Φ(points (K, 2), t) -> (K,)`` (t in seconds); ``density.at(t)`` is the static
density ``q -> Φ(q, t)``, a plain callable that :func:`mpcc.centroids`,
:func:`mpcc.coverage_cost`, :func:`mpcc.lloyd` and the plots accept like any
other density. :class:`MovingGaussianMixture` is a Gaussian mixture whose means
follow a path (a callable of t, or closed waypoints traversed once per period);
its ``.at(t)`` is a :class:`mpcc.GaussianMixture`, so its closed-form box
moments and accuracy statements carry over.

:func:`mpcc.simulate_mpcc` accepts a time-varying density and evaluates
iteration k with ``Φ(·, t_k)``, ``t_k = k dt``. The baselines it is compared
with are here too: :func:`tracking_lloyd` (single integrators moving toward the
current centroids, at most ``max_step`` per step) and
:func:`coverage_cost_over_time` (the cost of given, e.g. fixed, positions).
:func:`predicted_centroids` rolls that fleet out over the coming steps: the
references of ``simulate_mpcc(..., reference_update="predicted")``.
"""

from __future__ import annotations

import numbers

import numpy as np

from .density import GaussianMixture, evaluate_density

__all__ = ["TimeVaryingDensity", "MovingGaussianMixture", "tracking_lloyd", "predicted_centroids",
           "coverage_cost_over_time"]


def _check_time(t):
    if isinstance(t, bool) or not isinstance(t, numbers.Real):
        raise TypeError(f"t must be a real number of seconds, got {type(t).__name__}")
    t = float(t)
    if not np.isfinite(t):
        raise ValueError(f"t must be finite, got {t}")
    return t


class _FrozenDensity:
    """``q -> Φ(q, t)`` for one t: the static density of a :class:`TimeVaryingDensity`."""

    def __init__(self, parent, t):
        self.parent, self.t = parent, t

    def __call__(self, points):
        return self.parent(points, self.t)

    def __repr__(self):
        return f"{self.parent!r}.at({self.t!r})"


class TimeVaryingDensity:
    """A density that changes with time, Φ(q, t).

    Parameters
    ----------
    function : callable
        ``function(points, t)`` with points a (K, 2) ndarray and t a float
        (seconds), returning (K,) non-negative finite values.
    name : str, optional
        Shown by ``repr`` (and recorded in a run's metadata).

    Raises
    ------
    TypeError
        If ``function`` is not callable.

    Examples
    --------
    >>> import numpy as np
    >>> phi = TimeVaryingDensity(lambda q, t: 1.0 + q[:, 0] * t)
    >>> phi([[0.5, 0.5]], 2.0).tolist(), phi.at(2.0)(np.array([[0.5, 0.5]])).tolist()
    ([2.0], [2.0])
    """

    def __init__(self, function, name=None):
        if not callable(function):
            raise TypeError(f"function must be callable as function(points, t), got "
                            f"{type(function).__name__}")
        self.function = function
        self.name = name if name is not None else getattr(function, "__name__", "function")

    def __call__(self, points, t):
        """Evaluate Φ(points, t).

        Parameters
        ----------
        points : (K, 2) array_like
        t : float
            Seconds.

        Returns
        -------
        (K,) ndarray

        Raises
        ------
        ValueError
            If the points are not (K, 2) or a value is negative, not finite or
            of the wrong shape (the message names the point and t).
        """
        t = _check_time(t)
        q = np.asarray(points, dtype=float)
        if q.ndim != 2 or q.shape[1] != 2:
            raise ValueError(f"points must have shape (K, 2), got {q.shape}")
        try:
            return evaluate_density(lambda pts: self._evaluate(pts, t), q)
        except ValueError as exc:
            raise ValueError(f"{self!r} at t = {t:g}: {exc}") from None

    def _evaluate(self, points, t):
        return self.function(points, t)

    def at(self, t):
        """The static density ``q -> Φ(q, t)``.

        Parameters
        ----------
        t : float
            Seconds.

        Returns
        -------
        callable
            Maps (K, 2) points to (K,) values.
        """
        return _FrozenDensity(self, _check_time(t))

    def __repr__(self):
        return f"TimeVaryingDensity({self.name})"


class MovingGaussianMixture(TimeVaryingDensity):
    """A Gaussian mixture whose means move: Φ(q, t) = Σ_k w_k N(q; μ_k(t), Σ_k).

    Parameters
    ----------
    path : callable or (W, k, 2) array_like
        The means over time. A callable ``path(t)`` returns the (k, 2) means
        at t (a (2,) point when k = 1). An array holds W >= 2 waypoints of the
        k means ((W, 2) when k = 1); the means move at constant speed along
        the closed polyline through them, spending ``period / W`` on each
        segment and returning to the first waypoint at ``t = period``
        (periodic in t, also for t < 0).
    covariances : (k, 2, 2) array_like
        Fixed symmetric positive definite covariances ((2, 2) when k = 1).
    weights : (k,) array_like, optional
        As for :class:`mpcc.GaussianMixture`.
    period : float, optional
        Required (> 0) with waypoints, not allowed with a callable.

    Raises
    ------
    TypeError
        If ``path`` is neither callable nor an array.
    ValueError
        Bad shapes, non-finite waypoints, a bad period, or covariances and
        weights that :class:`mpcc.GaussianMixture` rejects.

    Examples
    --------
    >>> phi = MovingGaussianMixture([[0.2, 0.5], [0.8, 0.5]], [[0.01, 0], [0, 0.01]], period=4.0)
    >>> phi.means(1.0).tolist(), phi.means(5.0).tolist()
    ([[0.5, 0.5]], [[0.5, 0.5]])
    """

    def __init__(self, path, covariances, weights=None, period=None):
        self.covariances = covariances
        self.weights = weights
        if callable(path):
            if period is not None:
                raise ValueError("period is only used with waypoints, not with a callable path")
            self._path, self.waypoints, self.period = path, None, None
            k = None
        else:
            try:
                if not isinstance(path, (list, tuple, np.ndarray)):
                    raise TypeError
                wp = np.array(path, dtype=float)
            except (TypeError, ValueError):
                raise TypeError(f"path must be a callable of t or an array of waypoints, got "
                                f"{type(path).__name__}") from None
            if wp.ndim == 2 and wp.shape[1] == 2:
                wp = wp[:, None, :]
            if wp.ndim != 3 or wp.shape[2] != 2 or wp.shape[0] < 2 or wp.shape[1] < 1:
                raise ValueError(f"waypoints must have shape (W, k, 2) (or (W, 2)) with W >= 2, "
                                 f"got {np.shape(path)}")
            bad = ~np.isfinite(wp).all(axis=(1, 2))
            if bad.any():
                raise ValueError(f"waypoint {int(np.flatnonzero(bad)[0])} is not finite")
            if period is None:
                raise ValueError("waypoints need a period (seconds per lap)")
            if isinstance(period, bool) or not isinstance(period, numbers.Real):
                raise TypeError(f"period must be a real number, got {type(period).__name__}")
            period = float(period)
            if not (np.isfinite(period) and period > 0):
                raise ValueError(f"period must be positive and finite, got {period}")
            self._path, self.waypoints, self.period = None, wp, period
            k = wp.shape[1]
        # validate the fixed parts once, with means that are surely finite
        mu = np.zeros((k, 2)) if k is not None else self.means(0.0)
        self._template = GaussianMixture(mu, covariances, weights)
        super().__init__(self._evaluate, name="MovingGaussianMixture")

    def means(self, t):
        """(k, 2) ndarray: the means at time t.

        Parameters
        ----------
        t : float
            Seconds.
        """
        t = _check_time(t)
        if self._path is not None:
            mu = np.array(self._path(t), dtype=float)
            if mu.shape == (2,):
                mu = mu[None]
            if mu.ndim != 2 or mu.shape[1] != 2:
                raise ValueError(f"path({t:g}) must return (k, 2) means, got shape {mu.shape}")
            if not np.all(np.isfinite(mu)):
                raise ValueError(f"path({t:g}) returned non-finite means {mu.tolist()}")
            if hasattr(self, "_template") and len(mu) != len(self._template.means):
                raise ValueError(f"path({t:g}) returned {len(mu)} means, path(0) returned "
                                 f"{len(self._template.means)}")
            return mu
        wp, W = self.waypoints, len(self.waypoints)
        s = (t / self.period % 1.0) * W
        j = min(int(np.floor(s)), W - 1)
        frac = s - j
        return (1 - frac) * wp[j] + frac * wp[(j + 1) % W]

    def at(self, t):
        """The mixture at time t.

        Parameters
        ----------
        t : float
            Seconds.

        Returns
        -------
        GaussianMixture
        """
        g = self._template
        out = object.__new__(GaussianMixture)
        out.means = self.means(t)
        out.covariances, out.weights = g.covariances, g.weights
        out._prec, out._norm = g._prec, g._norm
        return out

    def _evaluate(self, points, t):
        return self.at(t)(points)

    def __repr__(self):
        how = "callable path" if self._path is not None else \
            f"{len(self.waypoints)} waypoints, period {self.period:g}"
        return f"MovingGaussianMixture(k={len(self._template.means)}, {how})"


def _check_step(dt, name="dt"):
    if isinstance(dt, bool) or not isinstance(dt, numbers.Real):
        raise TypeError(f"{name} must be a real number, got {type(dt).__name__}")
    dt = float(dt)
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"{name} must be positive and finite, got {dt!r}")
    return dt


def _static(density, t):
    return density.at(t) if isinstance(density, TimeVaryingDensity) else density


def _max_steps(max_step, M):
    """None (plain Lloyd), a float, or an (M,) array of per-robot steps (inf: unbounded)."""
    if max_step is None:
        return None
    if np.ndim(max_step) == 0:
        if isinstance(max_step, (int, float, np.integer, np.floating)) and not isinstance(max_step, bool) \
                and float(max_step) == np.inf:
            return None
        return _check_step(max_step, "max_step")
    d = np.asarray(max_step, dtype=float).reshape(-1)
    if d.size != M or not np.all(~np.isnan(d) & (d > 0)):
        raise ValueError(f"max_step must be one positive step per robot (inf: unbounded), got {d}")
    return d


def _rollout(p, region, density, steps, dt, d, t0):
    """Yield ``(p(l), c(p(l), t0 + l dt), H)`` for l = 0..steps of speed-limited Lloyd."""
    from .cost import centroids_and_cost

    for k in range(steps + 1):
        c, h = centroids_and_cost(p, region, _static(density, t0 + k * dt), check=False)
        yield p, c, h
        if k == steps:
            return
        step = c - p
        if d is not None:
            n = np.linalg.norm(step, axis=1)
            step = step * np.minimum(1.0, d / np.where(n > 0, n, 1.0))[:, None]
        p = p + step


def tracking_lloyd(positions, region, density, iterations, dt, max_step=None, t0=0.0):
    """Lloyd's map on a moving density: ``p(k+1) = p(k) + sat(c(p(k), t_k) - p(k))``.

    Single integrators, each moving straight toward its current centroid
    ``c_i(p(k), t_k)`` (computed with ``Φ(·, t_k)``, ``t_k = t0 + k dt``) by at most
    ``max_step`` per step (``v_max dt`` for a speed limit v_max; None: the
    whole way, plain Lloyd). The speed-limited fleet of
    :func:`mpcc.coverage.speed_limited_map`, applied with the density of each instant.

    Parameters
    ----------
    positions : (M, 2) array_like
        p(0), in the region.
    region : ConvexPolygon
    density : TimeVaryingDensity or static density or None
    iterations : int
        K >= 0.
    dt : float
        Seconds per step (> 0).
    max_step : float or (M,) array_like, optional
        Largest move per step (> 0), one per robot for robots of different
        speeds; ``inf`` (for all or for one robot) is no limit.
    t0 : float, optional
        Time of p(0), seconds (default 0).

    Returns
    -------
    LloydResult
        ``positions (K+1, M, 2)`` and ``costs (K+1,)``, ``costs[k]`` the cost
        of p(k) against ``Φ(·, t_k)``.
    """
    from .._validate import check_int as _check_int
    from .cost import LloydResult
    from .geometry import check_positions

    K = _check_int(iterations, "iterations", 0)
    dt, t0 = _check_step(dt), _check_time(t0)
    p = check_positions(positions, region)
    d = _max_steps(max_step, len(p))
    path, costs = [], []
    for q, _, h in _rollout(p, region, density, K, dt, d, t0):
        path.append(q)
        costs.append(h)
    return LloydResult(positions=np.array(path), costs=np.array(costs), converged=False, iterations=K)


def predicted_centroids(positions, region, density, t, dt, steps, max_step=None):
    """The centroids a speed-limited Lloyd fleet would chase over the next ``steps`` steps.

    From p(0) = ``positions`` at time ``t`` the fleet is rolled out with
    :func:`tracking_lloyd` on ``Φ(·, t + l dt)``; row l is the centroid of each
    robot's cell of the predicted configuration p(l) under ``Φ(·, t + l dt)``, so
    row 0 is the current centroids and row ``steps`` is the reference of
    ``simulate_mpcc(..., reference_update="predicted")`` (docs/motion.md, moving
    densities). For a static density the rows are the centroids of the first
    ``steps`` (speed-limited) Lloyd iterates.

    Parameters
    ----------
    positions : (M, 2) array_like
        Current positions, in the region.
    region : ConvexPolygon
    density : TimeVaryingDensity or static density or None
    t : float
        Time of ``positions``, seconds.
    dt : float
        Seconds per step (> 0).
    steps : int
        L >= 0.
    max_step : float or (M,) array_like, optional
        As for :func:`tracking_lloyd` (None or inf: plain Lloyd steps).

    Returns
    -------
    (L+1, M, 2) ndarray

    Examples
    --------
    >>> import mpcc
    >>> sq = mpcc.ConvexPolygon.box(0, 0, 1, 1)
    >>> phi = MovingGaussianMixture(lambda t: [0.4 + 0.1 * t, 0.5], [[0.0025, 0], [0, 0.0025]])
    >>> predicted_centroids([[0.5, 0.5]], sq, phi, 0.0, 1.0, 2).round(3).tolist()
    [[[0.4, 0.5]], [[0.5, 0.5]], [[0.6, 0.5]]]
    """
    from .._validate import check_int as _check_int
    from .geometry import check_positions

    L = _check_int(steps, "steps", 0)
    dt, t = _check_step(dt), _check_time(t)
    p = check_positions(positions, region)
    d = _max_steps(max_step, len(p))
    return np.array([c for _, c, _ in _rollout(p, region, density, L, dt, d, t)])


def coverage_cost_over_time(positions, region, density, dt, iterations=None):
    """``H(p(k), V(p(k)))`` against ``Φ(·, t_k)`` for k = 0..K.

    Parameters
    ----------
    positions : (M, 2) or (K+1, M, 2) array_like
        Fixed positions (a fleet that does not move; then ``iterations`` gives
        K) or one configuration per instant.
    region : ConvexPolygon
    density : TimeVaryingDensity or static density or None
    dt : float
        Seconds per step (> 0).
    iterations : int, optional
        K, required with fixed positions.

    Returns
    -------
    (K+1,) ndarray
    """
    from .._validate import check_int as _check_int
    from .cost import centroids_and_cost

    dt = _check_step(dt)
    P = np.asarray(positions, dtype=float)
    if P.ndim == 2:
        if iterations is None:
            raise ValueError("fixed (M, 2) positions need iterations (K)")
        P = np.broadcast_to(P, (_check_int(iterations, "iterations", 0) + 1,) + P.shape)
    elif P.ndim != 3 or P.shape[2] != 2:
        raise ValueError(f"positions must be (M, 2) or (K+1, M, 2), got shape {P.shape}")
    elif iterations is not None and iterations + 1 != len(P):
        raise ValueError(f"iterations={iterations} but positions hold {len(P)} instants")
    return np.array([centroids_and_cost(P[k], region, _static(density, k * dt))[1] for k in range(len(P))])
