"""Cost of the buffered-cell constraints (issue 13): solve time per robot with and without them.

One collision-free closed loop (6 bicycles in the unit square, uniform density,
safety radius 0.05, N = 10, IPOPT) records every robot's problem
``(x0, reference, cell)``. Each problem is then solved twice, side by side and
cold-started (so both see the same start): by the MPC built with
``cell_rows`` (its cell passed as parameters) and by the MPC without cells,
with IPOPT and with fatrop.
Also reported: the medians of the two closed loops themselves (with and
without the radius; different trajectories) and the time to compute the
buffered cells of the fleet.

``python benchmarks/bench_safety.py [--quick]`` prints the figures as JSON;
``run()`` returns them as a dict.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time

import numpy as np

import mpcc


def _fleet(M, seed, separation):
    rng = np.random.default_rng(seed)
    while True:
        p = rng.uniform(0.05, 0.95, (M, 2))
        if mpcc.coverage.check_separation(p, 0.0)[0] >= separation:
            x = np.zeros((M, 4))
            x[:, :2] = p
            return x


def run(quick=False, M=6, radius=0.05, horizon=10, seed=0, backend="ipopt"):
    """Measure; returns a dict of medians (ms) and ratios."""
    iterations = 5 if quick else 20
    region = mpcc.ConvexPolygon.box(0, 0, 1, 1)
    model = mpcc.Bicycle()
    x0 = _fleet(M, seed, 2 * radius + 0.05)
    # the paper's gate: its references are the centroids, the cold solves below re-solve them
    # (with the default rule's fixed-point references a cold solve here did not return within
    # 60 s, where the whole benchmark takes 12 s with the gate: a direct solve has no time limit)
    common = dict(iterations=iterations, horizon=horizon, backend=backend, progress=False,
                  reference_update="gate")
    safe = mpcc.simulate_mpcc(model, x0, region, safety_radius=radius, **common)
    plain = mpcc.simulate_mpcc(model, x0, region, **common)

    rows = max(1, min(M - 1, 10))
    constrained = model.with_region(region)
    cells_k, t_geom = [], []
    for k in range(iterations):
        t = time.perf_counter()
        cells_k.append(mpcc.buffered_voronoi_cells(safe.positions[k], region, radius))
        t_geom.append(time.perf_counter() - t)
    med = lambda v: float(np.median(v)) * 1e3  # noqa: E731
    per_backend = {}
    for name in ("ipopt", "fatrop"):
        with_cells = mpcc.TrackingMPC(constrained, horizon=horizon, backend=name, cell_rows=rows)
        without = mpcc.TrackingMPC(constrained, horizon=horizon, backend=name)
        t_cells, t_plain = [], []
        for k in range(iterations):
            for i in range(M):
                x, r = safe.states[k, i], safe.references[k, i]
                c = cells_k[k][i]
                t_cells.append(with_cells.solve(x, r, cell=(c.A, c.b)).solve_time)
                t_plain.append(without.solve(x, r).solve_time)
        per_backend[name] = {"solve_ms_median_with_cells": med(t_cells),
                             "solve_ms_median_without_cells": med(t_plain),
                             "ratio_with_over_without": med(t_cells) / med(t_plain)}
    return {
        "case": f"{M} bicycles, unit square, uniform density, r = {radius}, N = {horizon}, {backend}, "
                f"{iterations} iterations",
        "cell_rows": int(rows),
        "cold_solves": per_backend,
        "closed_loop_solve_ms_median_safe": med(safe.solve_times),
        "closed_loop_solve_ms_median_plain": med(plain.solve_times),
        "buffered_cells_ms_median": med(t_geom),
        "safe_run_min_separation": float(safe.min_separation.min()),
        "safe_run_fallbacks": int(safe.fallback.sum()),
        "machine": f"{platform.machine()} {os.cpu_count()} cpus (shared; loaded)",
    }


if __name__ == "__main__":
    print(json.dumps(run(quick="--quick" in sys.argv), indent=1))
