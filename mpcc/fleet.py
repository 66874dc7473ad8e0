"""Algorithm 1 of the paper (model predictive coverage control) for a fleet.

Every robot i runs the tracking MPC (4) locally on its own state and its own
reference r_i (lines 3-7 of Algorithm 1); only the reference gate of lines
8-10 is central: the references move to the centroids c_i(p(k)) of the new
Voronoi partition if and only if no robot increased its distance to its
reference and at least one robot decreased it.  The gate is what makes the
closed loop a map satisfying Proposition 1.

The result of a run is a :class:`FleetResult` (arrays of the applied
trajectory, the references, the exact coverage cost H of eq. (1) at every
iterate, and every solver outcome), which saves atomically, loads with
validation, summarises itself and can be checkpointed and resumed bit for bit.
"""

from __future__ import annotations

import dataclasses
import inspect
import json
import os
import platform
import tempfile
import time
import zipfile
from dataclasses import dataclass, field
from importlib import metadata as _importlib_metadata

import numpy as np

FORMAT_VERSION = 1
"""Version of the ``.npz`` layout written by :meth:`FleetResult.save`."""

GATE_TOL = 1e-12
"""Default tolerance of :func:`reference_gate` (see its docstring)."""

_FORMAT_TAG = "mpcc.FleetResult"


# ----------------------------------------------------------------------------
# Algorithm 1, lines 8-10
# ----------------------------------------------------------------------------
def reference_gate(distances, errors, tol=GATE_TOL):
    """Decide whether the references may move to the new centroids.

    Lines 8-10 of Algorithm 1: update iff every robot is not farther from its
    reference than its recorded tracking error, ``||p_i - r_i|| <= e_i`` for
    all i, and at least one robot is strictly closer, ``||p_j - r_j|| < e_j``.

    Parameters
    ----------
    distances : (M,) array_like
        Current distances ``||p_i(k) - r_i||`` of the robots to their references.
    errors : (M,) array_like
        Tracking errors ``e_i`` recorded at the last reference update.
    tol : float, optional
        Absolute tolerance, >= 0, applied in the conservative direction on
        both conditions::

            d_i <= e_i + tol   for all i      (non-increase)
            d_j <  e_j - tol   for some j     (strict decrease)

        The non-increase test gets ``+tol`` so that a robot parked on its
        steady state, whose distance wobbles by a few ulps, does not block the
        whole fleet forever.  The strict test gets ``-tol`` so that the same
        ulp-level noise is never mistaken for progress: an update is only
        accepted when some robot made a genuine decrease of more than ``tol``,
        which keeps condition (2) of Proposition 1 strict.  The relaxation of
        condition (1) is bounded by ``tol`` per update.  The default 1e-12 is
        about 4500 ulps at unit scale: far above the rounding of a distance
        computed from O(1) coordinates, far below any motion that matters.
        For regions much larger than the unit square scale ``tol`` with the
        region's size (:func:`simulate_mpcc` does this).  ``tol=0`` gives the
        exact comparisons of the paper.

    Returns
    -------
    bool
        True iff the references are to be updated.

    Examples
    --------
    >>> reference_gate([0.1, 0.2], [0.1, 0.3])
    True
    >>> reference_gate([0.1, 0.2], [0.1, 0.2])
    False
    >>> reference_gate([0.11, 0.1], [0.1, 0.3])
    False
    """
    d = np.asarray(distances, dtype=float)
    e = np.asarray(errors, dtype=float)
    if d.ndim != 1 or d.size == 0:
        raise ValueError(f"distances must be a non-empty (M,) array, got shape {d.shape}")
    if e.shape != d.shape:
        raise ValueError(f"errors must have the shape of distances {d.shape}, got {e.shape}")
    for name, a in (("distances", d), ("errors", e)):
        bad = np.flatnonzero(~np.isfinite(a) | (a < 0))
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"{name}[{i}] (robot {i}) must be finite and >= 0, got {a[i]!r}")
    tol = float(tol)
    if not np.isfinite(tol) or tol < 0:
        raise ValueError(f"tol must be finite and >= 0, got {tol!r}")
    return bool(np.all(d <= e + tol) and np.any(d < e - tol))


# ----------------------------------------------------------------------------
# Result
# ----------------------------------------------------------------------------
@dataclass
class FleetResult:
    """Closed-loop trajectory of Algorithm 1.

    Index conventions: ``k = 0..K-1`` are the iterations.  Iteration k solves
    (4) from ``states[k]`` with reference ``references[k]``, applies
    ``inputs[k]`` so that ``states[k+1] = f(states[k], inputs[k])`` exactly,
    then runs the gate; ``updated[k]`` says whether it moved the references,
    so ``references[k+1] != references[k]`` only where ``updated[k]``.
    """

    states: np.ndarray
    """(K+1, M, nx) applied states; ``states[0]`` is x0."""
    inputs: np.ndarray
    """(K, M, nu) applied inputs u_{i,0}^* (or the fallback plan's first input)."""
    positions: np.ndarray
    """(K+1, M, 2) positions p_i(k) = C_i x_i(k)."""
    references: np.ndarray
    """(K+1, M, 2) references r_i in force at iterate k (the last one after the final gate)."""
    errors: np.ndarray
    """(K+1, M) tracking errors e_{i,r} in force at iterate k (Algorithm 1, lines 1 and 9)."""
    centroids: np.ndarray
    """(K+1, M, 2) centroids c_i(p(k)) of the Voronoi partition generated by positions[k]."""
    costs: np.ndarray
    """(K+1,) exact coverage cost H(p(k), V(p(k))) of eq. (1), g(d) = d^2."""
    updated: np.ndarray
    """(K,) bool, True where the gate of iteration k updated the references."""
    solve_times: np.ndarray
    """(K, M) solver time of robot i at iteration k, seconds (as reported by the MPC)."""
    success: np.ndarray
    """(K, M) bool, the solver's success flag."""
    statuses: np.ndarray
    """(K, M) str, the solver's return status."""
    solver_iterations: np.ndarray
    """(K, M) int, solver iterations."""
    fallback: np.ndarray
    """(K, M) bool, True where the applied input came from the shifted previous plan."""
    predictions: np.ndarray
    """(K, M, N+1, nx) predicted state trajectory of each robot's MPC at iteration k
    (size 0 along axis 2 when predictions were not recorded)."""
    planned_inputs: np.ndarray
    """(K, M, N, nu) predicted input sequence of each robot's MPC at iteration k (its
    first row is ``inputs[k]``; size 0 along axis 2 when predictions were not recorded)."""
    artificial_references: np.ndarray
    """(K, M, 2) the MPC's artificial reference r_bar_i at iteration k."""
    state_violation: np.ndarray
    """(K+1, M) max(A_x x - b_x, 0) of each applied state, region rows included."""
    input_violation: np.ndarray
    """(K, M) max(A_u u - b_u, 0) of each applied input."""
    region: np.ndarray
    """(n, 2) vertices of the region Q, counter-clockwise."""
    metadata: dict = field(default_factory=dict)
    """Set-up and provenance: backend, horizon, options, models, versions, wall time."""

    # -- how the run ended, equality ---------------------------------------
    @property
    def stop_reason(self) -> str:
        """str: why the run ended: ``"completed"`` (all iterations), ``"tol"`` (centroidal
        to the ``tol`` of :func:`simulate_mpcc`), ``"callback"`` (the callback returned
        True), ``"interrupted"`` (KeyboardInterrupt) or ``"error: <exception>"``."""
        return str(self.metadata.get("stop_reason", "completed"))

    @property
    def stopped_early(self) -> bool:
        """bool: the run ended before its requested iterations."""
        return self.stop_reason != "completed"

    def __eq__(self, other):
        """Same arrays (NaN equal to NaN) and the same metadata; never raises."""
        if not isinstance(other, FleetResult):
            return NotImplemented
        for f in dataclasses.fields(self):
            a, b = getattr(self, f.name), getattr(other, f.name)
            if f.name == "metadata":
                try:
                    if _jsonable(a) != _jsonable(b):
                        return False
                except Exception:
                    return False
                continue
            a, b = np.asarray(a), np.asarray(b)
            if a.shape != b.shape or a.dtype.kind != b.dtype.kind:
                return False
            if not np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"):
                return False
        return True

    __hash__ = None

    # -- derived sizes ------------------------------------------------------
    @property
    def iterations(self) -> int:
        """K, the number of iterations run."""
        return int(self.inputs.shape[0])

    @property
    def n_robots(self) -> int:
        """M, the number of robots."""
        return int(self.states.shape[1])

    def region_polygon(self):
        """The region as a :class:`mpcc.ConvexPolygon`."""
        from .geometry import ConvexPolygon

        return ConvexPolygon(self.region)

    # -- summary ------------------------------------------------------------
    def summary(self) -> dict:
        """Headline figures of the run.

        Returns
        -------
        dict
            ``iterations``, ``robots``, ``initial_cost``, ``final_cost``,
            ``optimal_cost`` (when the set-up knows it, else None),
            ``max_distance_to_centroid`` (final iterate),
            ``max_distance_to_reference`` (final iterate), ``updates``,
            ``solver_failures``, ``fallbacks``, ``max_constraint_violation``
            (over every applied state and input, against the constraints of
            the robot's model with the region added), ``solve_time_median_ms``,
            ``solve_time_p95_ms``, ``solve_time_max_ms``, ``backend``,
            ``horizon``, ``wall_time_s``, ``stop_reason``.
        """
        K = self.iterations
        times_ms = 1e3 * self.solve_times.ravel()
        pos, cen = self.positions[-1], self.centroids[-1]
        viol = max(
            float(self.state_violation.max(initial=0.0)),
            float(self.input_violation.max(initial=0.0)),
        )
        md = self.metadata
        return {
            "iterations": K,
            "robots": self.n_robots,
            "initial_cost": float(self.costs[0]),
            "final_cost": float(self.costs[-1]),
            "optimal_cost": md.get("optimal_cost"),
            "max_distance_to_centroid": float(np.linalg.norm(pos - cen, axis=1).max()),
            "max_distance_to_reference": float(
                np.linalg.norm(pos - self.references[-1], axis=1).max()
            ),
            "updates": int(self.updated.sum()),
            "solver_failures": int((~self.success).sum()),
            "fallbacks": int(self.fallback.sum()),
            "max_constraint_violation": viol,
            "solve_time_median_ms": float(np.median(times_ms)) if K else None,
            "solve_time_p95_ms": float(np.percentile(times_ms, 95)) if K else None,
            "solve_time_max_ms": float(times_ms.max()) if K else None,
            "backend": md.get("backend"),
            "horizon": md.get("horizon"),
            "wall_time_s": md.get("wall_time_s"),
            "stop_reason": self.stop_reason,
        }

    # -- plots (the paper's figures) -----------------------------------------
    def plot_snapshots(self, iterations=(1, 10, 20, 100), axes=None, density=None):
        """Figure 1: positions and Voronoi cells at the given iterates; see
        :func:`mpcc.fleet_plots.plot_snapshots`."""
        from .fleet_plots import plot_snapshots

        return plot_snapshots(self, iterations, axes=axes, density=density)

    def plot_cost(self, ax=None):
        """Figure 2: coverage cost H over the iterations; see
        :func:`mpcc.fleet_plots.plot_cost_history`."""
        from .fleet_plots import plot_cost_history

        return plot_cost_history(self, ax=ax)

    def plot_trajectories(self, ax=None, density=None):
        """Figure 3: trajectories, final cells and centroids; see
        :func:`mpcc.fleet_plots.plot_trajectories`."""
        from .fleet_plots import plot_trajectories

        return plot_trajectories(self, ax=ax, density=density)

    # -- persistence ----------------------------------------------------------
    def _arrays(self) -> dict:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "metadata"}

    def save(self, path, extra=None):
        """Write the result to ``path`` (``.npz``) atomically.

        The file is written to a temporary file in the same directory, flushed
        to disk and moved over ``path`` with :func:`os.replace`, so a reader
        (or a crash) never sees a half-written file.

        Parameters
        ----------
        path : str or os.PathLike
            Destination; the directory must exist.
        extra : dict of str -> ndarray, optional
            Further arrays stored under ``extra/<name>`` (used by checkpoints).
        """
        path = os.fspath(path)
        arrays = {name: np.asarray(a) for name, a in self._arrays().items()}
        header = {"format": _FORMAT_TAG, "version": FORMAT_VERSION}
        arrays["__header__"] = np.array(json.dumps(header))
        arrays["__metadata__"] = np.array(json.dumps(_jsonable(self.metadata)))
        for name, a in (extra or {}).items():
            arrays[f"extra/{name}"] = np.asarray(a)
        _atomic_savez(path, arrays)
        return path

    @classmethod
    def load(cls, path, _with_extra=False):
        """Read a result written by :meth:`save`, validating it.

        Raises
        ------
        ValueError
            If the file is not an mpcc FleetResult, is truncated or damaged,
            has another format version, misses an array, or its arrays have
            inconsistent shapes, dtypes or non-finite values.
        """
        path = os.fspath(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {name: data[name] for name in data.files}
        except FileNotFoundError:
            raise
        except (zipfile.BadZipFile, EOFError, OSError, ValueError, KeyError) as exc:
            raise ValueError(
                f"{path}: not a readable FleetResult file (damaged or truncated?): {exc}"
            ) from exc
        if "__header__" not in arrays:
            raise ValueError(f"{path}: no mpcc header; not a file written by FleetResult.save")
        try:
            header = json.loads(str(arrays.pop("__header__")))
            md = json.loads(str(arrays.pop("__metadata__")))
        except (json.JSONDecodeError, KeyError) as exc:
            raise ValueError(f"{path}: damaged header or metadata: {exc}") from exc
        if header.get("format") != _FORMAT_TAG:
            raise ValueError(f"{path}: format {header.get('format')!r} is not {_FORMAT_TAG!r}")
        if header.get("version") != FORMAT_VERSION:
            raise ValueError(
                f"{path}: format version {header.get('version')!r}, this mpcc reads version "
                f"{FORMAT_VERSION}"
            )
        extra = {k[6:]: arrays.pop(k) for k in list(arrays) if k.startswith("extra/")}
        names = [f.name for f in dataclasses.fields(cls) if f.name != "metadata"]
        missing = [n for n in names if n not in arrays]
        if missing:
            raise ValueError(f"{path}: missing arrays {missing}")
        unknown = sorted(set(arrays) - set(names))
        if unknown:
            raise ValueError(f"{path}: unknown arrays {unknown}")
        result = cls(**{n: arrays[n] for n in names}, metadata=md)
        try:
            result.validate()
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from exc
        return (result, extra) if _with_extra else result

    def validate(self):
        """Check shapes, dtypes and finiteness of every array.

        Raises
        ------
        ValueError
            Naming the first inconsistent array.
        """
        s = np.asarray(self.states)
        if s.ndim != 3 or s.shape[0] < 1 or s.shape[1] < 1:
            raise ValueError(f"states must be (K+1, M, nx), got shape {s.shape}")
        K1, M, nx = s.shape
        K = K1 - 1
        u = np.asarray(self.inputs)
        if u.ndim != 3 or u.shape[:2] != (K, M):
            raise ValueError(f"inputs must be (K={K}, M={M}, nu), got shape {u.shape}")
        nu = u.shape[2]
        pred = np.asarray(self.predictions)
        if pred.ndim != 4 or pred.shape[:2] != (K, M) or pred.shape[3] != nx:
            raise ValueError(f"predictions must be (K={K}, M={M}, N+1, nx={nx}), got {pred.shape}")
        expected = {
            "states": ((K1, M, nx), "f"),
            "inputs": ((K, M, nu), "f"),
            "positions": ((K1, M, 2), "f"),
            "references": ((K1, M, 2), "f"),
            "errors": ((K1, M), "f"),
            "centroids": ((K1, M, 2), "f"),
            "costs": ((K1,), "f"),
            "updated": ((K,), "b"),
            "solve_times": ((K, M), "f"),
            "success": ((K, M), "b"),
            "statuses": ((K, M), "U"),
            "solver_iterations": ((K, M), "i"),
            "fallback": ((K, M), "b"),
            "predictions": (pred.shape, "f"),
            "planned_inputs": ((K, M, max(pred.shape[2] - 1, 0), nu), "f"),
            "artificial_references": ((K, M, 2), "f"),
            "state_violation": ((K1, M), "f"),
            "input_violation": ((K, M), "f"),
        }
        for name, (shape, kind) in expected.items():
            a = np.asarray(getattr(self, name))
            if a.shape != shape:
                raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
            if a.size and a.dtype.kind != kind and not (kind == "f" and a.dtype.kind == "i"):
                raise ValueError(f"{name} must have dtype kind {kind!r}, got {a.dtype}")
            if kind == "f" and a.size and not np.all(np.isfinite(a)):
                idx = tuple(int(j) for j in np.argwhere(~np.isfinite(a))[0])
                raise ValueError(f"{name}{list(idx)} is not finite")
        reg = np.asarray(self.region)
        if reg.ndim != 2 or reg.shape[1] != 2 or reg.shape[0] < 3 or not np.all(np.isfinite(reg)):
            raise ValueError(f"region must be finite (n >= 3, 2) vertices, got shape {reg.shape}")
        if not isinstance(self.metadata, dict):
            raise ValueError("metadata must be a dict")  # noqa: TRY004 -- a damaged file, not a caller error

    def truncated(self, iterations):
        """The first ``iterations`` iterations of this run as a new result."""
        K = int(iterations)
        if not 0 <= K <= self.iterations:
            raise ValueError(f"iterations must be in [0, {self.iterations}], got {iterations!r}")
        out = {}
        for name, a in self._arrays().items():
            if name == "region":
                out[name] = a
            elif a.shape[0] == self.iterations + 1:
                out[name] = a[: K + 1]
            else:
                out[name] = a[:K]
        return FleetResult(**out, metadata=dict(self.metadata))


def _atomic_savez(path, arrays):
    directory = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".npz", dir=directory)
    try:
        # mkstemp makes the file private (0600); give it the permissions open() would
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **arrays)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def _jsonable(obj):
    """Best-effort conversion of options and metadata to JSON (arrays -> lists)."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.generic,)):
        return obj.item()
    if obj is None or isinstance(obj, (bool, int, float, str)):
        if isinstance(obj, float) and not np.isfinite(obj):
            return repr(obj)
        return obj
    return repr(obj)


def package_versions() -> dict:
    """Versions of Python and of the packages a result depends on."""
    out = {"python": platform.python_version()}
    for pkg in ("mpcc", "numpy", "scipy", "casadi", "matplotlib"):
        try:
            out[pkg] = _importlib_metadata.version(pkg)
        except _importlib_metadata.PackageNotFoundError:
            out[pkg] = None
    return out


# ----------------------------------------------------------------------------
# Algorithm 1
# ----------------------------------------------------------------------------
class _Agent:
    """One robot of Algorithm 1: its model, its MPC and its local memory.

    Lines 4-6 run here and only here, on local information: the robot's own
    state, its own reference and its own previous plan (the warm start).
    """

    def __init__(self, index, model, controller, x0):
        self.index = index
        self.model = model
        self.controller = controller
        self.x = np.array(x0, dtype=float)
        self.previous = None  # last MPCSolution: warm start, and fallback on failure

    def act(self, reference):
        """Measure, solve (4), apply u_0.  Returns ``(solution, x_next)``."""
        x = self.x  # line 4: measure the state
        sol = self.controller.solve(x, reference, warm_start=self.previous)  # line 5
        u0 = np.asarray(sol.u0, dtype=float).reshape(-1)
        if not np.all(np.isfinite(u0)):
            raise RuntimeError(
                f"robot {self.index}: the MPC returned a non-finite input {u0} "
                f"(status {sol.status!r}); this is a bug in the controller"
            )
        x_next = np.asarray(self.model.step(x, u0), dtype=float)  # line 6: apply u_0
        self.previous = sol
        self.x = x_next
        return sol, u0, x_next


# options of simulate_mpcc itself (everything else goes to TrackingMPC)
_FLEET_OPTIONS = ("parallel", "gate_tol", "robot_options", "callback", "record_predictions",
                  "optimal_cost", "tol", "settle_radius")
# keyword arguments of simulate_mpcc itself, listed in the unknown-option message
_SIMULATE_ARGS = ("density", "iterations", "horizon", "backend", "progress", "checkpoint",
                  "checkpoint_every", "seed")


def _mpc_option_names():
    from .mpc import TrackingMPC

    params = inspect.signature(TrackingMPC).parameters
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        return None  # TrackingMPC checks its own keywords
    return {n for n in params if n not in ("self", "model")}


def _check_mpc_options(options, where):
    names = _mpc_option_names()
    if names is None:
        return
    unknown = sorted(set(options) - names)
    if unknown:
        import difflib

        accepted = sorted(set(names) | set(_FLEET_OPTIONS) | set(_SIMULATE_ARGS))
        hints = [f"{u!r} -> did you mean {m[0]!r}?" for u in unknown
                 for m in [difflib.get_close_matches(u, accepted, n=1)] if m]
        raise TypeError(
            f"simulate_mpcc() got unknown option(s) {unknown}{where}"
            + (f" ({'; '.join(hints)})" if hints else "") + f"; accepted: {accepted}"
        )


def simulate_mpcc(model, x0, region, density=None, iterations=100, horizon=None, backend=None,
                  progress=True, checkpoint=None, checkpoint_every=10, seed=None, **options):
    """Run Algorithm 1 (model predictive coverage control) for a fleet.

    Parameters
    ----------
    model : Model or sequence of M Model
        One model for every robot, or one per robot (a heterogeneous fleet;
        all must share nx and nu).  The region's half-spaces are added to
        each model's state constraints (``model.with_region(region)``,
        Assumption 1: Q subset of C X).  Robots given the *same* model object
        share one :class:`mpcc.TrackingMPC` (built once, solved many times).
    x0 : (M, nx) array_like
        Initial states; each must satisfy its model's constraints (position
        inside the region).
    region : ConvexPolygon or (n, 2) array_like
        The region Q to cover.
    density : callable, optional
        Density Phi(q) on (K, 2) points; None is the uniform Phi = 1.
    iterations : int
        Number K >= 0 of iterations of Algorithm 1.
    horizon : int, optional
        MPC horizon N (None: TrackingMPC's default).
    backend : str, optional
        MPC backend ("ipopt", "fatrop", ...; None: TrackingMPC's default).
    progress : bool
        Show a tqdm progress bar.
    checkpoint : str or os.PathLike, optional
        Checkpoint file.  If it exists and was written by the same set-up the
        run resumes from it and ends bit for bit where an uninterrupted run
        ends (solve times excepted, they are measured); it is (re)written
        every ``checkpoint_every`` iterations and at the end.
    checkpoint_every : int
        Iterations between checkpoints (>= 1).
    seed : int, optional
        Recorded in the metadata.  Algorithm 1 is deterministic, nothing is
        drawn at random; the argument exists so that callers that sample x0
        can record their seed with the result.
    **options
        Options of :class:`mpcc.TrackingMPC` (``Q``, ``R``, ``target_weight``,
        ``target_cost``, ``terminal``, ``max_solver_iterations``,
        ``solver_options``, ...) applied to every robot, plus:

        ``robot_options`` : sequence of M dict or None
            Per-robot TrackingMPC overrides (e.g. starve one robot's solver).
        ``gate_tol`` : float
            Tolerance of :func:`reference_gate`; default ``GATE_TOL`` times
            max(1, region diameter).
        ``parallel`` : None or int
            Number of threads for the robots' local solves (lines 3-7).  The
            robots are split into that many contiguous groups; each group gets
            its own TrackingMPC objects, because one CasADi solver must not be
            called from two threads at once (it crashed when tried).  Results
            are bit for bit those of the serial run.  Measured here (CasADi
            3.8.2, 2 cores), it is no reliable win: since the solves go through
            CasADi's buffer interface the threads overlap in part (CPU / wall
            1.3-1.7), and ``make bench`` has measured speed-ups from 0.7x to
            1.5x at M = 100 from run to run (bench.json,
            ``4_parallel_speedup``).  A process pool is not offered.
        ``callback`` : callable(k, result_so_far)
            Called after every iteration with a truncated FleetResult view
            (e.g. for live plots); must not mutate it.  Returning ``True``
            stops the run (``stop_reason "callback"``).  An exception raised
            in it (or anywhere in the loop) propagates with the FleetResult
            of the iterations done attached as ``exc.result``
            (``stop_reason "error: ..."``); ``KeyboardInterrupt`` returns that
            result (``stop_reason "interrupted"``) with a warning.
        ``tol`` : float or None
            Stop once the fleet is centroidal to ``tol``: after an iteration
            with ``max_i ||p_i - c_i(p)|| <= tol * D`` (D the region's
            diameter; relative, as in :func:`mpcc.lloyd` and
            :func:`mpcc.check_proposition1`), ``stop_reason "tol"``.
        ``settle_radius`` : float, default 0
            Documented relaxation of the gate (Algorithm 1, line 8), in
            position units: a robot within ``settle_radius`` of its reference
            never blocks an update, so nonholonomic robots that oscillate by a
            few cm around their references while parking do not stall the
            fleet.  Condition (1) of Proposition 1 then holds up to
            ``settle_radius`` (:func:`mpcc.check_proposition1` applies it
            from the result's metadata); 0 is the paper's gate.
        ``record_predictions`` : bool, default True
            Store each robot's predicted horizon per iteration.
        ``optimal_cost`` : float
            Known optimum of H, stored for :meth:`FleetResult.summary`.

    Returns
    -------
    FleetResult

    Raises
    ------
    ValueError
        Bad shapes, an x0 outside its constraints (naming the robot), a
        checkpoint from another set-up.
    TypeError
        Unknown options.
    """
    from .geometry import ConvexPolygon
    from .mpc import TrackingMPC

    fleet_opts = {k: options.pop(k) for k in list(options) if k in _FLEET_OPTIONS}
    _check_mpc_options(options, "")
    for key in ("horizon", "backend"):
        if key in options:
            raise TypeError(f"pass {key!r} as the argument of simulate_mpcc, not as an option")

    # --- region, models, initial states ------------------------------------
    poly = region if isinstance(region, ConvexPolygon) else ConvexPolygon(np.asarray(region, float))
    x0 = np.asarray(x0, dtype=float)
    if x0.ndim != 2 or x0.shape[0] < 1:
        raise ValueError(f"x0 must be an (M, nx) array with M >= 1, got shape {x0.shape}")
    M = x0.shape[0]
    models = list(model) if isinstance(model, (list, tuple)) else [model] * M
    if len(models) != M:
        raise ValueError(f"got {len(models)} models for {M} robots (rows of x0)")
    for i, m in enumerate(models):
        if not all(hasattr(m, a) for a in ("with_region", "step", "nx", "nu", "C")):
            raise ValueError(f"model of robot {i} is not an mpcc Model: {m!r}")
    nx, nu = models[0].nx, models[0].nu
    for i, m in enumerate(models):
        if (m.nx, m.nu) != (nx, nu):
            raise ValueError(
                f"robot {i}: model has (nx, nu) = ({m.nx}, {m.nu}), robot 0 has ({nx}, {nu}); "
                "a fleet's robots must share state and input sizes"
            )
    if x0.shape[1] != nx:
        raise ValueError(f"x0 has {x0.shape[1]} columns, the models have nx = {nx}")
    iterations = _check_int(iterations, "iterations", 0)
    checkpoint_every = _check_int(checkpoint_every, "checkpoint_every", 1)
    if horizon is not None:
        horizon = _check_int(horizon, "horizon", 1)

    robot_options = fleet_opts.get("robot_options")
    if robot_options is None:
        robot_options = [None] * M
    robot_options = list(robot_options)
    if len(robot_options) != M:
        raise ValueError(f"robot_options must have one entry per robot ({M}), got {len(robot_options)}")
    for i, ro in enumerate(robot_options):
        if ro is not None and not isinstance(ro, dict):
            raise ValueError(f"robot_options[{i}] must be a dict or None, got {type(ro).__name__}")
        if ro:
            _check_mpc_options(ro, f" in robot_options[{i}]")
            for key in ("horizon", "backend"):
                if key in ro:
                    raise ValueError(f"robot_options[{i}]: {key!r} must be common to the fleet")

    # Assumption 1: the region is part of every robot's state constraints.
    constrained = {}
    for m in models:
        if id(m) not in constrained:
            constrained[id(m)] = m.with_region(poly)
    robot_models = [constrained[id(m)] for m in models]
    for i, m in enumerate(robot_models):
        try:
            m.validate_state(x0[i], name=f"x0[{i}]")
        except ValueError as exc:
            raise ValueError(f"robot {i}: initial state outside its constraints: {exc}") from exc

    # Build once, solve many: one TrackingMPC per (model object, per-robot options,
    # worker thread).
    workers = _check_workers(fleet_opts.get("parallel"), M)
    groups = [g.tolist() for g in np.array_split(np.arange(M), workers)]
    group_of = {i: gi for gi, g in enumerate(groups) for i in g}
    common = dict(options)
    if horizon is not None:
        common["horizon"] = horizon
    if backend is not None:
        common["backend"] = backend
    controllers, robot_controllers = {}, []
    for i, m in enumerate(models):
        ro = robot_options[i] or {}
        key = (id(m), _options_key(ro), group_of[i])
        if key not in controllers:
            controllers[key] = TrackingMPC(robot_models[i], **{**common, **ro})
        robot_controllers.append(controllers[key])
    ctrl0 = robot_controllers[0]
    N = int(getattr(ctrl0, "horizon", horizon if horizon is not None else 0))
    used_backend = getattr(ctrl0, "backend", backend)

    diameter = float(getattr(poly, "diameter", 1.0))
    gate_tol = fleet_opts.get("gate_tol")
    gate_tol = GATE_TOL * max(1.0, diameter) if gate_tol is None else float(gate_tol)
    record_predictions = bool(fleet_opts.get("record_predictions", True))
    callback = fleet_opts.get("callback")
    if callback is not None and not callable(callback):
        raise ValueError("callback must be callable(k, result)")
    stop_tol = fleet_opts.get("tol")
    if stop_tol is not None:
        if isinstance(stop_tol, bool) or not isinstance(stop_tol, (int, float, np.integer, np.floating)):
            raise TypeError(f"tol must be a number or None, got {type(stop_tol).__name__}")
        stop_tol = float(stop_tol)
        if not (np.isfinite(stop_tol) and stop_tol >= 0):
            raise ValueError(f"tol must be finite and >= 0, got {stop_tol!r}")
    settle = fleet_opts.get("settle_radius")
    settle = 0.0 if settle is None else float(settle)
    if not (np.isfinite(settle) and settle >= 0):
        raise ValueError(f"settle_radius must be finite and >= 0, got {settle!r}")

    md = {
        "algorithm": "Algorithm 1 (Carron & Zeilinger 2020)",
        "backend": used_backend,
        "horizon": N,
        "options": _jsonable(options),
        "robot_options": _jsonable(robot_options),
        "models": [getattr(m, "name", type(m).__name__) for m in models],
        "density": None if density is None else repr(density),
        "gate_tol": gate_tol,
        "settle_radius": settle,
        "tol": stop_tol,
        "seed": seed,
        "optimal_cost": fleet_opts.get("optimal_cost"),
        "versions": package_versions(),
    }
    fingerprint = _fingerprint(x0, poly.vertices, robot_models, md, record_predictions)
    md["fingerprint"] = fingerprint

    # --- storage -------------------------------------------------------------
    K = iterations
    n_pred = N + 1 if record_predictions else 0
    arr = {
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
        "statuses": np.full((K, M), "", dtype="<U160"),
        "solver_iterations": np.zeros((K, M), dtype=np.int64),
        "fallback": np.zeros((K, M), dtype=bool),
        "predictions": np.zeros((K, M, n_pred, nx)),
        "planned_inputs": np.zeros((K, M, max(n_pred - 1, 0), nu)),
        "artificial_references": np.zeros((K, M, 2)),
        "state_violation": np.zeros((K + 1, M)),
        "input_violation": np.zeros((K, M)),
        "region": np.asarray(poly.vertices, dtype=float),
    }
    agents = [_Agent(i, robot_models[i], robot_controllers[i], x0[i]) for i in range(M)]

    def positions_of(states):
        return np.stack([robot_models[i].C @ states[i] for i in range(M)])

    def coverage(p):
        # centroids and H from one exact diagram; the cell polygons are not built
        # (plots recompute them from the stored positions)
        from .coverage import _centroids_and_cost

        c, h = _centroids_and_cost(p, poly, density)
        return np.asarray(c, float), float(h)

    start = 0
    wall_before = 0.0
    resumed = None
    if checkpoint is not None and os.path.exists(checkpoint):
        resumed = _load_checkpoint(checkpoint, fingerprint)
    if resumed is not None:
        prev, warm = resumed
        start = min(prev.iterations, K)
        for name, a in prev.truncated(start)._arrays().items():
            if name != "region":
                arr[name][: a.shape[0]] = a
        for i, ag in enumerate(agents):
            ag.x = arr["states"][start, i].copy()
            ag.previous = warm[i]
        wall_before = float(prev.metadata.get("wall_time_s") or 0.0)
        md["resumed_from"] = start
    else:
        # Line 1: r_i = c_i(p(0)), e_i = ||p_i(0) - c_i(p(0))||.
        arr["states"][0] = x0
        p0 = positions_of(x0)
        c0, h0 = coverage(p0)
        arr["positions"][0] = p0
        arr["centroids"][0] = c0
        arr["costs"][0] = h0
        arr["references"][0] = c0
        arr["errors"][0] = np.linalg.norm(p0 - c0, axis=1)
        arr["state_violation"][0] = [robot_models[i].state_violation(x0[i]) for i in range(M)]

    executor = None
    if workers > 1:
        from concurrent.futures import ThreadPoolExecutor

        executor = ThreadPoolExecutor(max_workers=workers)

    def act_group(group, r):
        return [agents[i].act(r[i]) for i in group]
    t_start = time.perf_counter()

    def result_view(k_done, stop_reason=None):
        view = {n: (a if n == "region" else a[: k_done + (1 if a.shape[0] == K + 1 else 0)])
                for n, a in arr.items()}
        wall = wall_before + time.perf_counter() - t_start
        extra = {} if stop_reason is None else {"stop_reason": stop_reason}
        return FleetResult(**view, metadata={**md, "wall_time_s": wall, "complete": k_done == K, **extra})

    bar = None
    k_done, stop_reason = start, "completed"
    try:
        if progress:
            from tqdm.auto import tqdm

            bar = tqdm(total=K, initial=start, desc="MPCC", unit="it", leave=False)
        r = arr["references"][start].copy()
        e = arr["errors"][start].copy()
        for k in range(start, K):
            # Lines 3-7: every agent, on local information only.
            if executor is None:
                outcomes = [ag.act(r[i]) for i, ag in enumerate(agents)]
            else:
                outcomes = [o for part in executor.map(act_group, groups, [r] * workers)
                            for o in part]
            for i, (sol, u0, x_next) in enumerate(outcomes):
                arr["inputs"][k, i] = u0
                arr["states"][k + 1, i] = x_next
                arr["success"][k, i] = bool(sol.success)
                arr["statuses"][k, i] = str(sol.status)[:160]
                arr["solve_times"][k, i] = float(sol.solve_time)
                arr["solver_iterations"][k, i] = int(getattr(sol, "iterations", 0) or 0)
                arr["fallback"][k, i] = bool(getattr(sol, "fallback", False))
                if record_predictions:
                    arr["predictions"][k, i] = np.asarray(sol.x_pred, float).reshape(n_pred, nx)
                    arr["planned_inputs"][k, i] = np.asarray(sol.u_pred, float).reshape(N, nu)
                arr["artificial_references"][k, i] = np.asarray(sol.r_bar, float).reshape(2)
                arr["state_violation"][k + 1, i] = robot_models[i].state_violation(x_next)
                arr["input_violation"][k, i] = robot_models[i].input_violation(u0)
            # Lines 8-10: the only central step.
            p = positions_of(arr["states"][k + 1])
            c, h = coverage(p)
            arr["positions"][k + 1] = p
            arr["centroids"][k + 1] = c
            arr["costs"][k + 1] = h
            dist = np.linalg.norm(p - r, axis=1)
            if settle > 0:
                # documented relaxation of line 8: a robot within settle_radius of its
                # reference never blocks an update (it still counts as progress only
                # by a genuine decrease)
                dist = np.where(dist <= settle, np.minimum(dist, e), dist)
            if reference_gate(dist, e, tol=gate_tol):
                r = c.copy()
                e = np.linalg.norm(p - r, axis=1)
                arr["updated"][k] = True
            arr["references"][k + 1] = r
            arr["errors"][k + 1] = e
            if bar is not None:
                bar.update(1)
            k_done = k + 1
            if checkpoint is not None and ((k + 1) % checkpoint_every == 0 or k + 1 == K):
                _save_checkpoint(checkpoint, result_view(k + 1), agents)
            if callback is not None and callback(k, result_view(k + 1)) is True:
                stop_reason = "callback"
                break
            if stop_tol is not None and np.max(np.linalg.norm(p - c, axis=1)) <= stop_tol * diameter:
                stop_reason = "tol"
                break
    except KeyboardInterrupt:
        stop_reason = "interrupted"
        import warnings

        warnings.warn(f"simulate_mpcc interrupted after {k_done} of {K} iterations; "
                      "returning the partial FleetResult (stop_reason 'interrupted')",
                      RuntimeWarning, stacklevel=2)
    except Exception as exc:
        # the iterations done are not lost: the exception carries them
        try:
            exc.result = result_view(k_done, f"error: {type(exc).__name__}: {exc}"[:300])
        except Exception:  # an exception type that refuses attributes
            pass
        raise
    finally:
        if bar is not None:
            bar.close()
        if executor is not None:
            executor.shutdown()
    if checkpoint is not None and start == K and resumed is not None:
        pass  # nothing ran; the checkpoint already holds the whole run
    return result_view(k_done, stop_reason)


def _check_int(value, name, minimum):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")  # noqa: TRY004
    if value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value}")
    return int(value)


def _options_key(opts):
    return json.dumps(_jsonable(opts), sort_keys=True)


def _check_workers(parallel, M):
    if parallel is None:
        return 1
    if isinstance(parallel, bool) or not isinstance(parallel, (int, np.integer)) or parallel < 1:
        raise ValueError(f"parallel must be None or a number of threads >= 1, got {parallel!r}")
    return int(min(parallel, M))


# ----------------------------------------------------------------------------
# Checkpoints
# ----------------------------------------------------------------------------
def _fingerprint(x0, vertices, robot_models, md, record_predictions):
    import hashlib

    h = hashlib.sha256()
    h.update(np.ascontiguousarray(x0).tobytes())
    h.update(np.ascontiguousarray(vertices, dtype=float).tobytes())
    for m in robot_models:
        for attr in ("A_x", "b_x", "A_u", "b_u", "C"):
            a = getattr(m, attr, None)
            if a is not None:
                h.update(np.ascontiguousarray(a, dtype=float).tobytes())
    keys = ("backend", "horizon", "options", "robot_options", "models", "density", "gate_tol")
    h.update(json.dumps({k: md[k] for k in keys}, sort_keys=True).encode())
    h.update(bytes([record_predictions]))
    return h.hexdigest()


def _solution_arrays(prefix, sol):
    out = {}
    if sol is None:
        return out
    none_fields = []
    for f in dataclasses.fields(sol):
        value = getattr(sol, f.name)
        if value is None:
            none_fields.append(f.name)
            continue
        a = np.asarray(value)
        if a.dtype.kind == "O":
            raise TypeError(f"cannot checkpoint MPCSolution.{f.name} of type {type(value).__name__}")
        out[f"{prefix}{f.name}"] = a
    out[f"{prefix}__none__"] = np.array(json.dumps(none_fields))
    return out


def _save_checkpoint(path, result, agents):
    extra = {}
    for ag in agents:
        extra.update(_solution_arrays(f"warm/{ag.index}/", ag.previous))
    result.metadata = {**result.metadata, "checkpoint": True}
    result.save(path, extra=extra)


def _load_checkpoint(path, fingerprint):
    from .mpc import MPCSolution

    prev, extra = FleetResult.load(path, _with_extra=True)
    if prev.metadata.get("fingerprint") != fingerprint:
        raise ValueError(
            f"checkpoint {os.fspath(path)} was written by another set-up (x0, region, models, "
            "horizon, backend or options differ); remove it or pass another path"
        )
    M = prev.n_robots
    warm = []
    names = [f.name for f in dataclasses.fields(MPCSolution)]
    for i in range(M):
        prefix = f"warm/{i}/"
        if f"{prefix}__none__" not in extra:
            warm.append(None)
            continue
        none_fields = json.loads(str(extra[f"{prefix}__none__"]))
        kwargs = {}
        for n in names:
            if n in none_fields:
                kwargs[n] = None
            elif f"{prefix}{n}" in extra:
                a = extra[f"{prefix}{n}"]
                kwargs[n] = a.item() if a.ndim == 0 else a
            else:
                raise ValueError(f"checkpoint {os.fspath(path)}: robot {i} warm start misses {n!r}")
        warm.append(MPCSolution(**kwargs))
    return prev, warm
