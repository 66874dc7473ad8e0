"""Issue 12 item 4 (tails): warm starts after a reference update, A/B on identical problems.

``python benchmarks/experiment_tails.py BACKEND VARIANT`` runs the paper
reproduction (100 iterations), replays it to collect every solve that comes
right after a gate update (state, new reference, previous plan), then solves
each of them twice, interleaved, from (a) the shifted previous plan (what
TrackingMPC does) and (b) a reference-aware start.  VARIANT letters: ``w``
moves the artificial steady state by the reference step d, ``x`` shifts the
predicted positions along a ramp (k/N) d, ``d`` drops the shifted multipliers.
Printed: solve time and solver iterations (median, p95, max) of both.  Solver
iterations are the figure to read on a loaded machine.
"""
import copy
import sys

import numpy as np

import mpcc
import mpcc.control.mpc as mm
from mpcc.experiments.paper import PAPER_MPC_OPTIONS, paper_setup

backend = sys.argv[1]
s = paper_setup()
res = mpcc.reproduce_paper(iterations=100, backend=backend, progress=False)
m = s.model.with_region(s.region)
mpc = mpcc.TrackingMPC(m, horizon=20, backend=backend, **copy.deepcopy(PAPER_MPC_OPTIONS))
# rebuild the warm starts by replaying the recorded run's solves
problems = []
prev = [None] * 4
for k in range(res.iterations):
    for i in range(4):
        x, r = res.states[k, i], res.references[k, i]
        if k > 0 and res.updated[k - 1]:
            problems.append((x, r, prev[i]))
        prev[i] = mpc.solve(x, r, warm_start=prev[i])
print("problems after updates:", len(problems))
Orig = mm.TrackingMPC._initial_guess
def moved(self, x0, warm_start, reference=None):
    z, lam_g, lam_x = Orig(self, x0, warm_start)
    if warm_start is None or reference is None:
        return z, lam_g, lam_x
    mdl, o, N = self.model, self.ocp, self.horizon
    d = np.asarray(reference) - warm_start.reference
    if mdl.steady_function is None or not np.any(d):
        return z, lam_g, lam_x
    V = sys.argv[2]
    if "w" in V:
        z[o.idx_w] = z[o.idx_w] + np.concatenate([d, np.zeros(o.nw - mdl.n_pos)])[None, :]
    if "x" in V:
        z[o.idx_x] = z[o.idx_x] + (np.arange(N + 1) / N)[:, None] * (d @ mdl.C)[None, :]
    if "d" in V:
        lam_g = lam_x = None
    return z, lam_g, lam_x
results = {"shift": [], "moved": []}
costs = {"shift": [], "moved": []}
for rep in range(2):
    for variant in (("shift", "moved") if rep == 0 else ("moved", "shift")):
        for x, r, w in problems:
            if variant == "moved":
                mpc._initial_guess = lambda x0, ws, _r=r: moved(mpc, x0, ws, _r)
            else:
                mpc._initial_guess = lambda x0, ws: Orig(mpc, x0, ws)
            sol = mpc.solve(x, r, warm_start=w)
            results[variant].append((1e3 * sol.solve_time, sol.iterations, sol.success))
            costs[variant].append(sol.cost)
for v, rs in results.items():
    t = np.array([a for a, _, _ in rs]); it = np.array([b for _, b, _ in rs]); ok = np.array([c for _, _, c in rs])
    print(f"{backend} {v:6s}: ms median {np.median(t):.2f} p95 {np.percentile(t,95):.2f} max {t.max():.2f}; iters median {np.median(it):.0f} p95 {np.percentile(it,95):.0f} max {it.max()}; failures {(~ok).sum()}")
c1, c2 = np.array(costs["shift"]), np.array(costs["moved"])
print("cost moved - shift: max", (c2 - c1).max(), "min", (c2 - c1).min())
