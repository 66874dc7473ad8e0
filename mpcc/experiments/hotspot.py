"""A moving hotspot: time-varying coverage with and without a safety radius.

The case of notebook 07 (after Eberhard, Köhler, Hüsser, Zeilinger & Carron
2025): bicycles (7) in the unit square cover a Gaussian hotspot that either
crosses the square from left to right or circles its centre. The MPCC fleet
(references predicted along Φ's motion, ``reference_update="predicted"``, or
following the current centroids; optionally collision-free with a safety
radius) is compared on the same Φ(·, t) with

* a speed-limited Lloyd fleet: single integrators moving straight toward the
  current centroids by at most ``v_max dt`` per step
  (:func:`mpcc.coverage.tracking_lloyd`, v_max the bicycle's speed bound);
* a fleet that does not move (:func:`mpcc.coverage.coverage_cost_over_time`).

The figure of merit is the time-averaged coverage cost
``(1 / (K + 1)) Σ_k H(p(k), V(p(k)); Φ(·, t_k))``.
"""

from __future__ import annotations

import numpy as np

from ..coverage.buffered import check_separation
from ..coverage.geometry import ConvexPolygon
from ..coverage.time_varying import MovingGaussianMixture, coverage_cost_over_time, tracking_lloyd

__all__ = ["hotspot_density", "hotspot_fleet", "compare_hotspot"]


def hotspot_density(kind="crossing", duration=6.0, std=0.12):
    """The hotspot Φ(q, t) on the unit square.

    Parameters
    ----------
    kind : {"crossing", "circling"}
        ``"crossing"``: the mean moves at constant speed from (0.1, 0.5) to
        (0.9, 0.5) during ``duration`` seconds, then stays. ``"circling"``: it
        circles (0.5, 0.5) at radius 0.3 once every ``duration`` seconds
        (24 waypoints, periodic).
    duration : float
        Seconds (> 0).
    std : float
        Standard deviation of the isotropic Gaussian (> 0).

    Returns
    -------
    MovingGaussianMixture
    """
    duration, std = float(duration), float(std)
    if not (np.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be positive, got {duration}")
    if not (np.isfinite(std) and std > 0):
        raise ValueError(f"std must be positive, got {std}")
    cov = [[std ** 2, 0.0], [0.0, std ** 2]]
    if kind == "crossing":
        return MovingGaussianMixture(lambda t: [0.1 + 0.8 * min(max(t / duration, 0.0), 1.0), 0.5], cov)
    if kind == "circling":
        a = np.linspace(0, 2 * np.pi, 25)[:-1]
        return MovingGaussianMixture(np.column_stack([0.5 + 0.3 * np.cos(a), 0.5 + 0.3 * np.sin(a)]), cov,
                                     period=duration)
    raise ValueError(f"kind must be 'crossing' or 'circling', got {kind!r}")


def hotspot_fleet(M=6, seed=0, separation=0.15, nx=4):
    """M robots at rest at seeded random positions of the unit square, pairwise >= ``separation`` apart.

    Parameters
    ----------
    M : int
        Number of robots.
    seed : int
        Seed of the positions (rejection sampling in [0.05, 0.95]²).
    separation : float
        Smallest pairwise distance.
    nx : int
        State size (positions first, the other states 0).

    Returns
    -------
    (M, nx) ndarray
        Positions in the first two columns, zeros elsewhere.
    """
    rng = np.random.default_rng(seed)
    for _ in range(10000):
        p = rng.uniform(0.05, 0.95, (int(M), 2))
        if check_separation(p, 0.0)[0] >= separation:
            x = np.zeros((int(M), nx))
            x[:, :2] = p
            return x
    raise ValueError(f"could not place {M} robots {separation} apart")


def compare_hotspot(kind="crossing", M=6, seed=0, iterations=60, safety_radius=0.05, horizon=10,
                    backend="ipopt", duration=6.0, v_max=1.0, include_gate=False, progress=False,
                    reference_update="predicted", lookahead=None, mpc_options=None):
    """Run the MPCC fleet with and without the safety radius and the two baselines.

    Parameters
    ----------
    kind : {"crossing", "circling"}
    M, seed : int
        Fleet size and seed of the initial positions.
    iterations : int
        K; the run covers ``K Ts`` seconds (Ts = 0.1).
    safety_radius : float
        r > 0 of the collision-free run.
    horizon : int
        MPC horizon N.
    backend : str
    duration : float
        See :func:`hotspot_density`.
    v_max : float
        Speed bound of the bicycles, and of the Lloyd fleet's single integrators.
    include_gate : bool
        Also run the fleet (no radius) with the paper's gate as the reference
        update (key ``"mpcc_gate"``).
    progress : bool
        Progress bars of the runs.
    reference_update : {"predicted", "centroids"}
        The reference rule of the two fleets (see :func:`mpcc.simulate_mpcc`).
    lookahead : int, optional
        Steps of the prediction (``"predicted"`` only; default 5).
    mpc_options : MPCOptions or dict, optional
        The fleets' MPC options (horizon and backend are set from the arguments).

    Returns
    -------
    dict
        ``"results"``: the two :class:`mpcc.FleetResult` (keys ``"mpcc"``,
        ``"mpcc_safe"``); ``"lloyd"``: the speed-limited Lloyd result;
        ``"static_costs"``; ``"time_averaged_cost"`` and ``"min_separation"``
        per fleet (``"mpcc"``, ``"mpcc_safe"``, ``"lloyd"``, ``"static"``);
        ``"safety_radius"``, ``"fallbacks"``, ``"solver_failures"``.
    """
    from ..control.models import Bicycle
    from ..fleet.simulate import simulate_mpcc

    region = ConvexPolygon.box(0, 0, 1, 1)
    phi = hotspot_density(kind, duration)
    model = Bicycle(v_max=v_max)
    x0 = hotspot_fleet(M, seed, separation=max(0.15, 2 * safety_radius + 0.02))
    runs = {}
    if reference_update not in ("predicted", "centroids"):
        raise ValueError(f"reference_update must be 'predicted' or 'centroids', got {reference_update!r}")
    cases = [("mpcc", 0.0, reference_update), ("mpcc_safe", safety_radius, reference_update)]
    if include_gate:
        cases.append(("mpcc_gate", 0.0, "gate"))
    for name, r, update in cases:
        runs[name] = simulate_mpcc(model, x0, region, density=phi, iterations=iterations, horizon=horizon,
                                   backend=backend, progress=progress, safety_radius=r, mpc_options=mpc_options,
                                   reference_update=update, lookahead=lookahead if update == "predicted" else None)
    dt = model.Ts
    lloyd = tracking_lloyd(x0[:, :2], region, phi, iterations, dt, max_step=v_max * dt)
    static = coverage_cost_over_time(x0[:, :2], region, phi, dt, iterations)
    sep = {n: float(res.min_separation.min()) for n, res in runs.items()}
    sep["lloyd"] = float(min(check_separation(p, 0.0)[0] for p in lloyd.positions))
    sep["static"] = float(check_separation(x0[:, :2], 0.0)[0])
    return {
        "results": runs, "lloyd": lloyd, "static_costs": static,
        "time_averaged_cost": {**{n: float(res.costs.mean()) for n, res in runs.items()},
                               "lloyd": float(lloyd.costs.mean()), "static": float(static.mean())},
        "min_separation": sep, "safety_radius": float(safety_radius),
        "fallbacks": {n: int(res.fallback.sum()) for n, res in runs.items()},
        "solver_failures": {n: int((~res.success).sum()) for n, res in runs.items()},
        "updates": {n: int(res.updated.sum()) for n, res in runs.items()},
    }


def _main(argv=None):
    """``python -m mpcc.experiments.hotspot [crossing|circling] [K] [r]``: the figures as JSON."""
    import json
    import sys

    args = sys.argv[1:] if argv is None else argv
    kind = args[0] if args else "crossing"
    K = int(args[1]) if len(args) > 1 else 60
    r = float(args[2]) if len(args) > 2 else 0.08
    out = compare_hotspot(kind, M=6, seed=0, iterations=K, safety_radius=r, horizon=10, include_gate=True)
    keys = ("time_averaged_cost", "min_separation", "safety_radius", "fallbacks", "solver_failures", "updates")
    print(json.dumps({"case": f"{kind}, 6 bicycles, seed 0, K = {K}, N = 10, ipopt", **{k: out[k] for k in keys}},
                     indent=1))


if __name__ == "__main__":
    _main()
