"""Where the paper run's solver work comes from (issue 19): every fatrop solve recorded and replayed.

``record(options)`` runs Section 6 (``mpcc.paper_setup()``, 100 iterations) with the given MPC
options and records every fatrop attempt: its start ``z0``, its parameters, the reference and
the previous solve's reference, the iterations and the solution.  ``summary(records)`` splits
the solves into *jumps* (the gate moved the reference since the previous solve) and *still*
solves, with the iteration histogram and, for the still solves, how far the solution lies from
the shifted warm start.  ``replay(records, controller, fatrop)`` re-solves every recorded problem
from its recorded start with other fatrop options: the same problems, so the iterations and
the solutions compare one to one (a closed loop with other options is another run, whose end
game decides its iteration count).

``python benchmarks/solver_work.py [--cases default,paper,no-rate] [--variants JSON] [--repeats 3]``
prints one JSON line per case (the closed loop's figures, the split, the replayed time per
fatrop iteration, median over ``--repeats`` interleaved passes) and one per option variant
(replayed on the defaults' records: iterations, solves whose solution moved by more than 1e-6,
time).  Not part of ``make bench``.  Findings: ``docs/backend_notes.md``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import time
import warnings

import numpy as np

import mpcc
from mpcc._casadi import Buffered
from mpcc.control import backends

CASES = {"default": {}, "paper": dict(mpcc.MPCOptions.PAPER), "no-rate": {"input_rate_weight": 0.0}}
"""MPC options over the paper's: the defaults, the paper's cost (5), the defaults without the rate cost
(no previous-input state)."""

VARIANTS = {"mu_init 1e-8": {"mu_init": 1e-8}, "mu_init 1e-5": {"mu_init": 1e-5},
            "bound_push 1e-6": {"bound_push": 1e-6}, "kappa_wmin 0.1": {"kappa_wmin": 0.1},
            "kappa_wplusem 10": {"kappa_wplusem": 10.0}, "max_soc 0": {"max_soc": 0},
            "tol 1e-7": {"tol": 1e-7}}
"""fatrop options replayed on the defaults' solves (each against fatrop as the backend sets it)."""

MOVED = 1e-6
"""A replayed solution farther than this (max norm) from the recorded one counts as moved."""


@contextlib.contextmanager
def _recording(records):
    """Record every :meth:`ExactNLP.attempt` (and the previous reference of its solve) into ``records``."""
    attempt, solve = backends.ExactNLP.attempt, backends.ExactNLP.solve
    state = {}

    def solve_rec(self, x0, reference, warm_start, parameters):
        state["previous"] = None if warm_start is None else np.array(warm_start.reference, dtype=float)
        return solve(self, x0, reference, warm_start, parameters)

    def attempt_rec(self, z_init, lam_g, lam_x, parameters, x0, reference):
        out = attempt(self, z_init, lam_g, lam_x, parameters, x0, reference)
        state["controller"] = self.controller
        buf = self.solvers.buffers[self.name]
        records.append({"z0": np.array(z_init, dtype=float), "p": np.array(parameters, dtype=float),
                        "reference": np.array(reference, dtype=float), "previous": state.get("previous"),
                        "iterations": int(out[3]), "z": buf.outputs["x"].copy(), "f": float(buf.outputs["f"][0]),
                        "ok": out[0] is not None,
                        "backend": self.name})
        return out

    backends.ExactNLP.attempt, backends.ExactNLP.solve = attempt_rec, solve_rec
    try:
        yield state
    finally:
        backends.ExactNLP.attempt, backends.ExactNLP.solve = attempt, solve


def record(overrides=None, iterations=100):
    """The paper run with ``overrides`` on its MPC options, every fatrop attempt recorded.

    Parameters
    ----------
    overrides : dict, optional
        :class:`mpcc.MPCOptions` fields over ``paper_setup().mpc_options``.
    iterations : int

    Returns
    -------
    result : FleetResult
    records : list of dict
        Per attempt: ``z0`` (n_z,), ``p`` (n_p,), ``reference`` (2,), ``previous`` (2,) or None,
        ``iterations``, ``z`` (n_z,) the solver's point, ``f`` its cost, ``ok``, ``backend``.
    controller : TrackingMPC
        The controller that solved them (its ``ocp`` is the recorded problem).
    wall : float
        Seconds.
    """
    s = mpcc.paper_setup()
    options = s.mpc_options.replace(**(overrides or {}))
    records = []
    with warnings.catch_warnings(), _recording(records) as state:
        warnings.simplefilter("ignore")
        t0 = time.perf_counter()
        result = mpcc.simulate_mpcc(s.model, s.x0, s.region, density=s.density, iterations=iterations,
                                    horizon=s.horizon, progress=False, optimal_cost=s.optimal_cost,
                                    mpc_options=options)
        wall = time.perf_counter() - t0
    return result, records, state.get("controller"), wall


def summary(records):
    """The solves split into reference jumps and still solves.

    Parameters
    ----------
    records : list of dict
        From :func:`record`.

    Returns
    -------
    dict
        ``iterations`` (total), ``histogram`` (solves per iteration count, the last bin 12+),
        ``first`` (iterations of the solves without a warm start), ``jumps`` and ``still``
        (``solves``, ``iterations``), ``still_far`` (still solves whose solution lies more than
        1e-2 from their start, max norm: the plan re-optimised although nothing moved) and
        their ``still_far_iterations``.
    """
    its = np.array([r["iterations"] for r in records], dtype=int)
    first = [r for r in records if r["previous"] is None]
    warm = [r for r in records if r["previous"] is not None]
    jump = [r for r in warm if np.any(r["reference"] != r["previous"])]
    still = [r for r in warm if not np.any(r["reference"] != r["previous"])]
    far = [r for r in still if np.max(np.abs(r["z"] - r["z0"])) > 1e-2]
    total = lambda rs: int(sum(r["iterations"] for r in rs))  # noqa: E731
    return {"iterations": int(its.sum()), "median": float(np.median(its)) if its.size else 0.0,
            "histogram": np.bincount(np.minimum(its, 12), minlength=13).tolist(),
            "first": total(first), "jumps": {"solves": len(jump), "iterations": total(jump)},
            "still": {"solves": len(still), "iterations": total(still)},
            "still_far": len(far), "still_far_iterations": total(far)}


def replay(records, controller, fatrop=None):
    """Re-solve every recorded fatrop problem from its recorded start with fatrop options ``fatrop``.

    Parameters
    ----------
    records : list of dict
        From :func:`record` (only the fatrop attempts are replayed).
    controller : TrackingMPC
        The controller of the records.
    fatrop : dict, optional
        fatrop options over those of :func:`mpcc.control.backends.solver_options`.

    Returns
    -------
    dict
        ``iterations`` (list, per record), ``moved`` (records whose solution moved by more
        than :data:`MOVED`), ``moved_cost`` (their cost minus the recorded one), ``failed``,
        ``time`` (seconds in the solver), ``calls`` (evaluations of the cost, the constraints
        and the Hessian).
    """
    ocp = controller.ocp
    opts = backends.solver_options("fatrop", ocp, controller.model, controller.options)
    opts["fatrop"].update(fatrop or {})
    import casadi as ca

    buf = Buffered(ca.nlpsol("replay", "fatrop", ocp.nlp, opts),
                   {"lbx": ocp.lbx, "ubx": ocp.ubx, "lbg": ocp.lbg, "ubg": ocp.ubg})
    its, moved, failed, spent, calls, dcost = [], 0, 0, 0.0, {}, []
    for r in records:
        if r["backend"] != "fatrop":
            continue
        np.copyto(buf.inputs["x0"], r["z0"])
        np.copyto(buf.inputs["p"], r["p"])
        t0 = time.perf_counter()
        buf.run()
        spent += time.perf_counter() - t0
        stats = buf.stats()
        its.append(int(stats["iter_count"]))
        # the buffer's counters run on over its calls (a new buffer here): the last value is the total
        calls = {key: int(stats.get(key, 0)) for key in ("n_call_nlp_f", "n_call_nlp_g", "n_call_nlp_hess_l")}
        failed += not stats.get("success", False)
        if np.max(np.abs(buf.outputs["x"] - r["z"])) > MOVED:
            moved += 1
            dcost.append(float(buf.outputs["f"][0]) - r["f"])
    return {"iterations": its, "moved": moved, "failed": failed, "time": spent, "calls": calls,
            "moved_cost": dcost}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--variants", default=None, help="JSON {name: {fatrop option: value}} (default: VARIANTS)")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    cases = [c.strip() for c in args.cases.split(",") if c.strip()]
    unknown = sorted(set(cases) - set(CASES))
    if unknown:
        raise SystemExit(f"unknown case(s) {unknown}; known: {sorted(CASES)}")
    variants = VARIANTS if args.variants is None else json.loads(args.variants)
    load = os.getloadavg()
    recorded = {}
    for case in cases:
        result, records, controller, wall = record(CASES[case])
        recorded[case] = (records, controller)
        print(json.dumps({"case": case, "wall_s": round(wall, 3),
                          "solve_s": round(float(np.sum(result.solve_times)), 3),
                          "H_times_24": float(result.costs[-1]) * 24, **summary(records)}), flush=True)
    per_iteration, calls = {case: [] for case in cases}, {}
    for _ in range(args.repeats):                     # interleaved passes: the load hits every case alike
        for case in cases:
            out = replay(*recorded[case])
            per_iteration[case].append(out["time"] / max(sum(out["iterations"]), 1))
            n = max(sum(out["iterations"]), 1)
            calls[case] = {k.replace("n_call_nlp_", "") + "_per_iteration": round(v / n, 2) for k, v in out["calls"].items()}
    for case in cases:
        print(json.dumps({"case": case, "replayed_us_per_iteration": round(1e6 * float(np.median(per_iteration[case])), 1),
                          "n_z": int(recorded[case][1].ocp.lbx.size), **calls[case]}), flush=True)
    if "default" in recorded and variants:
        base = replay(*recorded["default"])
        print(json.dumps({"variant": "fatrop as set", "iterations": sum(base["iterations"]), "moved": base["moved"],
                          "failed": base["failed"], "time_s": round(base["time"], 3)}), flush=True)
        for name, fat in variants.items():
            out = replay(*recorded["default"], fatrop=fat)
            print(json.dumps({"variant": name, "fatrop": fat, "iterations": sum(out["iterations"]),
                              "moved": out["moved"], "moved_cost": [float(f"{d:.2g}") for d in out["moved_cost"]],
                              "failed": out["failed"], "time_s": round(out["time"], 3)}),
                  flush=True)
    print(json.dumps({"load_before": load, "load_after": os.getloadavg()}))


if __name__ == "__main__":
    main()
