"""Proposition 1 (Cortés et al., 2004) checked numerically along the iterates of a map T.

A continuous map ``T : Q^M -> Q^M`` makes ``p, T(p), T²(p), ...`` converge to a
centroidal Voronoi configuration if

(1) ``||T_i(p) - c_i(p)|| <= ||p_i - c_i(p)||`` for every robot i, and
(2) if p is not centroidal, ``||T_j(p) - c_j(p)|| < ||p_j - c_j(p)||`` for some j.

:func:`check_proposition1` iterates a map and checks both conditions at every
iterate. The example maps below are the generalised Lloyd steps discussed in the
paper's Section 2 and used by Algorithm 1 (which moves robots toward their
centroids under dynamics).

Tolerances (``D`` the region diameter): p is *centroidal* when every
``||p_i - c_i|| <= tol D`` (``tol = 1e-9`` by default). The inequalities allow
rounding error only, ``ε = 1e-12 D``: condition (1) fails when
``||T_i - c_i|| > ||p_i - c_i|| + ε``, and condition (2) (checked only at
non-centroidal iterates) fails when no robot has ``||T_j - c_j|| < ||p_j - c_j|| - ε``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._validate import as_points, check_count, check_int, check_positive, check_tol
from .cost import centroids_and_cost
from .geometry import check_positions, check_region

__all__ = ["Proposition1Report", "check_proposition1", "lloyd_map", "damped_lloyd_map",
           "speed_limited_map", "one_at_a_time_map"]


# Slack for the inequalities (1) and (2): rounding error only, relative to D.
_ROUNDING = 1e-12


@dataclass
class Proposition1Report:
    """What :func:`check_proposition1` found along the iterates of T."""

    holds: bool
    """Conditions (1) and (2) held at every checked iterate and T stayed in Q."""
    violations: list
    """``(iteration, robot, condition)`` tuples; condition 1 or 2. Condition 2 is
    about the whole fleet, so its ``robot`` is -1."""
    dist_T: np.ndarray
    """(K, M) ``||T_i(p(k)) - c_i(p(k))||``."""
    dist_p: np.ndarray
    """(K, M) ``||p_i(k) - c_i(p(k))||``."""
    positions: np.ndarray
    """(K+1, M, 2) the iterates p(0), ..., p(K)."""
    costs: np.ndarray
    """(K+1,) H(p(k), V(p(k)))."""
    converged: bool
    """The last iterate is centroidal (every ``||p_i - c_i|| <= tol D``)."""
    maps_into_region: bool = True
    """False if T moved a robot out of Q (the iteration stops there)."""
    message: str = ""
    """Why the iteration stopped early, if it did."""
    tol: float = field(default=1e-9)
    """The relative tolerance used."""

    @property
    def iterations(self):
        """int: K, the number of checked iterates."""
        return len(self.dist_T)


def check_proposition1(T, positions=None, region=None, density=None, iterations=50, tol=1e-9,
                       gate_slack=None):
    """Iterate a map and check conditions (1) and (2) of Proposition 1 at each iterate.

    Called with a :class:`mpcc.FleetResult` instead of a map,
    ``check_proposition1(result)``, it checks the closed loop of Algorithm 1 itself:
    the map T is "the positions at the next reference update", and the checked
    iterates are the run's reference-update instants ``t_0 = 0`` and ``t_m = k + 1``
    for every ``k`` with ``result.updated[k]``.  Between consecutive instants,
    with ``p = positions[t_m]``, ``c = c(p)`` (the references set there) and
    ``T(p) = positions[t_{m+1}]``, condition (1) reads
    ``||T_i(p) - c_i|| <= ||p_i - c_i|| + s`` and condition (2)
    ``||T_j(p) - c_j|| < ||p_j - c_j|| - s`` for some j unless p is centroidal to
    ``tol``.  The slack ``s`` is ``gate_slack`` (default: the gate tolerance the run
    used, ``result.metadata["gate_tol"]``, at least 1e-12 D); a robot within the
    run's ``settle_radius`` of its reference (``result.metadata``, 0 for the paper's
    gate) satisfies (1) by definition, and (2) holds when every robot ends within
    it (the arrival update of that gate), which is the documented relaxation of
    that gate.  The last instant has no successor and is not checked.  The centroids
    are the run's own (``result.centroids``), recomputed and compared when
    ``density`` is given (or the run was uniform).  The references at the instants
    must be those centroids, except for a run of ``reference_update="fixed-point"``
    (the default for a static density), whose robots track Lloyd's fixed point while
    its gate checks the centroids: its gate rarely opens, so few or no updates are
    checked, and the report's ``message`` says how centroidal the tracked references
    are (what that rule's convergence rests on; docs/theory.md).

    Parameters
    ----------
    T : callable or FleetResult
        ``T(p) -> (M, 2)`` for positions ``p`` of shape (M, 2), or a finished run.
    positions : (M, 2) array_like
        The start p(0) in ``region`` (not with a FleetResult).
    region : ConvexPolygon
        The region (not with a FleetResult).
    density : None or callable, optional
        Φ for the centroids (None is Φ = 1).
    iterations : int
        The largest number of applications of T, >= 1. The iteration stops
        early at a centroidal iterate (checked, then stop) or when T leaves Q.
        Not used with a FleetResult.
    tol : float
        Relative tolerance (see the module docstring), >= 0.
    gate_slack : float, optional
        With a FleetResult only: the slack ``s`` of both conditions (default: the
        run's gate tolerance, at least 1e-12 D).

    Returns
    -------
    Proposition1Report

    Examples
    --------
    >>> from mpcc import ConvexPolygon
    >>> Q = ConvexPolygon.box(0, 0, 1, 1)
    >>> p0 = [[0.05, 0.15], [0.1, 0.15], [0.25, 0.35], [0.3, 0.1]]
    >>> check_proposition1(lloyd_map(Q), p0, Q, iterations=80).holds
    True
    """
    if _is_fleet_result(T):
        if positions is not None or region is not None:
            raise TypeError("check_proposition1(result) takes the FleetResult alone "
                            "(positions and region come from the run)")
        return _check_fleet_result(T, density, tol, gate_slack)
    if not callable(T):
        raise ValueError(f"T must be a callable map from (M, 2) positions to (M, 2), got {type(T).__name__}")
    if positions is None or region is None:
        raise TypeError("check_proposition1(T, positions, region, ...) needs positions and region")
    iterations = check_count(iterations, "iterations", "iterations", 1)
    tol = check_tol(tol)
    p = check_positions(positions, region)
    m = len(p)
    slack = tol * region.diameter
    eps = _ROUNDING * region.diameter
    A, b = region.halfspaces()
    path, costs, d_T, d_p, violations = [p], [], [], [], []
    maps_in, converged, message = True, False, ""
    for k in range(iterations):
        c, cost = centroids_and_cost(path[-1], region, density, check=False)
        costs.append(cost)
        q = as_points(T(path[-1].copy()), f"T(p) at iteration {k}", "robot")
        if q.shape != (m, 2):
            raise ValueError(f"T(p) at iteration {k} has shape {q.shape}, expected ({m}, 2)")
        dt = np.linalg.norm(q - c, axis=1)
        dp = np.linalg.norm(path[-1] - c, axis=1)
        d_T.append(dt)
        d_p.append(dp)
        violations += [(k, int(i), 1) for i in np.flatnonzero(dt > dp + eps)]
        centroidal = bool(np.all(dp <= slack))
        if not centroidal and not np.any(dt < dp - eps):
            violations.append((k, -1, 2))
        out = np.flatnonzero((q @ A.T - b).max(axis=1) > slack)
        if out.size:
            maps_in = False
            message = f"T moved robot {int(out[0])} out of the region at iteration {k}"
            break
        path.append(q)
        if centroidal:
            converged = True
            message = f"p({k}) is centroidal"
            break
    if len(costs) < len(path):
        c, cost = centroids_and_cost(path[-1], region, density, check=False)
        costs.append(cost)
        converged = converged or bool(np.all(np.linalg.norm(path[-1] - c, axis=1) <= slack))
    return Proposition1Report(holds=maps_in and not violations, violations=violations,
                              dist_T=np.array(d_T), dist_p=np.array(d_p), positions=np.array(path),
                              costs=np.array(costs), converged=converged, maps_into_region=maps_in,
                              message=message, tol=tol)


def _is_fleet_result(obj):
    return all(hasattr(obj, a) for a in ("updated", "positions", "references", "centroids", "metadata"))


def _check_fleet_result(result, density, tol, gate_slack):
    from .geometry import ConvexPolygon

    tol = check_tol(tol)
    region = ConvexPolygon(result.region)
    P = np.asarray(result.positions, dtype=float)
    updated = np.asarray(result.updated, dtype=bool)
    D = region.diameter
    md = dict(result.metadata or {})
    if gate_slack is None:
        gate_slack = float(md.get("gate_tol") or 0.0)
    gate_slack = max(float(gate_slack), _ROUNDING * D)
    settle = float(md.get("settle_radius") or 0.0)
    instants = np.concatenate([[0], np.flatnonzero(updated) + 1]).astype(int)
    cents = np.asarray(result.centroids, dtype=float)
    message = ""
    recompute = density is not None or md.get("density") is None
    if recompute:
        worst = 0.0
        for t in instants:
            c = centroids_and_cost(P[t], region, density, check=False)[0]
            worst = max(worst, float(np.max(np.abs(c - cents[t]))))
            cents[t] = c
        if worst > 1e-9 * D:
            message = f"the run's stored centroids differ from recomputed ones by {worst:.3g}; "
    refs = np.asarray(result.references, dtype=float)
    # the rule "fixed-point" tracks Lloyd's fixed point; its gate is on the centroids all the same
    tracked_centroids = md.get("reference_update") != "fixed-point"
    mismatch = [int(t) for t in instants if tracked_centroids and np.max(np.abs(refs[t] - cents[t])) > 1e-9 * D]
    if mismatch:
        message += f"references differ from the centroids at update instants {mismatch[:5]}; "
    slack = tol * D
    d_T, d_p, violations = [], [], []
    for m in range(len(instants) - 1):
        a, b = instants[m], instants[m + 1]
        c = cents[a]
        dp = np.linalg.norm(P[a] - c, axis=1)
        dt = np.linalg.norm(P[b] - c, axis=1)
        d_T.append(dt)
        d_p.append(dp)
        bad1 = (dt > dp + gate_slack) & (dt > settle)
        violations += [(m, int(i), 1) for i in np.flatnonzero(bad1)]
        arrived = settle > 0 and np.all(dt <= settle)   # the settle rule's update
        if not np.all(dp <= slack) and not np.any(dt < dp - gate_slack) and not arrived:
            violations.append((m, -1, 2))
    A, bvec = region.halfspaces()
    inside = bool(np.all((P[instants] @ A.T - bvec).max(axis=2) <= max(slack, 1e-9 * D)))
    last = instants[-1]
    converged = bool(np.all(np.linalg.norm(P[last] - cents[last], axis=1) <= slack))
    costs = np.asarray(result.costs, dtype=float)[instants]
    message += (f"{len(instants) - 1} reference updates checked (slack {gate_slack:.3g}"
                + (f", settle radius {settle:.3g}" if settle else "") + ")")
    if not tracked_centroids:
        message += "; " + _tracked_fixed_points(refs, region, density, D)
    M = P.shape[1]
    return Proposition1Report(holds=inside and not violations and not mismatch, violations=violations,
                              dist_T=np.array(d_T).reshape(-1, M), dist_p=np.array(d_p).reshape(-1, M),
                              positions=P[instants], costs=costs, converged=converged,
                              maps_into_region=inside, message=message, tol=tol)


def _tracked_fixed_points(refs, region, density, D):
    """What the rule "fixed-point"'s convergence rests on: how centroidal its tracked references are."""
    changed = np.concatenate([[True], np.any(refs[1:] != refs[:-1], axis=(1, 2))])
    off = [float(np.max(np.linalg.norm(centroids_and_cost(z, region, density, check=False)[0] - z, axis=1))) / D
           for z in refs[changed]]
    return (f"rule 'fixed-point': {len(off)} tracked reference sets, the last centroidal to {off[-1]:.2g} D "
            f"(the least {max(off):.2g} D; its convergence rests on the MPC reaching them, not on these updates)")


def _centroid_fn(region, density):
    check_region(region)

    def c(p):
        return centroids_and_cost(p, region, density)[0]
    return c


def lloyd_map(region, density=None):
    """Lloyd's map ``T(p) = c(p)``: satisfies (1) and (2) with equality zero.

    Parameters
    ----------
    region : ConvexPolygon
    density : None or callable, optional

    Returns
    -------
    callable
        (M, 2) -> (M, 2).
    """
    return _centroid_fn(region, density)


def damped_lloyd_map(region, lam, density=None):
    """The relaxed Lloyd map ``T(p) = p + λ (c(p) - p)``.

    ``||T_i - c_i|| = |1 - λ| ||p_i - c_i||``, so (1) and (2) hold for λ in
    (0, 2) and (1) fails for λ > 2. For λ in (0, 1] T(p) is a convex
    combination of points of Q and stays in Q; for λ > 1 it may leave Q.

    Parameters
    ----------
    region : ConvexPolygon
    lam : float
        λ > 0, finite.
    density : None or callable, optional

    Returns
    -------
    callable
    """
    lam = check_positive(lam, "lam")
    c = _centroid_fn(region, density)

    def T(p):
        p = np.asarray(p, dtype=float)
        return p + lam * (c(p) - p)
    return T


def speed_limited_map(region, max_step, density=None):
    """Each robot moves toward its centroid by at most ``max_step`` per step.

    ``T_i(p) = p_i + min(1, d / ||c_i - p_i||) (c_i - p_i)``: satisfies (1) and
    (2) (every robot not at its centroid gets strictly closer).

    Parameters
    ----------
    region : ConvexPolygon
    max_step : float
        d > 0, finite, in the units of the region.
    density : None or callable, optional

    Returns
    -------
    callable
    """
    d = check_positive(max_step, "max_step")
    c = _centroid_fn(region, density)

    def T(p):
        p = np.asarray(p, dtype=float)
        step = c(p) - p
        n = np.linalg.norm(step, axis=1)
        scale = np.minimum(1.0, d / np.where(n > 0, n, 1.0))
        return p + scale[:, None] * step
    return T


def one_at_a_time_map(region, density=None, start=0):
    """Move one robot to its centroid per call, cycling through the robots.

    The k-th call (counting from 0) moves robot ``(start + k) mod M``. The map
    keeps a counter, so it is not a function of p alone; (1) always holds,
    (2) fails at an iterate where the robot whose turn it is already sits at
    its centroid while others do not.

    Parameters
    ----------
    region : ConvexPolygon
    density : None or callable, optional
    start : int
        The first robot to move, >= 0.

    Returns
    -------
    callable
    """
    start = check_int(start, "start", 0)
    c = _centroid_fn(region, density)
    state = {"k": start}

    def T(p):
        p = np.array(p, dtype=float)
        i = state["k"] % len(p)
        p[i] = c(p)[i]
        state["k"] += 1
        return p
    return T
