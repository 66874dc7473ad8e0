"""Issue 19: how the robots move, before and after the motion defaults (docs/motion.md).

Cases (fleet runs of Algorithm 1; "before" is ``MPCOptions.PAPER`` (no motion term: the paper's
cost, the defaults before issue 19), "after" the defaults: the input-rate cost on a wheeled
model's speed, the steady-state continuity and the path cost):

* ``paper``: Section 6 (4 bicycles, unit square, its MPC options), 100 iterations;
* ``hexagon``: 6 bicycles, irregular hexagon, Gaussian mixture (``hexagon_case.py``), 300;
* ``hotspot``: 6 bicycles, a hotspot crossing the unit square, N = 10, 60 (the references
  follow the centroids every step, the default for a moving density);
* ``unicycles``: 6 unicycles, unit square, uniform, 100;
* ``pentagon``: 8 differential-drive robots (a user model from ``Model.from_continuous``),
  pentagon with 5 m sides, two bumps, from one corner (``own_robot.py``), 400;
* ``drag``: 8 drag double integrators in a regular hexagon with a bump, 150 (our own case);
* ``car``, ``agile-car``, ``lagged-unicycle``: 6 robots of a user model (``own_robot.py``: a car
  with inputs (a, steering rate), wheelbase 0.3 / 0.1; a unicycle whose speed follows a
  speed command with a lag), regular hexagon of radius 2 m, one bump, from one corner, 300.

Per run (:meth:`mpcc.FleetResult.motion_summary`): reversals per robot (min-max), path over
speed-limited Lloyd's (min-max), end distance to the centroids, H over its Lloyd fixed
point, iterations to 1 % of the final H against speed-limited Lloyd's, time-averaged H over
Lloyd's, wall time, solver failures and whether Proposition 1's check holds.

``python benchmarks/bench_motion.py [--cases paper,hexagon,...] [--settings before,after,gate]``
prints one JSON line per run (``before``: ``MPCOptions.PAPER`` with the paper's gate on static
cases, mpcc before issue 19; ``after``: the defaults, on static cases the rule ``"fixed-point"``
with its path cost; ``gate``: the defaults' MPC with the paper's gate, static cases only, the
defaults until the rule became one); ``run(quick)`` is what ``python -m mpcc bench`` calls (quick: the paper case
and short runs of two more).  Wall times are of one run on a shared machine.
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
if HERE not in sys.path:
    sys.path.insert(0, HERE)

from hexagon_case import hexagon_case  # noqa: E402

BEFORE = dict(mpcc.MPCOptions.PAPER)
"""No motion term: the paper's cost (5), the defaults before issue 19 (with the gate)."""
AFTER = {}
"""The defaults: the motion terms of issue 19 (and, on static cases, the rule "fixed-point")."""

END_H_RATIO = 1.005
"""Issue 19's end game: H within 0.5 % of the Lloyd fixed point reached from the final positions."""

RUN_SETTINGS = {"before": {"reference_update": "gate"}, "gate": {"reference_update": "gate"}}
"""Settings of the run rather than of the MPC, on static cases (a moving case keeps its default
rule, ``"predicted"``): the paper's gate."""
STATIC_ONLY = ("gate",)
"""Settings that are the defaults on a moving case, so run on static cases only."""

TARGETS = {"paper_H_ratio": 1.002, "paper_wall_ratio": 1.2, "static_reversals": 3, "static_path_ratio": 1.3,
           "moving_reversals_per_60": 5, "moving_cost_ratio": 1.1}


def _paper():
    s = mpcc.paper_setup()
    return s.model, s.x0, s.region, s.density, dict(s.mpc_options), {}, 100


def _hexagon():
    model, x0, region, density = hexagon_case()
    return model, x0, region, density, {}, {}, 300


def _hotspot():
    from mpcc.experiments.hotspot import hotspot_density, hotspot_fleet

    return (mpcc.Bicycle(), hotspot_fleet(6, 0), mpcc.ConvexPolygon.box(0, 0, 1, 1),
            hotspot_density("crossing"), {"horizon": 10}, {}, 60)


def _unicycles():
    from mpcc.experiments.hotspot import hotspot_fleet

    return mpcc.Unicycle(), hotspot_fleet(6, 1, nx=3), mpcc.ConvexPolygon.box(0, 0, 1, 1), None, {}, {}, 100


def _pentagon():
    from own_robot import case

    region, density, model, x0, options = case("pentagon")
    return model, x0, region, density, options, {}, 400


def _own(name):
    """A user-model case of ``own_robot.py`` (``car``, ``agile-car``, ``lagged-unicycle``), 300 iterations."""
    from own_robot import case

    region, density, model, x0, options = case(name)
    return model, x0, region, density, options, {}, 300


def _drag():
    region = mpcc.ConvexPolygon.regular(6, 1.0)
    density = mpcc.GaussianMixture([[0.3, 0.2]], [0.1 * np.eye(2)], [1.0])
    x0 = np.zeros((8, 4))
    x0[:, :2] = region.sample(8, np.random.default_rng(3))
    return mpcc.DragDoubleIntegrator(), x0, region, density, {}, {}, 150


CASES = {"paper": _paper, "hexagon": _hexagon, "hotspot": _hotspot, "unicycles": _unicycles,
         "pentagon": _pentagon, "drag": _drag, "car": lambda: _own("car"), "agile-car": lambda: _own("agile-car"),
         "lagged-unicycle": lambda: _own("lagged-unicycle")}


def measure(name, options=None, iterations=None, run=None):
    """One run of case ``name`` with ``options`` over the case's own; its motion figures.

    Parameters
    ----------
    name : str
        A key of ``CASES``.
    options : dict, optional
        MPC options on top of the case's (e.g. ``BEFORE``).
    iterations : int, optional
        Default: the case's.
    run : dict, optional
        ``simulate_mpcc`` keywords on top of the case's (``settle_radius``, ``reference_update``).

    Returns
    -------
    dict
    """
    model, x0, region, density, case_options, run_options, K = CASES[name]()
    run_options = dict(run_options, **(run or {}))
    K = int(iterations or K)
    opts = dict(case_options, **(options or {}))
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = mpcc.simulate_mpcc(model, x0, region, density, iterations=K, progress=False,
                                 record_predictions=False, **opts, **run_options)
    wall = time.perf_counter() - t0
    m = res.motion_summary(density)
    rev = [r["reversals"] for r in m["robots"]]
    ratio = [r["path_ratio"] for r in m["robots"]]
    moving = isinstance(density, mpcc.TimeVaryingDensity)
    return {
        "case": name, "options": {k: v for k, v in (options or {}).items()}, "iterations": K,
        "reversals": [min(rev), max(rev)],
        "reversals_per_60": round(max(rev) * 60 / K, 2),
        "path_ratio": [round(min(ratio), 3), round(max(ratio), 3)],
        "end_distance": m["max_distance_to_centroid"],
        "end_distance_rel": m["max_distance_to_centroid"] / region.diameter,
        "H_over_fixed_point": m["cost_ratio_to_fixed_point"],
        "lloyd_iterations_to_fixed_point": m["lloyd_iterations_to_fixed_point"],
        "final_H": float(res.costs[-1]),
        "iterations_to_1pct": m["iterations_to_1pct"],
        "lloyd_iterations_to_1pct": m["baseline_iterations_to_1pct"],
        "time_averaged_H_over_lloyd": m["mean_cost_ratio_to_baseline"],
        "wall_s": round(wall, 2), "failures": int((~res.success).sum()),
        "reference_update": res.metadata["reference_update"],
        "proposition1": None if moving else bool(mpcc.check_proposition1(res, density=density).holds),
    }


def paper_wall_ratio(repeats=3, iterations=100):
    """Wall time of the paper's run after over before, alternated ``repeats`` times in one process.

    Both on the current code: "before" is ``MPCOptions.PAPER`` (fd91640's NLP, today's Python).
    Issue 19's target compares with the code of fd91640 itself: ``paper_wall_history.py``.

    Returns
    -------
    dict
        ``before_s``, ``after_s`` (lists), ``ratio`` (of the medians).
    """
    times = {"before": [], "after": []}
    s = mpcc.paper_setup()
    for _ in range(int(repeats)):
        for label, opts in (("before", BEFORE), ("after", AFTER)):
            options = mpcc.MPCOptions(**dict(s.mpc_options, **opts))
            t0 = time.perf_counter()
            mpcc.simulate_mpcc(s.model, s.x0, s.region, iterations=iterations, progress=False,
                               mpc_options=options, **RUN_SETTINGS.get(label, {}))
            times[label].append(time.perf_counter() - t0)
    return {"before_s": times["before"], "after_s": times["after"],
            "ratio": float(np.median(times["after"]) / np.median(times["before"]))}


def _static(name):
    return not isinstance(CASES[name]()[3], mpcc.TimeVaryingDensity)


def run(quick=False, cases=None):
    """Before, after and (static cases) gate on every case (quick: paper, 60 iterations of hexagon and hotspot).

    Returns
    -------
    dict
        ``runs`` (one dict per case and setting) and ``targets`` (the issue's, measured).
    """
    names = cases or (["paper", "hexagon", "hotspot"] if quick else list(CASES))
    runs = []
    for name in names:
        K = None if not quick or name == "paper" else 60
        static = _static(name)
        for label, opts in (("before", BEFORE), ("after", AFTER), ("gate", AFTER)):
            if label in STATIC_ONLY and not static:
                continue
            row = measure(name, opts, K, RUN_SETTINGS.get(label) if static else None)
            row["setting"] = label
            runs.append(row)
    after = {r["case"]: r for r in runs if r["setting"] == "after"}
    gate = [r for r in runs if r["setting"] == "gate"]
    before = {r["case"]: r for r in runs if r["setting"] == "before"}
    static = [r for r in after.values() if r["proposition1"] is not None]
    targets = {}
    if "paper" in after:
        targets["paper_H_ratio"] = {"value": after["paper"]["final_H"] * 24, "target": TARGETS["paper_H_ratio"],
                                    "met": after["paper"]["final_H"] * 24 <= TARGETS["paper_H_ratio"]}
        wall = paper_wall_ratio(1 if quick else 3)["ratio"]
        targets["paper_wall_ratio"] = {"value": wall, "target": TARGETS["paper_wall_ratio"],
                                       "met": wall <= TARGETS["paper_wall_ratio"]}
    if static:
        worst = max(r["reversals"][1] for r in static)
        targets["static_reversals"] = {"value": worst, "target": TARGETS["static_reversals"],
                                       "met": worst <= TARGETS["static_reversals"]}
        worst = max(r["path_ratio"][1] for r in static)
        targets["static_path_ratio"] = {"value": worst, "target": TARGETS["static_path_ratio"],
                                        "met": worst <= TARGETS["static_path_ratio"]}
        worst = max(r["H_over_fixed_point"] for r in static)
        targets["static_end_H_ratio"] = {"value": worst, "target": END_H_RATIO, "met": worst <= END_H_RATIO}
    if gate:                                                # the paper's rule with today's MPC
        worst = max(r["path_ratio"][1] for r in gate)
        targets["gate_static_path_ratio"] = {"value": worst, "target": TARGETS["static_path_ratio"],
                                             "met": worst <= TARGETS["static_path_ratio"]}
        worst = max(r["H_over_fixed_point"] for r in gate)
        targets["gate_end_H_ratio"] = {"value": worst, "target": END_H_RATIO, "met": worst <= END_H_RATIO}
    if "hotspot" in after:
        h = after["hotspot"]
        targets["moving_reversals_per_60"] = {"value": h["reversals_per_60"],
                                              "target": TARGETS["moving_reversals_per_60"],
                                              "met": h["reversals_per_60"] <= TARGETS["moving_reversals_per_60"]}
        targets["moving_cost_ratio"] = {"value": h["time_averaged_H_over_lloyd"],
                                        "target": TARGETS["moving_cost_ratio"],
                                        "met": h["time_averaged_H_over_lloyd"] <= TARGETS["moving_cost_ratio"]}
    return {"runs": runs, "targets": targets}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--settings", default="before,after")
    ap.add_argument("--options", default="{}", help="JSON options of an extra setting 'custom'")
    ap.add_argument("--iterations", type=int, default=None)
    ap.add_argument("--run-options", default="{}", help="JSON simulate_mpcc keywords of every run")
    args = ap.parse_args()
    settings = {"before": BEFORE, "after": AFTER, "custom": json.loads(args.options),
                # moving densities: the references of the current centroids (the rule before
                # "predicted" became the default for a TimeVaryingDensity)
                "before-centroids": dict(BEFORE, reference_update="centroids"),
                "after-centroids": dict(AFTER, reference_update="centroids")}
    for name in args.cases.split(","):
        for label in args.settings.split(","):
            static = _static(name)
            if label in STATIC_ONLY and not static:
                continue                                   # the same as "after" on a moving case
            run = dict(json.loads(args.run_options), **(RUN_SETTINGS.get(label, {}) if static else {}))
            row = measure(name, settings.get(label, AFTER), args.iterations, run)
            row["setting"] = label
            print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
