"""Issue 10 figures: fatrop against IPOPT on non-box regions, and the crawl against Lloyd.

Cases (fleet runs of Algorithm 1, default MPC options, N = 20):

* ``pentagon``: the issue's user set-up: a differential drive (px, py, theta, v),
  inputs (a, omega), dt = 0.1, |v| <= 0.5, |a| <= 1, |omega| <= 2, from continuous
  dynamics (RK4), no explicit steady states (the implicit (4h)); a regular pentagon
  with 5 m sides; two Gaussian bumps; 8 robots from one corner;
* ``car``, ``agile-car``: a car-like user model (px, py, theta, v, phi), inputs (a, steering
  rate), wheelbase 0.3 with |phi| <= 0.6 / 0.1 with |phi| <= 0.8, |v| <= 0.5; ``lagged-unicycle``:
  (px, py, theta, v), inputs (speed command, omega), v following the command with a 0.3 s lag;
  from continuous dynamics, a regular hexagon of radius 2 m, one Gaussian bump, 6 robots from
  one corner (issue 19's own user models);
* ``hexagon-<model>``: a shipped model (Bicycle, Unicycle, DragDoubleIntegrator) in a
  regular hexagon of radius 1, uniform density, 6 robots from one corner;
* ``square``: the paper's set-up (Section 6, its MPC options).

For each: solver failures, final H, wall time per backend, and the iterations to
reach 1 % of the final H (``H(k) <= 1.01 H_final``) against Lloyd's algorithm from
the same start (Lloyd's own final H, and MPCC's count against Lloyd's final H);
with ``--settle`` also the run with ``settle_radius = 0.006 D``.

``python benchmarks/own_robot.py [--cases pentagon,hexagon-Bicycle,...] [--backends fatrop,ipopt]
[--iterations K] [--settle]`` prints one JSON line per run.  Wall times are of
one run each on a shared machine; read ratios, not absolutes.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time
import warnings

import casadi as ca
import numpy as np

import mpcc


def differential_drive():
    return mpcc.Model.from_continuous(
        lambda x, u: ca.vertcat(x[3] * ca.cos(x[2]), x[3] * ca.sin(x[2]), u[1], u[0]), 4, 2, dt=0.1,
        state_names=["px", "py", "theta", "v"], input_names=["a", "omega"], name="differential_drive",
        state_bounds={"v": (-0.5, 0.5)}, input_bounds={"a": (-1, 1), "omega": (-2, 2)})


def car_like(wheelbase=0.3, phi_max=0.6):
    return mpcc.Model.from_continuous(
        lambda x, u: ca.vertcat(x[3] * ca.cos(x[2]), x[3] * ca.sin(x[2]), x[3] * ca.tan(x[4]) / wheelbase, u[0],
                                u[1]),
        5, 2, dt=0.1, state_names=["px", "py", "theta", "v", "phi"], input_names=["a", "phi_rate"], name="car",
        state_bounds={"v": (-0.5, 0.5), "phi": (-phi_max, phi_max)}, input_bounds={"a": (-1, 1), "phi_rate": (-1, 1)})


def lagged_unicycle(tau=0.3):
    return mpcc.Model.from_continuous(
        lambda x, u: ca.vertcat(x[3] * ca.cos(x[2]), x[3] * ca.sin(x[2]), u[1], (u[0] - x[3]) / tau), 4, 2, dt=0.1,
        state_names=["px", "py", "theta", "v"], input_names=["v_cmd", "omega"], name="lagged_unicycle",
        state_bounds={"v": (-0.5, 0.5)}, input_bounds={"v_cmd": (-0.5, 0.5), "omega": (-2, 2)})


def from_corner(region, M, nx, spacing):
    corner = region.vertices[np.argmin(region.vertices.sum(axis=1))]
    inward = (region.centroid - corner) / np.linalg.norm(region.centroid - corner)
    across = np.array([-inward[1], inward[0]])
    x0 = np.zeros((M, nx))
    x0[:, :2] = [corner + inward * spacing * (1.4 + j // 3) + across * spacing * (j % 3 - 1) for j in range(M)]
    return x0


def case(name):
    if name == "pentagon":
        region = mpcc.ConvexPolygon.regular(5, 5 / (2 * math.sin(math.pi / 5)), rotation=math.pi / 2)
        density = mpcc.GaussianMixture([[-1.5, 1.0], [1.5, -1.0]], [0.5 * np.eye(2)] * 2, [0.5, 0.5])
        model = differential_drive()
        return region, density, model, from_corner(region, 8, 4, 0.35), {}
    if name in ("car", "agile-car", "lagged-unicycle"):
        region = mpcc.ConvexPolygon.regular(6, 2.0)
        density = mpcc.GaussianMixture([[0.6, 0.4]], [0.4 * np.eye(2)], [1.0])
        model = {"car": car_like, "agile-car": lambda: car_like(0.1, 0.8), "lagged-unicycle": lagged_unicycle}[name]()
        return region, density, model, from_corner(region, 6, model.nx, 0.3), {}
    if name.startswith("hexagon-"):
        model = getattr(mpcc, name.split("-", 1)[1])()
        region = mpcc.ConvexPolygon.regular(6, 1.0)
        return region, None, model, from_corner(region, 6, model.nx, 0.08), {}
    if name == "square":
        s = mpcc.paper_setup()
        return s.region, s.density, s.model, s.x0, dict(s.mpc_options)
    raise SystemExit(f"unknown case {name!r}")


def first_within(costs, final, rel=0.01):
    hit = np.flatnonzero(np.asarray(costs) <= (1 + rel) * final)
    return int(hit[0]) if hit.size else None


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="pentagon,hexagon-Bicycle,hexagon-Unicycle,hexagon-DragDoubleIntegrator,square")
    ap.add_argument("--backends", default="fatrop,ipopt")
    ap.add_argument("--iterations", type=int, default=None, help="default: 300 for pentagon, 150 otherwise")
    ap.add_argument("--settle", action="store_true", help="also run fatrop with settle_radius = 0.006 D")
    args = ap.parse_args()
    print(json.dumps({"machine": platform.platform(), "cpus": os.cpu_count(),
                      "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS")}), flush=True)
    for name in args.cases.split(","):
        region, density, model, x0, options = case(name)
        K = args.iterations or (300 if name == "pentagon" else 150)
        lloyd = mpcc.lloyd(x0[:, :2], region, density, iterations=K, tol=0.0)
        runs = [(b, 0.0) for b in args.backends.split(",")]
        if args.settle:
            runs.append(("fatrop", 0.006))
        for backend, settle_rel in runs:
            t0 = time.perf_counter()
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                res = mpcc.simulate_mpcc(model, x0, region, density, iterations=K, backend=backend,
                                         progress=False, record_predictions=False,
                                         settle_radius=settle_rel * region.diameter, **options)
            wall = time.perf_counter() - t0
            rep = mpcc.check_proposition1(res, density=density)
            rescued = int(np.char.find(res.statuses.astype(str), "ipopt:").__ge__(0).sum())
            print(json.dumps({
                "case": name, "model": model.name, "backend": backend, "settle_rel": settle_rel,
                "iterations": K, "solves": int(res.success.size), "failures": int((~res.success).sum()),
                "ipopt_rescues": rescued, "final_H": round(float(res.costs[-1]), 6),
                "lloyd_final_H": round(float(lloyd.costs[-1]), 6), "wall_s": round(wall, 1),
                "solve_median_ms": round(1e3 * float(np.median(res.solve_times)), 2),
                "solve_max_ms": round(1e3 * float(res.solve_times.max()), 1),
                "updates": int(res.updated.sum()),
                "k_1pct_own": first_within(res.costs, res.costs[-1]),
                "k_1pct_vs_lloyd_final": first_within(res.costs, lloyd.costs[-1]),
                "lloyd_k_1pct_own": first_within(lloyd.costs, lloyd.costs[-1]),
                "proposition1_holds": bool(rep.holds),
                "warnings": sorted({str(w.message)[:100] for w in caught}),
            }), flush=True)


if __name__ == "__main__":
    main()
