"""Benchmark of whole closed loops of Algorithm 1 (issue 5, targets 2 and 4).

Target 2, the paper reproduction: ``mpcc.reproduce_paper(iterations=100)`` (the
Section 6 experiment, solver build included, figures excluded) with the fast
backend and with IPOPT, the reference, repeated with the two backends
interleaved (the order alternates from repeat to repeat, so that a burst of
load from other processes hits both).  Reported: wall time of each run (median
and p95 over the repeats), the ratio fast / IPOPT of the medians, and whether
both runs reach the same end (cost H at k = 100 within 1e-4 of each other,
every robot within 0.01 of its centre of the 2 x 2 grid, the same robot on the
same centre, zero solver failures).

Target 4, fleets: M = 4, 25, 100 bicycles (``mpcc.Bicycle()``, zero heading and
steering) at uniformly random positions (fixed seed) in a square of side
sqrt(M), so that the area per robot is 1 at every M (the 10 x 10 square of the
issue for M = 100; the paper's 4 robots in the unit square have 0.25), with the
paper's MPC options (:data:`mpcc.experiments.paper.PAPER_MPC_OPTIONS`, N = 20; plus the
large-fleet fatrop setting of :func:`fleet_options`) and the fast
backend.  The time of one iteration of Algorithm 1 is the wall time between the
ends of two consecutive iterations, taken with ``simulate_mpcc``'s
``callback``: it holds everything the loop does (every robot's solve and its
Python around it, the model steps, the exact Voronoi partition, the gate, the
bookkeeping) and nothing of the solver build.  Iteration 0 (cold solves, no
warm start) is not among them: its time is not separable from the build.
Reported per M: median and p95 over iterations 1..K-1 of every repeat, the time
per robot, the solver's own share (sum over robots of ``FleetResult.solve_times``),
the partition time, the exponent a of a least-squares fit time ~ M^a, and, where
``simulate_mpcc(parallel=2)`` is offered, its speed-up on this machine's cores
against the serial run in the same repeat (and whether the two runs agree bit
for bit).

``python benchmarks/bench_fleet.py [--quick]`` prints the figures as JSON;
``MPCC_FAST=1`` (or ``--quick``) shrinks everything to a smoke test whose
figures are not comparable with the targets.
"""

from __future__ import annotations

import argparse
import copy
import hashlib
import json
import os
import subprocess
import sys
import time

import numpy as np

import mpcc
from mpcc.control.options import default_backend
from mpcc.experiments.paper import PAPER_MPC_OPTIONS, paper_setup

REFERENCE_BACKEND = "ipopt"
FLEET_SIZES = (4, 25, 100)
AREA_PER_ROBOT = 1.0
"""Area of the square per robot: side = sqrt(M * AREA_PER_ROBOT) (10 x 10 for M = 100)."""
MARGIN = 0.05
"""Initial positions are drawn at least this far from the walls (the paper's p1 is 0.05 off)."""

TARGETS = {
    "reproduction_ratio": 0.35,
    "reproduction_wall_s": 1.5,
    "fleet100_iteration_ms": 100.0,
    "cost_difference": 1e-4,
    "grid_tolerance": 0.01,
}


# ----------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------
def _stats(samples, scale=1.0):
    s = scale * np.asarray(samples, dtype=float)
    return {"median": float(np.median(s)), "p95": float(np.percentile(s, 95)),
            "min": float(s.min()), "max": float(s.max()), "n": int(s.size)}


def machine():
    """The machine as ``mpcc bench`` records it, plus usable CPUs, the load and the date (UTC)."""
    from mpcc.cli import machine_info

    return {**machine_info(),
            "usable_cpus": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
            "load_average_1min": os.getloadavg()[0] if hasattr(os, "getloadavg") else None,
            "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}


def _fast_backend():
    fast = default_backend()
    if fast == REFERENCE_BACKEND:
        raise RuntimeError("no fast backend available (default_backend() is IPOPT); "
                           "nothing to compare against")
    return fast


# ----------------------------------------------------------------------------
# Target 2: the whole reproduction
# ----------------------------------------------------------------------------
def _grid_assignment(final_positions, grid, tol):
    """Nearest grid centre of each robot, its distance, and whether the grid is covered once each."""
    d = np.linalg.norm(final_positions[:, None, :] - grid[None, :, :], axis=2)
    nearest = d.argmin(axis=1)
    dist = d[np.arange(len(nearest)), nearest]
    on_grid = bool(np.all(dist <= tol) and len(set(nearest.tolist())) == len(grid))
    return nearest.tolist(), dist, on_grid


def _build_time(backend, horizon):
    """Seconds to build the reproduction's TrackingMPC alone (part of every reproduction run)."""
    setup = paper_setup(horizon=horizon)
    model = setup.model.with_region(setup.region)
    t0 = time.perf_counter()
    mpcc.TrackingMPC(model, horizon=horizon, backend=backend, **copy.deepcopy(PAPER_MPC_OPTIONS))
    return time.perf_counter() - t0


def reproduction(repeats=3, iterations=100, horizon=20):
    """Time the paper reproduction with the fast backend and IPOPT, interleaved.

    Parameters
    ----------
    repeats : int
        Runs per backend; the order fast/IPOPT alternates between repeats.
    iterations : int
        Iterations of Algorithm 1 (100 for the target).
    horizon : int
        MPC horizon N.

    Returns
    -------
    dict
        Per backend: ``wall_s`` (median, p95 over repeats), ``build_s``,
        ``solver_s`` (sum of the recorded solve times of one run),
        ``final_cost``, ``solver_failures``, ``rescued_by_ipopt``,
        ``final_positions``, ``grid_assignment``, ``max_distance_to_grid``,
        ``on_grid``, ``deterministic`` (every repeat ended at the same
        states bit for bit); then ``ratio_median`` (fast / IPOPT),
        ``cost_difference`` at k = iterations, ``same_grid`` and ``same_end``.
    """
    fast = _fast_backend()
    backends = (fast, REFERENCE_BACKEND)
    setup = paper_setup(horizon=horizon)
    grid = np.asarray(setup.optimal_positions, float)
    walls = {b: [] for b in backends}
    builds = {b: [] for b in backends}
    last = {}
    finals = {b: [] for b in backends}
    for rep in range(repeats):
        for b in (backends if rep % 2 == 0 else backends[::-1]):
            builds[b].append(_build_time(b, horizon))
            t0 = time.perf_counter()
            res = mpcc.reproduce_paper(iterations=iterations, backend=b, progress=False,
                                       horizon=horizon)
            walls[b].append(time.perf_counter() - t0)
            last[b] = res
            finals[b].append(np.asarray(res.states[-1]).copy())
    out = {"iterations": iterations, "horizon": horizon, "repeats": repeats,
           "fast_backend": fast, "reference_backend": REFERENCE_BACKEND,
           "timed": "mpcc.reproduce_paper(...) wall time: set-up, solver build, Algorithm 1, "
                    "exact cost at every iterate; no figures; imports done before"}
    for b in backends:
        res = last[b]
        s = res.summary()
        nearest, dist, on_grid = _grid_assignment(np.asarray(res.positions[-1]), grid,
                                                  TARGETS["grid_tolerance"])
        statuses = np.asarray(res.statuses).ravel()
        per_iter = np.asarray(res.solve_times).sum(axis=1)
        out[b] = {
            "wall_s": _stats(walls[b]),
            "wall_s_samples": walls[b],
            "build_s": _stats(builds[b]),
            "solver_s": float(np.sum(res.solve_times)),
            "solve_ms": _stats(res.solve_times.ravel(), 1e3),
            "solver_s_per_iteration": _stats(per_iter),
            "solver_iterations_median": float(np.median(res.solver_iterations)),
            "final_cost": float(res.costs[-1]),
            "optimal_cost": float(setup.optimal_cost),
            "solver_failures": int(s["solver_failures"]),
            "fallbacks": int(s["fallbacks"]),
            "rescued_by_ipopt": int(sum("ipopt:" in str(w) for w in statuses)) if b != "ipopt" else 0,
            "updates": int(s["updates"]),
            "max_constraint_violation": float(s["max_constraint_violation"]),
            "final_positions": np.asarray(res.positions[-1]).tolist(),
            "grid_assignment": nearest,
            "max_distance_to_grid": float(dist.max()),
            "on_grid": on_grid,
            "deterministic": bool(all(np.array_equal(f, finals[b][0]) for f in finals[b])),
        }
    f, r = out[fast], out[REFERENCE_BACKEND]
    out["ratio_median"] = f["wall_s"]["median"] / r["wall_s"]["median"]
    out["ratio_p95"] = f["wall_s"]["p95"] / r["wall_s"]["p95"]
    out["cost_difference"] = abs(f["final_cost"] - r["final_cost"])
    out["same_grid"] = bool(f["on_grid"] and r["on_grid"]
                            and f["grid_assignment"] == r["grid_assignment"])
    out["same_end"] = bool(out["cost_difference"] <= TARGETS["cost_difference"] and out["same_grid"]
                           and f["solver_failures"] == 0 and r["solver_failures"] == 0)
    return out


# ----------------------------------------------------------------------------
# Target 4: fleets
# ----------------------------------------------------------------------------
def fleet_setup(M, seed=0):
    """Region and initial states of the fleet benchmark.

    Parameters
    ----------
    M : int
        Number of bicycles.
    seed : int
        Seed of the initial positions.

    Returns
    -------
    region : ConvexPolygon
        The square [0, s] x [0, s], s = sqrt(M * AREA_PER_ROBOT).
    x0 : (M, 4) ndarray
        Positions uniform in the square shrunk by MARGIN, zero heading and steering.
    """
    side = float(np.sqrt(M * AREA_PER_ROBOT))
    rng = np.random.default_rng(seed)
    x0 = np.zeros((M, 4))
    x0[:, :2] = rng.uniform(MARGIN, side - MARGIN, (M, 2))
    return mpcc.ConvexPolygon.box(0.0, 0.0, side, side), x0


def _fleet_worker(M, iterations, backend, parallel, seed, horizon):
    """Child-process side of :func:`_run_fleet`: one fleet run, one JSON line per event on stdout."""
    region, x0 = fleet_setup(M, seed)

    def emit(**record):
        sys.stdout.write(json.dumps(record) + "\n")
        sys.stdout.flush()

    emit(event="start", t=time.perf_counter())
    res = mpcc.simulate_mpcc(mpcc.Bicycle(), x0, region, iterations=iterations, horizon=horizon,
                             backend=backend, progress=False, parallel=parallel,
                             callback=lambda k, view: emit(event="iteration", k=k,
                                                           t=time.perf_counter(),
                                                           cpu=time.process_time()),
                             **fleet_options())
    t_end = time.perf_counter()
    solve_times = np.asarray(res.solve_times)
    statuses = np.asarray(res.statuses).ravel()
    emit(event="done", t=t_end,
         solver_s_per_iteration=solve_times.sum(axis=1).tolist(),
         solve_ms=(1e3 * solve_times[1:]).ravel().tolist(),
         partition_ms=[1e3 * v for v in _partition_time(np.asarray(res.positions[-1]), region)],
         solver_failures=int((~np.asarray(res.success)).sum()),
         rescued_by_ipopt=int(sum("ipopt:" in str(w) for w in statuses)),
         updates=int(np.asarray(res.updated).sum()),
         initial_cost=float(res.costs[0]), final_cost=float(res.costs[-1]),
         states_sha256=hashlib.sha256(np.ascontiguousarray(res.states).tobytes()).hexdigest())


def fleet_options():
    """MPC options of the fleet runs: the paper's, with the large-fleet fatrop setting.

    ``fatrop.linsol_lu_fact_tol = 1e-3`` is the setting TrackingMPC's docstring
    recommends for large fleets (fatrop 1.1.8 can otherwise hang inside a
    warm-started solve); IPOPT ignores it.  The child-process timeout stays,
    because the threshold moves that failure rather than bounding it.
    """
    options = copy.deepcopy(PAPER_MPC_OPTIONS)
    options["solver_options"] = {**options.get("solver_options", {}),
                                 "fatrop.linsol_lu_fact_tol": 1e-3}
    return options


def _run_fleet(M, iterations, backend, parallel, seed, horizon, timeout):
    """One fleet run in a child process, killed after ``timeout`` seconds.

    A child process because a solver call that never returns (seen with fatrop
    1.1.8 on some warm-started problems) must not hang the whole benchmark: the
    iterations finished before the kill are still timed and the hang is
    reported with the iteration it happened in.

    Returns
    -------
    dict
        ``iteration_s`` (wall times of iterations 1..K'-1, K' the iterations
        finished), ``completed`` iterations, ``hung`` (bool) and, for a finished
        run, the ``done`` record of :func:`_fleet_worker`.
    """
    cmd = [sys.executable, os.path.abspath(__file__), "--fleet-worker",
           json.dumps([M, iterations, backend, parallel, seed, horizon])]
    hung = False
    try:
        proc = subprocess.run(cmd, check=False, capture_output=True, text=True, timeout=timeout)
        text, err = proc.stdout, proc.stderr
        if proc.returncode != 0:
            raise RuntimeError(f"fleet run M={M} parallel={parallel} failed:\n{err[-2000:]}")
    except subprocess.TimeoutExpired as exc:
        hung = True
        text = exc.stdout.decode() if isinstance(exc.stdout, bytes) else (exc.stdout or "")
    records = [json.loads(line) for line in text.splitlines() if line.startswith("{")]
    stamps = [r["t"] for r in records if r["event"] == "iteration"]
    cpu = [r["cpu"] for r in records if r["event"] == "iteration"]
    done = next((r for r in records if r["event"] == "done"), None)
    return {"iteration_s": np.diff(stamps).tolist(), "completed": len(stamps), "hung": hung,
            "done": done,
            "cpu_s": cpu[-1] - cpu[0] if len(cpu) > 1 else 0.0,
            "wall_s": stamps[-1] - stamps[0] if len(stamps) > 1 else 0.0}


def _partition_time(positions, region, repeats=5):
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        mpcc.partition(positions, region)
        out.append(time.perf_counter() - t0)
    return out


def fleets(sizes=FLEET_SIZES, iterations=10, repeats=2, parallel=2, seed=0, horizon=20, timeout=60.0):
    """Time one iteration of Algorithm 1 for fleets of bicycles, serial and parallel.

    Parameters
    ----------
    sizes : sequence of int
        Fleet sizes M.
    iterations : int
        Iterations per run (>= 2; iteration 0 is not timed, see the module docstring).
    repeats : int
        Runs per (M, mode); serial and parallel runs alternate.
    parallel : int or None
        Threads of the parallel map (``simulate_mpcc(parallel=...)``); None: serial only.
    seed : int
        Seed of the initial positions.
    horizon : int
        MPC horizon N.
    timeout : float
        Seconds after which a run is killed as hung (each run is a child process).
        After a hang at iteration k, the later runs of that M stop after the k
        iterations that finished, so the same iterations are timed in every mode.

    Returns
    -------
    dict
        ``sizes`` (per M: ``iteration_ms`` median/p95, ``per_robot_ms``,
        ``solver_ms_per_iteration``, ``solver_share``, ``partition_ms``,
        ``solver_failures``, ``rescued_by_ipopt``, costs, ``hangs``, and for the
        parallel map ``parallel_iteration_ms``, ``parallel_speedup``,
        ``parallel_bit_identical``, ``parallel_cpu_over_wall``), ``exponent`` (least-squares a of median
        time ~ M^a), ``growth``.
    """
    if iterations < 2:
        raise ValueError(f"iterations must be >= 2 (iteration 0 is not timed), got {iterations}")
    backend = _fast_backend()
    modes = [None] + ([parallel] if parallel else [])
    times = {(M, p): [] for M in sizes for p in modes}
    cpu_wall = {(M, p): [0.0, 0.0] for M in sizes for p in modes}
    done = {}
    hangs = {M: [] for M in sizes}
    K = {M: iterations for M in sizes}
    for rep in range(repeats):
        for M in sizes:
            for p in (modes if rep % 2 == 0 else modes[::-1]):
                run_ = _run_fleet(M, K[M], backend, p, seed, horizon, timeout)
                times[(M, p)].extend(run_["iteration_s"])
                cpu_wall[(M, p)][0] += run_["cpu_s"]
                cpu_wall[(M, p)][1] += run_["wall_s"]
                if run_["hung"]:
                    hangs[M].append({"repeat": rep, "parallel": p, "hung_in_iteration": run_["completed"],
                                     "iterations_requested": K[M], "killed_after_s": timeout})
                    K[M] = max(2, run_["completed"])
                elif run_["done"] is not None:
                    done[(M, p)] = {**run_["done"], "iteration_s": run_["iteration_s"]}
    out = {"backend": backend, "horizon": horizon, "iterations_per_run": iterations,
           "repeats": repeats, "seed": seed, "area_per_robot": AREA_PER_ROBOT,
           "square_side": {str(M): float(np.sqrt(M * AREA_PER_ROBOT)) for M in sizes},
           "mpc_options": "mpcc.experiments.paper.PAPER_MPC_OPTIONS + fatrop.linsol_lu_fact_tol 1e-3 (fleet_options)",
           "timed": "wall time between the ends of consecutive iterations (simulate_mpcc "
                    "callback), iterations 1..K-1 of every run: all solves, model steps, exact "
                    "partition, gate, bookkeeping; no solver build, no cold iteration 0",
           "sizes": {}}
    for M in sizes:
        if not times[(M, None)]:
            out["sizes"][str(M)] = {"error": "no iteration timed", "hangs": hangs[M]}
            continue
        it = _stats(times[(M, None)], 1e3)
        c, w = cpu_wall[(M, None)]
        entry = {"iteration_ms": it, "per_robot_ms": it["median"] / M, "hangs": hangs[M],
                 "cpu_over_wall": c / w if w > 0 else None,
                 "iterations_timed_per_run": K[M] - 1}
        d = done.get((M, None))
        if d is not None:
            solver = np.asarray(d["solver_s_per_iteration"][1:])
            entry.update({
                "solver_ms_per_iteration": _stats(solver, 1e3),
                # same run, same iterations: solver time over loop time
                "solver_share": float(solver.sum() / np.sum(d["iteration_s"])),
                "solve_ms": _stats(d["solve_ms"]),
                "partition_ms": _stats(d["partition_ms"]),
                **{k: d[k] for k in ("solver_failures", "rescued_by_ipopt", "updates",
                                     "initial_cost", "final_cost")},
                "initial_cost_per_robot": d["initial_cost"] / M,
                "final_cost_per_robot": d["final_cost"] / M,
            })
        if parallel and times[(M, parallel)]:
            pit = _stats(times[(M, parallel)], 1e3)
            entry["parallel_threads"] = int(min(parallel, M))
            entry["parallel_iteration_ms"] = pit
            entry["parallel_speedup"] = it["median"] / pit["median"]
            c, w = cpu_wall[(M, parallel)]
            # CPU time over wall time of the timed iterations: about 1 means the threads
            # did not run at the same time
            entry["parallel_cpu_over_wall"] = c / w if w > 0 else None
            pd = done.get((M, parallel))
            if d is not None and pd is not None:
                entry["parallel_bit_identical"] = d["states_sha256"] == pd["states_sha256"]
        out["sizes"][str(M)] = entry
    timed = [M for M in sizes if "iteration_ms" in out["sizes"][str(M)]]
    med = np.array([out["sizes"][str(M)]["iteration_ms"]["median"] for M in timed])
    if len(timed) >= 2:
        a, _ = np.polyfit(np.log(np.asarray(timed, float)), np.log(med), 1)
        out["exponent"] = float(a)
        out["growth"] = {f"{timed[j + 1]}/{timed[j]}": {"time_ratio": float(med[j + 1] / med[j]),
                                                         "linear_would_be": timed[j + 1] / timed[j]}
                         for j in range(len(timed) - 1)}
    out["cpu_count"] = os.cpu_count()
    return out


# ----------------------------------------------------------------------------
def _quick_default(quick):
    return os.environ.get("MPCC_FAST") == "1" if quick is None else bool(quick)


def run(quick=None):
    """Every figure of issue 5 targets 2 and 4, with the machine and the date.

    Parameters
    ----------
    quick : bool, optional
        Smoke-test sizes (10-iteration reproduction, one repeat, M = 4 and 25,
        3 iterations).  None: ``MPCC_FAST=1`` in the environment decides.

    Returns
    -------
    dict
        ``machine``, ``quick``, ``reproduction`` (target 2, see
        :func:`reproduction`), ``fleets`` (target 4, see :func:`fleets`) and
        ``targets``: for each target its measured figure, its baseline and
        whether it is met.
    """
    quick = _quick_default(quick)
    # imports and the loading of the solver plugins outside every timing
    mpcc.simulate_mpcc, mpcc.partition  # noqa: B018
    for backend in (_fast_backend(), REFERENCE_BACKEND):
        _build_time(backend, 20)
    out = {"machine": machine(), "quick": quick}
    t0 = time.perf_counter()
    if quick:
        out["reproduction"] = reproduction(repeats=1, iterations=10)
        out["fleets"] = fleets(sizes=(4, 25), iterations=3, repeats=1)
    else:
        out["reproduction"] = reproduction(repeats=3, iterations=100)
        out["fleets"] = fleets(sizes=FLEET_SIZES, iterations=10, repeats=2)
    out["wall_time_s"] = time.perf_counter() - t0
    rep, fl = out["reproduction"], out["fleets"]
    fast, ref = rep["fast_backend"], rep["reference_backend"]
    full = rep["iterations"] == 100  # the targets speak of the 100-iteration reproduction
    targets = {
        "2_reproduction_ratio": {
            "measured": rep["ratio_median"], "target": TARGETS["reproduction_ratio"],
            "fast_median_s": rep[fast]["wall_s"]["median"], "fast_p95_s": rep[fast]["wall_s"]["p95"],
            "baseline": f"{ref} reproduction", "baseline_median_s": rep[ref]["wall_s"]["median"],
            "baseline_p95_s": rep[ref]["wall_s"]["p95"],
            "met": full and rep["ratio_median"] <= TARGETS["reproduction_ratio"]},
        "2_reproduction_wall_s": {
            "measured": rep[fast]["wall_s"]["median"], "target": TARGETS["reproduction_wall_s"],
            "met": full and rep[fast]["wall_s"]["median"] <= TARGETS["reproduction_wall_s"]},
        "2_same_end": {"cost_difference": rep["cost_difference"],
                       "target": TARGETS["cost_difference"], "same_grid": rep["same_grid"],
                       "fast_failures": rep[fast]["solver_failures"],
                       "reference_failures": rep[ref]["solver_failures"], "met": full and rep["same_end"]},
    }
    sizes = fl["sizes"]
    largest = max(sizes, key=int)
    entry = sizes[largest]
    timed = "iteration_ms" in entry
    targets["4_fleet_iteration_ms"] = {
        "M": int(largest), "measured": entry["iteration_ms"]["median"] if timed else None,
        "p95": entry["iteration_ms"]["p95"] if timed else None,
        "target": TARGETS["fleet100_iteration_ms"], "hangs": entry.get("hangs"),
        "met": bool(timed and int(largest) == 100 and not entry.get("hangs")
                    and entry["iteration_ms"]["median"] <= TARGETS["fleet100_iteration_ms"])}
    if "exponent" in fl:
        targets["4_growth_exponent"] = {"measured": fl["exponent"], "target": "about 1 (linear)",
                                        "met": bool(abs(fl["exponent"] - 1.0) <= 0.2)}
    if "parallel_speedup" in entry:
        targets["4_parallel_speedup"] = {
            "M": int(largest), "measured": entry["parallel_speedup"],
            "threads": entry["parallel_threads"], "cpu_count": os.cpu_count(),
            "baseline": "serial run, same M, same repeat", "serial_median_ms": entry["iteration_ms"]["median"],
            "parallel_median_ms": entry["parallel_iteration_ms"]["median"],
            "parallel_p95_ms": entry["parallel_iteration_ms"]["p95"],
            "bit_identical": entry.get("parallel_bit_identical"),
            "serial_cpu_over_wall": entry.get("cpu_over_wall"),
            "parallel_cpu_over_wall": entry.get("parallel_cpu_over_wall")}
    out["targets"] = targets
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", default=None,
                    help="smoke-test sizes (also MPCC_FAST=1)")
    ap.add_argument("--fleet-worker", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.fleet_worker is not None:
        _fleet_worker(*json.loads(args.fleet_worker))
        sys.exit(0)
    json.dump(run(quick=args.quick), sys.stdout, indent=2)
    print()
