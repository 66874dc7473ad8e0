"""Benchmark of the tracking-MPC backends (issue 5, target 1).

The paper's problem (bicycle (7), unit square, N = 20, norm target cost,
steady-state terminal set) is solved along one closed-loop sequence: robots start
at the Section 6 positions and chase references that jump to new seeded random
points of the square every ``hold`` steps (as centroids do in Algorithm 1).  The
sequence (x0, r) is generated once with IPOPT; every backend then solves the
same sequence, warm-started from its own previous solution.

``python benchmarks/bench_mpc.py`` prints the figures as JSON.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time

import casadi as ca
import numpy as np

import mpcc

PAPER_X0 = np.array([[0.05, 0.15, 0, 0], [0.1, 0.15, 0, 0], [0.25, 0.35, 0, 0], [0.3, 0.1, 0, 0]])


class _Square:
    def halfspaces(self):
        return np.array([[1.0, 0], [-1, 0], [0, 1], [0, -1]]), np.array([1.0, 0, 1, 0])


def unit_square():
    """The paper's region (a ConvexPolygon when the geometry module is importable)."""
    try:
        return mpcc.ConvexPolygon.box(0.0, 0.0, 1.0, 1.0)
    except Exception:  # geometry under construction: duck-typed stand-in
        return _Square()


def closed_loop_sequence(steps=60, hold=15, seed=0, horizon=20):
    """IPOPT closed loop of the 4 paper robots; returns the problems and IPOPT's solutions."""
    model = mpcc.Bicycle().with_region(unit_square())
    mpc = mpcc.TrackingMPC(model, horizon=horizon, backend="ipopt")
    rng = np.random.default_rng(seed)
    problems = []
    for i, x in enumerate(PAPER_X0):
        x = x.copy()
        prev = None
        for k in range(steps):
            if k % hold == 0:
                r = rng.uniform(0.05, 0.95, 2)
            problems.append((i, k, x.copy(), r.copy()))
            prev = mpc.solve(x, r, warm_start=prev)
            x = model.step(x, prev.u0)
    return model, problems


def solve_sequence(model, problems, backend, horizon=20, repeats=1):
    """Solve the sequence warm-started.

    Returns per-solve wall times of ``solve()`` and of the solver calls alone (each the
    minimum over ``repeats``, to damp the noise of a shared machine) and the solutions.
    """
    mpc = mpcc.TrackingMPC(model, horizon=horizon, backend=backend)
    best_times = best_solver = None
    for _ in range(repeats):
        times, sols, prev = [], [], None
        for i, k, x, r in problems:
            if k == 0:
                prev = None
            t0 = time.perf_counter()
            prev = mpc.solve(x, r, warm_start=prev)
            times.append(time.perf_counter() - t0)
            sols.append(prev)
        times, solver = np.array(times), np.array([s.solve_time for s in sols])
        best_times = times if best_times is None else np.minimum(best_times, times)
        best_solver = solver if best_solver is None else np.minimum(best_solver, solver)
    return best_times, best_solver, sols


def run(steps=60, hold=15, seed=0, horizon=20, repeats=3, quick=False):
    """Median and p95 per-robot solve time of IPOPT and fatrop on the same sequence.

    Parameters
    ----------
    steps : int
        Closed-loop steps per robot.
    hold : int
        Steps between reference jumps.
    seed : int
        Seed of the reference sequence.
    horizon : int
    repeats : int
        Each sequence is solved this many times; per-solve minimum is kept (noise).
    quick : bool
        Smoke test (20 steps, one repeat): figures not comparable with the targets.

    Returns
    -------
    dict
        ``ipopt_median_ms``, ``ipopt_p95_ms``, ``fatrop_median_ms``, ``fatrop_p95_ms``,
        ``ratio_median`` (fatrop / ipopt), ``max_u0_difference``, ``max_x_pred_difference``,
        ``median_u0_difference``, ``fraction_u0_agree_1e-6`` (the problem is non-convex: after a
        large reference jump the two solvers can end in different local minima),
        failure counts, iteration medians, solver-only median times, machine info.
    """
    if quick:
        steps, repeats = 20, 1
    model, problems = closed_loop_sequence(steps, hold, seed, horizon)
    warm = np.array([k > 0 for _, k, _, _ in problems])
    out = {"problem": "bicycle (7), unit square, N=%d, norm target, steady-state terminal" % horizon,
           "solves": len(problems), "warm_solves": int(warm.sum())}
    sols = {}
    for backend in ("ipopt", "fatrop"):
        times, solver_times, sol = solve_sequence(model, problems, backend, horizon, repeats)
        sols[backend] = sol
        t = times[warm] * 1e3
        out[f"{backend}_median_ms"] = float(np.median(t))
        out[f"{backend}_p95_ms"] = float(np.percentile(t, 95))
        out[f"{backend}_solver_median_ms"] = float(np.median(solver_times[warm]) * 1e3)
        out[f"{backend}_cold_median_ms"] = float(np.median(times[~warm]) * 1e3)
        out[f"{backend}_median_iterations"] = float(np.median([s.iterations for s, w in zip(sol, warm) if w]))
        out[f"{backend}_failures"] = int(sum(not s.success for s in sol))
        out[f"{backend}_rescued_by_ipopt"] = int(sum("ipopt:" in s.status for s in sol))
    out["ratio_median"] = out["fatrop_median_ms"] / out["ipopt_median_ms"]
    out["max_u0_difference"] = float(max(np.max(np.abs(a.u0 - b.u0)) for a, b in zip(sols["ipopt"], sols["fatrop"])))
    out["max_x_pred_difference"] = float(max(np.max(np.abs(a.x_pred - b.x_pred))
                                             for a, b in zip(sols["ipopt"], sols["fatrop"])))
    d = np.array([np.max(np.abs(a.u0 - b.u0)) for a, b in zip(sols["ipopt"], sols["fatrop"])])
    out["median_u0_difference"] = float(np.median(d))
    out["fraction_u0_agree_1e-6"] = float(np.mean(d < 1e-6))
    out["targets"] = {
        "1_fast_solve_median_ms": {"measured": out["fatrop_median_ms"], "target": 1.0,
                                   "p95_ms": out["fatrop_p95_ms"],
                                   "met": bool(out["fatrop_median_ms"] <= 1.0)},
        "1_fast_solve_ratio": {"measured": out["ratio_median"], "target": 0.35,
                               "baseline": "ipopt, same sequence of problems",
                               "baseline_median_ms": out["ipopt_median_ms"],
                               "baseline_p95_ms": out["ipopt_p95_ms"],
                               "met": bool(out["ratio_median"] <= 0.35)}}
    out["machine"] = {"cpus": os.cpu_count(), "python": platform.python_version(),
                      "casadi": ca.__version__, "numpy": np.__version__,
                      "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS")}
    out["date"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    return out


if __name__ == "__main__":
    fast = os.environ.get("MPCC_FAST") == "1"
    json.dump(run(steps=20 if fast else 60, repeats=1 if fast else 3), sys.stdout, indent=2)
    print()
