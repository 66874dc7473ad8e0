"""Issue 19, item 4: how the fleet follows a moving density (docs/motion.md, moving densities).

The hotspot case of ``bench_motion.py`` (6 bicycles, a hotspot crossing the unit square, N = 10,
60 iterations, ``MPCOptions.VEHICLE_MOTION`` unless said otherwise), measured per reference rule:

* ``--part lookahead``: ``reference_update="predicted"`` for lookahead L in 0..10 (L = 0 is
  ``"centroids"``) at horizons 10 and 20;
* ``--part windows``: the time-averaged H over speed-limited Lloyd's in windows of the run
  (where the excess comes from), and the mean distance of the robots to their current centroids
  over iterations 20-60 (the lag), for the gate, "centroids" and "predicted", with and without
  the motion terms;
* ``--part cases``: other seeds of the start, the circling hotspot, both rules;
* ``--part start``: the four starts with the defaults (``VEHICLE_MOTION`` without its path cost),
  the predicted references.

Every run also gives H(k) over Lloyd's for k = 1..8 and the fleet's mean speed over v_max in
steps 0..5 (the start from rest).

``python benchmarks/bench_moving.py --part lookahead|windows|cases|start`` prints one JSON line per run;
``run(quick)`` is what ``python -m mpcc bench`` calls.
"""

from __future__ import annotations

import argparse
import json
import time
import warnings

import numpy as np

import mpcc
from mpcc.coverage import tracking_lloyd
from mpcc.experiments.hotspot import hotspot_density, hotspot_fleet

SQUARE = mpcc.ConvexPolygon.box(0, 0, 1, 1)
OFF = {name: 0.0 for name in mpcc.MPCOptions.VEHICLE_MOTION}
"""Every motion term of ``VEHICLE_MOTION`` off (the paper's problem)."""
WINDOWS = ((0, 5), (5, 10), (10, 20), (20, 40), (40, 61))


def measure(rule="predicted", lookahead=None, horizon=10, kind="crossing", seed=0, iterations=60, options=None):
    """One hotspot run; its reversals, time-averaged H over Lloyd's (whole run and windows) and lag.

    Returns
    -------
    dict
    """
    phi, x0 = hotspot_density(kind), hotspot_fleet(6, seed)
    opts = mpcc.MPCOptions(**dict(mpcc.MPCOptions.VEHICLE_MOTION, horizon=horizon, **(options or {})))
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = mpcc.simulate_mpcc(mpcc.Bicycle(), x0, SQUARE, phi, iterations=iterations, progress=False,
                                 record_predictions=False, mpc_options=opts, reference_update=rule,
                                 lookahead=lookahead if rule == "predicted" else None)
    wall = time.perf_counter() - t0
    base = tracking_lloyd(x0[:, :2], SQUARE, phi, iterations, 0.1, max_step=0.1)
    m = res.motion_summary(phi)
    lag = np.linalg.norm(res.positions - res.centroids, axis=2)
    speed = np.linalg.norm(np.diff(res.positions[:7], axis=0), axis=2).mean(axis=1) / 0.1
    base_lag = np.linalg.norm(base.positions[20:] - np.array(
        [mpcc.centroids(p, SQUARE, phi.at(0.1 * (20 + k))) for k, p in enumerate(base.positions[20:])]), axis=2)
    return {"rule": rule, "lookahead": res.metadata["lookahead"], "horizon": horizon, "kind": kind, "seed": seed,
            "options": options or {}, "reversals": [r["reversals"] for r in m["robots"]],
            "time_averaged_H_over_lloyd": round(m["mean_cost_ratio_to_baseline"], 4),
            "windows": {f"{a}-{b - 1}": round(float(res.costs[a:b].mean() / base.costs[a:b].mean()), 3)
                        for a, b in WINDOWS},
            "H_over_lloyd_1_8": [round(float(a / b), 3) for a, b in zip(res.costs[1:9], base.costs[1:9])],
            "mean_speed_0_5": [round(float(v), 3) for v in speed],
            "lag_20_60": round(float(lag[20:].mean()), 4), "lloyd_lag_20_60": round(float(base_lag.mean()), 4),
            "failures": int((~res.success).sum()), "wall_s": round(wall, 2)}


def runs(part):
    """The keyword sets of :func:`measure` of one ``--part``.

    Parameters
    ----------
    part : {"lookahead", "windows", "cases", "start"}

    Returns
    -------
    list of dict
    """
    if part == "lookahead":
        return ([dict(lookahead=L, horizon=10) for L in (0, 2, 3, 4, 5, 6, 8, 10)]
                + [dict(lookahead=L, horizon=20) for L in (0, 5, 10)])
    if part == "windows":
        return [dict(rule=rule, options=options) for options in ({}, OFF)
                for rule in ("gate", "centroids", "predicted")]
    if part == "start":
        return [dict(kind=kind, seed=seed, options={"path_weight": 0.0})
                for kind, seed in (("crossing", 0), ("crossing", 1), ("crossing", 2), ("circling", 0))]
    return [dict(rule=rule, kind=kind, seed=seed) for kind, seed in (("crossing", 1), ("crossing", 2), ("circling", 0))
            for rule in ("centroids", "predicted")]


def run(quick=False):
    """What ``python -m mpcc bench`` calls: the windows part (quick: the two rules with the motion terms).

    The issue's moving targets are reported by ``bench_motion.py`` (its hotspot case).

    Returns
    -------
    dict
        ``runs``: one dict per run (see :func:`measure`).
    """
    kws = [dict(rule=rule) for rule in ("centroids", "predicted")] if quick else runs("windows")
    return {"runs": [measure(**kw) for kw in kws]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", default="windows", choices=("lookahead", "windows", "cases", "start"))
    args = ap.parse_args()
    for kw in runs(args.part):
        print(json.dumps(measure(**kw)), flush=True)


if __name__ == "__main__":
    main()
