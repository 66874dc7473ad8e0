"""Benchmark of issue 12: speed without hangs (worker processes, fleets of 4-400, RTI, tails, hexagon).

Every figure is measured side by side in ONE run, the things compared interleaved;
the machine is small (2 cores) and shared, so medians and ratios are what count.

* ``fleets``: one iteration of Algorithm 1 (wall time between the ends of two
  consecutive iterations, taken in ``simulate_mpcc``'s callback; iteration 0,
  the cold start, is not timed) for M = 4, 25, 100, 400 bicycles (the fleets of
  ``bench_fleet.py``: one unit of area per robot, seed 0, paper options with the
  large-fleet fatrop setting, N = 20), for

  - ``ipopt`` serial: the reference backend, the baseline of the targets;
  - ``fatrop`` serial, in-process;
  - ``fatrop`` with ``workers=1`` and ``workers=W`` (W = usable cores), the
    worker processes of :mod:`mpcc.fleet.workers` (time limit 10 s per solve);
  - ``rti`` (the real-time iteration backend) when this mpcc has it.

  Reported per M and mode: median / p95 iteration ms, ms per robot, and the
  worker events (kills).  Targets: M = 100 fatrop with workers <= 0.2 x IPOPT;
  worker speed-up (workers=1 / workers=W) >= 1.7 at M = 100; growth exponent.
  Runs bounded by the worker pool's time limit cannot hang; the in-process runs
  (IPOPT, fatrop serial) are those of today and could (fatrop 1.1.8), so M >= 100
  in-process fatrop runs use the large-fleet fatrop setting.
* ``hexagon``: the general case of issue 12 (``hexagon_case.py``: six bicycles,
  irregular hexagon, Gaussian mixture, 300 iterations): ``simulate_mpcc`` with
  the defaults of the day the issue was filed (IPOPT, ``norm_epsilon = 1e-5``),
  IPOPT with today's smoothing, today's defaults (no backend given: fatrop) and
  ``workers="auto"``, with the end compared to Lloyd's (H within 2 %, every
  robot within 0.02 of its centroid).
* ``batched``: item 1, the M = 100 fleet's solves of one iteration as one mapped
  CasADi call (``Function.map``) against the per-robot loop, bit-identity checked.
* ``tails``: the solves right after a gate update in the paper reproduction
  (each backend's own recorded run, replayed), each solved from the old start
  (the shifted previous plan) and the new one (``JumpStartMPC`` here: the
  plan moved by the reference step), interleaved: iterations and ms (median,
  p95, max), failures, cost differences (another local optimum), and the closed
  loop with each start (its end).  Target ``12_tails_<backend>``: the new p95 and
  max iterations both below the old ones.

``MPCC_FAST=1`` (or ``--quick``): a smoke test (M = 4, 9, 3 iterations; 3 hexagon
iterations; a 10-iteration reproduction and tails), figures not comparable with the
targets, every ``met`` false.
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import sys
import time

import numpy as np

import mpcc
from mpcc.experiments.paper import PAPER_MPC_OPTIONS, paper_setup

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

from hexagon_case import hexagon_case

SIZES = (4, 25, 100, 400)
TARGETS = {"fleet100_ratio_to_ipopt": 0.2, "worker_speedup": 1.7, "hexagon_ratio": 0.2,
           "hexagon_cost_rel": 0.02, "hexagon_centroid": 0.02}


def _stats(samples, scale=1.0):
    s = scale * np.asarray(samples, dtype=float)
    if s.size == 0:
        return None
    return {"median": float(np.median(s)), "mean": float(s.mean()), "p95": float(np.percentile(s, 95)),
            "min": float(s.min()), "max": float(s.max()), "n": int(s.size)}


def _cores():
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def fleet_setup(M, seed=0):
    """Square of side sqrt(M), M bicycles uniform (seed) at least 0.05 from the walls."""
    side = float(np.sqrt(M))
    rng = np.random.default_rng(seed)
    x0 = np.zeros((M, 4))
    x0[:, :2] = rng.uniform(0.05, side - 0.05, (M, 2))
    return mpcc.ConvexPolygon.box(0.0, 0.0, side, side), x0


def _fleet_options():
    options = copy.deepcopy(PAPER_MPC_OPTIONS)
    options["solver_options"] = {**options.get("solver_options", {}), "fatrop.linsol_lu_fact_tol": 1e-3}
    return options


def _has_rti():
    import casadi

    from mpcc.control.options import BACKENDS

    return "rti" in BACKENDS and casadi.has_conic("hpipm")


def run_fleet(M, backend, workers, iterations, seed=0):
    """One timed fleet run; dict with iteration_ms samples, events, end state."""
    region, x0 = fleet_setup(M, seed)
    stamps = []
    t0 = time.perf_counter()
    res = mpcc.simulate_mpcc(mpcc.Bicycle(), x0, region, iterations=iterations, horizon=20,
                             backend=backend, progress=False, workers=workers,
                             callback=lambda k, view: stamps.append(time.perf_counter()),
                             **_fleet_options())
    wall = time.perf_counter() - t0
    return {"iteration_ms": (1e3 * np.diff(stamps)).tolist(), "wall_s": wall,
            "events": res.metadata.get("worker_events", []),
            "failures": int((~res.success).sum()), "fallbacks": int(res.fallback.sum()),
            "states": res.states}


def fleets(sizes=SIZES, iterations=6, repeats=1):
    cores = _cores()
    modes = [("ipopt", None), ("fatrop", None), ("fatrop", 1), ("fatrop", cores)]
    if _has_rti():
        modes.append(("rti", cores))
    out = {"sizes": {}, "cores": cores, "modes": [f"{b}/{w or 'serial'}" for b, w in modes]}
    for M in sizes:
        samples = {m: [] for m in out["modes"]}
        extra = {m: {"events": [], "failures": 0, "fallbacks": 0} for m in out["modes"]}
        ends = {}
        its = iterations if M <= 100 else 3
        for rep in range(repeats):
            order = modes if rep % 2 == 0 else modes[::-1]
            for backend, workers in order:
                key = f"{backend}/{workers or 'serial'}"
                r = run_fleet(M, backend, workers, its)
                samples[key] += r["iteration_ms"]
                extra[key]["events"] += r["events"]
                extra[key]["failures"] += r["failures"]
                extra[key]["fallbacks"] += r["fallbacks"]
                ends[key] = r["states"]
        entry = {"iterations": its}
        for key in out["modes"]:
            st = _stats(samples[key])
            entry[key] = {"iteration_ms": st, "per_robot_ms": st["median"] / M if st else None,
                          **extra[key]}
        ref = entry["ipopt/serial"]["iteration_ms"]["median"]
        for key in out["modes"]:
            entry[key]["ratio_to_ipopt"] = entry[key]["iteration_ms"]["median"] / ref
        w1, wn = entry["fatrop/1"]["iteration_ms"]["median"], entry[f"fatrop/{cores}"]["iteration_ms"]["median"]
        entry["worker_speedup"] = w1 / wn
        entry["workers_bit_identical_to_serial"] = bool(
            np.array_equal(ends["fatrop/serial"], ends[f"fatrop/{cores}"])
            and not entry[f"fatrop/{cores}"]["events"])
        out["sizes"][str(M)] = entry
    Ms = np.array([int(m) for m in out["sizes"]], float)
    if len(Ms) >= 2:
        for key in out["modes"]:
            t = np.array([out["sizes"][str(int(m))][key]["iteration_ms"]["median"] for m in Ms])
            out.setdefault("exponent", {})[key] = float(np.polyfit(np.log(Ms), np.log(t), 1)[0])
    return out


def hexagon(iterations=300, lloyd_iterations=2000):
    """The defaults of the day issue 12 was filed against today's, on the hexagon case.

    ``filed``: IPOPT with ``norm_epsilon = 1e-5``, the defaults then (the 34 s of
    the issue); ``ipopt``: IPOPT with today's other defaults (the norm smoothing
    relative to the region, issue 10); ``default``: no backend or option given
    (fatrop, every solve bounded in time); ``workers``: the same in worker
    processes (``workers="auto"``).  Ends against Lloyd's.
    """
    model, x0, region, density = hexagon_case()
    lloyd = mpcc.lloyd(x0[:, :2], region, density, iterations=lloyd_iterations, tol=1e-13)
    h_star = float(lloyd.costs[-1])
    out = {"iterations": iterations, "lloyd_cost": h_star}
    runs = {"filed": {"backend": "ipopt", "norm_epsilon": 1e-5}, "ipopt": {"backend": "ipopt"},
            "default": {}, "workers": {"workers": "auto"}}
    for name, kw in runs.items():
        t0 = time.perf_counter()
        res = mpcc.simulate_mpcc(model, x0, region, density=density, iterations=iterations,
                                 progress=False, **kw)
        wall = time.perf_counter() - t0
        s = res.summary()
        first = res.solve_times[:5].max(axis=1)
        out[name] = {"options": {k: str(v) for k, v in kw.items()}, "wall_s": wall,
                     "backend": s["backend"], "final_cost": s["final_cost"],
                     "cost_rel_to_lloyd": s["final_cost"] / h_star - 1.0,
                     "max_distance_to_centroid": s["max_distance_to_centroid"],
                     "first_iterations_slowest_solve_ms": (1e3 * first).tolist(),
                     "solve_ms": _stats(res.solve_times.ravel(), 1e3),
                     "solver_iterations": _stats(res.solver_iterations.ravel()),
                     "solver_failures": s["solver_failures"],
                     "worker_events": res.metadata.get("worker_events", [])}
    for name in ("ipopt", "default", "workers"):
        out[name]["ratio_to_filed"] = out[name]["wall_s"] / out["filed"]["wall_s"]
    out["ratio"] = out["default"]["ratio_to_filed"]
    n = out["default"]
    out["same_end"] = bool(abs(n["cost_rel_to_lloyd"]) <= TARGETS["hexagon_cost_rel"]
                           and n["max_distance_to_centroid"] <= TARGETS["hexagon_centroid"])
    return out


def batched(M=100, iteration=3, repeats=5):
    """Item 1: the fleet's solves as one mapped CasADi call against the per-robot loop.

    The problems are those of iteration ``iteration`` of the M-robot fleet (fatrop,
    the large-fleet setting): each robot's (initial guess, parameters) is built as
    :meth:`TrackingMPC.solve` builds it, then solved (a) robot by robot through the
    controller's buffered solver, as the fleet does, and (b) in one call of
    ``solver.map(M, "serial")`` with the bounds shared; interleaved, ``repeats``
    times.  Reported: the medians, their ratio, and whether the solutions are bit
    for bit the same.
    """
    from mpcc._casadi import Buffered

    region, x0 = fleet_setup(M)
    opts = _fleet_options()
    model = mpcc.Bicycle().with_region(region)
    mpc = mpcc.TrackingMPC(model, horizon=20, backend="fatrop", **opts)
    res = mpcc.simulate_mpcc(mpcc.Bicycle(), x0, region, iterations=iteration + 1, horizon=20,
                             backend="fatrop", progress=False, time_limit=np.inf, **opts)
    prev = [None] * M
    for k in range(iteration):  # the warm starts of iteration k, rebuilt by replaying the run
        prev = [mpc.solve(res.states[k, i], res.references[k, i], warm_start=prev[i]) for i in range(M)]
    X, R = res.states[iteration], res.references[iteration]
    guesses = [mpc.initial_guess(X[i], prev[i]) for i in range(M)]
    P = [mpc.parameters(X[i], R[i]) for i in range(M)]
    buf, solver, o = mpc.exact.solvers.buffer("fatrop"), mpc.exact.solvers.solvers["fatrop"], mpc.ocp
    shared = [j for j, n in enumerate(solver.name_in()) if n in ("lbx", "ubx", "lbg", "ubg")]
    mapped = Buffered(solver.map("fleet", "serial", M, shared, []),
                      {"lbx": o.lbx, "ubx": o.ubx, "lbg": o.lbg, "ubg": o.ubg})
    for name, j in (("x0", 0), ("lam_g0", 1), ("lam_x0", 2)):
        mapped.inputs[name][:] = np.concatenate([g[j] for g in guesses])
    mapped.inputs["p"][:] = np.concatenate(P)

    def loop():
        out = []
        for (z, lg, lx), p in zip(guesses, P):
            ins = buf.inputs
            ins["x0"][:], ins["p"][:], ins["lam_g0"][:], ins["lam_x0"][:] = z, p, lg, lx
            buf.run()
            out.append(buf.outputs["x"].copy())
        return np.array(out)

    def one_call():
        mapped.run()
        return mapped.outputs["x"].reshape(M, -1).copy()

    t_loop, t_map = [], []
    for rep in range(repeats):
        for f, ts in ((loop, t_loop), (one_call, t_map))[::1 if rep % 2 == 0 else -1]:
            t0 = time.perf_counter()
            z = f()
            ts.append(time.perf_counter() - t0)
            if f is loop:
                z_loop = z
            else:
                z_map = z
    return {"M": M, "iteration": iteration, "loop_ms": _stats(t_loop, 1e3), "mapped_ms": _stats(t_map, 1e3),
            "ratio": float(np.median(t_map) / np.median(t_loop)),
            "bit_identical": bool(np.array_equal(z_loop, z_map))}


def _grid_distance(positions, grid):
    d = np.linalg.norm(positions[:, None, :] - grid[None, :, :], axis=2)
    return float(d.min(axis=1).max())


def reproduction(repeats=3, iterations=100, perturbed=0):
    """The paper's problem with each backend, interleaved: wall, per-solve times, end.

    For ``rti`` also what it gives up, measured: the closed loop's end (H(100) /
    optimum, max distance to the 2 x 2 grid), fallbacks, and, every 5th iteration,
    the cost of its plan over the cost of an exact (cold) solve of the very same
    problem (state, reference) by fatrop, else IPOPT (a cold solve can land in
    another local optimum, so ratios below 1 occur), and the distance of the plan's
    final position from its artificial reference (the terminal constraint, which
    the real-time iteration meets only to first order); the number of its solves
    that were exact (a plan lagging its reference); and, with ``perturbed > 0``,
    its end from that many perturbed starts.
    """
    from mpcc.control.mpc import available_backends

    setup = paper_setup()
    grid = np.asarray(setup.optimal_positions, float)
    backends = [b for b in ("ipopt", "fatrop") if b in available_backends()]
    if _has_rti():
        backends.append("rti")
    walls = {b: [] for b in backends}
    last = {}
    for rep in range(repeats):
        for b in (backends if rep % 2 == 0 else backends[::-1]):
            t0 = time.perf_counter()
            res = mpcc.simulate_mpcc(setup.model, setup.x0, setup.region, iterations=iterations,
                                     horizon=20, backend=b, progress=False, **copy.deepcopy(PAPER_MPC_OPTIONS))
            walls[b].append(time.perf_counter() - t0)
            last[b] = res
    out = {"iterations": iterations, "repeats": repeats}
    for b in backends:
        res = last[b]
        out[b] = {"wall_s": _stats(walls[b]), "solve_ms": _stats(res.solve_times[1:].ravel(), 1e3),
                  "final_cost_over_optimum": float(res.costs[-1] / setup.optimal_cost),
                  "max_distance_to_grid": _grid_distance(res.positions[-1], grid),
                  "fallbacks": int(res.fallback.sum()), "failures": int((~res.success).sum())}
    for b in backends:
        out[b]["wall_ratio_to_ipopt"] = out[b]["wall_s"]["median"] / out["ipopt"]["wall_s"]["median"]
    if "rti" in backends:
        res = last["rti"]
        exact_backend = "fatrop" if "fatrop" in backends else "ipopt"
        model = setup.model.with_region(setup.region)
        exact = mpcc.TrackingMPC(model, horizon=20, backend=exact_backend, **copy.deepcopy(PAPER_MPC_OPTIONS))
        ratios, terminal = [], []
        for k in range(1, res.iterations, 5):
            for i in range(res.n_robots):
                if res.fallback[k, i]:
                    continue
                prev = _recorded_solution(exact, res, k - 1, i)
                sol = exact.solve(res.states[k, i], res.references[k, i], warm_start=prev)  # the same problem
                rti_cost = exact.plan_cost(*_plan_z(exact, res, k, i, previous=prev))
                ratios.append(rti_cost / max(sol.cost, 1e-12))
                terminal.append(float(np.linalg.norm(res.predictions[k, i, -1, :2]
                                                     - res.artificial_references[k, i])))
        out["rti"]["plan_cost_over_exact"] = _stats(ratios)
        out["rti"]["terminal_position_residual"] = _stats(terminal)
        out["rti"]["exact_backend"] = exact_backend
        out["rti"]["exact_solves"] = int(sum("exact solve" in st for st in res.statuses[1:].ravel()))
        if perturbed:
            out["rti"]["perturbed_starts"] = _perturbed_starts(setup, grid, perturbed, iterations)
    return out


def _perturbed_starts(setup, grid, n, iterations):
    """The rti end from n perturbed starts (positions + 0.02 N(0, 1), seeds 1..n): how robust it is."""
    ends = []
    for seed in range(1, n + 1):
        x0 = np.array(setup.x0, float)
        rng = np.random.default_rng(seed)
        x0[:, :2] = np.clip(x0[:, :2] + 0.02 * rng.standard_normal((len(x0), 2)), 0.02, 0.98)
        res = mpcc.simulate_mpcc(setup.model, x0, setup.region, iterations=iterations, horizon=20,
                                 backend="rti", progress=False, **copy.deepcopy(PAPER_MPC_OPTIONS))
        ends.append((float(res.costs[-1] / setup.optimal_cost), _grid_distance(res.positions[-1], grid)))
    H, d = np.array(ends).T
    return {"runs": n, "met": int(np.sum((H <= 1.002) & (d <= 0.01))), "final_cost_over_optimum_max": float(H.max()),
            "max_distance_to_grid_max": float(d.max())}


def _plan_z(mpc, res, k, i, previous=None):
    """(z, p) of the plan the run recorded for robot i at iteration k (for its cost).

    ``previous`` (an MPCSolution, e.g. :func:`_recorded_solution` of iteration k - 1) gives the
    input-rate and steady-state continuity terms their references, as in the run.
    """
    o = mpc.ocp
    z = np.zeros(o.nlp["x"].numel())
    z[o.idx_x] = res.predictions[k, i]
    z[o.idx_u] = res.planned_inputs[k, i]
    rb = res.artificial_references[k, i]
    w = np.concatenate([rb, np.zeros(o.nw - rb.size)])
    # the steady-state parameters s (heading, steering) are not recorded: take them from
    # the plan's last state, where x_N = x_bar(w) holds to first order
    w[rb.size:] = res.predictions[k, i, -1][rb.size:rb.size + o.nw - rb.size]
    z[o.idx_w] = w
    p = mpc.parameters(res.states[k, i], res.references[k, i], previous=previous)
    if o.idx_v is not None and o.idx_v.size:       # the previous-input states v_l = u_{l-1}
        u_prev = p[mpc.parameter_layout["u_prev"]]
        z[o.idx_v] = np.vstack([u_prev[None, :], res.planned_inputs[k, i]])[:, o.rated]
    return z, p


def _recorded_solution(mpc, res, k, i):
    """The run's plan of robot i at iteration k as an MPCSolution (a warm start of iteration k + 1)."""
    z, _ = _plan_z(mpc, res, k, i)
    return mpc.solution_from(z, res.states[k, i], res.references[k, i], "recorded", 0.0)


def jump_guess(mpc, z, step):
    """Move a shifted plan ``z`` (in place) by a reference step ``step`` (the start after a jump).

    The artificial reference (the position part of w) moves by the whole step,
    the predicted positions by ``k/N`` of it (x_0 stays): the start meets the
    terminal position constraint ``C x_N = C x_bar(w)`` again and its target
    cost is that of the old plan.  For a model without a steady-state map
    w = (x_bar, u_bar).  Measured here (``tails``), not adopted by TrackingMPC.
    """
    o, N, m = mpc.ocp, mpc.horizon, mpc.model
    dq = step @ m.C                      # (nx,) the step in state coordinates
    dw = np.zeros(o.nw)
    if m.steady_function is not None:
        dw[:m.n_pos] = step
    else:
        dw[:m.nx] = dq
    z[o.idx_w] += dw[None, :]
    z[o.idx_x] += (np.arange(N + 1) / N)[:, None] * dq[None, :]


class JumpStartMPC(mpcc.TrackingMPC):
    """TrackingMPC whose warm start after a reference jump is :func:`jump_guess` (``jump`` True).

    The shifted multipliers, which belong to the old reference, are dropped then.
    """

    jump = True
    _reference = None

    def solve(self, x0, reference, warm_start=None, cell=None):
        self._reference = np.asarray(reference, dtype=float)
        return super().solve(x0, reference, warm_start, cell)

    def initial_guess(self, x0, warm_start=None):
        z, lam_g, lam_x = super().initial_guess(x0, warm_start)
        if self.jump and warm_start is not None and self._reference is not None:
            step = self._reference - warm_start.reference
            if np.any(step):
                jump_guess(self, z, step)
                lam_g = lam_x = None
        return z, lam_g, lam_x


def _paper_run(backend, iterations, jump=False):
    """The paper reproduction, with :class:`JumpStartMPC` controllers if ``jump``."""
    setup = paper_setup()
    return mpcc.simulate_mpcc(setup.model, setup.x0, setup.region, iterations=iterations, horizon=20,
                              backend=backend, progress=False, mpc_options=copy.deepcopy(PAPER_MPC_OPTIONS),
                              controller_factory=JumpStartMPC if jump else None)


def _after_updates(backend, iterations):
    """The paper run of ``backend`` (old start) and its solves right after a gate update.

    The run is replayed (the recorded states and references, each robot warm-started
    from its previous replayed solution, the old start) to rebuild the warm start
    each of those solves had; returns (the run, [(x0, reference, previous plan)]).
    """
    setup = paper_setup()
    res = _paper_run(backend, iterations)
    mpc = mpcc.TrackingMPC(setup.model.with_region(setup.region), horizon=20, backend=backend,
                           **copy.deepcopy(PAPER_MPC_OPTIONS))
    problems, prev = [], [None] * res.n_robots
    for k in range(res.iterations):
        for i in range(res.n_robots):
            x, r = res.states[k, i], res.references[k, i]
            if k > 0 and res.updated[k - 1]:
                problems.append((x, r, prev[i]))
            prev[i] = mpc.solve(x, r, warm_start=prev[i])
    return res, problems


def _start_stats(rows):
    """Iterations and ms (median, p95, max) and failures of one start's solves."""
    a = np.asarray(rows, dtype=float).reshape(-1, 4)
    return {"iterations": _stats(a[:, 1]), "ms": _stats(a[:, 0]), "failures": int((a[:, 2] == 0).sum())}


def tails(iterations=100, repeats=3):
    """The solves right after a gate update in the paper reproduction, old start against new.

    For each backend, every solve right after a gate update in its recorded
    paper run (:func:`_after_updates`) is solved from the old start (the shifted
    previous plan and multipliers, the library's start) and from the new one
    (``JumpStartMPC`` here: the artificial reference moved by the reference
    step, the predicted positions along the ramp ``k/N`` of it, the multipliers
    dropped), interleaved problem by problem, ``repeats`` times (ms: the fastest of
    the repeats; iterations do not vary).  Reported: iterations and ms (median,
    p95, max), failures, the cost of the new start's optimum minus the old one's
    (max |difference|, how many differ by more than 1e-6, how many of those are
    lower), and the closed loop run with each start: its H(iterations), its
    relative difference and the iterations of its own after-update solves.
    """
    from mpcc.control.mpc import available_backends

    setup = paper_setup()
    out = {"iterations": iterations, "repeats": repeats}
    for b in [b for b in ("ipopt", "fatrop") if b in available_backends()]:
        res, problems = _after_updates(b, iterations)
        mpc = JumpStartMPC(setup.model.with_region(setup.region), horizon=20, backend=b,
                           **copy.deepcopy(PAPER_MPC_OPTIONS))
        rows = {"old": [[np.inf, 0, 1, 0.0] for _ in problems], "new": [[np.inf, 0, 1, 0.0] for _ in problems]}
        for rep in range(repeats):
            for j, (x, r, warm) in enumerate(problems):
                for start in (("old", "new") if (rep + j) % 2 == 0 else ("new", "old")):
                    mpc.jump = start == "new"
                    sol = mpc.solve(x, r, warm_start=warm)
                    row = rows[start][j]
                    row[0] = min(row[0], 1e3 * sol.solve_time)
                    row[1:] = [sol.iterations, float(sol.success), sol.cost]
        entry = {"problems": len(problems), **{k: _start_stats(v) for k, v in rows.items()}}
        dc = np.array([n[3] - o[3] for n, o in zip(rows["new"], rows["old"])])
        entry["cost_new_minus_old"] = {"max_abs": float(np.abs(dc).max()) if dc.size else 0.0,
                                       "other_local_optimum": int((np.abs(dc) > 1e-6).sum()),
                                       "of_which_lower": int((dc < -1e-6).sum())}
        entry["closed_loop"] = {}
        for start, run in (("old", res), ("new", _paper_run(b, iterations, jump=True))):
            after = np.zeros(run.iterations, bool)
            after[1:] = run.updated[:-1]
            entry["closed_loop"][start] = {"final_cost": float(run.costs[-1]),
                                           "iterations_after_update": _stats(run.solver_iterations[after]),
                                           "iterations_total": int(run.solver_iterations.sum())}
        cl = entry["closed_loop"]
        entry["closed_loop"]["end_rel_difference"] = abs(cl["new"]["final_cost"] / cl["old"]["final_cost"] - 1)
        out[b] = entry
    return out


def run(quick=None):
    """Issue-12 figures and targets (see the module docstring)."""
    quick = os.environ.get("MPCC_FAST") == "1" if quick is None else bool(quick)
    out = {"quick": quick, "cores": _cores(),
           "load_average_1min": os.getloadavg()[0] if hasattr(os, "getloadavg") else None,
           "note": "2-core machine shared with other agents: compare ratios measured in this run"}
    t0 = time.perf_counter()
    if quick:
        out["reproduction"] = reproduction(repeats=1, iterations=10)
        out["fleets"] = fleets(sizes=(4, 9), iterations=2)
        out["hexagon"] = hexagon(iterations=2, lloyd_iterations=20)
        out["batched"] = batched(M=9, iteration=1, repeats=1)
        out["tails"] = tails(iterations=10, repeats=1)
    else:
        out["reproduction"] = reproduction(repeats=2, iterations=100, perturbed=5)
        out["fleets"] = fleets(sizes=SIZES, iterations=8)
        out["hexagon"] = hexagon(iterations=300)
        out["batched"] = batched()
        out["tails"] = tails(iterations=100, repeats=3)
    out["wall_time_s"] = time.perf_counter() - t0
    fl, hx, rep = out["fleets"], out["hexagon"], out["reproduction"]
    cores = fl["cores"]
    big = fl["sizes"].get("100")
    targets = {}
    from mpcc.control.mpc import resolve_backend

    default = resolve_backend(None)  # what backend=None picks (the options' field stays None)
    targets["12_reproduction_default_ratio"] = {
        "measured": rep[default]["wall_ratio_to_ipopt"], "target": 0.25, "backend": default,
        "median_s": rep[default]["wall_s"]["median"], "baseline": "ipopt, same run",
        "baseline_median_s": rep["ipopt"]["wall_s"]["median"],
        "rti_ratio_to_ipopt": rep["rti"]["wall_ratio_to_ipopt"] if "rti" in rep else None,
        "met": (not quick) and rep[default]["wall_ratio_to_ipopt"] <= 0.25}
    if "rti" in rep:
        r = rep["rti"]
        targets["12_rti_paper"] = {
            "measured": r["solve_ms"]["median"], "target": "0.3 ms, H <= 1.002/24, grid <= 0.01",
            "solve_median_ms": r["solve_ms"]["median"], "solve_p95_ms": r["solve_ms"]["p95"],
            "target_solve_ms": 0.3, "final_cost_over_optimum": r["final_cost_over_optimum"],
            "target_cost": 1.002, "max_distance_to_grid": r["max_distance_to_grid"], "target_grid": 0.01,
            "exact_solves": r.get("exact_solves"), "perturbed_starts": r.get("perturbed_starts"),
            "baseline": f"{default} solve median {rep[default]['solve_ms']['median']:.3f} ms, same run",
            "met": (not quick) and r["solve_ms"]["median"] <= 0.3 and r["final_cost_over_optimum"] <= 1.002
                   and r["max_distance_to_grid"] <= 0.01}
    if big is not None:
        targets["12_fleet100_ratio_to_ipopt"] = {
            "measured": big[f"fatrop/{cores}"]["ratio_to_ipopt"], "target": TARGETS["fleet100_ratio_to_ipopt"],
            "fatrop_workers_median_ms": big[f"fatrop/{cores}"]["iteration_ms"]["median"],
            "baseline": "ipopt serial, same M, same run",
            "baseline_median_ms": big["ipopt/serial"]["iteration_ms"]["median"],
            "met": (not quick) and big[f"fatrop/{cores}"]["ratio_to_ipopt"] <= TARGETS["fleet100_ratio_to_ipopt"]}
        targets["12_worker_speedup_M100"] = {
            "measured": big["worker_speedup"], "target": TARGETS["worker_speedup"], "workers": cores,
            "baseline": "workers=1, same M, same run",
            "bit_identical_to_serial": big["workers_bit_identical_to_serial"],
            "met": (not quick) and big["worker_speedup"] >= TARGETS["worker_speedup"]}
        if "rti/" + str(cores) in big:
            targets["12_fleet100_rti_ms"] = {
                "measured": big[f"rti/{cores}"]["iteration_ms"]["median"], "target": "20 ms class",
                "baseline_ipopt_ms": big["ipopt/serial"]["iteration_ms"]["median"],
                "met": (not quick) and big[f"rti/{cores}"]["iteration_ms"]["median"] <= 20.0}
    if "exponent" in fl:
        targets["12_growth_exponent"] = {"measured": fl["exponent"][f"fatrop/{cores}"],
                                         "target": "about 1 (linear)", "by_mode": fl["exponent"],
                                         "baseline": "slope of log(median iteration) over log(M), M = 4..400",
                                         "met": None}
    targets["12_hexagon_ratio"] = {
        "measured": hx["ratio"], "target": TARGETS["hexagon_ratio"],
        "default_wall_s": hx["default"]["wall_s"],
        "baseline": "the defaults when issue 12 was filed (IPOPT, norm_epsilon 1e-5), same run",
        "baseline_wall_s": hx["filed"]["wall_s"], "ipopt_now_wall_s": hx["ipopt"]["wall_s"],
        "workers_wall_s": hx["workers"]["wall_s"], "same_end": hx["same_end"],
        "met": (not quick) and hx["same_end"] and hx["ratio"] <= TARGETS["hexagon_ratio"]}
    for b, t in out["tails"].items():
        if not isinstance(t, dict) or t.get("problems", 0) == 0:
            continue
        old, new = t["old"]["iterations"], t["new"]["iterations"]
        targets[f"12_tails_{b}"] = {
            "measured": new["p95"], "target": "p95 and max solver iterations below the old start's, adopted by TrackingMPC",
            "baseline": old["p95"], "baseline_is": "the old start (shifted plan), same problems, same run",
            "median_before": old["median"], "median_after": new["median"],
            "max_before": old["max"], "max_after": new["max"],
            "ms_p95_before": t["old"]["ms"]["p95"], "ms_p95_after": t["new"]["ms"]["p95"],
            "ms_max_before": t["old"]["ms"]["max"], "ms_max_after": t["new"]["ms"]["max"],
            "other_local_optimum": t["cost_new_minus_old"]["other_local_optimum"],
            "problems": t["problems"], "adopted": False,
            "improved": bool(new["p95"] < old["p95"] and new["max"] < old["max"]),
            "met": False}   # measured, not adopted (the library keeps the shifted plan)
    bt = out["batched"]
    targets["12_batched_call_ratio"] = {
        "measured": bt["ratio"], "target": "<= 0.9 (the issue measured 0.88: 87 -> 77 ms)",
        "baseline": f"per-robot loop of the same {bt['M']} solves, same run: {bt['loop_ms']['median']:.1f} ms",
        "bit_identical": bt["bit_identical"], "met": (not quick) and bt["bit_identical"] and bt["ratio"] <= 0.9}
    out["targets"] = targets
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", default=None)
    args = ap.parse_args()
    res = run(quick=args.quick)

    def clean(o):
        if isinstance(o, dict):
            return {k: clean(v) for k, v in o.items() if k != "states"}
        if isinstance(o, list):
            return [clean(v) for v in o]
        return o

    json.dump(clean(res), sys.stdout, indent=2)
    print()
