"""Robot models: discrete-time dynamics (2), polytopic constraints (3), the bicycle (7).

A :class:`Model` holds a discrete-time map ``x+ = f(x, u)`` written with CasADi
operations, the position selector ``C`` of eq. (2), the state and input polytopes
``X = {x : A_x x <= b_x}`` and ``U = {u : A_u u <= b_u}`` of eq. (3) and, where
known, an explicit parametrisation of its steady states ``(x_bar, u_bar) =
g(r, s)`` (Assumption 2(1)) with ``C x_bar = r`` and ``s`` a vector of free
parameters in a box.  The tracking MPC (problem (4)) uses that parametrisation
instead of the equality ``x_bar = f(x_bar, u_bar)`` of (4h), which is
rank-deficient for the bicycle (every state at rest is an equilibrium).

The polytopes themselves are built and checked in :mod:`mpcc.control.constraints`, continuous
dynamics discretised in :mod:`mpcc.control.discretise`.

Three robots are provided: :class:`Bicycle` (eq. (7) with the Section 6
constraints), :class:`Unicycle` and the holonomic :class:`DragDoubleIntegrator`
(whose linearisation at rest is stabilisable, so Algorithm 2 applies).
:func:`check_position_invariance` checks Assumption 1 numerically.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .._casadi import ThreadLocalBuffered
from .._validate import ArgumentTypeError, as_matrix, check_int, check_positive
from .constraints import (
    as_vector_1d,
    box_polytope,
    check_nonempty,
    check_rows,
    polytope,
    position_bounds,
    violation,
    with_bounds,
)
from .discretise import discretise
from .turning import turning_inputs as find_turning_inputs

__all__ = [
    "Bicycle",
    "DragDoubleIntegrator",
    "Model",
    "Unicycle",
    "box_polytope",   # defined in .constraints, kept importable from here
    "check_position_invariance",
]

_CASADI_TYPES = (ca.SX, ca.MX)


def _is_symbolic(*args):
    return any(isinstance(a, _CASADI_TYPES) for a in args)


def _function_name(name):
    """``name`` as a valid CasADi function name (a letter first, then letters, digits and
    single underscores).

    A model's name is free text (it labels plots and results: ``"my robot"``,
    ``"robot-1"``); only the CasADi functions built from it need an identifier.
    """
    ident = re.sub(r"_+", "_", re.sub(r"[^0-9A-Za-z]", "_", name)).strip("_")
    return ident if ident[:1].isalpha() else ("m_" + ident).rstrip("_")


def input_bounds(model):
    """The largest ``|u_j|`` each input's own rows of ``A_u u <= b_u`` allow.

    Parameters
    ----------
    model : Model

    Returns
    -------
    (nu,) ndarray
        ``min |b_i / a_ij|`` over the rows that bound u_j alone; inf where none does.

    Examples
    --------
    >>> input_bounds(Bicycle(v_max=0.5, delta_max=2.0)).tolist()
    [0.5, 2.0]
    """
    A, b = np.asarray(model.A_u, dtype=float), np.asarray(model.b_u, dtype=float)
    out = np.full(model.nu, np.inf)
    if A.shape[0] == 0:
        return out
    alone = np.count_nonzero(A, axis=1) == 1
    for i in np.flatnonzero(alone):
        j = int(np.flatnonzero(A[i])[0])
        out[j] = min(out[j], abs(b[i] / A[i, j]))
    return out


class Model:
    """A discrete-time robot ``x+ = f(x, u)`` with position ``p = C x`` (eq. (2), (3)).

    Parameters
    ----------
    f : callable
        ``f(x, u)`` written with CasADi operations (``ca.cos``, ``ca.vertcat``...),
        returning an ``(nx,)`` or ``(nx, 1)`` expression.  It is traced once on
        CasADi ``SX`` symbols; numeric calls go through the traced function.
    nx, nu : int
        State and input sizes.
    C : (n_pos, nx) array_like, optional
        Position selector, ``p = C x``.  None for dynamics without a position
        (:meth:`from_function`); such a model cannot join a fleet.
    A_x, b_x : (m_x, nx), (m_x,) array_like, optional
        State polytope ``A_x x <= b_x`` (default: unconstrained).
    A_u, b_u : (m_u, nu), (m_u,) array_like, optional
        Input polytope ``A_u u <= b_u`` (default: unconstrained).
    steady_state : callable, optional
        Explicit steady-state parametrisation ``(x_bar, u_bar) = steady_state(r, s)``
        with ``r`` of size p and ``s`` of size ``n_steady``, written with CasADi
        operations.  It must satisfy ``C x_bar = r`` and ``f(x_bar, u_bar) = x_bar``
        (both are checked numerically at construction).  Without it the MPC
        falls back to the implicit equality ``x_bar = f(x_bar, u_bar)``.
    n_steady : int
        Number of free steady-state parameters s.
    steady_lower, steady_upper : (n_steady,) array_like, optional
        Box on s (default unbounded).
    name : str
    state_names, input_names : sequence of str, optional
    state_labels, input_labels : sequence of str, optional
        One label per constraint row, used in error messages.
    state_bounds, input_bounds : dict or (lower, upper), optional
        Box bounds appended to the polytope rows, so boxes need no hand-written
        rows: a dict from a name of ``state_names`` / ``input_names`` (or an
        integer index) to ``(lower, upper)``, e.g. ``{"v": (-0.5, 0.5)}``, or a
        pair of ``(nx,)`` / ``(nu,)`` arrays.  ``-inf`` / ``inf`` (or None) leave
        a side open.
    dt : float, optional
        Sampling time [s] of the discrete-time map (metadata, e.g. for
        time-varying densities); :meth:`from_continuous` sets it.
    turning_inputs : sequence of str or int, optional
        The inputs that steer (names of ``input_names`` or indices), which the default
        input weight R of :class:`mpcc.MPCOptions` weighs less.  None (default): found from
        the dynamics, :func:`mpcc.control.turning.turning_inputs` (the inputs with no
        first-order effect on the position at rest, e.g. a yaw rate); ``()`` declares none.

    Attributes
    ----------
    nx, nu : int
        State and input sizes.
    n_pos : int
        Size of the position ``p = C x`` (2 for a planar robot; 0 for a model without one).
    C : (p, nx) ndarray
    A_x, b_x, A_u, b_u : ndarray
    function : casadi.Function
        ``f`` traced on SX, ``(x, u) -> x+``.
    region : ConvexPolygon or None
        The region added to the state constraints by :meth:`with_region`.
    dt : float or None
        Sampling time [s], where known.
    speed_input : int or None
        Index of the input that is the robot's forward speed (a wheeled model: 0 for the
        Bicycle and the Unicycle), None for the others.  The default input-rate cost of
        :class:`mpcc.MPCOptions` weighs it; set it on a user model with such an input.
    turning_inputs : tuple of int
        Indices of the inputs that steer (the Bicycle's steering rate, a yaw rate): as
        given, else found from the dynamics on first use
        (:func:`mpcc.control.turning.turning_inputs`).  The default input weight R of
        :class:`mpcc.MPCOptions` weighs them by ``mpcc.control.ocp.TURN_WEIGHT``.

    Notes
    -----
    Models pickle (the traced CasADi functions carry the dynamics), so they can
    be sent to worker processes.
    """

    speed_input = None

    def __init__(self, f, nx, nu, C, A_x=None, b_x=None, A_u=None, b_u=None,
                 steady_state=None, n_steady=0, steady_lower=None, steady_upper=None,
                 name="model", state_names=None, input_names=None,
                 state_labels=None, input_labels=None, state_bounds=None, input_bounds=None,
                 dt=None, turning_inputs=None):
        if not callable(f):
            raise ArgumentTypeError(f"f must be callable f(x, u), got {type(f).__name__}")
        for label, val in (("nx", nx), ("nu", nu), ("n_steady", n_steady)):
            if isinstance(val, bool) or int(val) != val or val < (0 if label == "n_steady" else 1):
                raise ValueError(f"{label} must be a {'non-negative' if label == 'n_steady' else 'positive'} integer, got {val!r}")
        self.nx, self.nu, self.n_steady = int(nx), int(nu), int(n_steady)
        self.name = str(name)
        self.state_names = self._names(state_names, self.nx, "x", "state_names")
        self.input_names = self._names(input_names, self.nu, "u", "input_names")
        self.region = None  # the polygon added by with_region, if any
        self.C = np.zeros((0, self.nx)) if C is None else as_matrix(C, "C", cols=self.nx)
        if C is not None and (self.C.shape[0] != 2 or np.linalg.matrix_rank(self.C) != 2):
            raise ValueError(f"C must select the robot's 2 planar position coordinates from its {self.nx} "
                             f"states (shape (2, {self.nx}), rank 2; e.g. the first two rows of "
                             f"np.eye({self.nx})), got shape {self.C.shape}"
                             + (f" of rank {np.linalg.matrix_rank(self.C)}" if self.C.shape[0] == 2 else ""))
        self.n_pos = self.C.shape[0]
        self.dt = None if dt is None else check_positive(dt, "dt")
        self._turning_inputs = None if turning_inputs is None else self._input_indices(turning_inputs,
                                                                                      "turning_inputs")
        self.A_x, self.b_x, self.state_labels = polytope(A_x, b_x, self.nx, "A_x", "b_x", state_labels)
        self.A_u, self.b_u, self.input_labels = polytope(A_u, b_u, self.nu, "A_u", "b_u", input_labels)
        self.A_x, self.b_x, self.state_labels = with_bounds(
            self.A_x, self.b_x, self.state_labels, state_bounds, self.state_names, "state_bounds")
        self.A_u, self.b_u, self.input_labels = with_bounds(
            self.A_u, self.b_u, self.input_labels, input_bounds, self.input_names, "input_bounds")
        check_nonempty(self.A_x, self.b_x, "state constraint set X = {x : A_x x <= b_x}")
        check_nonempty(self.A_u, self.b_u, "input constraint set U = {u : A_u u <= b_u}")
        xs, us = ca.SX.sym("x", self.nx), ca.SX.sym("u", self.nu)
        try:
            fx = ca.vec(ca.SX(f(xs, us)))
        except Exception as exc:  # a user f that cannot be traced is a usage error
            raise ValueError(f"f(x, u) could not be evaluated on CasADi symbols: {exc}") from exc
        if fx.numel() != self.nx:
            raise ValueError(f"f(x, u) returns {fx.numel()} entries, expected nx = {self.nx} "
                             f"(f must return nx = {self.nx} values)")
        self.function = ca.Function(f"{_function_name(self.name)}_f", [xs, us], [fx], ["x", "u"], ["x_next"])
        self._evaluator = ThreadLocalBuffered(self.function)
        if steady_state is None:
            if self.n_steady:
                raise ValueError("n_steady > 0 given without a steady_state parametrisation")
            self.steady_lower = np.zeros(0)
            self.steady_upper = np.zeros(0)
            self.steady_function = None
        else:
            if not callable(steady_state):
                raise ValueError("steady_state must be callable steady_state(r, s)")
            lo = np.full(self.n_steady, -np.inf) if steady_lower is None else steady_lower
            hi = np.full(self.n_steady, np.inf) if steady_upper is None else steady_upper
            self.steady_lower = as_vector_1d(lo, "steady_lower", self.n_steady, allow_inf=True)
            self.steady_upper = as_vector_1d(hi, "steady_upper", self.n_steady, allow_inf=True)
            if np.any(self.steady_lower > self.steady_upper):
                raise ValueError("steady_lower must not exceed steady_upper")
            rs, ss = ca.SX.sym("r", self.n_pos), ca.SX.sym("s", self.n_steady)
            try:
                xb, ub = steady_state(rs, ss)
            except Exception as exc:
                hint = ""
                if self.n_steady == 0:
                    hint = ("; n_steady = 0, so s is empty: if steady_state uses s (e.g. s[0] for a "
                            "free heading), pass n_steady=<number of entries of s> (and "
                            "steady_lower/steady_upper for its box)")
                first = str(exc).strip().splitlines()[-1] if str(exc).strip() else type(exc).__name__
                raise ValueError(f"steady_state(r, s) could not be evaluated on CasADi symbols "
                                 f"(r of size {self.n_pos}, s of size {self.n_steady}): {first}{hint}") from exc
            xb, ub = ca.vec(ca.SX(xb)), ca.vec(ca.SX(ub))
            if xb.numel() != self.nx or ub.numel() != self.nu:
                raise ValueError(f"steady_state(r, s) must return (x_bar (nx={self.nx}), u_bar (nu={self.nu})), "
                                 f"got sizes {xb.numel()}, {ub.numel()}")
            self.steady_function = ca.Function(f"{_function_name(self.name)}_steady", [rs, ss], [xb, ub],
                                               ["r", "s"], ["x_bar", "u_bar"])
            self._check_steady_parametrisation()

    @classmethod
    def from_function(cls, f, nx, nu, name="f"):
        """A model of plain dynamics ``x+ = f(x, u)`` without position or constraints.

        What :func:`mpcc.terminal_ingredients` and friends wrap a plain callable in.

        Parameters
        ----------
        f : callable
            ``f(x, u)`` written with CasADi operations.
        nx, nu : int
            State and input sizes.
        name : str

        Returns
        -------
        Model
        """
        return cls(f, nx, nu, None, name=name)

    @classmethod
    def from_continuous(cls, f, nx, nu, dt, method="rk4", C=None, substeps=1, **options):
        """A discrete-time model from continuous dynamics ``dx/dt = f(x, u)``.

        The input is held constant over each sampling interval (zero-order hold)
        and the ODE is integrated with ``substeps`` fixed steps of ``method``; the
        result is an ordinary :class:`Model` (its ``function`` is the discrete map).

        Parameters
        ----------
        f : callable
            ``f(x, u) -> (nx,)`` time derivative, written with CasADi operations.
        nx, nu : int
            State and input sizes.
        dt : float
            Sampling time [s], > 0 (stored as ``model.dt``).
        method : {"rk4", "euler"}
            Classical 4th-order Runge-Kutta (default) or explicit Euler.
        C : (2, nx) array_like, optional
            Position selector; default: the first two states are the position.
        substeps : int
            Integration steps per sampling interval (>= 1).
        **options
            Any other :class:`Model` argument (``state_bounds``, ``input_bounds``,
            ``A_x``/``b_x``, ``steady_state``, ``name``, ``state_names``, ...).

        Returns
        -------
        Model

        Examples
        --------
        A differential-drive robot with states (px, py, theta, v) and inputs (a, omega):

        >>> import casadi as ca
        >>> def xdot(x, u):
        ...     return ca.vertcat(x[3] * ca.cos(x[2]), x[3] * ca.sin(x[2]), u[1], u[0])
        >>> robot = Model.from_continuous(xdot, 4, 2, dt=0.1,
        ...                               state_names=["px", "py", "theta", "v"],
        ...                               input_names=["a", "omega"],
        ...                               state_bounds={"v": (-0.5, 0.5)},
        ...                               input_bounds={"a": (-1, 1), "omega": (-2, 2)})
        >>> robot.dt, robot.step([0, 0, 0, 0.5], [0, 0]).round(6).tolist()
        (0.1, [0.05, 0.0, 0.0, 0.5])
        """
        if not callable(f):
            raise TypeError(f"f must be callable f(x, u), got {type(f).__name__}")
        for label, val in (("nx", nx), ("nu", nu), ("substeps", substeps)):
            if isinstance(val, bool) or not isinstance(val, (int, np.integer)):
                raise TypeError(f"{label} must be an integer, got {type(val).__name__}")
            if val < 1:
                raise ValueError(f"{label} must be >= 1, got {val}")
        if isinstance(dt, bool) or not isinstance(dt, (int, float, np.integer, np.floating)):
            raise TypeError(f"dt must be a number (seconds), got {type(dt).__name__}")
        dt = check_positive(dt, "dt")
        if "dt" in options:
            raise TypeError("dt is given twice")
        step = discretise(f, dt, method=method, substeps=int(substeps))
        if C is None:
            C = _selector(int(nx)) if nx >= 2 else np.eye(2, int(nx))
        options.setdefault("name", "continuous_model")
        return cls(step, int(nx), int(nu), C, dt=dt, **options)

    @property
    def turning_inputs(self):
        """Indices of the inputs that steer, as declared or found from the dynamics (tuple of int).

        Found once, on first use, by :func:`mpcc.control.turning.turning_inputs`: the inputs
        that reach the position only through the motion (no first-order effect at rest).

        Examples
        --------
        >>> Bicycle().turning_inputs
        (1,)
        """
        found = self.__dict__.get("_turning_inputs")
        if found is None:
            found = find_turning_inputs(self)
            self.__dict__["_turning_inputs"] = found
        return found

    # ----------------------------------------------------------------- helpers
    def _input_indices(self, inputs, label):
        """A sorted tuple of input indices from names of ``input_names`` or integers."""
        if isinstance(inputs, (str, int, np.integer)):
            inputs = [inputs]
        try:
            items = list(inputs)
        except TypeError:
            raise ArgumentTypeError(f"{label} must be a sequence of input names or indices, "
                                    f"got {type(inputs).__name__}") from None
        out = set()
        for item in items:
            if isinstance(item, str):
                if item not in self.input_names:
                    raise ValueError(f"{label}: {item!r} is not an input name; the inputs are {self.input_names}")
                out.add(self.input_names.index(item))
            elif isinstance(item, (int, np.integer)) and not isinstance(item, bool):
                if not 0 <= int(item) < self.nu:
                    raise ValueError(f"{label}: input index {item} is out of range 0..{self.nu - 1}")
                out.add(int(item))
            else:
                raise ArgumentTypeError(f"{label} entries must be input names or indices, got {item!r}")
        return tuple(sorted(out))

    @staticmethod
    def _names(names, n, prefix, label):
        if names is None:
            return [f"{prefix}[{i}]" for i in range(n)]
        names = [str(s) for s in names]
        if len(names) != n:
            raise ValueError(f"{label} must have {n} entries, got {len(names)}")
        return names

    def _check_steady_parametrisation(self):
        rng = np.random.default_rng(0)
        lo = np.where(np.isfinite(self.steady_lower), self.steady_lower, -1.0)
        hi = np.where(np.isfinite(self.steady_upper), self.steady_upper, 1.0)
        for _ in range(5):
            r = rng.uniform(-1.0, 1.0, self.n_pos)
            s = rng.uniform(lo, hi) if self.n_steady else np.zeros(0)
            xb, ub = self.steady_state(r, s)
            if not np.allclose(self.C @ xb, r, rtol=0, atol=1e-9):
                raise ValueError(f"steady_state(r, s) does not satisfy C x_bar = r at r={r}, s={s}")
            res = np.max(np.abs(self.step(xb, ub) - xb))
            if res > 1e-9:
                raise ValueError(f"steady_state(r, s) is not a steady state at r={r}, s={s}: "
                                 f"|f(x_bar, u_bar) - x_bar| = {res:.3g}")

    def _vec(self, value, n, name):
        arr = np.asarray(value, dtype=float)
        if arr.shape != (n,):
            raise ValueError(f"{name} must have shape ({n},), got {arr.shape}")
        if not np.isfinite(arr).all():
            i = int(np.flatnonzero(~np.isfinite(arr))[0])
            raise ValueError(f"{name} has non-finite entry {i}")
        return arr

    # ----------------------------------------------------------------- dynamics
    def f(self, x, u):
        """Evaluate ``x+ = f(x, u)``.

        Parameters
        ----------
        x : (nx,) ndarray or CasADi expression
        u : (nu,) ndarray or CasADi expression

        Returns
        -------
        (nx,) ndarray for numeric arguments, a CasADi ``(nx, 1)`` expression otherwise.
        """
        if _is_symbolic(x, u):
            return self.function(x, u)
        return self.step(x, u)

    def step(self, x, u):
        """One step of the dynamics on floats, ``(nx,)`` in, ``(nx,)`` out.

        Evaluated through the traced CasADi function, so it is the very same
        arithmetic the MPC predicts with.

        Parameters
        ----------
        x : (nx,) array_like
            State.
        u : (nu,) array_like
            Input.

        Returns
        -------
        (nx,) ndarray
        """
        x = self._vec(x, self.nx, "x")
        u = self._vec(u, self.nu, "u")
        # a buffered evaluation: a plain Function call converts each NumPy argument
        # to DM, ~0.1 ms per step, a tenth of a warm solve (see mpcc._casadi)
        return self._evaluator(x, u)[0]

    def simulate(self, x0, inputs):
        """Roll the dynamics out, ``inputs (K, nu) -> states (K+1, nx)``.

        Parameters
        ----------
        x0 : (nx,) array_like
            Initial state.
        inputs : (K, nu) array_like
            Inputs applied in turn.

        Returns
        -------
        (K+1, nx) ndarray
        """
        inputs = np.asarray(inputs, dtype=float)
        if inputs.ndim != 2 or inputs.shape[1] != self.nu:
            raise ValueError(f"inputs must have shape (K, {self.nu}), got {inputs.shape}")
        states = [self._vec(x0, self.nx, "x0")]
        for u in inputs:
            states.append(self.step(states[-1], u))
        return np.array(states)

    def steady_state(self, r, s=None):
        """Steady state ``(x_bar, u_bar)`` for position ``r`` and parameters ``s``.

        Parameters
        ----------
        r : (p,) ndarray or CasADi expression
        s : (n_steady,) ndarray or CasADi expression, optional (empty by default)

        Returns
        -------
        x_bar : (nx,), u_bar : (nu,)
        """
        if self.steady_function is None:
            raise ValueError(f"model {self.name!r} has no explicit steady-state parametrisation")
        if s is None:
            s = np.zeros(0)
        if _is_symbolic(r, s):
            xb, ub = self.steady_function(r, s)
            return xb, ub
        r = self._vec(r, self.n_pos, "r")
        s = self._vec(s, self.n_steady, "s")
        xb, ub = self.steady_function(r, s)
        return np.asarray(xb, float).reshape(self.nx), np.asarray(ub, float).reshape(self.nu)

    # --------------------------------------------------------------- constraints
    def with_region(self, region):
        """Copy of the model with the position constraint ``C x in region`` added.

        Parameters
        ----------
        region : object with ``halfspaces() -> (A (n, p), b (n,))``
            E.g. :class:`mpcc.ConvexPolygon`; region = {q : A q <= b}.
        """
        if not hasattr(region, "halfspaces"):
            raise ValueError("region must provide halfspaces() -> (A, b), e.g. a ConvexPolygon")
        A, b = region.halfspaces()
        A = as_matrix(A, "region A", cols=self.n_pos)
        b = as_vector_1d(b, "region b", size=A.shape[0])
        new = object.__new__(type(self))
        new.__dict__.update(self.__dict__)
        new.A_x = np.vstack([self.A_x, A @ self.C])
        new.b_x = np.concatenate([self.b_x, b])
        new.state_labels = self.state_labels + [f"region facet {j}" for j in range(A.shape[0])]
        new.region = region
        return new

    def position_bounds(self):
        """Bounding box of the positions the state constraints allow, ``{C x : A_x x <= b_x}``.

        Four LPs (scipy's HiGHS); a side the constraints leave open is infinite.

        Returns
        -------
        lower, upper : (2,) ndarray
        """
        cached = self.__dict__.get("_position_bounds")
        if cached is not None and cached[0] is self.A_x:
            return cached[1].copy(), cached[2].copy()
        lower, upper = position_bounds(self.C, self.A_x, self.b_x)
        self.__dict__["_position_bounds"] = (self.A_x, lower, upper)
        return lower.copy(), upper.copy()

    def state_violation(self, x):
        """Largest violation ``max(A_x x - b_x, 0)``; ``(..., nx) -> (...)`` (a float for one state).

        Parameters
        ----------
        x : (..., nx) array_like
            States.
        """
        v = violation(self.A_x, self.b_x, x, self.nx, "x")
        return float(v) if np.ndim(v) == 0 else v

    def input_violation(self, u):
        """Largest violation ``max(A_u u - b_u, 0)``; ``(..., nu) -> (...)`` (a float for one input).

        Parameters
        ----------
        u : (..., nu) array_like
            Inputs.
        """
        v = violation(self.A_u, self.b_u, u, self.nu, "u")
        return float(v) if np.ndim(v) == 0 else v

    def validate_state(self, x, name="x0", tol=1e-9):
        """Return ``x`` as a float array, or raise ``ValueError`` naming the violated row.

        Parameters
        ----------
        x : (nx,) array_like
        name : str
            Used in the message (e.g. ``"x0 of robot 3"``).
        tol : float
            Allowed violation of ``A_x x <= b_x``.
        """
        return check_rows(self.A_x, self.b_x, self.state_labels, self._vec(x, self.nx, name),
                                name, "state", tol)

    def validate_input(self, u, name="u", tol=1e-9):
        """Input counterpart of :meth:`validate_state`.

        Parameters
        ----------
        u : (nu,) array_like
        name : str
            Used in the message.
        tol : float
            Allowed violation of ``A_u u <= b_u``.
        """
        return check_rows(self.A_u, self.b_u, self.input_labels, self._vec(u, self.nu, name),
                                name, "input", tol)

    def __repr__(self):
        return (f"{type(self).__name__}(name={self.name!r}, nx={self.nx}, nu={self.nu}, "
                f"state rows={self.A_x.shape[0]}, input rows={self.A_u.shape[0]}, n_steady={self.n_steady})")


def _selector(nx, p=2):
    C = np.zeros((p, nx))
    C[:, :p] = np.eye(p)
    return C


class Bicycle(Model):
    """The paper's bicycle, eq. (7), explicit Euler, with the Section 6 constraints.

    ``x = (px, py, theta, gamma)``, ``u = (v, delta)``::

        px+    = px + Ts cos(theta) v
        py+    = py + Ts sin(theta) v
        theta+ = theta + Ts tan(gamma) v / L
        gamma+ = gamma + Ts delta

    Constraints ``|theta| <= pi``, ``|gamma| <= pi/2.1``, ``|v| <= v_max``,
    ``|delta| <= delta_max``; the position constraint comes from the region
    (:meth:`Model.with_region`).  Every state at rest is an equilibrium with
    ``u = 0``, so the steady states are ``x_bar = (r, theta, gamma)``,
    ``u_bar = 0`` with ``s = (theta, gamma)`` in their boxes.

    Parameters
    ----------
    Ts : float
        Sampling time [s] (0.1 in the paper).
    L : float
        Wheelbase (0.005 in the paper).
    gamma_max, theta_max, v_max, delta_max : float
        Bounds (pi/2.1, pi, 1, 1 in the paper).
    """

    speed_input = 0

    def __init__(self, Ts=0.1, L=0.005, gamma_max=math.pi / 2.1, theta_max=math.pi,
                 v_max=1.0, delta_max=1.0):
        self.Ts, self.L = check_positive(Ts, "Ts"), check_positive(L, "L")
        gamma_max = check_positive(gamma_max, "gamma_max")
        if gamma_max >= math.pi / 2:
            raise ValueError(f"gamma_max must be below pi/2 (tan is unbounded there), got {gamma_max}")
        theta_max = check_positive(theta_max, "theta_max")
        v_max, delta_max = check_positive(v_max, "v_max"), check_positive(delta_max, "delta_max")
        self.gamma_max, self.theta_max, self.v_max, self.delta_max = gamma_max, theta_max, v_max, delta_max
        Ts_, L_ = self.Ts, self.L

        def f(x, u):
            return ca.vertcat(x[0] + Ts_ * ca.cos(x[2]) * u[0],
                              x[1] + Ts_ * ca.sin(x[2]) * u[0],
                              x[2] + Ts_ * ca.tan(x[3]) * u[0] / L_,
                              x[3] + Ts_ * u[1])

        def steady(r, s):
            return ca.vertcat(r[0], r[1], s[0], s[1]), ca.SX.zeros(2)

        names = ["px", "py", "theta", "gamma"]
        A_x, b_x, lx = box_polytope([-np.inf, -np.inf, -theta_max, -gamma_max],
                                    [np.inf, np.inf, theta_max, gamma_max], names)
        A_u, b_u, lu = box_polytope([-v_max, -delta_max], [v_max, delta_max], ["v", "delta"])
        super().__init__(f, 4, 2, _selector(4), A_x, b_x, A_u, b_u, steady_state=steady,
                         n_steady=2, steady_lower=[-theta_max, -gamma_max],
                         steady_upper=[theta_max, gamma_max], name="bicycle",
                         state_names=names, input_names=["v", "delta"],
                         state_labels=lx, input_labels=lu, dt=self.Ts)


    def limits(self):
        """The bounds a motion is measured against: ``{"speed", "steering", "steering_rate"}``.

        Returns
        -------
        dict of str -> float
            ``|v| <= v_max``, ``|gamma| <= gamma_max``, ``|delta| <= delta_max`` (the turn
            rate has no bound of its own).
        """
        return {"speed": self.v_max, "steering": self.gamma_max, "steering_rate": self.delta_max}


class Unicycle(Model):
    """Unicycle, explicit Euler: ``x = (px, py, theta)``, ``u = (v, omega)``.

    ``px+ = px + Ts cos(theta) v``, ``py+ = py + Ts sin(theta) v``,
    ``theta+ = theta + Ts omega``; ``|theta| <= theta_max``, ``|v| <= v_max``,
    ``|omega| <= omega_max``.  Steady states ``x_bar = (r, theta)``, ``u_bar = 0``.

    Parameters
    ----------
    Ts : float, default 0.1
        Sampling time, seconds (> 0).
    v_max : float, default 1.0
        Speed bound ``|v| <= v_max`` (> 0).
    omega_max : float, default 2.0
        Turn-rate bound ``|omega| <= omega_max``, rad/s (> 0).
    theta_max : float, default pi
        Heading bound ``|theta| <= theta_max``, rad (> 0).
    """

    speed_input = 0

    def __init__(self, Ts=0.1, v_max=1.0, omega_max=2.0, theta_max=math.pi):
        self.Ts = check_positive(Ts, "Ts")
        v_max, omega_max = check_positive(v_max, "v_max"), check_positive(omega_max, "omega_max")
        theta_max = check_positive(theta_max, "theta_max")
        self.v_max, self.omega_max = v_max, omega_max
        Ts_ = self.Ts

        def f(x, u):
            return ca.vertcat(x[0] + Ts_ * ca.cos(x[2]) * u[0],
                              x[1] + Ts_ * ca.sin(x[2]) * u[0],
                              x[2] + Ts_ * u[1])

        def steady(r, s):
            return ca.vertcat(r[0], r[1], s[0]), ca.SX.zeros(2)

        names = ["px", "py", "theta"]
        A_x, b_x, lx = box_polytope([-np.inf, -np.inf, -theta_max], [np.inf, np.inf, theta_max], names)
        A_u, b_u, lu = box_polytope([-v_max, -omega_max], [v_max, omega_max], ["v", "omega"])
        super().__init__(f, 3, 2, _selector(3), A_x, b_x, A_u, b_u, steady_state=steady,
                         n_steady=1, steady_lower=[-theta_max], steady_upper=[theta_max],
                         name="unicycle", state_names=names, input_names=["v", "omega"],
                         state_labels=lx, input_labels=lu, dt=self.Ts)


class DragDoubleIntegrator(Model):
    """Holonomic planar robot with quadratic (per-axis) drag, explicit Euler.

    ``x = (px, py, vx, vy)``, ``u = (ax, ay)``::

        p+ = p + Ts v
        v+ = v + Ts (u - drag * v * |v|)      (componentwise)

    The drag term is quadratic, so its Jacobian vanishes at rest: the
    linearisation there is the (stabilisable) double integrator and
    Algorithm 2 applies, with a genuinely nonlinear remainder.  Boxes
    ``|v_i| <= v_max``, ``|a_i| <= a_max``.  Steady states ``x_bar = (r, 0, 0)``,
    ``u_bar = 0`` (no free parameter).

    Parameters
    ----------
    Ts : float
        Sampling time [s].
    drag : float
        Quadratic drag coefficient (>= 0).
    v_max, a_max : float
    """

    def __init__(self, Ts=0.1, drag=0.5, v_max=1.0, a_max=1.0):
        self.Ts = check_positive(Ts, "Ts")
        drag = float(drag)
        if not (math.isfinite(drag) and drag >= 0):
            raise ValueError(f"drag must be a non-negative finite number, got {drag!r}")
        self.drag = drag
        v_max, a_max = check_positive(v_max, "v_max"), check_positive(a_max, "a_max")
        self.v_max, self.a_max = v_max, a_max
        Ts_ = self.Ts

        def f(x, u):
            return ca.vertcat(x[0] + Ts_ * x[2],
                              x[1] + Ts_ * x[3],
                              x[2] + Ts_ * (u[0] - drag * x[2] * ca.fabs(x[2])),
                              x[3] + Ts_ * (u[1] - drag * x[3] * ca.fabs(x[3])))

        def steady(r, s):
            return ca.vertcat(r[0], r[1], 0, 0), ca.SX.zeros(2)

        names = ["px", "py", "vx", "vy"]
        A_x, b_x, lx = box_polytope([-np.inf, -np.inf, -v_max, -v_max], [np.inf, np.inf, v_max, v_max], names)
        A_u, b_u, lu = box_polytope([-a_max, -a_max], [a_max, a_max], ["ax", "ay"])
        super().__init__(f, 4, 2, _selector(4), A_x, b_x, A_u, b_u, steady_state=steady,
                         n_steady=0, name="drag_double_integrator", state_names=names,
                         input_names=["ax", "ay"], state_labels=lx, input_labels=lu, dt=self.Ts)


@dataclass(frozen=True)
class InvarianceCheck:
    """The verdict of :func:`check_position_invariance` on Assumption 1."""

    holds: bool
    """The residual is at most the tolerance."""
    residual: float
    """Largest relative residual over the samples."""
    samples: int
    """Number of sampled (state, input, shift) triples."""

    def __bool__(self):
        return self.holds


def check_position_invariance(model, samples=200, scale=1.0, seed=0, tol=1e-12):
    """Numerical check of Assumption 1: ``f(x + psi(p), u) = f(x, u) + psi(p)``.

    ``psi(p) = C^+ p`` (for a selector C this is the paper's ``[p' 0 ... 0]'``).
    States and inputs are drawn uniformly in the finite parts of the model's
    bounding boxes (``[-scale, scale]`` where a coordinate is unbounded),
    shifts ``p`` uniformly in ``[-10 scale, 10 scale]^p``.

    Parameters
    ----------
    model : Model
    samples : int
    scale : float
    seed : int

    tol : float
        The residual below which Assumption 1 counts as holding.

    Returns
    -------
    InvarianceCheck
        ``.residual``: ``max |f(x + psi(p), u) - f(x, u) - psi(p)|`` over the samples,
        relative to ``1 + |p|_inf`` (so round-off of large shifts does not count): ~1e-16
        for a position-invariant model, O(1) otherwise; ``.holds``: ``residual <= tol``.
    """
    if not isinstance(model, Model):
        raise ValueError("model must be an mpcc.Model")
    samples = check_int(samples, "samples", 1)
    scale = check_positive(scale, "scale")
    rng = np.random.default_rng(seed)
    psi = np.linalg.pinv(model.C)

    def box(A, b, n):
        lo, hi = np.full(n, -scale), np.full(n, scale)
        for a, bj in zip(A, b):
            nz = np.flatnonzero(a)
            if nz.size == 1:
                i = nz[0]
                bound = bj / a[i]
                if a[i] > 0:
                    hi[i] = min(hi[i], bound) if np.isfinite(hi[i]) else bound
                else:
                    lo[i] = max(lo[i], bound)
        return lo, np.maximum(hi, lo)

    xlo, xhi = box(model.A_x, model.b_x, model.nx)
    ulo, uhi = box(model.A_u, model.b_u, model.nu)
    worst = 0.0
    for _ in range(int(samples)):
        x, u = rng.uniform(xlo, xhi), rng.uniform(ulo, uhi)
        p = rng.uniform(-10 * scale, 10 * scale, model.n_pos)
        lhs = model.step(x + psi @ p, u)
        rhs = model.step(x, u) + psi @ p
        worst = max(worst, float(np.max(np.abs(lhs - rhs))) / (1.0 + np.max(np.abs(p))))
    return InvarianceCheck(holds=worst <= tol, residual=worst, samples=int(samples))
