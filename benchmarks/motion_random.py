"""Issue 19's targets over random static cases: how often each one is met, per model.

The cases are the closed-loop property tests' (``tests/test_motion_properties.py::_setup``):
a regular polygon of random size, sides and rotation, 6 robots at random distinct
positions, a Gaussian bump at a random point; seeds ``1000 + s``.  Each run uses the
default MPC options (horizon 20) unless ``--options`` says otherwise, for ``--iterations``
(default 150) iterations.  Per run (:meth:`mpcc.FleetResult.motion_summary`): the most
reversals of a robot, the largest path ratio to speed-limited Lloyd's, the end distance
to the centroids over the region's diameter, H over the Lloyd fixed point reached from
the final positions, and the exact Lloyd iterations it takes to get within 0.5 % of it.

Every run's end is classed as ``met`` (within 1 % of D of the centroids and H within
0.5 % of its fixed point), ``saddle`` (H more than 0.5 % above, but Lloyd itself needs
``SADDLE_ITERATIONS`` or more iterations from there: the fleet ended near a saddle of H)
or ``short`` (the rest: stopped short or still descending).  Exact Lloyd from the same
starts is measured alongside (``lloyd_H_over_fixed_point``: its H after as many iterations
over its own fixed point): on seeds 8 and 10 Lloyd itself ends near a saddle.

``python benchmarks/motion_random.py [--models bicycle,unicycle,...] [--seeds 0:14]
[--iterations 150] [--options JSON] [--jsonl FILE]`` prints one JSON line per run and then a
markdown table per model.  Wall times are of one run each on a shared machine.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import warnings

import numpy as np

import mpcc

HERE = os.path.dirname(os.path.abspath(__file__))
TESTS = os.path.join(os.path.dirname(HERE), "tests")
if TESTS not in sys.path:
    sys.path.insert(0, TESTS)

from test_motion_properties import MODELS, _setup  # noqa: E402

SADDLE_ITERATIONS = 50
"""Lloyd iterations from the end to the 0.5 % band from which an end counts as a saddle."""
TARGETS = {"reversals": 3, "path_ratio": 1.3, "end_distance": 0.01, "H_ratio": 1.005}


def measure(model_name, seed, iterations=150, options=None, robots=6):
    """One random case; its motion figures (a dict)."""
    model, x0, region, density = _setup(1000 + seed, model_name, robots)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = mpcc.simulate_mpcc(model, x0, region, density, iterations=iterations, progress=False,
                                 record_predictions=False, **(options or {}))
    m = res.motion_summary(density)
    exact = mpcc.lloyd(x0[:, :2], region, density, iterations=iterations, tol=0.0)
    exact_ratio = exact.costs[-1] / mpcc.lloyd(exact.positions[-1], region, density, iterations=2000,
                                               tol=1e-10).costs[-1]
    dist = m["max_distance_to_centroid"] / region.diameter
    ratio = m["cost_ratio_to_fixed_point"]
    lloyd_its = m["lloyd_iterations_to_fixed_point"]
    if dist <= TARGETS["end_distance"] and ratio <= TARGETS["H_ratio"]:
        end = "met"
    elif ratio > TARGETS["H_ratio"] and lloyd_its >= SADDLE_ITERATIONS:
        end = "saddle"
    else:
        end = "short"
    return {"model": model_name, "seed": seed, "iterations": iterations,
            "reversals": max(r["reversals"] for r in m["robots"]),
            "path_ratio": round(max(r["path_ratio"] for r in m["robots"]), 3),
            "end_distance_rel": round(dist, 5), "H_over_fixed_point": round(ratio, 5),
            "lloyd_iterations_to_fixed_point": lloyd_its, "end": end,
            "lloyd_H_over_fixed_point": round(float(exact_ratio), 5),
            "failures": int((~res.success).sum()), "wall_s": round(time.perf_counter() - t0, 2)}


def table(rows):
    """Markdown: per model, the share of runs meeting each target, medians and worst values."""
    out = ["| model | runs | reversals <= 3 (worst) | path <= 1.3 (median, worst) | end met / saddle / short "
           "| H over fixed point (median, worst) | exact Lloyd's (worst) | failures |", "|---|---|---|---|---|---|---|---|"]
    for name in dict.fromkeys(r["model"] for r in rows):
        rs = [r for r in rows if r["model"] == name]
        rev = np.array([r["reversals"] for r in rs])
        path = np.array([r["path_ratio"] for r in rs])
        h = np.array([r["H_over_fixed_point"] for r in rs])
        ends = [sum(r["end"] == e for r in rs) for e in ("met", "saddle", "short")]
        out.append(f"| {name} | {len(rs)} | {np.sum(rev <= 3)} ({rev.max()}) | {np.sum(path <= 1.3)} "
                   f"({np.median(path):.2f}, {path.max():.2f}) | {ends[0]} / {ends[1]} / {ends[2]} "
                   f"| {np.median(h):.4f}, {h.max():.4f} | {max(r['lloyd_H_over_fixed_point'] for r in rs):.4f} "
                   f"| {sum(r['failures'] for r in rs)} |")
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", default="bicycle,unicycle,differential_drive")
    ap.add_argument("--seeds", default="0:14", help="start:stop")
    ap.add_argument("--iterations", type=int, default=150)
    ap.add_argument("--options", default="{}", help="JSON MPC options of every run")
    ap.add_argument("--jsonl", default=None, help="also append the JSON lines to this file")
    a = ap.parse_args()
    models = a.models.split(",")
    unknown = sorted(set(models) - set(MODELS))
    if unknown:
        raise SystemExit(f"unknown model(s) {unknown}; choose from {sorted(MODELS)}")
    start, stop = (int(s) for s in a.seeds.split(":"))
    options = json.loads(a.options)
    rows = []
    for name in models:
        for seed in range(start, stop):
            row = measure(name, seed, a.iterations, options)
            rows.append(row)
            line = json.dumps(row)
            print(line, flush=True)
            if a.jsonl:
                with open(a.jsonl, "a") as fh:
                    fh.write(line + "\n")
    print(table(rows))


if __name__ == "__main__":
    main()
