"""The tracking MPC's settings as one dataclass, :class:`MPCOptions` (problem (4)-(5)).

``TrackingMPC(model, options)`` and ``simulate_mpcc(..., mpc_options=options)``
take it; keyword overrides (``TrackingMPC(model, horizon=10)``) go through
:meth:`MPCOptions.replace`, which rejects unknown names with a suggestion.
"""

from __future__ import annotations

import dataclasses
import difflib
from dataclasses import dataclass, field

import numpy as np

from .._validate import ArgumentTypeError, check_count, check_int, check_real

__all__ = ["BACKENDS", "MPCOptions", "TARGET_COSTS", "TERMINALS", "default_backend"]

TERMINALS = ("steady-state", "ellipsoid", "none")
"""Terminal ingredients (4f) :class:`MPCOptions` accepts."""
TARGET_COSTS = ("norm", "quadratic")
"""Target costs l_t of (5) :class:`MPCOptions` accepts."""
BACKENDS = ("ipopt", "fatrop", "rti")
"""Solvers :class:`mpcc.TrackingMPC` can build: the NLP solvers IPOPT and fatrop (where
this CasADi build has it), and ``"rti"``, the real-time iteration of
:mod:`mpcc.control.rti` (a fixed number of SQP steps on HPIPM; its cold starts use
fatrop, else IPOPT)."""


def default_backend():
    """The backend ``backend=None`` picks: fatrop where this CasADi build has it, else IPOPT.

    fatrop (a structure-exploiting interior-point solver) reaches the end IPOPT, the
    reference, reaches on the paper's problem (``tests/test_paper.py``), on convex
    polygons and the shipped models (``tests/test_fatrop_regions.py``), 2-4 x faster
    (``make bench``).  Its solves can fail to return (fatrop 1.1.8, see the backend notes),
    so :func:`mpcc.simulate_mpcc` bounds every solve in time.

    Returns
    -------
    str
    """
    import casadi

    return "fatrop" if casadi.has_nlpsol("fatrop") else "ipopt"


@dataclass(frozen=True)
class MPCOptions:
    """Settings of the tracking MPC (4)-(5); every field has a working default.

    Examples
    --------
    >>> opts = MPCOptions(horizon=10)
    >>> opts.replace(backend="fatrop").backend
    'fatrop'
    >>> MPCOptions().replace(horizion=5)
    Traceback (most recent call last):
    ...
    TypeError: unknown MPC option 'horizion' (did you mean 'horizon'?); accepted: backend, forward_weight, horizon, ingredients, input_rate_weight, jit, max_solver_iterations, norm_epsilon, path_weight, Q, R, solver_options, steady_state_weight, target_cost, target_tolerance, target_weight, terminal
    """

    horizon: int = 20
    """Prediction horizon N >= 1 (stages of (4))."""
    Q: object = None
    """Stage state weight, (nx, nx) or its (nx,) diagonal, symmetric PSD.  None: 10 on the
    position (``C'C``), 0.01 on the other states."""
    R: object = None
    """Stage input weight, (nu, nu), its (nu,) diagonal or a scalar s (s I), symmetric PD.
    None: 0.1 on every input, 0.003 on the model's turning inputs (``model.turning_inputs``,
    found from the dynamics: the Bicycle's steering rate, the Unicycle's yaw rate, a user
    differential drive's yaw rate), so that turning costs less than the drive it saves
    (``mpcc.control.ocp.default_input_weight``;
    ``MPCOptions.PAPER`` sets 0.1 I, the paper's)."""
    target_weight: float = 100.0
    """Weight w_t >= 0 of the target cost l_t.  With the norm it must exceed the sensitivity
    of the tracking cost to r_bar for the exact penalty to put r_bar on the reference."""
    target_cost: str = "norm"
    """``"norm"``: ``w_t (sqrt(|r_bar - r|^2 + eps^2) - eps)``, a smoothed Euclidean norm
    (Ferramosca's exact-penalty offset cost), which reaches the reference also for
    nonholonomic robots; ``"quadratic"``: ``w_t |r_bar - r|^2``, which parks them short."""
    norm_epsilon: float = None
    """Smoothing eps > 0 of the norm target cost, in position units.  None (default): 1e-3
    times the diagonal of the bounding box of the positions the model's state constraints
    allow (the region; 1e-3 if unbounded), see ``mpcc.control.mpc.default_norm_epsilon``:
    the cost's curvature at its kink is w_t / eps, and a tiny eps stalls the solvers where
    the optimum sits on the kink (measurements: ``docs/backend_notes.md``).  The price is an
    offset of r_bar from the reference of order eps, which vanishes as the robot arrives."""
    target_tolerance: object = 0.0
    """Dead band tau >= 0 of the target cost, in position units: an artificial reference
    r_bar within tau of the reference costs nothing, ``w_t z^3 / (z^2 + eps^2)`` with
    ``z = max(s - tau, 0)`` and ``s = sqrt(|r_bar - r|^2 + eps^2) - eps`` the smoothed
    distance (twice continuously differentiable; ``"quadratic"``: ``w_t z^2``).  A robot
    that has arrived within tau stays at rest instead of re-parking for every millimetre
    its reference moves (a wheeled robot pays a manoeuvre of path ~ sqrt(turning radius x
    offset) for a lateral offset), so the fleet ends within about tau of a centroidal configuration (``simulate_mpcc``'s
    default ``settle_radius`` lets the gate move on once every robot has arrived).  None:
    ``mpcc.control.mpc.TARGET_TOLERANCE_SCALE`` (1) x ``norm_epsilon`` for the norm
    cost, 0 for the quadratic one; 0 (default) switches it off (measurements:
    docs/motion_path.md)."""
    terminal: str = "steady-state"
    """``"steady-state"``: x_N = x_bar on the steady-state manifold, law u = u_bar;
    ``"ellipsoid"``: the Lemma-4 set (x_N - x_bar)'P(x_N - x_bar) <= alpha with cost
    ``|x_N - x_bar|_P^2`` and law u_bar + K (x - x_bar) from ``ingredients``; ``"none"``: no
    terminal ingredient (teaching only, no guarantee)."""
    ingredients: object = field(default=None, compare=False)
    """Object with ``.P``, ``.alpha`` and ``.K`` (e.g. from :func:`mpcc.terminal_ingredients`),
    required by ``terminal="ellipsoid"`` and only used by it."""
    backend: str = None
    """Solver, one of ``BACKENDS`` (``"ipopt"``, ``"fatrop"``, ``"rti"``), or None (default):
    :func:`default_backend` picks one when a controller is built (fatrop where this CasADi
    build has it, 2-4 x faster than IPOPT to the same end, else IPOPT, the reference).  The
    field stays None, so the options read the same on every machine; the built
    :class:`mpcc.TrackingMPC`'s ``backend`` (and a run's ``metadata["backend"]``) is the
    one used.  A failed fatrop solve is retried by IPOPT.  ``"rti"`` takes
    ``solver_options`` ``"rti.<name>"`` for the fields of
    :class:`mpcc.control.rti.RTISettings`."""
    input_rate_weight: object = None
    """Weight Rd of the input-rate cost ``sum_{l=0}^{N} |u_l - u_{l-1}|_Rd^2`` over the whole
    horizon, with u_{-1} the input applied at the previous step (a parameter of the problem;
    the first solve of a run, with no input applied yet, has no u_0 term) and u_N = u_bar.
    None (default): 10 times R on the drive inputs of a wheeled model, one with turning
    inputs (``mpcc.control.turning.drive_inputs``: ``model.speed_input``, the Bicycle's and
    the Unicycle's v, else every input but ``model.turning_inputs``, e.g. the acceleration of
    a user's differential drive), off for the other models (double integrators); a
    scalar multiplies R; an (nu,) diagonal or (nu, nu) PSD matrix is Rd itself; 0 switches it
    off (the paper's cost (5), ``MPCOptions.PAPER``).  With the turning weight of ``R`` it stops
    the bicycles' back-and-forth (docs/motion.md)."""
    steady_state_weight: object = None
    """Weight S of the steady-state continuity cost ``|w - w_prev|_S^2`` (w_prev: the previous
    solve's artificial steady state, a parameter; the steady state at the robot's position
    for a solve without a warm start).  A scalar weighs the free steady-state variables (the
    bicycle's heading and steering; for ``w = (x_bar, u_bar)`` all of w but the position),
    never r_bar, so the artificial reference still follows the reference; an (nw,) diagonal
    or (nw, nw) PSD matrix weighs all of w; 0 switches it off (the paper's cost (5),
    ``MPCOptions.PAPER``).  None (default): 0 for a wheeled model (one with turning inputs,
    ``model.turning_inputs``), whose turning weight keeps it from swinging and which must be
    free to park facing a new way, ``mpcc.control.ocp.STEADY_STATE_WEIGHT`` (0.1) for the
    other models (``mpcc.control.ocp.default_steady_state_weight``; docs/motion_path.md)."""
    forward_weight: float = 0.0
    """Weight w_f >= 0 of the reverse-driving cost ``w_f min(u_l[0], 0)^2`` at every stage l:
    for wheeled models, whose first input is the speed, it makes driving backwards dearer
    than forwards.  0 switches it off (leave it 0 for models whose first input is not a speed)."""
    path_weight: object = "auto"
    """Weight w_p >= 0 of the path cost ``w_p sum_l (sqrt(|p_{l+1} - p_l|^2 + eps^2) - eps)``:
    the distance the plan drives (p = C x; eps = ``norm_epsilon``), for every model.  Zero
    at rest, hence at every steady state, so the tracking argument of problem (4) is
    unchanged; it makes the plan drive the shorter way to its reference.  Linear in the
    distance, it damps the last approach to a reference, so it suits a reference that stays
    put until it is reached (:func:`mpcc.simulate_mpcc`'s rule ``"fixed-point"``) and not one
    that moves by millimetres every few steps (the paper's gate), whose robots it makes
    crawl.  ``"auto"`` (default): ``target_weight`` times
    ``mpcc.fleet.fixed_point.FIXED_POINT_PATH_WEIGHT`` (1/10) in a
    :func:`mpcc.simulate_mpcc` run with the rule ``"fixed-point"`` and a backend other than
    ``"rti"``, else 0; None: ``target_weight / 100``; a number is w_p itself, 0 switches it
    off.  Its curvature at rest is ``w_p / eps``: for a robot at rest facing across a
    reference close by, standing still can become a strict local minimum
    (docs/motion_path.md)."""
    max_solver_iterations: int = None
    """Iteration cap of every solver call (None: 300); small values inject faults."""
    solver_options: dict = None
    """Extra options merged into the backend's option dict (``{"ipopt.tol": 1e-10}``;
    ``"fatrop.<name>"`` goes to fatrop's own options)."""
    jit: bool = False
    """Compile the NLP's functions to machine code with the C compiler on ``PATH`` (CasADi's
    ``jit``, ``-O3``).  Optional: the closed loop is the same, warm solves are a little
    faster, but a build takes seconds instead of milliseconds, so it pays only for long
    runs (measurements: ``docs/backend_notes.md``).  ``True`` without a C compiler raises
    ``ValueError`` when the controller is built."""

    PAPER = {"input_rate_weight": 0.0, "steady_state_weight": 0.0, "path_weight": 0.0, "target_tolerance": 0.0,
             "R": 0.1}
    """The motion terms off: the cost (5) of the paper exactly, the problem of mpcc before
    issue 19 (``MPCOptions(**MPCOptions.PAPER)`` or ``options.replace(**MPCOptions.PAPER)``).
    The robots then reverse to steer (docs/motion.md)."""

    VEHICLE_MOTION = {"input_rate_weight": None, "steady_state_weight": None, "path_weight": None}
    """The motion terms of issue 19 (docs/motion.md) with the path cost on whatever the rule
    (``path_weight=None``, ``target_weight / 100``); by default it is on only under the rule
    ``"fixed-point"`` (``path_weight="auto"``)."""

    def __post_init__(self):
        check_count(self.horizon, "horizon", "horizon", 1)
        check_real(self.target_weight, "target_weight", minimum=0.0)
        for name, value, allowed in (("target_cost", self.target_cost, TARGET_COSTS),
                                     ("terminal", self.terminal, TERMINALS),
                                     ("backend", self.backend, BACKENDS + (None,))):
            if value not in allowed:
                raise ValueError(f"{name} must be one of {allowed}, got {value!r}")
        check_real(self.forward_weight, "forward_weight", minimum=0.0)
        if isinstance(self.path_weight, str):
            if self.path_weight != "auto":
                raise ValueError(f"path_weight must be 'auto', None or a weight >= 0, got {self.path_weight!r}")
        elif self.path_weight is not None:
            check_real(self.path_weight, "path_weight", minimum=0.0)
        for name in ("input_rate_weight", "steady_state_weight"):
            if getattr(self, name) is None:
                continue
            w = np.asarray(getattr(self, name), dtype=float)
            if not np.all(np.isfinite(w)) or (w.ndim == 0 and w < 0):
                raise ValueError(f"{name} must be a finite weight >= 0 (a scalar, diagonal or matrix), "
                                 f"got {getattr(self, name)!r}")
        if self.target_tolerance is not None:
            check_real(self.target_tolerance, "target_tolerance", minimum=0.0)
        if self.norm_epsilon is not None:
            check_real(self.norm_epsilon, "norm_epsilon", minimum=0.0, strict=True)
        if self.max_solver_iterations is not None:
            check_int(self.max_solver_iterations, "max_solver_iterations", 1)
        if not isinstance(self.jit, (bool, np.bool_)):
            raise ArgumentTypeError(f"jit must be True or False, got {self.jit!r}")
        if self.solver_options is not None and not isinstance(self.solver_options, dict):
            raise ArgumentTypeError(f"solver_options must be a dict, got {type(self.solver_options).__name__}")
        if self.ingredients is not None and self.terminal != "ellipsoid":
            raise ValueError(f"ingredients are only used with terminal='ellipsoid', not {self.terminal!r}")
        if self.terminal == "ellipsoid" and (
                self.ingredients is None
                or not all(hasattr(self.ingredients, a) for a in ("P", "alpha", "K"))):
            raise ValueError("terminal='ellipsoid' needs ingredients with .P, .alpha and .K")

    @classmethod
    def coerce(cls, value, name="options"):
        """``value`` as MPCOptions: None gives the defaults, a dict its fields.

        Parameters
        ----------
        value : MPCOptions, dict or None
        name : str
            The argument's name, for the message.

        Returns
        -------
        MPCOptions
        """
        if value is None:
            return cls()
        if isinstance(value, dict):
            return cls().replace(**value)
        if not isinstance(value, cls):
            raise ArgumentTypeError(f"{name} must be an MPCOptions (or a dict of its fields), "
                                    f"got {type(value).__name__}")
        return value

    @classmethod
    def names(cls):
        """The option names, sorted (case-insensitively)."""
        return sorted((f.name for f in dataclasses.fields(cls)), key=str.lower)

    @classmethod
    def check_names(cls, names, where=""):
        """Raise ``TypeError`` for names that are not options, suggesting the closest one.

        Parameters
        ----------
        names : iterable of str
            Candidate option names.
        where : str
            Appended to the message (e.g. ``" in simulate_mpcc"``).
        """
        valid = cls.names()
        for name in names:
            if name not in valid:
                close = difflib.get_close_matches(name, valid, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                raise TypeError(f"unknown MPC option {name!r}{where}{hint}; accepted: {', '.join(valid)}")

    def replace(self, **changes):
        """A copy with some fields changed (unknown names raise ``TypeError``).

        Parameters
        ----------
        **changes
            Field names and their new values.
        """
        self.check_names(changes)
        return dataclasses.replace(self, **changes)

    def path_weight_value(self):
        """w_p of the path cost as a float: ``"auto"`` unresolved is 0, None ``target_weight / 100``."""
        if isinstance(self.path_weight, str):     # "auto": simulate_mpcc resolves it for its rule
            return 0.0
        return float(self.target_weight) / 100.0 if self.path_weight is None else float(self.path_weight)

    def keys(self):
        """The fields set away from their defaults: ``**options`` unpacks like the older dict spelling.

        ``simulate_mpcc(..., **options)`` (deprecated) and ``TrackingMPC(model, **options)``
        keep working with an MPCOptions where a dict of fields used to be.
        """
        default = MPCOptions()
        return [f.name for f in dataclasses.fields(self)
                if not _same(getattr(self, f.name), getattr(default, f.name))]

    def __getitem__(self, name):
        if name not in self.names():
            raise KeyError(name)
        return getattr(self, name)

    def to_dict(self):
        """The fields as a dict (for metadata; ingredients as their repr)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


def _same(a, b):
    """Field values equal (arrays compared elementwise)."""
    if a is b:
        return True
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and a.shape == b.shape and bool(
            np.array_equal(a, b))
    try:
        return bool(a == b)
    except Exception:  # noqa: BLE001 -- incomparable values differ
        return False
