"""The arrays of a fleet run, owned in one place while Algorithm 1 runs.

:class:`Recorder` allocates every array of a :class:`mpcc.FleetResult` for K
iterations, records the solves (lines 3-7) and the iterate and gate (lines 8-10)
of each iteration, and gives a truncated :class:`FleetResult` view at any time
(for callbacks, checkpoints, and the partial result of an interrupted run).
"""

from __future__ import annotations

import time

import numpy as np

from .._validate import MAX_RECORDED
from .result import FleetResult

__all__ = ["Recorder"]

_STATUS_LEN = 160


class Recorder:
    """Arrays of a run of K iterations of M robots.

    Parameters
    ----------
    iterations : int
        K.
    robot_models : list of M Model
        The robots' models with the region added (for positions and violations).
    horizon : int
        N (predictions are ``(N+1, nx)`` per robot and iteration).
    record_predictions : bool
        Keep each robot's predicted horizon per iteration.
    region : ConvexPolygon
    metadata : dict
        The run's metadata (copied into every view).
    """

    def __init__(self, iterations, robot_models, horizon, record_predictions, region, metadata):
        K, M = iterations, len(robot_models)
        nx, nu = robot_models[0].nx, robot_models[0].nu
        self.K, self.M, self.N = K, M, horizon
        self.models = robot_models
        groups = {}
        for i, m in enumerate(robot_models):
            groups.setdefault(id(m), (m, []))[1].append(i)
        self._by_model = [(m, np.array(r)) for m, r in groups.values()]
        self.record_predictions = record_predictions
        self.metadata = metadata
        n_pred = horizon + 1 if record_predictions else 0
        # every float the arrays below hold, checked before any is allocated
        floats = (K + 1) * M * (nx + 8) + K * M * (nu + 8 + n_pred * nx + max(n_pred - 1, 0) * nu)
        if floats > MAX_RECORDED:
            raise ValueError(f"a run of K = {K} iterations, M = {M} robots and horizon N = {horizon} "
                             f"records {floats} numbers, more than the documented maximum "
                             f"{MAX_RECORDED} (16 GiB); pass record_predictions=False or run fewer "
                             "iterations")
        self.arrays = {
            "states": np.zeros((K + 1, M, nx)),
            "inputs": np.zeros((K, M, nu)),
            "positions": np.zeros((K + 1, M, 2)),
            "references": np.zeros((K + 1, M, 2)),
            "errors": np.zeros((K + 1, M)),
            "centroids": np.zeros((K + 1, M, 2)),
            "costs": np.zeros(K + 1),
            "updated": np.zeros(K, dtype=bool),
            "solve_times": np.zeros((K, M)),
            "success": np.zeros((K, M), dtype=bool),
            "statuses": np.full((K, M), "", dtype=f"<U{_STATUS_LEN}"),
            "solver_iterations": np.zeros((K, M), dtype=np.int64),
            "fallback": np.zeros((K, M), dtype=bool),
            "predictions": np.zeros((K, M, n_pred, nx)),
            "planned_inputs": np.zeros((K, M, max(n_pred - 1, 0), nu)),
            "artificial_references": np.zeros((K, M, 2)),
            "state_violation": np.zeros((K + 1, M)),
            "input_violation": np.zeros((K, M)),
            "region": np.asarray(region.vertices, dtype=float),
        }
        self.done = 0                 # iterations recorded
        self.wall_before = 0.0        # wall time of the run this one resumes
        self._t0 = time.perf_counter()

    def positions_of(self, states):
        """(M, 2) positions ``C_i x_i`` of (M, nx) states."""
        return np.stack([m.C @ x for m, x in zip(self.models, states)])

    def start(self, x0, centroids, cost):
        """Line 1: the initial iterate, ``r_i = c_i(p(0))``, ``e_i = ||p_i(0) - c_i(p(0))||``."""
        a = self.arrays
        p0 = self.positions_of(x0)
        a["states"][0] = x0
        a["positions"][0] = p0
        a["centroids"][0] = centroids
        a["costs"][0] = cost
        a["references"][0] = centroids
        a["errors"][0] = np.linalg.norm(p0 - centroids, axis=1)
        a["state_violation"][0] = [m.state_violation(x) for m, x in zip(self.models, x0)]

    def resume(self, previous):
        """Copy the first iterations of a checkpointed run; returns the iteration to go on from."""
        start = min(previous.iterations, self.K)
        for name, arr in previous.truncated(start)._arrays().items():
            if name != "region":
                self.arrays[name][: arr.shape[0]] = arr
        self.done = start
        self.wall_before = float(previous.metadata.get("wall_time_s") or 0.0)
        return start

    def record_solves(self, k, outcomes):
        """Lines 3-7 of iteration k: every robot's solution and applied successor."""
        a = self.arrays
        sols = [sol for sol, _ in outcomes]
        a["inputs"][k] = [np.asarray(sol.u0, float).reshape(-1) for sol in sols]
        a["states"][k + 1] = [x_next for _, x_next in outcomes]
        a["success"][k] = [bool(sol.success) for sol in sols]
        a["statuses"][k] = [str(sol.status)[:_STATUS_LEN] for sol in sols]
        a["solve_times"][k] = [float(sol.solve_time) for sol in sols]
        a["solver_iterations"][k] = [int(sol.iterations or 0) for sol in sols]
        a["fallback"][k] = [bool(sol.fallback) for sol in sols]
        if self.record_predictions:
            a["predictions"][k] = [np.asarray(sol.x_pred, float) for sol in sols]
            a["planned_inputs"][k] = [np.asarray(sol.u_pred, float) for sol in sols]
        a["artificial_references"][k] = [np.asarray(sol.r_bar, float).reshape(2) for sol in sols]
        for model, robots in self._by_model:   # the violations robot by robot, a model at a time
            a["state_violation"][k + 1, robots] = model.state_violation(a["states"][k + 1, robots])
            a["input_violation"][k, robots] = model.input_violation(a["inputs"][k, robots])

    def record_iterate(self, k, positions, centroids, cost, updated, references, errors):
        """Lines 8-10 of iteration k: the new iterate, its partition and the gate's outcome."""
        a = self.arrays
        a["positions"][k + 1] = positions
        a["centroids"][k + 1] = centroids
        a["costs"][k + 1] = cost
        a["updated"][k] = updated
        a["references"][k + 1] = references
        a["errors"][k + 1] = errors
        self.done = k + 1

    def result(self, **metadata):
        """The run so far as a :class:`FleetResult` (views of the arrays, not copies)."""
        k = self.done
        K = self.K
        view = {n: (arr if n == "region" else arr[: k + (1 if arr.shape[0] == K + 1 else 0)])
                for n, arr in self.arrays.items()}
        wall = self.wall_before + time.perf_counter() - self._t0
        return FleetResult(**view, metadata={**self.metadata, "wall_time_s": wall, "complete": k == K,
                                             **metadata})
