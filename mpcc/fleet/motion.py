"""How a fleet's robots moved: reversals, paths, input variation, the end game.

The metrics of :meth:`mpcc.FleetResult.motion_summary` (issue 19), each a small
function of plain arrays so that it can be tested against hand-computed values:

- :func:`reversals`: sign changes of a wheeled model's speed input
  (``model.speed_input``) among the steps where it exceeds a fraction of its bound;
- :func:`direction_reversals`: for a model without a speed input (a double
  integrator, a user model driven by accelerations), the steps where the direction
  of travel turns back (consecutive displacements with a negative inner product),
  among the steps longer than a fraction of the top step;
- :func:`path_length` and :func:`input_variation` (total variation);
- :func:`iterations_to_within`: the first iterate from which a cost stays within
  a relative band of its final value;
- :func:`motion_limits`: a model's first-input bound, top speed and sampling time,
  stored with a run so that a saved result can be measured later.

The reference motion is speed-limited Lloyd descent
(:func:`mpcc.coverage.time_varying.tracking_lloyd`, the map :func:`mpcc.coverage.speed_limited_map`
at every instant), from the same start, on the same density, at the robots' top speed.
"""

from __future__ import annotations

import numpy as np

from ..control.models import input_bounds

__all__ = ["FIXED_POINT_BAND", "REVERSAL_FRACTION", "direction_reversals", "input_variation", "iterations_to_within", "motion_limits",
           "motion_summary", "path_length", "reversals"]

REVERSAL_FRACTION = 0.1
"""A step counts for :func:`reversals` when ``|u_0|`` exceeds this fraction of its bound."""

FIXED_POINT_BAND = 0.005
"""Relative band of ``lloyd_iterations_to_fixed_point`` (issue 19's end game: H within 0.5 %)."""


def _array(values, name, ndim):
    a = np.asarray(values, dtype=float)
    if a.ndim != ndim:
        raise ValueError(f"{name} must have {ndim} dimension(s), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} has non-finite entries")
    return a


def reversals(u, bound, fraction=REVERSAL_FRACTION):
    """Sign changes of ``u`` among the steps where ``|u| > fraction * bound``.

    Parameters
    ----------
    u : (K,) array_like
        One input over the run (the speed of a wheeled robot).
    bound : float
        Its bound (> 0).
    fraction : float
        Share of the bound below which a step is ignored (standing still, creeping).

    Returns
    -------
    int

    Examples
    --------
    >>> reversals([0.5, 0.05, -0.5, -0.6, 0.0, 0.7], bound=1.0)
    2
    """
    u = _array(u, "u", 1)
    bound = float(bound)
    if not (np.isfinite(bound) and bound > 0):
        raise ValueError(f"bound must be positive and finite, got {bound!r}")
    s = np.sign(u[np.abs(u) > fraction * bound])
    return int(np.count_nonzero(s[1:] != s[:-1]))


def direction_reversals(positions, max_step, fraction=REVERSAL_FRACTION):
    """Turn-backs of the direction of travel among the steps longer than ``fraction * max_step``.

    A turn-back is a pair of consecutive counted displacements ``d_j, d_{j+1}`` with
    ``d_j . d_{j+1} < 0`` (the robot now moves against where it moved before).  For a
    wheeled robot whose heading changes little per step this counts the same events
    as :func:`reversals` of its speed; it is the measure for models without a speed input.

    Parameters
    ----------
    positions : (K+1, 2) array_like
        One robot's positions over the run.
    max_step : float
        Its longest possible step (top speed times the sampling time; > 0).
    fraction : float
        Share of ``max_step`` below which a step is ignored (standing still, creeping).

    Returns
    -------
    int

    Examples
    --------
    >>> direction_reversals([[0, 0], [1, 0], [2, 0], [1.5, 0.1], [1.5, 0.105], [2.5, 0]], max_step=1.0)
    2
    """
    p = _array(positions, "positions", 2)
    max_step = float(max_step)
    if not (np.isfinite(max_step) and max_step > 0):
        raise ValueError(f"max_step must be positive and finite, got {max_step!r}")
    d = np.diff(p, axis=0)
    d = d[np.linalg.norm(d, axis=1) > fraction * max_step]
    return int(np.count_nonzero(np.einsum("ij,ij->i", d[1:], d[:-1]) < 0))


def path_length(positions):
    """Length of the polyline through ``positions``.

    Parameters
    ----------
    positions : (K+1, 2) array_like

    Returns
    -------
    float

    Examples
    --------
    >>> path_length([[0, 0], [3, 4], [3, 0]])
    9.0
    """
    p = _array(positions, "positions", 2)
    return float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)))


def input_variation(inputs):
    """Total variation ``sum_k sum_j |u_j(k+1) - u_j(k)|`` of an input sequence.

    Parameters
    ----------
    inputs : (K, nu) array_like

    Returns
    -------
    float

    Examples
    --------
    >>> input_variation([[0, 0], [1, -1], [0.5, -1]])
    2.5
    """
    u = _array(inputs, "inputs", 2)
    return float(np.abs(np.diff(u, axis=0)).sum())


def iterations_to_within(costs, fraction=0.01):
    """First iterate k from which ``costs[j] <= (1 + fraction) costs[-1]`` for every j >= k.

    Parameters
    ----------
    costs : (K+1,) array_like
    fraction : float
        Relative band above the final value (0.01: within 1 %).

    Returns
    -------
    int

    Examples
    --------
    >>> iterations_to_within([4.0, 2.0, 1.005, 1.02, 1.0])
    4
    >>> iterations_to_within([4.0, 2.0, 1.005, 1.008, 1.0])
    2
    """
    c = _array(costs, "costs", 1)
    if c.size == 0:
        raise ValueError("costs is empty")
    out = np.flatnonzero(c > (1.0 + fraction) * c[-1] + 1e-15 * abs(c[-1]))
    return 0 if out.size == 0 else int(out[-1]) + 1


def motion_limits(model):
    """The bounds a robot's motion is measured against.

    Parameters
    ----------
    model : Model

    Returns
    -------
    dict
        ``input_bound``: the bound of the first input (its box; None when it has none);
        ``max_speed``: the robot's top speed, ``model.limits()["speed"]`` where the model
        has it, else its ``v_max`` attribute, else None (a user model: the fastest speed
        it drove is used); ``dt``: its sampling time (``model.dt``, or None);
        ``speed_input``: ``model.speed_input`` (the index of the forward-speed input, or
        None: reversals are then counted on the path, :func:`direction_reversals`).
    """
    speed = None
    limits = getattr(model, "limits", None)
    if callable(limits):
        speed = limits().get("speed")
    if speed is None:
        speed = getattr(model, "v_max", None)
    dt = getattr(model, "dt", None) or getattr(model, "Ts", None)
    j = getattr(model, "speed_input", None)
    bound = float(input_bounds(model)[0 if j is None else int(j)])
    return {"input_bound": bound if np.isfinite(bound) else None, "max_speed": None if speed is None else float(speed),
            "dt": None if dt is None else float(dt), "speed_input": None if j is None else int(j)}


def _robot_limits(result):
    """Per robot (speed_input, input_bound, max_step) from the metadata, else from the run.

    A result saved before ``speed_input`` was recorded counts on its first input, as then.
    """
    md = result.metadata or {}
    stored = md.get("motion_limits") or [None] * result.n_robots
    steps = np.linalg.norm(np.diff(result.positions, axis=0), axis=2)      # (K, M)
    out = []
    for i in range(result.n_robots):
        lim = stored[i] or {}
        j = lim.get("speed_input", 0)
        bound = lim.get("input_bound")
        if j is not None and (bound is None or not np.isfinite(bound)):
            bound = float(np.max(np.abs(result.inputs[:, i, int(j)]), initial=0.0)) or 1.0
        speed, dt = lim.get("max_speed"), lim.get("dt")
        if speed is not None and dt is not None:
            max_step = float(speed) * float(dt)
        else:   # a user model without a known top speed: the fastest step it took
            max_step = float(np.max(steps[:, i], initial=0.0))
        out.append((j, None if bound is None else float(bound), max_step))
    return out


def _reversals(result, i, limits):
    """Reversals of robot ``i``: of its speed input, else of its direction of travel."""
    j, bound, max_step = limits
    if j is not None:
        return reversals(result.inputs[:, i, int(j)], bound)
    return direction_reversals(result.positions[:, i], max_step) if max_step > 0 else 0


def motion_summary(result, density=None):
    """The motion metrics of a fleet run; see :meth:`mpcc.FleetResult.motion_summary`.

    Parameters
    ----------
    result : FleetResult
    density : callable or TimeVaryingDensity, optional
        The run's Φ (None: the uniform density).

    Returns
    -------
    dict
    """
    from ..coverage.cost import centroids_and_cost, lloyd
    from ..coverage.time_varying import tracking_lloyd

    region = result.region_polygon()
    K, M = result.iterations, result.n_robots
    limits = _robot_limits(result)
    max_step = np.array([s for _, _, s in limits])
    dt = (result.metadata or {}).get("dt")
    moving = hasattr(density, "at") and callable(density.at)
    final_density = density.at(K * dt) if moving else density
    robots = []
    base = None
    if K and np.all(max_step > 0):
        base = tracking_lloyd(result.positions[0], region, density, K, dt or 1.0, max_step=max_step)
    for i in range(M):
        own = path_length(result.positions[:, i])
        ref = None if base is None else path_length(base.positions[:, i])
        robots.append({
            "reversals": _reversals(result, i, limits[i]) if K else 0,
            "path_length": own,
            "path_ratio": (own / ref) if ref else None,
            "input_variation": input_variation(result.inputs[:, i]) if K else 0.0,
        })
    pos = result.positions[-1]
    cen, final_cost = centroids_and_cost(pos, region, final_density, check=False)
    continuation = np.asarray(lloyd(pos, region, final_density, iterations=2000, tol=1e-10).costs, dtype=float)
    fixed = continuation[-1]
    costs = np.asarray(result.costs, dtype=float)
    out = {
        "robots": robots,
        "max_reversals": max(r["reversals"] for r in robots),
        "max_path_ratio": (max(r["path_ratio"] for r in robots) if base is not None else None),
        "max_distance_to_centroid": float(np.linalg.norm(pos - cen, axis=1).max()),
        "cost_ratio_to_fixed_point": float(final_cost / fixed) if fixed > 0 else None,
        "lloyd_iterations_to_fixed_point": iterations_to_within(continuation, FIXED_POINT_BAND),
        "iterations_to_1pct": iterations_to_within(costs),
        "baseline_iterations_to_1pct": None if base is None else iterations_to_within(base.costs),
        "mean_cost_ratio_to_baseline": (float(costs.mean() / base.costs.mean())
                                        if base is not None and base.costs.mean() > 0 else None),
    }
    return out
