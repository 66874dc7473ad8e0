"""Regression: warm-started fatrop solves that fatrop 1.1.8 never returned from.

Each data file holds one robot of a bicycle fleet (paper options, N = 20, the paper's
cost: ``MPCOptions.PAPER``): its
state, its new reference and its previous plan (the warm start).
``mpc_fatrop_hang_warm_start.json``: robot 22 of 25 in the 5 x 5 square at
iteration 5, which hangs with fatrop's default ``linsol_lu_fact_tol`` (<= 1e-5);
``mpc_fatrop_hang_warm_start_100.json``: robot 58 of 100 in the 10 x 10 square
at iteration 8, which still hangs with TrackingMPC's 1e-4 and is solved with
the documented override 1e-3 (see the backend notes of TrackingMPC).  A hanging
solve loops inside the inertia correction of fatrop's first iteration while
(with the GIL released, but it would keep a core of the test run busy), so each
solve runs in a child process with a timeout.
"""

import json
import os
import subprocess
import sys

import pytest

HERE = os.path.join(os.path.dirname(__file__), "data")
# (data file, solver_options on top of the paper's)
CASES = [("mpc_fatrop_hang_warm_start.json", {}),
         ("mpc_fatrop_hang_warm_start_100.json", {"fatrop.linsol_lu_fact_tol": 1e-3})]

CHILD = r"""
import json, sys
import numpy as np
from mpcc import Bicycle, ConvexPolygon, MPCOptions, TrackingMPC
from mpcc.control import MPCSolution
c = json.load(open(sys.argv[1]))
extra = json.loads(sys.argv[2])
warm = MPCSolution(u0=np.array(c["u_pred"][0]), x_pred=np.array(c["x_pred"]), u_pred=np.array(c["u_pred"]),
                   x_bar=np.array(c["x_bar"]), u_bar=np.array(c["u_bar"]), r_bar=np.array(c["r_bar"]),
                   cost=0.0, success=True, status="", solve_time=0.0, iterations=0, fallback=False,
                   w=np.array(c["w"]))
model = Bicycle().with_region(ConvexPolygon.box(0, 0, c["side"], c["side"]))
# the problem the data were recorded with: the paper's cost, no motion terms
mpc = TrackingMPC(model, horizon=20, backend="fatrop", norm_epsilon=1e-3, **MPCOptions.PAPER,
                  solver_options={"ipopt.bound_relax_factor": 0.0, **extra})
sol = mpc.solve(c["x0"], c["reference"], warm_start=warm)
cold = mpc.solve(c["x0"], c["reference"])
print(json.dumps({"success": bool(sol.success), "status": sol.status, "cost": sol.cost,
                  "cold_success": bool(cold.success), "cold_cost": cold.cost}))
"""


@pytest.mark.parametrize("name, extra", CASES, ids=["25_robots_default", "100_robots_tol_1e-3"])
def test_warm_started_fatrop_solve_returns(name, extra):
    try:
        proc = subprocess.run([sys.executable, "-c", CHILD, os.path.join(HERE, name), json.dumps(extra)], check=False, capture_output=True, text=True,
                              timeout=60, env={**os.environ, "OMP_NUM_THREADS": "1"})
    except subprocess.TimeoutExpired:
        pytest.fail("the warm-started fatrop solve did not return within 60 s (fatrop inertia-correction loop)")
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    # fatrop itself converges (no IPOPT rescue) and agrees with the cold start
    assert out["success"] and out["status"] == "SOLVER_RET_SUCCESS", out
    assert out["cold_success"], out
    assert out["cost"] == pytest.approx(out["cold_cost"], rel=1e-6, abs=1e-9), out
