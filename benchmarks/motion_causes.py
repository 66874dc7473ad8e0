"""Issue 19, item 1: why the bicycles reverse, measured (the tables of docs/motion.md).

One robot (the paper's bicycle, unit square, N = 20, the paper's MPC options), closed
loop for 40 steps towards a fixed reference, from rest with heading 0:

* ``lateral``: the reference 0.3 to the robot's left (perpendicular to its heading);
* ``behind``: the reference 0.3 behind it;
* ``ahead``, ``diagonal``: references it can drive straight to.

and the paper's fleet (Section 6, 100 iterations).  Each row switches one candidate cause:
the input-rate cost (``input_rate_weight``), a rate cost on u_0 alone (the first-stage rate
without the previous-input states: ``first_stage_rate``), the steady-state continuity
(``steady_state_weight``), the reverse-driving cost (``forward_weight``), the horizon, the
target-cost smoothing (``norm_epsilon``), cold starts instead of warm starts, and
references that follow the centroids every step instead of the gate's jumps.

``python benchmarks/motion_causes.py [--part one|fleet|both]`` prints one JSON line per row:
reversals (sign changes of v among the steps where |v| > 0.1), path over the straight
distance (one robot) or over speed-limited Lloyd's (fleet), steps to reach 1e-3, the sign
pattern of v (one robot), H(100) x 24, iterations to 1 % of the final H (fleet).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import warnings

import numpy as np

import mpcc
from mpcc.control.mpc import closed_loop
from mpcc.fleet.motion import path_length, reversals

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

ONE = {"lateral": ([0.5, 0.3, 0.0, 0.0], [0.5, 0.6]), "behind": ([0.6, 0.5, 0.0, 0.0], [0.3, 0.5]),
       "ahead": ([0.3, 0.5, 0.0, 0.0], [0.6, 0.5]), "diagonal": ([0.2, 0.2, 0.0, 0.0], [0.7, 0.6])}

OFF = {"input_rate_weight": 0.0, "steady_state_weight": 0.0}
VARIANTS = [
    ("off (MPCOptions.PAPER)", OFF, {}),
    ("the defaults (issue 19)", dict(mpcc.MPCOptions.VEHICLE_MOTION), {}),
    ("rate on v, 10 x R_v, no continuity", {"input_rate_weight": [1.0, 0.0], "steady_state_weight": 0.0}, {}),
    ("rate on v and steering, 10 x R", {"input_rate_weight": 10.0, "steady_state_weight": 0.0}, {}),
    ("continuity of s only, S = 0.1", {"input_rate_weight": 0.0, "steady_state_weight": 0.1}, {}),
    ("reverse cost w_f = 1 only", {"input_rate_weight": 0.0, "forward_weight": 1.0}, {}),
    ("R x 10 (slow robots)", {**OFF, "R": [1.0, 1.0]}, {}),
    ("horizon 10", {**OFF, "horizon": 10}, {}),
    ("horizon 40", {**OFF, "horizon": 40}, {}),
    ("norm_epsilon 1e-2", {**OFF, "norm_epsilon": 1e-2}, {}),
    ("cold starts", OFF, {"cold": True}),
    ("references = centroids every step", OFF, {"reference_update": "centroids"}),
]


def _signs(v, bound=1.0):
    return "".join("+" if a > 0.1 * bound else "-" if a < -0.1 * bound else "." for a in v)


def one_robot(options, how):
    """The four single-robot cases under ``options``; how = {"cold": True} solves without warm starts."""
    s = mpcc.paper_setup()
    model = s.model.with_region(s.region)
    mpc = mpcc.TrackingMPC(model, dict(s.mpc_options, **options))
    rows = {}
    for name, (x0, r) in ONE.items():
        if how.get("cold"):
            xs, us = [np.asarray(x0, float)], []
            for _ in range(40):
                u = mpc.solve(xs[-1], r).u0
                us.append(u)
                xs.append(model.step(xs[-1], u))
            states, v = np.array(xs), np.array(us)[:, 0]
            far = np.flatnonzero(np.linalg.norm(states[:, :2] - r, axis=1) >= 1e-3)
            reach = int(far[-1]) + 1 if far.size and far[-1] + 1 < len(states) else (0 if not far.size else None)
        else:
            cl = closed_loop(mpc, x0, r, 40)
            states, v, reach = cl.states, cl.inputs[:, 0], cl.steps_to_reach(1e-3)
        rows[name] = {"reversals": reversals(v, 1.0),
                      "path": round(path_length(states[:, :2]) / np.linalg.norm(np.subtract(r, x0[:2])), 2),
                      "reach": reach, "v": _signs(v)}
    return rows


def fleet(options, how):
    """The paper's fleet under ``options``: reversals, path ratios, H(100) x 24, iterations to 1 %."""
    s = mpcc.paper_setup()
    opts = dict(s.mpc_options, **options)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if how.get("cold"):
            res = mpcc.simulate_mpcc(s.model, s.x0, s.region, iterations=100, progress=False,
                                     controller_factory=_cold_factory, **opts)
        else:
            res = mpcc.simulate_mpcc(s.model, s.x0, s.region, iterations=100, progress=False,
                                     reference_update=how.get("reference_update"), **opts)
    m = res.motion_summary()
    return {"reversals": [r["reversals"] for r in m["robots"]],
            "path_ratio": [round(r["path_ratio"], 2) for r in m["robots"]],
            "H24": round(float(res.costs[-1]) * 24, 6), "iterations_to_1pct": m["iterations_to_1pct"],
            "lloyd_iterations_to_1pct": m["baseline_iterations_to_1pct"],
            "proposition1": bool(mpcc.check_proposition1(res).holds), "failures": int((~res.success).sum())}


class _Cold(mpcc.TrackingMPC):
    """A TrackingMPC that ignores its warm start: every solve from the robot held at rest.

    Used with the motion terms off only (a cold solve also forgets the applied input).
    """

    def solve(self, x0, reference, warm_start=None, cell=None):
        return super().solve(x0, reference, None, cell)


def _cold_factory(model, options, cell_rows=0):
    return _Cold(model, options, cell_rows=cell_rows)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", default="both", choices=["one", "fleet", "both"])
    args = ap.parse_args()
    for label, options, how in VARIANTS:
        if args.part in ("one", "both") and "reference_update" not in how:   # one robot: one reference
            print(json.dumps({"part": "one robot", "variant": label, **one_robot(options, how)}), flush=True)
        if args.part in ("fleet", "both"):
            print(json.dumps({"part": "fleet", "variant": label, **fleet(options, how)}), flush=True)


if __name__ == "__main__":
    main()
