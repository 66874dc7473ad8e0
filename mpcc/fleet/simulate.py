"""Algorithm 1 of the paper (model predictive coverage control) for a fleet.

Every robot i runs the tracking MPC (4) locally on its own state and its own
reference r_i (lines 3-7 of Algorithm 1, :mod:`.agents`); only the reference
gate of lines 8-10 (:mod:`.gate`) is central.  :func:`simulate_mpcc` is the
orchestrator: it validates the set-up (:func:`prepare`), builds the controllers
once, and loops, recording into a :class:`.recorder.Recorder`; checkpoints are
:mod:`.io`'s.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, replace

import numpy as np

from .._validate import ArgumentTypeError, check_count, check_int, check_real, check_tol
from .agents import Agent, LocalFleet, build_controllers
from .gate import GATE_TOL, reference_gate
from .checkpoint import fingerprint, load_checkpoint, save_checkpoint
from .io import jsonable, package_versions, plot_metadata
from .motion import motion_limits
from .recorder import Recorder

__all__ = ["FleetSetup", "prepare", "simulate_mpcc"]


@dataclass
class FleetSetup:
    """A validated fleet set-up: what :func:`simulate_mpcc` runs."""

    region: object
    """The region Q (ConvexPolygon)."""
    density: object
    """Φ, or None for Φ = 1."""
    x0: np.ndarray
    """(M, nx) initial states."""
    models: list
    """M models as given (robots sharing an object share a controller)."""
    robot_models: list
    """M models with the region added to their state constraints (Assumption 1)."""
    options: list
    """M :class:`mpcc.MPCOptions`, one per robot."""
    iterations: int
    """K."""
    gate_tol: float
    """Tolerance of the reference gate."""


def _check_option_names(names):
    """Unknown keywords of simulate_mpcc: name the closest option or keyword, list them all."""
    import difflib
    import inspect

    from ..control.options import MPCOptions

    own = [n for n, p in inspect.signature(simulate_mpcc).parameters.items()
           if p.kind is not inspect.Parameter.VAR_KEYWORD and n not in ("model", "x0", "region")]
    valid = set(MPCOptions.names())
    for name in names:
        if name not in valid:
            close = difflib.get_close_matches(name, sorted(valid | set(own)), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise TypeError(f"simulate_mpcc() got an unknown option {name!r}{hint}; MPC options: "
                            f"{', '.join(MPCOptions.names())}; simulate_mpcc keywords: {', '.join(own)}")


def _robot_options(mpc_options, legacy, robot_options, horizon, backend, M):
    """One MPCOptions per robot from the fleet's options and the per-robot overrides."""
    from ..control.options import MPCOptions

    mpc_options = MPCOptions.coerce(mpc_options, "mpc_options")
    _check_option_names(legacy)
    common = {**legacy}
    if horizon is not None:
        common["horizon"] = check_int(horizon, "horizon", 1)
    if backend is not None:
        common["backend"] = backend
    base = mpc_options.replace(**common)
    if robot_options is None:
        return [base] * M
    robot_options = list(robot_options)
    if len(robot_options) != M:
        raise ValueError(f"robot_options must have one entry per robot ({M}), got {len(robot_options)}")
    out = []
    for i, ro in enumerate(robot_options):
        if ro is None:
            out.append(base)
            continue
        if isinstance(ro, MPCOptions):
            ro = {k: v for k, v in ro.to_dict().items() if v != getattr(MPCOptions(), k)}
        if not isinstance(ro, dict):
            raise ValueError(f"robot_options[{i}] must be a dict, an MPCOptions or None, got {type(ro).__name__}")
        MPCOptions.check_names(ro, f" in robot_options[{i}]")
        for key in ("horizon", "backend"):
            if key in ro and ro[key] != getattr(base, key):
                raise ValueError(f"robot_options[{i}]: {key!r} must be common to the fleet")
        out.append(base.replace(**ro))
    return out


def prepare(model, x0, region, density=None, iterations=100, horizon=None, backend=None, *,
            mpc_options=None, robot_options=None, gate_tol=None, **options):
    """Validate a fleet set-up (the arguments of :func:`simulate_mpcc`).

    Returns
    -------
    FleetSetup

    Raises
    ------
    ValueError
        Bad shapes or values, naming the robot.
    TypeError
        Unknown options, wrong types.
    """
    from ..control.models import Model
    from ..coverage.geometry import ConvexPolygon

    poly = region if isinstance(region, ConvexPolygon) else ConvexPolygon(np.asarray(region, float))
    x0 = np.asarray(x0, dtype=float)
    if x0.ndim != 2 or x0.shape[0] < 1:
        raise ValueError(f"x0 must be an (M, nx) array with M >= 1, got shape {x0.shape}")
    M = check_count(x0.shape[0], "M (rows of x0, robots)", "robots", 1)
    models = list(model) if isinstance(model, (list, tuple)) else [model] * M
    if len(models) != M:
        raise ValueError(f"got {len(models)} models for {M} robots (rows of x0)")
    for i, m in enumerate(models):
        if not isinstance(m, Model):
            raise ArgumentTypeError(f"model of robot {i} is not an mpcc Model: {m!r}")
        if m.n_pos != 2:
            raise ValueError(f"model of robot {i} has a {m.n_pos}-dimensional position (C has {m.n_pos} "
                             "rows); a fleet in a planar region needs 2")
    nx, nu = models[0].nx, models[0].nu
    for i, m in enumerate(models):
        if (m.nx, m.nu) != (nx, nu):
            raise ValueError(f"robot {i}: model has (nx, nu) = ({m.nx}, {m.nu}), robot 0 has ({nx}, {nu}); "
                             "a fleet's robots must share state and input sizes")
    if x0.shape[1] != nx:
        raise ValueError(f"x0 has {x0.shape[1]} columns, the models have nx = {nx}")
    iterations = check_count(iterations, "iterations", "iterations")
    opts = _robot_options(mpc_options, options, robot_options, horizon, backend, M)
    if len({o.horizon for o in opts}) != 1 or len({o.backend for o in opts}) != 1:
        raise ValueError("horizon and backend must be common to the fleet")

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
    diameter = float(poly.diameter)
    gate_tol = GATE_TOL * max(1.0, diameter) if gate_tol is None else check_tol(gate_tol, "gate_tol")
    return FleetSetup(region=poly, density=density, x0=x0, models=models, robot_models=robot_models,
                      options=opts, iterations=iterations, gate_tol=gate_tol)


REFERENCE_UPDATES = ("gate", "centroids", "predicted", "fixed-point")
"""The named rules of ``simulate_mpcc(reference_update=...)`` (a callable is the other kind)."""

def simulate_mpcc(model, x0, region, density=None, iterations=100, horizon=None, backend=None, *,
                  mpc_options=None, robot_options=None, gate_tol=None, callback=None,
                  record_predictions=True, optimal_cost=None, execution=None, parallel=None, workers=None,
                  time_limit=None, progress=True, checkpoint=None, checkpoint_every=10, seed=None,
                  controller_factory=None, safety_radius=0.0, dt=None, reference_update=None,
                  max_cell_rows=None, tol=None, settle_radius=None, learning=None, lookahead=None, **options):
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
    density : callable or TimeVaryingDensity, optional
        Density Φ(q) on (K, 2) points; None is the uniform Φ = 1.  A
        :class:`mpcc.TimeVaryingDensity` Φ(q, t) is evaluated at ``t_k = k dt``
        at iterate k (partition, centroids and the recorded cost H).
    iterations : int
        Number K >= 0 of iterations of Algorithm 1.
    horizon : int, optional
        MPC horizon N (overrides ``mpc_options.horizon``).
    backend : str, optional
        MPC backend (overrides ``mpc_options.backend``).
    mpc_options : MPCOptions or dict, optional
        The tracking MPC's settings for every robot (default ``MPCOptions()``).
    robot_options : sequence of M (dict, MPCOptions or None), optional
        Per-robot overrides of ``mpc_options`` (e.g. starve one robot's solver);
        horizon and backend must be common to the fleet.
    gate_tol : float, optional
        Tolerance of :func:`mpcc.reference_gate`; default ``GATE_TOL`` times
        max(1, region diameter).
    callback : callable(k, result_so_far), optional
        Called after every iteration with a truncated FleetResult view (e.g. for
        live plots); must not mutate it.  Returning ``True`` stops the run
        (``stop_reason "callback"``).  An exception raised in it (or anywhere in
        the loop) propagates with the FleetResult of the iterations done attached
        as ``exc.result`` (``stop_reason "error: ..."``); ``KeyboardInterrupt``
        returns that result (``stop_reason "interrupted"``) with a warning.
    record_predictions : bool
        Store each robot's predicted horizon per iteration.
    optimal_cost : float, optional
        Known optimum of H, stored for :meth:`FleetResult.summary`.
    execution : Execution, ExecutionSession or str, optional
        Where the robots' solves (lines 3-7) run and how long one may take:
        :class:`mpcc.Execution` (``mode`` ``"auto"``, ``"serial"``, ``"threads"`` or
        ``"processes"``, ``workers``, ``time_limit``) or a mode alone.  Default
        ``Execution()``: worker processes from ``mpcc.fleet.execution.PROCESSES_MIN_ROBOTS``
        robots and ``PROCESSES_MIN_SOLVES`` solves (robots x iterations) on (2+ usable
        cores, no ``controller_factory``), else this process;
        every solve bounded by 10 s.  Every mode gives the same run bit for bit; a
        solve past the limit is abandoned (threads) or killed with its worker
        (processes), its robot applies its fallback plan (status ``"timeout: ..."``,
        :attr:`FleetResult.timeouts`) and the event is listed in
        ``metadata["worker_events"]``, so no run can hang.  The mode used is
        ``metadata["execution"]``.  An :meth:`Execution.session` keeps its worker
        processes between runs (one start-up for many short runs).
    parallel, workers, time_limit
        Deprecated spellings of ``execution`` (one release, with a
        ``DeprecationWarning``): ``parallel=n`` is ``Execution("threads", workers=n)``,
        ``workers=n`` is ``Execution("processes", workers=n)``, ``time_limit=t`` is
        ``Execution(time_limit=t)``.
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
        Recorded in the metadata only (Algorithm 1 draws nothing at random; the
        argument lets callers that sampled x0 keep their seed with the result).
    controller_factory : callable, optional
        Called as ``controller_factory(model, options, cell_rows=...)`` instead of
        ``TrackingMPC(model, options)`` to get each controller;
        :func:`mpcc.sweep`'s workers pass a cache so that a controller is built
        once per process.  It must return a controller equivalent to
        ``TrackingMPC(model, options)`` and never one another thread uses.
    safety_radius : float, default 0
        Robot footprint radius r >= 0.  When > 0 every robot's predicted
        positions are constrained to its buffered Voronoi cell (its cell shrunk
        by r from every bisector, :func:`mpcc.buffered_voronoi_cells`) computed
        from the current positions, passed as parameters of the built problem;
        the applied step is checked and falls back to a motion that stays in the
        cell (``mpcc.fleet.safety``), so robots stay >= 2r apart.  The region
        itself is not shrunk.  0 is the paper's problem exactly.  Robots starting
        closer than 2r raise ValueError naming them.
    dt : float, optional
        Seconds per iteration for a time-varying density.  Default: the models'
        sampling time (``model.dt``, else ``model.Ts``); required for a
        TimeVaryingDensity when the models have none.  Unused for a static Φ.
    reference_update : {"gate", "centroids", "predicted", "fixed-point"} or callable, optional
        ``"fixed-point"`` (the default for a static Φ): the gate of lines 8-10 of
        Algorithm 1 decides the updates on the centroids and records the errors, but
        each robot tracks where Lloyd's algorithm ends from the fleet's positions (a
        centroidal configuration, :class:`mpcc.fleet.fixed_point.FixedPointReferences`),
        with the path cost on (``MPCOptions(path_weight="auto")``), so that vehicles
        drive there in one go instead of parking anew at every centroid; the gate
        rarely opens, so convergence rests on the MPC tracking a constant, centroidal
        reference rather than on Proposition 1 (``references`` records the tracked
        points; docs/theory.md, docs/motion_path.md).  Not with ``learning``.
        ``"gate"``: lines 8-10 of Algorithm 1 as the paper states them, the references
        the centroids (:func:`mpcc.reproduce_paper` uses it).
        ``"centroids"``: the references move to the current centroids
        ``c_i(p(k), t_k)`` at every iterate.  ``"predicted"`` (the default for a
        TimeVaryingDensity): at every iterate the references are the centroids the
        fleet will chase ``lookahead`` steps ahead, ``c_i(p(L), t_k + L dt)`` with
        p(L) the fleet rolled out from p(k) by speed-limited Lloyd on
        ``Φ(·, t_k + l dt)`` at each robot's top speed
        (:class:`mpcc.fleet.prediction.PredictedReferences`); it makes up for the
        MPC's lag behind a moving Φ (docs/motion.md, moving densities).  With a
        moving Φ the gate closes once the robots park on stale references.  Only
        the gate on a static Φ has Proposition 1's guarantee on H (with
        ``"fixed-point"`` it holds at the updates the gate grants, rarely any); the constraints
        and the separation do not depend on the references.  A callable ``f(k,
        t_k, positions, centroids)`` returning (M, 2) references sets them at
        every iterate (a planned schedule, e.g. :meth:`mpcc.PeriodicPlan.references`).
    lookahead : int, optional
        Steps L >= 0 of the prediction of ``reference_update="predicted"``
        (default :data:`mpcc.fleet.prediction.PREDICTION_STEPS`, 5); 0 is
        ``"centroids"``.  Only with that rule (else ValueError).
    max_cell_rows : int, optional
        Half-planes per buffered cell the MPC is built for (default
        min(M - 1, 10)); a robot whose cell needs more holds (recorded).
    tol : float, optional
        Stop once the fleet is centroidal to ``tol``: after the first iteration
        with ``max_i ||p_i - c_i(p)|| <= tol * D`` (D the region's diameter;
        relative, as in :func:`mpcc.lloyd` and :func:`mpcc.check_proposition1`),
        ``stop_reason "tol"``.  None runs all iterations.
    settle_radius : float or None
        Documented relaxation of the gate (Algorithm 1, line 8), in position
        units: a robot within ``settle_radius`` of its reference never blocks an
        update (a strict decrease still needs a genuine decrease), and once every
        robot is within it the references move on (the robots have arrived: with
        the target cost's dead band ``MPCOptions.target_tolerance`` they park up
        to that far from their references and would otherwise hold stale
        references forever).  Conditions (1) and (2) of Proposition 1 then hold up
        to ``settle_radius`` (:func:`mpcc.check_proposition1` reads it from the
        result's metadata).  None (default): the largest
        :func:`mpcc.control.mpc.arrival_radius` of the fleet's controllers
        (``target_tolerance + 2 norm_epsilon``; 0 without a dead band, the paper's
        gate); 0: the paper's gate.
    learning : ActiveLearning, optional
        Learn Φ while covering it (:mod:`mpcc.fleet.learning`): every robot
        measures the true density at every iterate, the server refits a
        :class:`mpcc.GPDensity` and takes the references from its strategy;
        ``density`` must then be None.  The references move at every iterate
        while the model learns and under the paper's gate once it is frozen
        (``reference_update="gate"``: the gate throughout).  The result's
        ``learning`` records hold the samples, the model's hyperparameters, the
        largest std per iterate, each reference's reason, ``true_costs`` and
        ``regret``; ``costs`` is H of the model's density.
    **options
        Fields of :class:`mpcc.MPCOptions` (``Q``, ``R``, ...): the deprecated spelling
        of ``mpc_options=mpcc.MPCOptions(...)`` (one release, with a
        ``DeprecationWarning``); unknown names raise ``TypeError``.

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
    setup = prepare(model, x0, region, density, iterations, horizon, backend, mpc_options=mpc_options,
                    robot_options=robot_options, gate_tol=gate_tol, **options)
    if options:
        warnings.warn("passing MPC options to simulate_mpcc as keywords "
                      f"({', '.join(sorted(options))}) is deprecated; use "
                      "mpc_options=mpcc.MPCOptions(...) instead", DeprecationWarning, stacklevel=2)
    execution = _execution(execution, parallel, workers, time_limit)
    learner = _learner(learning, setup, density, reference_update, checkpoint)
    if learner is not None:
        reference_update = "centroids" if reference_update is None else reference_update
    run = _run_options(setup, density, tol=tol, settle_radius=settle_radius, safety_radius=safety_radius,
                       max_cell_rows=max_cell_rows, dt=dt, reference_update=reference_update,
                       execution=execution, controller_factory=controller_factory,
                       checkpoint_every=checkpoint_every, callback=callback, lookahead=lookahead)
    setup = _resolved(setup, run)
    record_predictions = bool(record_predictions)
    md = _metadata(setup, run, density, seed, optimal_cost)
    if learner is not None:
        md["learning"] = learner.metadata()
    md["fingerprint"] = fingerprint(setup.x0, setup.region.vertices, setup.robot_models, md, record_predictions)
    K = setup.iterations
    rec = Recorder(K, setup.robot_models, setup.options[0].horizon, record_predictions, setup.region, md)
    agents = _agents(setup, run, controller_factory)
    coverage = _coverage(setup, density, run) if learner is None else learner.coverage
    refs = _References(run.reference_update, run.settle, setup.gate_tol, run.dt, learner,
                       predictor=_predictor(setup, density, run), fixed_point=_fixed_point(setup, density, run))
    start = _begin(rec, agents, setup, checkpoint, coverage, refs)
    fleet = _fleet(agents, setup, run, start, controller_factory)

    def result(**extra):
        res = rec.result(**fleet.metadata(), **extra)
        if learner is not None and "stop_reason" in extra:
            res.learning = learner.arrays(res.positions, res.costs)
        return res

    bar, stop_reason, diameter = None, "completed", float(setup.region.diameter)
    try:
        bar = _progress_bar(progress, K, start)
        r, e = rec.arrays["references"][start].copy(), rec.arrays["errors"][start].copy()
        for k in range(start, K):
            cells = _cells(rec.positions_of(rec.arrays["states"][k]), setup, run.safety_radius, run.cell_rows)
            rec.record_solves(k, fleet.act(r, cells))               # lines 3-7, local
            p = rec.positions_of(rec.arrays["states"][k + 1])
            c, h = coverage(p, k + 1)
            updated, r, e = refs.step(k, p, c, r, e)                # lines 8-10
            rec.record_iterate(k, p, c, h, updated, r, e)
            if bar is not None:
                bar.update(1)
            if checkpoint is not None and ((k + 1) % run.checkpoint_every == 0 or k + 1 == K):
                save_checkpoint(checkpoint, result(), agents)
            if callback is not None and callback(k, result()) is True:
                stop_reason = "callback"
                break
            if run.stop_tol is not None and np.max(np.linalg.norm(p - c, axis=1)) <= run.stop_tol * diameter:
                stop_reason = "tol"
                break
    except KeyboardInterrupt:
        stop_reason = "interrupted"
        warnings.warn(f"simulate_mpcc interrupted after {rec.done} of {K} iterations; returning "
                      "the partial FleetResult (stop_reason 'interrupted')", RuntimeWarning, stacklevel=2)
    except Exception as exc:
        # the iterations done are not lost: the exception carries them
        try:
            exc.result = result(stop_reason=f"error: {type(exc).__name__}: {exc}"[:300])
        except Exception:   # an exception type that refuses attributes
            pass
        raise
    finally:
        if bar is not None:
            bar.close()
        fleet.close()
    return result(stop_reason=_failed_robots(rec, stop_reason))


def _failed_robots(rec, stop_reason):
    """The stop reason, saying so (with a warning) when every solve of a robot failed."""
    success = rec.arrays["success"][:rec.done]
    robots = np.flatnonzero(~success.any(axis=0)) if len(success) else []
    if not len(robots):
        return stop_reason
    reason = (f"solver failed: every solve of robot(s) {[int(i) for i in robots]} failed "
              f"({rec.done} iterations; they applied only fallback plans)")
    warnings.warn(f"simulate_mpcc: {reason}", RuntimeWarning, stacklevel=3)
    return reason if stop_reason == "completed" else f"{stop_reason}; {reason}"


@dataclass
class _RunOptions:
    """The validated options of the loop itself (everything but the set-up and the MPC)."""

    stop_tol: float
    settle: float
    safety_radius: float
    cell_rows: int
    dt: float
    reference_update: object
    moving: bool
    lookahead: object
    n_workers: int
    mode: str
    session: object
    time_limit: float
    groups: list
    checkpoint_every: int


def _execution(execution, parallel, workers, time_limit):
    """The Execution of simulate_mpcc's arguments; the old spellings warn (one release)."""
    from .execution import Execution, ExecutionSession

    old = {k: v for k, v in (("parallel", parallel), ("workers", workers), ("time_limit", time_limit))
           if v is not None}
    if not old:
        return execution if isinstance(execution, ExecutionSession) else Execution.coerce(execution)
    if execution is not None:
        raise TypeError(f"pass execution= alone, not with {', '.join(old)} (their older spelling)")
    if parallel is not None and workers is not None:
        raise ValueError("pass either parallel (threads) or workers (processes), not both")
    if isinstance(workers, str) and workers != "auto":
        raise ValueError(f"workers must be None, a positive integer or 'auto', got {workers!r}")
    if parallel is not None:
        parallel = check_int(parallel, "parallel", 1)
    kw = {}
    if time_limit is not None:
        kw["time_limit"] = check_real(time_limit, "time_limit (seconds; inf: unbounded)", minimum=0.0,
                                      strict=True, allow_inf=True)
    if workers is not None:
        new = Execution("processes", workers=workers, **kw)
        spelled = f"execution=mpcc.Execution('processes', workers={workers!r}" + (
            f", time_limit={time_limit!r})" if kw else ")")
    elif parallel is not None:
        new = Execution("threads", workers=parallel, **kw)
        spelled = f"execution=mpcc.Execution('threads', workers={parallel!r}" + (
            f", time_limit={time_limit!r})" if kw else ")")
    else:
        new = Execution(**kw)
        spelled = f"execution=mpcc.Execution(time_limit={time_limit!r})"
    warnings.warn(f"simulate_mpcc({', '.join(f'{k}=' for k in old)}...) is deprecated; use {spelled}",
                  DeprecationWarning, stacklevel=3)
    return new


def _run_options(setup, density, *, tol, settle_radius, safety_radius, max_cell_rows, dt, reference_update,
                 execution, controller_factory, checkpoint_every, callback, lookahead=None):
    """Validate the loop's options against the set-up; see :func:`simulate_mpcc`."""
    checkpoint_every = check_int(checkpoint_every, "checkpoint_every", 1)
    if callback is not None and not callable(callback):
        raise ArgumentTypeError("callback must be callable(k, result)")
    M = len(setup.x0)
    safety_radius, cell_rows = _safety_options(safety_radius, max_cell_rows, setup)
    dt, reference_update = _time_options(density, setup.models, dt, reference_update)
    if lookahead is not None and reference_update != "predicted":
        raise ValueError(f"lookahead is the prediction of reference_update='predicted'; the rule here is "
                         f"{reference_update if isinstance(reference_update, str) else 'a callable'!r}")
    if reference_update == "predicted":
        from .prediction import PREDICTION_STEPS

        lookahead = PREDICTION_STEPS if lookahead is None else check_int(lookahead, "lookahead", 0)
    mode, count, time_limit = execution.resolve(M, controller_factory, setup.iterations)
    n_workers = count if mode == "processes" else None
    return _RunOptions(
        stop_tol=None if tol is None else check_tol(tol, "tol"),
        settle=_settle_radius(settle_radius, setup), safety_radius=safety_radius, cell_rows=cell_rows,
        dt=dt, reference_update=reference_update, moving=_is_time_varying(density), lookahead=lookahead,
        n_workers=n_workers,
        mode=mode, time_limit=time_limit, session=execution if hasattr(execution, "pool") else None,
        groups=[g.tolist() for g in np.array_split(np.arange(M), count if mode == "threads" else 1)],
        checkpoint_every=checkpoint_every)


def _settle_radius(settle_radius, setup):
    """``settle_radius``, None: the largest :func:`mpcc.control.mpc.arrival_radius` of the fleet."""
    if settle_radius is not None:
        return check_tol(settle_radius, "settle_radius")
    from ..control.mpc import arrival_radius

    return max(arrival_radius(m, o) for m, o in zip(setup.robot_models, setup.options))


def _metadata(setup, run, density, seed, optimal_cost):
    """Set-up and provenance of a run, as stored in its FleetResult."""
    opts0 = setup.options[0]
    update = run.reference_update
    return {
        "algorithm": "Algorithm 1 (Carron & Zeilinger 2020)",
        "backend": opts0.backend,
        "horizon": opts0.horizon,
        "options": jsonable(opts0.to_dict()),
        "robot_options": jsonable([o.to_dict() if o is not opts0 else None for o in setup.options]),
        "models": [m.name for m in setup.models],
        "density": None if density is None else repr(density),
        "safety_radius": run.safety_radius,
        "dt": run.dt,
        "reference_update": update if isinstance(update, str) else repr(update),
        "lookahead": run.lookahead,
        "gate_tol": setup.gate_tol,
        "settle_radius": run.settle,
        "tol": run.stop_tol,
        "seed": seed,
        "optimal_cost": optimal_cost,
        "motion_limits": [motion_limits(m) for m in setup.models],
        "versions": package_versions(),
        **plot_metadata(density, setup.robot_models),   # plain data: plots never rebuild the run
    }


def _agents(setup, run, controller_factory):
    """The M agents; their controllers are built here, or in the worker processes."""
    M = len(setup.x0)
    if run.n_workers is None:
        controllers = build_controllers(setup.models, setup.robot_models, setup.options, run.groups,
                                        factory=controller_factory, cell_rows=run.cell_rows)
    else:
        controllers = [None] * M
    return [Agent(i, setup.robot_models[i], controllers[i], setup.x0[i]) for i in range(M)]


def _coverage(setup, density, run):
    """``coverage(p, k)``: centroids and H of positions p at iteration k (Φ(·, t_k) if Φ moves)."""
    from ..coverage.cost import centroids_and_cost

    def coverage(p, k):
        # one exact diagram; the cell polygons are not built
        phi = density.at(k * run.dt) if run.moving else density
        c, h = centroids_and_cost(p, setup.region, phi)
        return np.asarray(c, float), float(h)

    return coverage


class _References:
    """Lines 1 and 8-10 of Algorithm 1 under the chosen reference-update rule.

    ``"gate"``: the paper's gate (a robot within ``settle`` of its reference never
    blocks an update, the documented relaxation); ``"centroids"``: the references
    follow the centroids at every iterate; ``"predicted"``: the references follow
    ``predictor(k, p)`` at every iterate; ``"fixed-point"``: the gate on the centroids
    (``gate_r``, the centroids of the last update), the references Lloyd's fixed point
    from the positions (``fixed_point``); a callable: a planned schedule.
    """

    def __init__(self, rule, settle, gate_tol, dt, learner=None, predictor=None, fixed_point=None):
        self.rule, self.settle, self.gate_tol, self.dt = rule, settle, gate_tol, dt
        self.learner = learner   # a LearningRun: its targets replace the centroids, its freeze brings the gate
        self.predictor = predictor
        self.fixed_point = fixed_point   # "fixed-point": the MPC tracks z, the gate checks the centroids
        self.gate_r, self.since = None, 0

    def initial(self, p0, c0):
        """(r, e) of line 1."""
        r = _scheduled(self.rule, 0, self.dt, p0, c0) if callable(self.rule) else c0
        if self.predictor is not None:
            r = self.predictor(0, p0)
        if self.learner is not None:
            r = self.learner.targets(0, p0, c0)
        e = np.linalg.norm(p0 - r, axis=1)
        if self.fixed_point is not None:
            self.gate_r = np.array(c0, dtype=float)
            r = self.fixed_point.target(p0)
        return r, e

    def resume(self, arrays, start):
        """The rule's own state after ``start`` recorded iterations (a checkpointed run)."""
        if self.fixed_point is None:
            return
        done = np.flatnonzero(arrays["updated"][:start])
        last = int(done[-1]) + 1 if len(done) else 0     # the iterate of the last update
        self.gate_r = np.array(arrays["centroids"][last], dtype=float)
        self.since = start - last

    def step(self, k, p, c, r, e):
        """(updated, r, e) after iteration k."""
        if callable(self.rule):                                  # a planned schedule
            r = _scheduled(self.rule, k + 1, self.dt, p, c)
            return True, r, np.linalg.norm(p - r, axis=1)
        if self.predictor is not None:                           # "predicted"
            r = self.predictor(k + 1, p)
            return True, r, np.linalg.norm(p - r, axis=1)
        dist = np.linalg.norm(p - (r if self.gate_r is None else self.gate_r), axis=1)
        # the documented relaxation: a settled robot never blocks, and once every robot has
        # settled (arrived within its target cost's dead band) the references move on
        arrived = self.settle > 0 and bool(np.all(dist <= self.settle))
        if self.settle > 0:
            dist = np.where(dist <= self.settle, np.minimum(dist, e), dist)
        every = arrived or (self.rule == "centroids" and (self.learner is None or not self.learner.gate()))
        updated = every or reference_gate(dist, e, tol=self.gate_tol)   # line 8
        if updated:                                              # line 9
            r = c.copy() if self.learner is None else self.learner.targets(k + 1, p, c)
            e = np.linalg.norm(p - r, axis=1)
        if self.fixed_point is not None:
            self.since = 0 if updated else self.since + 1
            if updated:
                self.gate_r, r = r, self.fixed_point.target(p)
            elif self.fixed_point.stalled(self.since, p, r, max(self.settle, self.gate_tol)):
                r = self.fixed_point.target(p)
        return updated, r, e


def _predictor(setup, density, run):
    """The rule ``"predicted"``'s :class:`.prediction.PredictedReferences`, or None."""
    if run.reference_update != "predicted":
        return None
    from .prediction import PredictedReferences

    return PredictedReferences(setup.region, density, run.dt, setup.models, run.lookahead)


def _resolved(setup, run):
    """``setup`` with every robot's ``path_weight="auto"`` resolved for the run's rule."""
    from .fixed_point import resolve_path_weight

    done = {}     # robots that shared an options object still share one
    for o in setup.options:
        if id(o) not in done:
            done[id(o)] = resolve_path_weight(o, run.reference_update)
    return replace(setup, options=[done[id(o)] for o in setup.options])


def _fixed_point(setup, density, run):
    """The rule ``"fixed-point"``'s :class:`.fixed_point.FixedPointReferences`, or None."""
    if run.reference_update != "fixed-point":
        return None
    from .fixed_point import FixedPointReferences

    return FixedPointReferences(setup.region, density)


def _learner(learning, setup, density, reference_update, checkpoint):
    """The run's LearningRun (None without learning); checks what learning cannot be combined with."""
    if learning is None:
        return None
    from .learning import ActiveLearning

    if not isinstance(learning, ActiveLearning):
        raise ArgumentTypeError(f"learning must be an ActiveLearning or None, got {type(learning).__name__}")
    if density is not None:
        raise ValueError("pass either density (known) or learning (Φ learned from measurements), not both")
    if checkpoint is not None:
        raise ValueError("checkpoint= does not support learning= yet")
    if reference_update not in (None, "gate", "centroids"):
        raise ValueError("learning= sets the references itself; reference_update must be None, 'gate' or "
                         f"'centroids', got {reference_update!r}")
    return learning.start(setup.region, len(setup.x0), gate=reference_update == "gate")


def _begin(rec, agents, setup, checkpoint, coverage, refs):
    """Line 1, or the state of a checkpointed run; returns the iteration to start from."""
    if checkpoint is not None and os.path.exists(checkpoint):
        previous, warm = load_checkpoint(checkpoint, rec.metadata["fingerprint"])
        start = rec.resume(previous)
        for i, ag in enumerate(agents):
            ag.x = rec.arrays["states"][start, i].copy()
            ag.previous = warm[i]
        rec.metadata["resumed_from"] = start
        refs.resume(rec.arrays, start)
        return start
    p0 = rec.positions_of(setup.x0)
    c0, h0 = coverage(p0, 0)
    rec.start(setup.x0, c0, h0)
    rec.arrays["references"][0], rec.arrays["errors"][0] = refs.initial(p0, c0)
    return 0


def _fleet(agents, setup, run, start, controller_factory):
    """Lines 3-7 for every agent: in this process (serial or threads) or in worker processes."""
    if run.n_workers is None:
        return LocalFleet(agents, run.groups, time_limit=run.time_limit, start=start)
    from .workers import WorkerFleet, worker_specs

    specs = worker_specs(setup.models, setup.robot_models, setup.options)
    pool = None
    if run.session is not None:   # a session's pool, kept running between runs
        pool = run.session.pool(run.n_workers, *specs, run.time_limit, run.cell_rows, controller_factory)
    return WorkerFleet(agents, *specs, run.n_workers, time_limit=run.time_limit, start=start,
                       cell_rows=run.cell_rows, controller_factory=controller_factory, pool=pool)


def _safety_options(radius, max_cell_rows, setup):
    """(safety_radius, cell_rows); checks the initial separation."""
    from .safety import check_initial_separation

    if isinstance(radius, bool) or not isinstance(radius, (int, float, np.integer, np.floating)):
        raise ArgumentTypeError(f"safety_radius must be a real number, got {type(radius).__name__}")
    radius = float(radius)
    if not (np.isfinite(radius) and radius >= 0):
        raise ValueError(f"safety_radius must be finite and >= 0, got {radius!r}")
    if radius == 0:
        return 0.0, 0
    M = len(setup.x0)
    check_initial_separation(np.stack([m.C @ x for m, x in zip(setup.robot_models, setup.x0)]), radius)
    rows = max(1, min(M - 1, 10)) if max_cell_rows is None else check_int(max_cell_rows, "max_cell_rows", 1)
    return radius, rows


def _cells(positions, setup, radius, rows):
    """Each robot's (padded rows, BufferedCell, tol) from the current positions, or None."""
    if radius == 0:
        return None
    from .safety import CELL_TOL, fleet_cells

    padded, buffered = fleet_cells(positions, setup.region, radius, rows)
    tol = CELL_TOL * setup.region.diameter
    return [(padded[i], buffered[i], tol) for i in range(len(positions))]


def _is_time_varying(density):
    from ..coverage.time_varying import TimeVaryingDensity

    return isinstance(density, TimeVaryingDensity)


def _time_options(density, models, dt, update):
    """(dt or None, reference_update); dt is None for a static density."""
    from ..coverage.time_varying import TimeVaryingDensity

    moving = isinstance(density, TimeVaryingDensity)
    update = ("predicted" if moving else "fixed-point") if update is None else update
    if not callable(update) and update not in REFERENCE_UPDATES:
        raise ValueError(f"reference_update must be one of {', '.join(map(repr, REFERENCE_UPDATES))} or a "
                         f"callable, got {update!r}")
    if moving and update == "fixed-point":
        raise ValueError("reference_update='fixed-point' needs a static density (Lloyd's fixed point of a "
                         "moving one moves); use 'predicted' for a TimeVaryingDensity")
    timed = moving or update == "predicted"
    if dt is None:
        steps = {getattr(m, "dt", None) or getattr(m, "Ts", None) for m in models}
        if timed and (None in steps or len(steps) != 1):
            raise ValueError(("a TimeVaryingDensity" if moving else "reference_update='predicted'")
                             + " needs dt (seconds per iteration): the models have "
                             + ("no sampling time" if None in steps else
                                f"different sampling times {sorted(steps)}"))
        dt = steps.pop() if len(steps) == 1 else None
    if dt is not None:
        if isinstance(dt, bool) or not isinstance(dt, (int, float, np.integer, np.floating)):
            raise ArgumentTypeError(f"dt must be a real number of seconds, got {type(dt).__name__}")
        dt = float(dt)
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be positive and finite, got {dt!r}")
    return (dt if timed or callable(update) else None), update


def _scheduled(update, k, dt, p, c):
    r = np.asarray(update(k, None if dt is None else k * dt, p.copy(), c.copy()), dtype=float)
    if r.shape != p.shape or not np.all(np.isfinite(r)):
        raise ValueError(f"reference_update({k}, ...) must return finite ({len(p)}, 2) references, "
                         f"got shape {r.shape}")
    return r


def _progress_bar(progress, total, initial):
    if not progress:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=initial, desc="MPCC", unit="it", leave=False)
