"""Issue 19's wall-time target: the paper's run now against the code before issue 19 (fd91640).

``paper_wall_ratio`` of ``bench_motion.py`` compares the defaults with ``MPCOptions.PAPER`` on
the *current* code; the issue's target ("a run takes no more than 1.2 x today's wall time")
compares with the code of the day the issue was filed, commit ``fd91640`` (the paper's cost,
no motion terms).  This script times ``mpcc.reproduce_paper(iterations=100, progress=False)``
(set-up, solver build, 100 iterations, the exact cost at every iterate) in child processes,
alternating the old checkout and this one (``PYTHONPATH`` selects the package; same
interpreter, same CasADi), ``--rounds`` times with ``--repeats`` timed runs per child after
one untimed warm-up run (imports, solver plugins).

``python benchmarks/paper_wall_history.py [--old fd91640 | --old-path DIR] [--new-path DIR] [--reference-update fixed-point]
[--rounds 4] [--repeats 2]`` prints one JSON line per child run and a summary line: medians of the wall
times, of the recorded solve times (``FleetResult.solve_times`` summed), their difference
(Python, geometry, build, bookkeeping), solver iterations, H(100) x 24, the ratio of the
wall medians and the load average before and after.  ``--old REV`` checks the revision out
in a temporary ``git worktree`` (removed afterwards).  Not part of ``make bench`` (not a
``bench_*.py``): it needs git and the old revision.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
BEFORE_ISSUE_19 = "fd91640"
"""The commit before issue 19's work (the paper's cost, no motion terms)."""


def child(repeats, iterations=100, rule=None):
    """Time ``repeats`` paper runs in this process (after a warm-up); one JSON line each.

    ``rule``: a ``reference_update`` of ``simulate_mpcc`` on the paper's set-up instead of
    ``reproduce_paper`` (the paper's gate).
    """
    import time
    import warnings

    warnings.simplefilter("ignore")
    import mpcc

    mpcc.reproduce_paper(iterations=2, progress=False)          # imports, solver plugins
    for _ in range(int(repeats)):
        t0 = time.perf_counter()
        if rule is None:
            res = mpcc.reproduce_paper(iterations=iterations, progress=False)
        else:
            s = mpcc.paper_setup()
            res = mpcc.simulate_mpcc(s.model, s.x0, s.region, s.density, iterations=iterations, progress=False,
                                     mpc_options=s.mpc_options, reference_update=rule)
        wall = time.perf_counter() - t0
        print(json.dumps({"package": os.path.dirname(mpcc.__file__), "wall_s": wall,
                          "solve_s": float(np.sum(res.solve_times)),
                          "solver_iterations": int(np.sum(res.solver_iterations)),
                          "median_iterations": float(np.median(res.solver_iterations)),
                          "H_times_24": float(res.costs[-1]) * 24}), flush=True)


def _run_child(path, repeats, iterations, rule=None):
    env = dict(os.environ, PYTHONPATH=path, OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "1"))
    out = subprocess.run([sys.executable, os.path.abspath(__file__), "--child", str(repeats),
                          "--iterations", str(iterations)] + ([] if rule is None else ["--reference-update", rule]),
                         env=env, capture_output=True, text=True, check=True, cwd=tempfile.gettempdir())
    return [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]


def compare(old_path, new_path=REPO, rounds=4, repeats=2, iterations=100, rule=None):
    """Alternate child runs of the old and the new checkout; the figures of both.

    Parameters
    ----------
    old_path, new_path : str
        Checkouts whose ``mpcc`` package is timed.
    rounds : int
        Old-new pairs of child processes.
    repeats : int
        Timed runs per child.
    iterations : int
    rule : str, optional
        ``reference_update`` of the new checkout's runs (None: ``reproduce_paper``, the gate).

    Returns
    -------
    dict
        ``old`` and ``new`` (lists of per-run dicts), ``summary`` (medians, ratio, load).
    """
    load_before = os.getloadavg()
    runs = {"old": [], "new": []}
    for _ in range(int(rounds)):
        for label, path in (("old", old_path), ("new", new_path)):
            for row in _run_child(path, repeats, iterations, rule if label == "new" else None):
                row["label"] = label
                runs[label].append(row)
                print(json.dumps(row), flush=True)
    summary = {"load_before": load_before, "load_after": os.getloadavg(), "rounds": rounds, "repeats": repeats}
    for label, rows in runs.items():
        wall = np.median([r["wall_s"] for r in rows])
        solve = np.median([r["solve_s"] for r in rows])
        summary[label] = {"wall_s": float(wall), "solve_s": float(solve), "rest_s": float(wall - solve),
                          "min_wall_s": float(min(r["wall_s"] for r in rows)),
                          "solver_iterations": rows[0]["solver_iterations"],
                          "median_iterations": rows[0]["median_iterations"],
                          "H_times_24": rows[0]["H_times_24"]}
    summary["wall_ratio"] = summary["new"]["wall_s"] / summary["old"]["wall_s"]
    summary["solve_ratio"] = summary["new"]["solve_s"] / summary["old"]["solve_s"]
    return {**runs, "summary": summary}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", default=BEFORE_ISSUE_19, help="revision to compare with (a temporary worktree)")
    ap.add_argument("--old-path", default=None, help="an existing checkout instead of --old")
    ap.add_argument("--new-path", default=REPO, help="the checkout compared with it (default: this one)")
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--iterations", type=int, default=100)
    ap.add_argument("--reference-update", default=None,
                    help="the new checkout's rule on the paper's set-up (e.g. fixed-point; default: reproduce_paper)")
    ap.add_argument("--child", type=int, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child is not None:
        child(args.child, args.iterations, args.reference_update)
        return
    if args.old_path:
        result = compare(args.old_path, args.new_path, args.rounds, args.repeats, args.iterations,
                         args.reference_update)
    else:
        with tempfile.TemporaryDirectory() as tmp:
            old = os.path.join(tmp, "old")
            subprocess.run(["git", "-C", REPO, "worktree", "add", "--detach", old, args.old],
                           check=True, capture_output=True)
            try:
                result = compare(old, args.new_path, args.rounds, args.repeats, args.iterations,
                                 args.reference_update)
            finally:
                subprocess.run(["git", "-C", REPO, "worktree", "remove", "--force", old], capture_output=True)
    print(json.dumps({"summary": result["summary"]}))


if __name__ == "__main__":
    main()
