"""Regression: a warm-started fatrop solve that fatrop 1.1.8 never returned from.

The data (``data/mpc_fatrop_hang_warm_start.json``) are robot 22 of a 25-robot
bicycle fleet in the 5 x 5 square (paper options, N = 20) at iteration 5: its
state, its new reference and its previous plan (the warm start).  With fatrop's
default ``linsol_lu_fact_tol`` the solve loops forever inside the inertia
correction of the first iteration while holding the GIL, so the solve runs in a
child process with a timeout.
"""

import json
import os
import subprocess
import sys

import pytest

DATA = os.path.join(os.path.dirname(__file__), "data", "mpc_fatrop_hang_warm_start.json")

CHILD = r"""
import json, sys
import numpy as np
from mpcc import Bicycle, ConvexPolygon, MPCSolution, TrackingMPC
c = json.load(open(sys.argv[1]))
warm = MPCSolution(u0=np.array(c["u_pred"][0]), x_pred=np.array(c["x_pred"]), u_pred=np.array(c["u_pred"]),
                   x_bar=np.array(c["x_bar"]), u_bar=np.array(c["u_bar"]), r_bar=np.array(c["r_bar"]),
                   cost=0.0, success=True, status="", solve_time=0.0, iterations=0, fallback=False,
                   w=np.array(c["w"]))
model = Bicycle().with_region(ConvexPolygon.box(0, 0, 5, 5))
mpc = TrackingMPC(model, horizon=20, backend="fatrop", norm_epsilon=1e-3,
                  solver_options={"ipopt.bound_relax_factor": 0.0})
sol = mpc.solve(c["x0"], c["reference"], warm_start=warm)
cold = mpc.solve(c["x0"], c["reference"])
print(json.dumps({"success": bool(sol.success), "status": sol.status, "cost": sol.cost,
                  "cold_success": bool(cold.success), "cold_cost": cold.cost}))
"""


def test_warm_started_fatrop_solve_returns():
    try:
        proc = subprocess.run([sys.executable, "-c", CHILD, DATA], check=False, capture_output=True, text=True,
                              timeout=60, env={**os.environ, "OMP_NUM_THREADS": "1"})
    except subprocess.TimeoutExpired:
        pytest.fail("the warm-started fatrop solve did not return within 60 s (fatrop inertia-correction loop)")
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    # fatrop itself converges (no IPOPT rescue) and agrees with the cold start
    assert out["success"] and out["status"] == "SOLVER_RET_SUCCESS", out
    assert out["cold_success"], out
    assert out["cost"] == pytest.approx(out["cold_cost"], rel=1e-6, abs=1e-9), out
