"""The nonlinear tracking MPC of problem (4)-(5) (Ferramosca et al. 2009), one robot.

:class:`TrackingMPC` builds the CasADi NLP once (SX, with the initial state x0,
the reference r and the cell's rows as parameters) and is the controller
interface the fleet layers use: :meth:`~TrackingMPC.solve` (cheap and stateless
apart from an explicit warm start, so one object serves every robot that shares a
model), :meth:`~TrackingMPC.parameters` (the one packer of the NLP's parameter
vector), :meth:`~TrackingMPC.initial_guess`, :meth:`~TrackingMPC.fallback`,
:meth:`~TrackingMPC.hold` and :meth:`~TrackingMPC.rebuild`.  How it solves is a
strategy: the exact NLP solve (:class:`mpcc.control.backends.ExactNLP`, IPOPT or
fatrop) or the real-time iteration (:class:`mpcc.control.rti.RealTimeIteration`).
The transcription lives in :mod:`mpcc.control.ocp`, the settings in
:class:`mpcc.MPCOptions`, the starts and fallback plans in
:mod:`mpcc.control.warmstart`.

Solver outcomes are data, not exceptions: a failed solve returns the shifted
previous plan (followed by the terminal law) with ``success=False`` and
``fallback=True``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .._casadi import Buffered
from .._validate import ArgumentTypeError, check_weight
from .backends import ExactNLP
from .models import Model
from .ocp import build_stage_ocp, input_weight, motion_weights
from .options import BACKENDS, TARGET_COSTS, TERMINALS, MPCOptions, default_backend
from .warmstart import WarmStarts

__all__ = ["BACKENDS", "ClosedLoop", "MPCSolution", "TARGET_COSTS", "TERMINALS", "TrackingMPC",
           "arrival_radius", "available_backends", "closed_loop", "default_norm_epsilon", "resolve_backend"]


NORM_EPSILON_SCALE = 1e-3
"""Default smoothing of the norm target cost, relative to the size of the position set."""

TARGET_TOLERANCE_SCALE = 1.0
"""Default dead band of the norm target cost (``MPCOptions.target_tolerance``), in units of
``norm_epsilon``."""


def default_norm_epsilon(model):
    """Default ``norm_epsilon``: ``1e-3`` times the diagonal of the positions' bounding box.

    The box is that of ``{C x : A_x x <= b_x}`` (the region, once
    ``model.with_region`` added it); for a model whose positions are unbounded
    it is 1e-3 (position units).  See ``norm_epsilon`` of :class:`TrackingMPC`.

    Parameters
    ----------
    model : Model

    Returns
    -------
    float
    """
    lo, hi = model.position_bounds()
    diag = float(np.linalg.norm(hi - lo))
    return NORM_EPSILON_SCALE * diag if np.isfinite(diag) and diag > 0 else NORM_EPSILON_SCALE


def arrival_radius(model, options=None):
    """How far short of its reference a :class:`TrackingMPC` may park: ``tau + 2 eps``.

    With the target cost's dead band ``tau = target_tolerance`` (``eps =
    norm_epsilon``, both filled in for ``model`` as the controller does) the robot
    stops where the artificial reference enters the band, ``tau`` plus O(eps) away;
    ``simulate_mpcc`` uses the largest of its robots' radii as the default
    ``settle_radius`` of the gate.  0 without a dead band.

    Parameters
    ----------
    model : Model
        The robot's model with the region among its constraints (``model.with_region``).
    options : MPCOptions or dict, optional

    Returns
    -------
    float
    """
    o = _filled_options(model, MPCOptions.coerce(options))
    return o.target_tolerance + 2.0 * o.norm_epsilon if o.target_tolerance > 0 else 0.0


@dataclass
class MPCSolution:
    """Result of one solve of problem (4).

    Attributes
    ----------
    u0 : (nu,) ndarray
        Input to apply now (the receding-horizon law kappa(x, r)).
    x_pred : (N+1, nx) ndarray
        Predicted states, ``x_pred[0] = x0``.
    u_pred : (N, nu) ndarray
        Predicted inputs.
    x_bar : (nx,) ndarray
        Artificial steady state.
    u_bar : (nu,) ndarray
        Its input.
    r_bar : (p,) ndarray
        Artificial reference ``C x_bar``.
    cost : float
        Optimal value of (5) (NaN-free; for a fallback, the cost of the plan returned).
    success : bool
        The solver converged and the plan meets every constraint to 1e-6.
    status : str
        The solver's return word (e.g. ``"Solve_Succeeded"``), or why the plan was rejected.
    solve_time : float
        Wall time of the solver call [s].
    iterations : int
        Solver iterations.
    fallback : bool
        True when ``u0``/``u_pred`` are the shifted previous plan (or the hold input)
        rather than a fresh optimum.
    w : (nw,) ndarray
        Steady-state decision variables (``(r_bar, s)``), used for warm starts.
    x0, reference : ndarray
        The data this solution was computed for.
    lam_g, lam_x : ndarray
        Constraint and bound multipliers (warm start of the next solve); None for a fallback.
    rti_z, rti_lam : ndarray
        Real-time iteration only: the SQP iterate (the next solve's linearisation
        point, kept even when the step was rejected) and its QP multipliers; None
        otherwise.
    """

    u0: np.ndarray
    x_pred: np.ndarray
    u_pred: np.ndarray
    x_bar: np.ndarray
    u_bar: np.ndarray
    r_bar: np.ndarray
    cost: float
    success: bool
    status: str
    solve_time: float
    iterations: int
    fallback: bool
    w: np.ndarray = field(default=None, repr=False)
    x0: np.ndarray = field(default=None, repr=False)
    reference: np.ndarray = field(default=None, repr=False)
    lam_g: np.ndarray = field(default=None, repr=False)
    lam_x: np.ndarray = field(default=None, repr=False)
    rti_z: np.ndarray = field(default=None, repr=False)
    rti_lam: np.ndarray = field(default=None, repr=False)


class TrackingMPC:
    """Tracking MPC (4)-(5) for one robot model, built once, solved many times.

    This is the controller interface of the package: the fleet layers (time limits,
    worker processes, the safety layer) use only its public methods, and its solver
    is a *strategy* behind :meth:`solve`: :class:`mpcc.control.backends.ExactNLP`
    (IPOPT or fatrop to convergence, IPOPT rescuing fatrop) for ``backend="ipopt"``
    / ``"fatrop"``, :class:`mpcc.control.rti.RealTimeIteration` for ``"rti"``.

    ========================  ===========================================================
    :meth:`solve`             one solve of (4) with the strategy (warm start, cell)
    :meth:`solve_exact`       one exact NLP solve, whatever the strategy
    :meth:`parameters`        the NLP parameter vector ``p`` of a solve (the one packer)
    :meth:`cell_parameters`   the cell's part of ``p``
    :meth:`initial_guess`     the warm start: shifted previous plan (or the robot held)
    :meth:`fallback`          the plan applied when a solve fails (shifted previous plan)
    :meth:`hold`              the plan holding the steady state at the robot's position
    :meth:`solution_from`     an :class:`MPCSolution` from a decision vector
    :meth:`validate`          checked ``(x0, reference)``
    :meth:`rebuild`           a fresh controller with the same model, options and cell rows
    ========================  ===========================================================

    One object must not be used from two threads at once (its solvers evaluate in
    preallocated memory); the fleet builds one per thread or process.

    Parameters
    ----------
    model : Model
        Robot model; its state constraints should already contain the region
        (``model.with_region(region)``).
    options : MPCOptions, optional
        The settings (horizon, weights, target cost, terminal ingredient, backend,
        solver options); see :class:`mpcc.MPCOptions` for each field and its default.
    cell_rows : int, optional
        When > 0, :meth:`solve` takes a position cell ``cell = (A, b)`` of at most
        this many half-planes ``A q <= b`` (a buffered Voronoi cell), passed as
        parameters of the built problem (never rebuilt) and imposed on every
        predicted position that carries state constraints and on r_bar (with the
        terminal set).  Default 0: no cell, the problem without it exactly.
    **overrides
        Fields of :class:`mpcc.MPCOptions` to change (``TrackingMPC(model, horizon=10)``);
        unknown names raise ``TypeError``.

    Attributes
    ----------
    model : Model
    options : MPCOptions
        The options in force: the defaults filled in (``Q``, ``R``, ``norm_epsilon``)
        and ``backend`` the solver this controller uses (never None).
    ocp : mpcc.control.ocp.StageOCP
        The transcription.
    warm_starts : mpcc.control.warmstart.WarmStarts
        Its initial points and fallback plans.
    exact : mpcc.control.backends.ExactNLP
        The exact NLP solve (the strategy of ``"ipopt"`` / ``"fatrop"``; the cold and
        lagging solves of ``"rti"``).
    strategy : ExactNLP or RealTimeIteration
        What :meth:`solve` calls.

    Examples
    --------
    >>> import mpcc
    >>> square = mpcc.ConvexPolygon.box(0, 0, 1, 1)               # doctest: +SKIP
    >>> mpc = mpcc.TrackingMPC(mpcc.Bicycle().with_region(square))  # doctest: +SKIP
    >>> sol = mpc.solve([0.1, 0.1, 0, 0], [0.7, 0.4])              # doctest: +SKIP
    >>> sol2 = mpc.solve(mpc.model.step(sol.x0, sol.u0), [0.7, 0.4], warm_start=sol)  # doctest: +SKIP
    """

    def __init__(self, model, options=None, *, cell_rows=0, **overrides):
        if not isinstance(model, Model):
            raise ArgumentTypeError(f"model must be an mpcc.Model, got {type(model).__name__}")
        if isinstance(cell_rows, bool) or not isinstance(cell_rows, (int, np.integer)) or cell_rows < 0:
            raise ValueError(f"cell_rows must be an integer >= 0, got {cell_rows!r}")
        self.cell_rows = int(cell_rows)
        options = MPCOptions.coerce(options)
        if overrides:
            options = options.replace(**overrides)
        backend = resolve_backend(options.backend)
        self.options = _filled_options(model, options.replace(backend=backend))
        self.model = model
        o = self.options
        self.ocp = build_stage_ocp(model, o.horizon, o.Q, o.R, o.target_weight, o.target_cost,
                                   o.terminal, o.ingredients, o.norm_epsilon, cell_rows=self.cell_rows,
                                   target_tolerance=o.target_tolerance, **motion_weights(o, model))
        self.warm_starts = WarmStarts(self.ocp, model, self.terminal_gain)
        self._cost_fn = ca.Function("J", [self.ocp.nlp["x"], self.ocp.nlp["p"]], [self.ocp.nlp["f"]])
        self._steady_eval = Buffered(self.ocp.xbar)
        # Only the chosen NLP solver is built now.  IPOPT, the rescue of a failed fatrop
        # solve, is built on the first failure: most fatrop runs never need it, and
        # building it is a third of the start-up of a short run.  For "rti" the NLP
        # solver (its cold and lagging solves) is fatrop where this build has it.
        nlp = backend if backend != "rti" else ("fatrop" if ca.has_nlpsol("fatrop") else "ipopt")
        self.exact = ExactNLP(self, nlp, stacklevel=3)
        if self.exact.fallback is not None and backend != "rti":
            self.options = self.options.replace(backend="ipopt")   # rti keeps its steps
        self.strategy = self.exact
        if backend == "rti":
            from .rti import RealTimeIteration, rti_settings

            self.strategy = RealTimeIteration(self, rti_settings(self.options.solver_options))

    @property
    def nlp_backend(self):
        """str: the NLP solver of the exact solves (for ``"rti"``: fatrop where it builds, else IPOPT)."""
        return self.exact.name

    # the options, read through (one place holds them)
    horizon = property(lambda self: self.options.horizon, doc="int: the horizon N.")
    Q = property(lambda self: self.options.Q, doc="(nx, nx) ndarray: the stage state weight.")
    R = property(lambda self: self.options.R, doc="(nu, nu) ndarray: the stage input weight.")
    target_weight = property(lambda self: self.options.target_weight, doc="float: w_t.")
    target_cost = property(lambda self: self.options.target_cost, doc="str: the target cost.")
    terminal = property(lambda self: self.options.terminal, doc="str: the terminal ingredient.")
    ingredients = property(lambda self: self.options.ingredients, doc="the terminal ingredients or None.")
    backend = property(lambda self: self.options.backend,
                       doc="str: the solver in use ('ipopt', 'fatrop' or 'rti'; never None).")
    norm_epsilon = property(lambda self: self.options.norm_epsilon, doc="float: eps of the norm target cost.")
    max_solver_iterations = property(lambda self: self.options.max_solver_iterations,
                                     doc="int or None: the solver's iteration cap.")
    solver_options = property(lambda self: dict(self.options.solver_options or {}),
                              doc="dict: extra solver options.")

    @property
    def terminal_gain(self):
        """(nu, nx) ndarray or None: K of the terminal law (``terminal="ellipsoid"``), else None."""
        if self.terminal != "ellipsoid":
            return None
        return np.asarray(self.ingredients.K, dtype=float)

    @property
    def backend_fallback(self):
        """str or None: why the requested backend was replaced by IPOPT, if it was."""
        return self.exact.fallback

    # ------------------------------------------------------------- the data of a solve
    @property
    def parameter_layout(self):
        """dict of str -> slice: where each datum sits in the NLP parameter vector.

        ``"x0"`` (nx), ``"reference"`` (p), ``"u_prev"`` (nu, the input applied at the
        previous step), ``"w_prev"`` (nw, the previous artificial steady state) and
        ``"u_prev_applied"`` (1: 1.0 when ``u_prev`` was applied, the input-rate cost's
        first term on; 0.0 for the first solve of a run, that term off), and,
        with ``cell_rows > 0``, ``"cell_A"`` (2 cell_rows, row-major) and ``"cell_b"``
        (cell_rows); see :meth:`parameters`.
        """
        nx, n_pos, n, nu, nw = self.model.nx, self.model.n_pos, self.cell_rows, self.model.nu, self.ocp.nw
        at = nx + n_pos
        layout = {"x0": slice(0, nx), "reference": slice(nx, at), "u_prev": slice(at, at + nu),
                  "w_prev": slice(at + nu, at + nu + nw), "u_prev_applied": slice(at + nu + nw, at + nu + nw + 1)}
        at += nu + nw + 1
        if n:
            layout["cell_A"] = slice(at, at + 2 * n)
            layout["cell_b"] = slice(at + 2 * n, at + 3 * n)
        return layout

    def parameters(self, x0, reference, cell=None, previous=None):
        """The NLP parameter vector ``p`` of one solve (every strategy solves with it).

        This is the one place that packs the parameters of the transcription
        (:func:`mpcc.control.ocp.build_stage_ocp`); :attr:`parameter_layout` says
        where each datum sits.

        Parameters
        ----------
        x0 : (nx,) ndarray
            Validated state (see :meth:`validate`).
        reference : (p,) ndarray
            Validated reference.
        cell : tuple (A (n, 2), b (n,)), optional
            The position cell (see :meth:`solve`); None: no cell.
        previous : MPCSolution, optional
            The previous solution (the warm start): its ``u0`` is the input applied at
            the previous step and its ``w`` the previous artificial steady state, the
            references of the input-rate and steady-state continuity costs.  None (the
            first solve of a run): ``w`` of the steady state at ``x0``, and no input
            applied yet, so the input-rate cost has no term for ``u_0`` (``u_prev`` is
            that steady state's ``u_bar``, ``"u_prev_applied"`` 0).

        Returns
        -------
        (np,) ndarray
        """
        if previous is None:
            w_prev = self.warm_starts.hold_steady(x0)
            u_prev = self.warm_starts.steady(w_prev)[1]
        else:
            u_prev = np.asarray(previous.u0, dtype=float).ravel()
            w_prev = np.asarray(previous.w, dtype=float).ravel()
        applied = [0.0 if previous is None else 1.0]
        return np.concatenate([x0, reference, u_prev, w_prev, applied, self.cell_parameters(cell)])

    def cell_parameters(self, cell):
        """vec(A) row-major and b of the cell, padded to ``cell_rows`` rows (``0 q <= 1``).

        Parameters
        ----------
        cell : tuple (A (n, 2), b (n,)) or None
            None: every row padded (no cell).

        Returns
        -------
        (3 cell_rows,) ndarray
        """
        n = self.cell_rows
        if cell is None:
            return np.concatenate([np.zeros(2 * n), np.ones(n)])
        if n == 0:
            raise ValueError("cell needs a TrackingMPC built with cell_rows > 0")
        A, b = (np.asarray(a, dtype=float) for a in cell)
        if A.ndim != 2 or A.shape[1] != 2 or b.shape != (A.shape[0],):
            raise ValueError(f"cell must be (A (n, 2), b (n,)), got shapes {A.shape} and {b.shape}")
        if A.shape[0] > n:
            raise ValueError(f"cell has {A.shape[0]} half-planes, the MPC was built for cell_rows={n}")
        if not (np.all(np.isfinite(A)) and np.all(np.isfinite(b))):
            raise ValueError("cell has non-finite entries")
        Ap, bp = np.zeros((n, 2)), np.ones(n)
        Ap[:len(b)], bp[:len(b)] = A, b
        return np.concatenate([Ap.ravel(), bp])

    def validate(self, x0, reference):
        """``(x0 (nx,), reference (p,))`` as float arrays, checked.

        Parameters
        ----------
        x0 : (nx,) array_like
            A state; must satisfy the state constraints.
        reference : (p,) array_like
            A reference position.

        Returns
        -------
        x0 : (nx,) ndarray
        reference : (p,) ndarray

        Raises
        ------
        ValueError
            x0 outside the state constraints, a reference of the wrong shape or not finite.
        """
        m = self.model
        x0 = m.validate_state(x0, "x0")
        reference = np.asarray(reference, dtype=float)
        if reference.shape != (m.n_pos,):
            raise ValueError(f"reference must have shape ({m.n_pos},), got {reference.shape}")
        if not np.isfinite(reference).all():
            raise ValueError(f"reference has non-finite entries: {reference}")
        return x0, reference

    def _check_warm_start(self, warm_start):
        if warm_start is not None and not isinstance(warm_start, MPCSolution):
            raise ValueError("warm_start must be an MPCSolution (or None)")
        if warm_start is not None and (warm_start.x_pred.shape != (self.horizon + 1, self.model.nx)
                                       or warm_start.w is None or warm_start.w.shape != (self.ocp.nw,)):
            raise ValueError("warm_start comes from a TrackingMPC with another model or horizon")

    # ------------------------------------------------------------------ solve
    def solve(self, x0, reference, warm_start=None, cell=None):
        """Solve problem (4) for state ``x0`` and reference ``reference``.

        Parameters
        ----------
        x0 : (nx,) array_like
            Current state; must satisfy the state constraints (else ``ValueError``).
        reference : (p,) array_like
            Reference position r (the centroid in Algorithm 1).
        warm_start : MPCSolution, optional
            The previous solution for this robot; it is shifted one step and used
            as the initial point, and it is the fallback plan if this solve fails.
        cell : tuple (A (n, 2), b (n,)), optional
            Only with ``cell_rows >= n``: the predicted positions must satisfy
            ``A q <= b`` (rows padded with ``0 q <= 1``).  None: no cell.

        Notes
        -----
        The strategy decides how: the exact solve
        (:meth:`mpcc.control.backends.ExactNLP.solve`: the warm start, then a cold
        and a perturbed start when needed, the lowest-cost success kept) or the
        real-time iteration (:meth:`mpcc.control.rti.RealTimeIteration.solve`).

        Returns
        -------
        MPCSolution
            On failure ``success=False``, ``fallback=True`` and the shifted previous
            plan (``u_pred[1:]`` then the terminal law at ``x_N``); with no previous
            plan the robot holds its steady state at its current position
            (``u_bar`` of ``x_bar = (C x0, s0)``, ``s0`` = 0 clipped to the s box; for
            the bicycle and unicycle ``u = 0`` keeps every state exactly where it is).
        """
        x0, reference = self.validate(x0, reference)
        self._check_warm_start(warm_start)
        return self.strategy.solve(x0, reference, warm_start, self.parameters(x0, reference, cell, warm_start))

    def solve_exact(self, x0, reference, warm_start=None, cell=None):
        """One exact NLP solve of (4) (:class:`ExactNLP`), whatever ``strategy`` is.

        Parameters
        ----------
        x0 : (nx,) array_like
        reference : (p,) array_like
        warm_start : MPCSolution, optional
        cell : tuple (A (n, 2), b (n,)), optional
            As for :meth:`solve`.

        Returns
        -------
        MPCSolution
        """
        x0, reference = self.validate(x0, reference)
        self._check_warm_start(warm_start)
        return self.exact.solve(x0, reference, warm_start, self.parameters(x0, reference, cell, warm_start))

    def initial_guess(self, x0, warm_start=None):
        """The warm start of a solve: the shifted previous plan (x_0 = x0), or the robot held at x0.

        Parameters
        ----------
        x0 : (nx,) ndarray
        warm_start : MPCSolution, optional

        Returns
        -------
        z : (n_z,) ndarray
            Primal start (the NLP's decision vector).
        lam_g, lam_x : ndarray or None
            The previous multipliers shifted one stage (None without them).
        """
        return self.warm_starts.initial_guess(x0, warm_start)

    def plan_cost(self, z, parameters):
        """The cost (5) of a plan.

        Parameters
        ----------
        z : (n_z,) ndarray
            The NLP's decision vector (:meth:`WarmStarts.pack` builds one).
        parameters : (np,) ndarray
            The parameter vector (:meth:`parameters`).

        Returns
        -------
        float
        """
        return float(self._cost_fn(z, parameters))

    def solution_from(self, z, x0, reference, status, cost, lam_g=None, lam_x=None):
        """An :class:`MPCSolution` (success, no fallback) from the NLP's decision vector.

        Parameters
        ----------
        z : (n_z,) ndarray
            The decision vector (owned by the solution from now on).
        x0, reference : ndarray
            The solve's data; ``x_pred[0]`` is set to ``x0`` exactly.
        status : str
        cost : float
        lam_g, lam_x : ndarray, optional
            Multipliers (the next warm start).

        Returns
        -------
        MPCSolution
            ``solve_time`` and ``iterations`` 0 (the caller fills them in).
        """
        o = self.ocp
        w = z[o.idx_w[0]]
        xb, ub, rb = self._steady_eval(w)
        x_pred, u_pred = z[o.idx_x], z[o.idx_u]
        # x_0 is the parameter x0 itself, not the solver's copy of it
        x_pred[0] = x0
        return MPCSolution(u0=u_pred[0].copy(), x_pred=x_pred, u_pred=u_pred, x_bar=xb, u_bar=ub,
                           r_bar=rb, cost=cost, success=True, status=status, solve_time=0.0,
                           iterations=0, fallback=False, w=w, x0=x0, reference=reference,
                           lam_g=lam_g, lam_x=lam_x)

    def _plan_solution(self, plan, x0, reference, status, solve_time, iterations, parameters, cell,
                       previous=None):
        xs, us, w = plan
        xb, ub, rb = self.warm_starts.steady(w)
        if parameters is None:
            parameters = self.parameters(x0, reference, cell, previous)
        u_prev = parameters[self.parameter_layout["u_prev"]]
        cost = self.plan_cost(self.warm_starts.pack(xs, us, w, u_prev), parameters)
        return MPCSolution(u0=us[0].copy(), x_pred=xs, u_pred=us, x_bar=xb, u_bar=ub, r_bar=rb,
                           cost=cost, success=False, status=status, solve_time=solve_time,
                           iterations=iterations, fallback=True, w=w, x0=x0, reference=reference)

    def fallback(self, x0, reference, warm_start, status, solve_time=0.0, iterations=0, *,
                 cell=None, parameters=None):
        """The plan applied when a solve fails: the shifted previous plan, or :meth:`hold`'s.

        Parameters
        ----------
        x0 : (nx,) ndarray
            Current state; the plan is simulated exactly from it.
        reference : (p,) ndarray
        warm_start : MPCSolution or None
            The previous plan (None: hold).
        status : str
            Why (recorded in the solution).
        solve_time : float
            Seconds spent before falling back.
        iterations : int
        cell : tuple (A, b), optional
            The cell of the solve (enters the plan's cost only).
        parameters : (np,) ndarray, optional
            The parameter vector, when already packed (instead of ``cell``).

        Returns
        -------
        MPCSolution
            ``success=False``, ``fallback=True``; ``cost`` is the plan's cost (5).
        """
        return self._plan_solution(self.warm_starts.fallback_plan(x0, warm_start), x0, reference, status,
                                   solve_time, iterations, parameters, cell, warm_start)

    def hold(self, x0, reference, status="hold", *, cell=None):
        """The plan holding the steady state at the robot's position (u_bar repeated).

        For the bicycle and the unicycle ``u = 0`` keeps every state exactly where it is.

        Parameters
        ----------
        x0 : (nx,) ndarray
        reference : (p,) ndarray
        status : str
        cell : tuple (A, b), optional
            Enters the plan's cost only.

        Returns
        -------
        MPCSolution
            ``success=False``, ``fallback=True``.
        """
        return self._plan_solution(self.warm_starts.hold_plan(x0), x0, reference, status, 0.0, 0, None, cell)

    def rebuild(self):
        """A fresh controller with this one's model, options and cell rows (new solver memory).

        Returns
        -------
        TrackingMPC
        """
        return type(self)(self.model, self.options, cell_rows=self.cell_rows)

    def __repr__(self):
        return (f"TrackingMPC(model={self.model.name!r}, horizon={self.horizon}, backend={self.backend!r}, "
                f"terminal={self.terminal!r}, target_cost={self.target_cost!r})")


def resolve_backend(backend):
    """The solver a controller builds for ``backend`` (None: :func:`mpcc.default_backend`).

    Parameters
    ----------
    backend : str or None

    Returns
    -------
    str

    Raises
    ------
    ValueError
        The backend is not available in this CasADi build.
    """
    if backend is None:
        return default_backend()
    if backend == "rti":  # not an NLP solver: not in available_backends()
        if not ca.has_conic("hpipm"):
            raise ValueError("backend 'rti' needs CasADi's HPIPM plugin, absent from this build")
    elif backend not in available_backends():
        raise ValueError(f"backend {backend!r} is not available in this CasADi build")
    return backend


def _filled_options(model, options):
    """``options`` with the model-dependent defaults filled in (Q, R, norm_epsilon,
    target_tolerance), checked."""
    nx, nu = model.nx, model.nu
    Q = options.Q
    if Q is None:
        Q = 0.01 * np.eye(nx) + (10.0 - 0.01) * model.C.T @ model.C
    R = input_weight(options.R, model)
    Q = check_weight(Q, nx, "Q", definite=False)
    R = check_weight(R, nu, "R", definite=True)
    eps = default_norm_epsilon(model) if options.norm_epsilon is None else options.norm_epsilon
    ingredients = options.ingredients
    if options.terminal == "ellipsoid":
        P = np.asarray(ingredients.P, dtype=float)
        K = np.asarray(ingredients.K, dtype=float)
        if P.shape != (nx, nx) or K.shape != (nu, nx):
            raise ValueError(f"ingredients.P must be ({nx}, {nx}) and .K ({nu}, {nx}); "
                             f"got {P.shape} and {K.shape}")
        check_weight(P, nx, "ingredients.P", definite=True, diagonal=False)
        if not (np.isfinite(float(ingredients.alpha)) and float(ingredients.alpha) > 0):
            raise ValueError(f"ingredients.alpha must be positive, got {ingredients.alpha!r}")
    tau = options.target_tolerance
    if tau is None:
        tau = TARGET_TOLERANCE_SCALE * eps if options.target_cost == "norm" else 0.0
    return options.replace(Q=Q, R=R, norm_epsilon=float(eps), target_tolerance=float(tau))


@dataclass
class ClosedLoop:
    """One robot under :class:`TrackingMPC`, the applied trajectory and every solve.

    Attributes
    ----------
    states : (K+1, nx) ndarray
        Applied states, ``states[k+1] = model.step(states[k], inputs[k])`` exactly.
    inputs : (K, nu) ndarray
    solutions : list of MPCSolution
        One per step (predictions, r_bar, status, timing).
    reference : (p,) ndarray
    """

    states: np.ndarray
    inputs: np.ndarray
    solutions: list
    reference: np.ndarray

    @property
    def distances(self):
        """(K+1,) distance of the position to the reference."""
        return np.linalg.norm(self.states[:, :self.reference.size] - self.reference, axis=1)

    def steps_to_reach(self, tol=1e-3):
        """First k with distance < tol from then on, or None.

        Parameters
        ----------
        tol : float
            Distance to the reference, in the position's units.
        """
        far = np.flatnonzero(self.distances >= tol)
        k = 0 if far.size == 0 else int(far[-1]) + 1
        return k if k < len(self.distances) else None

    @property
    def solve_times(self):
        """(K,) solver wall times [s]."""
        return np.array([s.solve_time for s in self.solutions])

    @property
    def success(self):
        """(K,) bool."""
        return np.array([s.success for s in self.solutions])

    def margins(self, model):
        """Smallest constraint slack per step: ``(state (K+1,), input (K,))``, min_j b_j - a_j'z.

        Parameters
        ----------
        model : Model
            The model whose constraints the slack is measured against.
        """
        xs = np.min(model.b_x - self.states @ model.A_x.T, axis=1) if model.A_x.shape[0] else \
            np.full(len(self.states), np.inf)
        us = np.min(model.b_u - self.inputs @ model.A_u.T, axis=1) if model.A_u.shape[0] else \
            np.full(len(self.inputs), np.inf)
        return xs, us


def closed_loop(mpc, x0, reference, steps):
    """Run ``steps`` receding-horizon steps of ``mpc`` from ``x0`` towards ``reference``.

    Each solve is warm-started from the previous one, the first input is applied
    with ``model.step`` (never clipped).

    Parameters
    ----------
    mpc : TrackingMPC
    x0 : (nx,) array_like
    reference : (p,) array_like
    steps : int

    Returns
    -------
    ClosedLoop
    """
    if not isinstance(mpc, TrackingMPC):
        raise ValueError("mpc must be a TrackingMPC")
    if isinstance(steps, bool) or int(steps) != steps or steps < 1:
        raise ValueError(f"steps must be a positive integer, got {steps!r}")
    model = mpc.model
    x0, reference = mpc.validate(x0, reference)
    states, inputs, sols, sol = [x0], [], [], None
    for _ in range(int(steps)):
        sol = mpc.solve(states[-1], reference, warm_start=sol)
        sols.append(sol)
        inputs.append(sol.u0)
        states.append(model.step(states[-1], sol.u0))
    return ClosedLoop(np.array(states), np.array(inputs), sols, reference)


def available_backends():
    """The NLP backends this CasADi build can construct, fastest first (``"rti"``, a
    real-time approximation, is not among them: it does not reach their end).

    Returns
    -------
    list of str
    """
    order = ("fatrop", "ipopt")
    return [b for b in order if b in BACKENDS and ca.has_nlpsol(b)]
