"""The tracking-MPC problem (4)-(5) transcribed as a stage-ordered CasADi NLP.

One transcription serves every backend, so IPOPT and fatrop solve literally the
same problem.  The decision vector is in stage order::

    [x_0, w_0, u_0,  x_1, w_1, u_1,  ...,  x_N, w_N]

where ``w`` are the artificial steady-state variables: ``w = (r_bar, s)`` when the
model has an explicit steady-state parametrisation (Assumption 2(1)), else
``w = (x_bar, u_bar)`` with the equality (4h) ``x_bar = f(x_bar, u_bar)``.  ``w`` is
carried as a constant extra state (``w_{l+1} = w_l``) so the problem is a pure
optimal-control problem whose structure fatrop detects automatically; the
constraint vector is in stage order too (dynamics of stage l, then its path
constraints), with an ``equality`` flag per row.

Constraint rows that are bounds on a single decision variable (boxes on x, u, s)
are turned into simple bounds ``lbx <= z <= ubx``; rows that cannot depend on the
decision variables are checked once here and dropped.

Cost (5), summed from l = 0 so that u_0 is penalised too::

    J = sum_{l=0}^{N-1} |x_l - x_bar|_Q^2 + |u_l - u_bar|_R^2  +  l_N(x_N - x_bar)  +  l_t(r_bar - r)

with ``l_N = |.|_P^2`` for the ellipsoid terminal set and 0 otherwise, and
``l_t = w_t |.|^2`` (quadratic) or ``w_t (sqrt(|.|^2 + eps^2) - eps)`` (norm: a
smoothed Euclidean norm, Ferramosca's exact-penalty offset cost; eps is
documented in :class:`mpcc.MPCOptions`).  Two motion terms are added by default (issue 19,
``docs/motion.md``; ``MPCOptions.PAPER`` switches both off), the input-rate cost
``sum_{l=0}^{N} |u_l - u_{l-1}|_Rd^2`` (u_{-1} = u_prev, u_N = u_bar) and the steady-state
continuity ``|w - w_prev|_S^2``, with the input applied at the previous step and the
previous artificial steady state as parameters; the l = 0 rate term is weighted by the
parameter ``applied`` (0 in the first solve of a run, when no input has been applied).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .turning import drive_inputs

_BOUND_TOL = 1e-12


@dataclass
class StageOCP:
    """Symbolic NLP plus the index maps needed to pack and unpack it."""

    nlp: dict
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    equality: list
    idx_x: np.ndarray          # (N+1, nx) positions of x_l in the decision vector
    idx_w: np.ndarray          # (N+1, nw)
    idx_u: np.ndarray          # (N, nu)
    g_stage: list              # per stage (start, stop) of its rows in g
    xbar: ca.Function          # w -> (x_bar, u_bar, r_bar)
    nw: int
    tightening_x: np.ndarray = field(default_factory=lambda: np.zeros(0))
    tightening_u: np.ndarray = field(default_factory=lambda: np.zeros(0))
    idx_v: np.ndarray = None   # (N+1, nv) the previous-input states v_l = u_{l-1}[rated]
    rated: np.ndarray = None   # (nv,) the inputs the rate cost weighs (none: no v states)

    def pack(self, xs, w, us, u_prev):
        """The decision vector of a plan.

        Parameters
        ----------
        xs : (N+1, nx) ndarray
        w : (nw,) ndarray
        us : (N, nu) ndarray
        u_prev : (nu,) ndarray
            The input applied before the plan (v_0; used only with the input-rate cost).

        Returns
        -------
        (n_z,) ndarray
        """
        z = np.zeros(self.lbx.size)
        z[self.idx_x], z[self.idx_w], z[self.idx_u] = xs, w, us
        if self.idx_v.size:
            z[self.idx_v] = np.vstack([np.reshape(u_prev, (1, -1)), us])[:, self.rated]
        return z


class _Builder:
    """Accumulates stage-ordered variables and constraints."""

    def __init__(self):
        self.z, self.lbx, self.ubx = [], [], []
        self.g, self.lbg, self.ubg, self.eq = [], [], [], []
        self.n = 0

    def var(self, name, size):
        sym = ca.SX.sym(name, size)
        self.z.append(sym)
        self.lbx.append(np.full(size, -np.inf))
        self.ubx.append(np.full(size, np.inf))
        idx = np.arange(self.n, self.n + size)
        self.n += size
        return sym, idx

    def _bound(self, idx, lo=None, hi=None):
        """Tighten the simple bounds of variables ``idx`` to ``lo`` and ``hi`` (scalars or arrays)."""
        self._bounds(idx if lo is not None else [], 0.0 if lo is None else lo,
                     idx if hi is not None else [], 0.0 if hi is None else hi)

    def _bounds(self, lo_idx, lo, hi_idx, hi):
        """``lbx[lo_idx] = max(lbx, lo)``, ``ubx[hi_idx] = min(ubx, hi)`` (a repeated index: the tightest)."""
        lbx = np.concatenate(self.lbx)
        ubx = np.concatenate(self.ubx)
        np.maximum.at(lbx, np.asarray(lo_idx, dtype=int), lo)
        np.minimum.at(ubx, np.asarray(hi_idx, dtype=int), hi)
        self.lbx, self.ubx = [lbx], [ubx]

    def equal(self, expr):
        expr = ca.vec(expr)
        self.g.append(expr)
        self.lbg.append(np.zeros(expr.numel()))
        self.ubg.append(np.zeros(expr.numel()))
        self.eq += [True] * expr.numel()

    def upper(self, expr, ub, variables, indices, what):
        """Impose ``expr <= ub`` row-wise; single-variable linear rows become bounds."""
        expr = ca.vec(expr)
        n = expr.numel()
        ub = np.asarray(ub, dtype=float).reshape(-1)
        allv = ca.vertcat(*variables)
        allidx = np.concatenate(indices)
        # one Jacobian, one offset and one numerical evaluation for all rows: per-row
        # symbolic queries were the bulk of the controller's build time
        J = ca.jacobian(expr, allv)
        at_zero = ca.substitute(expr, allv, ca.DM.zeros(allv.numel()))
        dep = np.array(ca.which_depends(expr, allv, 1, True), dtype=bool).reshape(n)
        rows, cols = (np.asarray(v, dtype=int) for v in J.sparsity().get_triplet())
        jnz = J.nz[:]
        count = np.bincount(rows, minlength=n)
        single = np.flatnonzero(count[rows] == 1)            # the entries alone in their row
        entry = np.full(n, -1)
        entry[rows[single]] = single
        if single.size:
            const_entry = ~np.array(ca.which_depends(jnz, allv, 1, True), dtype=bool).reshape(-1)
        else:
            const_entry = np.zeros(0, dtype=bool)
        # a row linear in one variable with a constant coefficient becomes a bound
        linear = np.flatnonzero(dep & (entry >= 0))
        linear = linear[const_entry[entry[linear]]]
        constant = np.flatnonzero(~dep)
        values = np.asarray(ca.evalf(ca.vertcat(expr[constant.tolist()], jnz[entry[linear].tolist()],
                                                at_zero[linear.tolist()])), dtype=float).ravel()
        value = dict(zip(constant.tolist(), values[:constant.size].tolist()))
        coef = dict(zip(linear.tolist(), zip(values[constant.size:constant.size + linear.size].tolist(),
                                             values[constant.size + linear.size:].tolist())))
        keep, lo_idx, lo_val, hi_idx, hi_val = [], [], [], [], []
        for i in range(n):
            if i in value:
                # a constant row cannot be enforced, only checked; 1e-6 absorbs the
                # back-off margin when a terminal ellipsoid touches a constraint exactly
                if value[i] > ub[i] + 1e-6:
                    raise ValueError(f"{what} row {i} cannot be met: {value[i]:.6g} > {ub[i]:.6g}")
                continue
            if i in coef:
                a, c = coef[i]
                if abs(a) > _BOUND_TOL:
                    limit = (ub[i] - c) / a
                    var = allidx[cols[entry[i]]]
                    if a > 0:
                        hi_idx.append(var), hi_val.append(limit)
                    else:
                        lo_idx.append(var), lo_val.append(limit)
                    continue
            keep.append(i)
        if lo_idx or hi_idx:
            self._bounds(lo_idx, lo_val, hi_idx, hi_val)
        if keep:
            self.g.append(expr[keep])
            self.lbg.append(np.full(len(keep), -np.inf))
            self.ubg.append(ub[keep])
            self.eq += [False] * len(keep)

    def upper_linear(self, A, v, idx, ub, what):
        """Impose ``A v <= ub`` on a block ``v`` of decision variables (indices ``idx``), A numeric.

        The classification of :meth:`upper` read off A instead of a symbolic Jacobian (the
        controller's build spent most of its time there): a row with one nonzero coefficient
        becomes a bound (an all-zero row is checked), every other row stays a row of ``A @ v``.

        Parameters
        ----------
        A : (n, len(v)) ndarray
        v : casadi.SX
            Decision variables (a block made by :meth:`var`).
        idx : (len(v),) int ndarray
        ub : (n,) array_like
        what : str
            Named in the error of a row that cannot be met.
        """
        A = np.asarray(A)
        ub = np.asarray(ub, dtype=float).reshape(-1)
        nonzero = A != 0
        count = nonzero.sum(axis=1)
        keep, lo_idx, lo_val, hi_idx, hi_val = [], [], [], [], []
        for i in range(A.shape[0]):
            if count[i] == 0:
                if 0.0 > ub[i] + 1e-6:
                    raise ValueError(f"{what} row {i} cannot be met: {0.0:.6g} > {ub[i]:.6g}")
                continue
            if count[i] == 1:
                j = int(np.flatnonzero(nonzero[i])[0])
                a = float(A[i, j])
                if abs(a) > _BOUND_TOL:
                    limit = (ub[i] - 0.0) / a
                    if a > 0:
                        hi_idx.append(idx[j]), hi_val.append(limit)
                    else:
                        lo_idx.append(idx[j]), lo_val.append(limit)
                    continue
            keep.append(i)
        if lo_idx or hi_idx:
            self._bounds(lo_idx, lo_val, hi_idx, hi_val)
        if keep:
            expr = ca.vec(A @ v)
            self.g.append(expr[keep])
            self.lbg.append(np.full(len(keep), -np.inf))
            self.ubg.append(ub[keep])
            self.eq += [False] * len(keep)

    def general(self, expr):
        """Impose ``expr <= 0`` as general rows (expr may depend on parameters)."""
        expr = ca.vec(expr)
        self.g.append(expr)
        self.lbg.append(np.full(expr.numel(), -np.inf))
        self.ubg.append(np.zeros(expr.numel()))
        self.eq += [False] * expr.numel()

    def rows(self):
        return len(self.eq)  # one flag per constraint row, kept in step with g


def _steady_map(model):
    """Symbols w and expressions (x_bar, u_bar, r_bar) of the artificial steady state."""
    if model.steady_function is not None:
        nw = model.n_pos + model.n_steady
        w = ca.SX.sym("w", nw)
        xb, ub = model.steady_function(w[:model.n_pos], w[model.n_pos:])
        return w, xb, ub, w[:model.n_pos], None
    nw = model.nx + model.nu
    w = ca.SX.sym("w", nw)
    xb, ub = w[:model.nx], w[model.nx:]
    return w, xb, ub, ca.mtimes(ca.DM(model.C), xb), xb - model.function(xb, ub)


def ellipsoid_tightening(A, P, alpha, K=None):
    """Margins ``sqrt(alpha a_j' M a_j)`` with ``M = P^-1`` (or ``K P^-1 K'``).

    The support function of ``{d : d'Pd <= alpha}`` in direction a is
    ``sqrt(alpha a' P^-1 a)``, so ``A x_bar <= b - margin`` keeps the whole
    terminal ellipsoid around x_bar inside ``A x <= b``.
    """
    Pinv = np.linalg.inv(P)
    M = Pinv if K is None else K @ Pinv @ K.T
    return np.sqrt(np.maximum(alpha * np.einsum("ij,jk,ik->i", A, M, A), 0.0))


def _terminal_tightening(model, terminal, ingredients):
    """(tight_x, tight_u, P, alpha): the terminal ellipsoid's margins on X and U (zeros without it)."""
    if terminal != "ellipsoid":
        return np.zeros(model.A_x.shape[0]), np.zeros(model.A_u.shape[0]), None, None
    P = np.asarray(ingredients.P, dtype=float)
    alpha = float(ingredients.alpha)
    K = np.asarray(ingredients.K, dtype=float)
    tight_x = ellipsoid_tightening(model.A_x, P, alpha) if model.A_x.shape[0] else np.zeros(0)
    tight_u = ellipsoid_tightening(model.A_u, P, alpha, K) if model.A_u.shape[0] else np.zeros(0)
    return tight_x, tight_u, P, alpha


@dataclass
class _Problem:
    """What the stage loop of :func:`build_stage_ocp` reads: model, data, symbols."""

    model: object
    B: _Builder
    terminal: str
    bx: np.ndarray
    bu: np.ndarray
    tight_x: np.ndarray
    tight_u: np.ndarray
    P: object
    alpha: object
    cell_A: object
    cell_b: object
    margin: float
    ss_res: object
    wsym: object
    Q: object = None
    R: object = None
    rate_weight: object = None
    steady_weight: object = None
    forward_weight: float = 0.0
    path_weight: float = 0.0
    path_epsilon: float = 1e-3
    rated: np.ndarray = None


def _stage_cost(pb, k, xk, uk, vk, wk, xb, ub, w_prev, applied=1):
    """Stage k < N of (5) plus the motion terms: rate, steady-state continuity (k = 0), reverse, path.

    ``applied`` (a scalar or symbol, 0 or 1) multiplies stage 0's rate term ``|u_0 - u_prev|``:
    0 when no input has been applied yet (the first solve of a run).
    """
    dx, du = xk - xb, uk - ub
    rate = _rate_cost(pb, uk, vk)
    cost = ca.bilin(ca.DM(pb.Q), dx, dx) + ca.bilin(ca.DM(pb.R), du, du) + (applied * rate if k == 0 else rate)
    if k == 0 and pb.steady_weight is not None:
        cost += ca.bilin(ca.DM(pb.steady_weight), wk - w_prev, wk - w_prev)
    if pb.forward_weight:
        cost += pb.forward_weight * ca.fmin(uk[0], 0) ** 2
    if pb.path_weight:
        cost += pb.path_weight * _step_length(pb, xk, uk)
    return cost


def _step_length(pb, xk, uk):
    """``sqrt(|C (f(x, u) - x)|^2 + eps^2) - eps``: the smoothed length of the step from stage k.

    Written with the dynamics, so that it depends on stage k's variables only (fatrop's
    stage structure); zero at rest, so zero at every steady state.
    """
    dp = ca.mtimes(ca.DM(pb.model.C), pb.model.function(xk, uk) - xk)
    return ca.sqrt(ca.sumsqr(dp) + pb.path_epsilon ** 2) - pb.path_epsilon


def _steady_rows(pb, wk, iw, xb, ub):
    """Path rows of stage 0 on the artificial steady state: (4g)-(4h), the cell, the s box."""
    m, B, rows = pb.model, pb.B, []
    if m.A_x.shape[0]:
        rows.append(lambda: B.upper(m.A_x @ xb, pb.bx - pb.tight_x, [wk], [iw], "steady-state x_bar in X"))
    if m.A_u.shape[0]:
        rows.append(lambda: B.upper(m.A_u @ ub, pb.bu - pb.tight_u, [wk], [iw], "steady-state u_bar in U"))
    if pb.cell_A is not None:                               # r_bar (and its terminal set) in the cell
        C_pos = ca.DM(np.asarray(m.C, dtype=float)[:2])
        tight_c = 0
        if pb.terminal == "ellipsoid":
            Mp = C_pos @ ca.DM(np.linalg.inv(pb.P)) @ C_pos.T
            tight_c = ca.sqrt(pb.alpha * ca.sum2(ca.mtimes(pb.cell_A, Mp) * pb.cell_A))
        rows.append(lambda: B.general(ca.mtimes(pb.cell_A, ca.mtimes(C_pos, xb)) - pb.cell_b
                                      + tight_c + pb.margin))
    if m.steady_function is not None and m.n_steady:
        B._bound(iw[m.n_pos:], lo=m.steady_lower + pb.margin, hi=m.steady_upper - pb.margin)
    if pb.ss_res is not None:                               # (4h), implicit form only
        rows.append(lambda: B.equal(ca.substitute(pb.ss_res, pb.wsym, wk)))
    return rows


def _state_rows(pb, k, xk, ix):
    """Path rows of stage 0 < k (< N): the state constraint (4e) and the position cell."""
    m, B, rows = pb.model, pb.B, []
    if m.A_x.shape[0]:
        rows.append(lambda: B.upper_linear(m.A_x, xk, ix, pb.bx, f"state constraint at stage {k}"))
    if pb.cell_A is not None:
        C_pos = ca.DM(np.asarray(m.C, dtype=float)[:2])
        rows.append(lambda: B.general(ca.mtimes(pb.cell_A, ca.mtimes(C_pos, xk)) - pb.cell_b + pb.margin))
    return rows


def _terminal_rows(pb, xk, wk, ix, iw, dx):
    """Rows and cost of the terminal ingredient (4f)."""
    B = pb.B
    if pb.terminal == "steady-state":
        return [lambda: B.equal(dx)], 0
    if pb.terminal == "ellipsoid":
        Pd = ca.DM(pb.P)
        return [lambda: B.upper(ca.bilin(Pd, dx, dx), np.array([pb.alpha]), [xk, wk], [ix, iw],
                                "terminal ellipsoid")], ca.bilin(Pd, dx, dx)
    return [], 0


def target_cost_term(d, target_weight, target_cost, norm_epsilon, tolerance=0.0):
    """l_t(r_bar - r) of (5), with the dead band ``tolerance`` (``MPCOptions.target_tolerance``).

    Parameters
    ----------
    d : (p,) casadi.SX
        ``r_bar - r``.
    target_weight, norm_epsilon, tolerance : float
    target_cost : {"norm", "quadratic"}

    Returns
    -------
    casadi.SX
    """
    if not tolerance:
        if target_cost == "quadratic":
            return target_weight * ca.sumsqr(d)
        return target_weight * (ca.sqrt(ca.sumsqr(d) + norm_epsilon ** 2) - norm_epsilon)
    return target_weight * target_profile(ca.sumsqr(d), target_cost, norm_epsilon, tolerance)


def target_profile(t, target_cost, norm_epsilon, tolerance):
    """The target cost with a dead band as a function of ``t = |r_bar - r|^2`` (weight 1).

    ``z = max(sqrt(t + eps^2) - eps - tau, 0)``; ``"norm"``: ``z^3 / (z^2 + eps^2)``,
    ``"quadratic"``: ``z^2``.  Zero for ``|r_bar - r| <= tau``, twice continuously
    differentiable for the norm (the solvers' Hessians do not jump at the band), and
    ``|r_bar - r| - tau`` up to O(eps) beyond.

    Parameters
    ----------
    t : casadi.SX or float
        The squared distance.
    target_cost : {"norm", "quadratic"}
    norm_epsilon, tolerance : float
        eps > 0 and tau >= 0.

    Returns
    -------
    casadi.SX or float
    """
    eps = norm_epsilon
    z = ca.fmax(ca.sqrt(t + eps ** 2) - eps - tolerance, 0)
    if target_cost == "quadratic":
        return z ** 2
    return z ** 3 / (z ** 2 + eps ** 2)


def _check_bounds(lbx, ubx, idx_w0, terminal):
    """Raise ValueError when a simple bound is empty (no admissible steady state)."""
    empty = np.flatnonzero(lbx > ubx)
    if empty.size:
        j = int(empty[0])
        what = ("a steady-state variable" if j in idx_w0 else "a decision variable")
        hint = (" (the terminal ellipsoid does not fit in the state constraints around any "
                "admissible steady state; use a smaller alpha)" if terminal == "ellipsoid" else "")
        raise ValueError(f"no admissible steady state: bounds on {what} (index {j}) are empty, "
                         f"{lbx[j]:.6g} > {ubx[j]:.6g}{hint}")


def _rate_cost(pb, u, v):
    """``|u - v|_Rd^2`` on the rated inputs: the input-rate cost of one stage (v its previous input)."""
    if not pb.rated.size:
        return 0
    d = u[pb.rated.tolist()] - v
    return ca.bilin(ca.DM(pb.rate_weight[np.ix_(pb.rated, pb.rated)]), d, d)


TURN_WEIGHT = 0.003
"""Default stage weight of a model's turning inputs (``model.turning_inputs``)."""

STEADY_STATE_WEIGHT = 0.1
"""Default weight S of the steady-state continuity cost for a model without turning inputs."""


def default_steady_state_weight(model):
    """The default S of ``MPCOptions.steady_state_weight``: 0 for a wheeled model, else 0.1.

    A wheeled model (one with turning inputs, ``model.turning_inputs``: the Bicycle, the
    Unicycle, a user's differential drive or car) has the turning weight of
    :func:`default_input_weight` to keep it from swinging to and fro; a continuity cost on
    its free heading on top pins the heading it parks with, so that every small move of its
    reference sideways costs a parking manoeuvre (docs/motion_path.md).  The other models
    (double integrators) keep ``STEADY_STATE_WEIGHT``.

    Parameters
    ----------
    model : Model

    Returns
    -------
    float

    Examples
    --------
    >>> import mpcc
    >>> default_steady_state_weight(mpcc.Bicycle()), default_steady_state_weight(mpcc.DragDoubleIntegrator())
    (0.0, 0.1)
    """
    return 0.0 if tuple(getattr(model, "turning_inputs", ())) else STEADY_STATE_WEIGHT


def default_input_weight(model):
    """The default R of (5): 0.1 on every input, ``TURN_WEIGHT`` on the model's turning inputs.

    A turning input (``model.turning_inputs``: the Bicycle's steering rate, the Unicycle's
    yaw rate, the yaw rate of a user's differential drive; :mod:`mpcc.control.turning`)
    moves the robot only while it drives, and a turn of O(1) rad is needed whatever the
    distance to go.  With 0.1 on it turning costs more than driving, and near their
    references the robots hold their heading or steering and swing to and fro instead of
    turning to face the reference (docs/motion_path.md); 0.003 prices a turn below the
    drive it saves.  A model without turning inputs (a double integrator) gets 0.1 I.

    Parameters
    ----------
    model : Model

    Returns
    -------
    (nu, nu) ndarray
    """
    w = np.full(model.nu, 0.1)
    w[list(getattr(model, "turning_inputs", ()))] = TURN_WEIGHT
    return np.diag(w)


def input_weight(R, model):
    """``MPCOptions.R`` as given (an (nu,) diagonal or (nu, nu) matrix), a scalar s as s I, None
    as :func:`default_input_weight`.

    Parameters
    ----------
    R : None, float or array_like
    model : Model

    Returns
    -------
    ndarray
    """
    if R is None:
        return default_input_weight(model)
    R = np.asarray(R, dtype=float)
    return R * np.eye(model.nu) if R.ndim == 0 else R


def motion_weights(options, model):
    """``{"rate_weight", "steady_weight"}`` for :func:`build_stage_ocp` from :class:`mpcc.MPCOptions`.

    Parameters
    ----------
    options : MPCOptions
        Its ``input_rate_weight`` ((nu, nu), (nu,), a scalar times the input weight R, or
        None: 10 R on the drive inputs, :func:`mpcc.control.turning.drive_inputs`),
        ``steady_state_weight`` (a scalar on the free steady-state variables s, or (nw, nw)/(nw,)
        on all of w; None: :func:`default_steady_state_weight`), ``forward_weight`` and
        ``path_weight`` (None: ``target_weight / 100``; ``"auto"``: 0, what a controller
        built outside :func:`mpcc.simulate_mpcc`'s rule ``"fixed-point"`` uses).
    model : Model

    Returns
    -------
    dict
        (nu, nu) and (nw, nw) ndarrays, or None where the term is off (weight 0); the
        forward and path weights as floats.
    """
    nu = model.nu
    nw = (model.n_pos + model.n_steady) if model.steady_function is not None else model.nx + nu
    R = input_weight(options.R, model)
    R = np.diag(R) if R.ndim == 1 else R
    rate_value = options.input_rate_weight
    if rate_value is None:        # the default: 10 R on a wheeled model's drive inputs, else off
        rate_value = np.where(np.isin(np.arange(nu), drive_inputs(model)), 10.0 * np.diag(R), 0.0)
    rate = _square(rate_value, nu, "input_rate_weight", scale=R)
    free = np.zeros(nw)
    free[model.n_pos:] = 1.0          # s of (r_bar, s); for w = (x_bar, u_bar), all but the position
    if model.steady_function is None:
        free[:] = 1.0
        free[np.flatnonzero(np.abs(np.asarray(model.C)).sum(axis=0))] = 0.0
    steady_value = options.steady_state_weight
    if steady_value is None:
        steady_value = default_steady_state_weight(model)
    steady = _square(steady_value, nw, "steady_state_weight", scale=np.diag(free))
    return {"rate_weight": rate, "steady_weight": steady, "forward_weight": float(options.forward_weight),
            "path_weight": options.path_weight_value()}


def _square(value, n, name, scale):
    """A PSD (n, n) weight from a scalar (times ``scale``), an (n,) diagonal or an (n, n) matrix."""
    if value is None:
        return None
    W = np.asarray(value, dtype=float)
    if W.ndim == 0:
        W = float(W) * scale
    elif W.shape == (n,):
        W = np.diag(W)
    if W.shape != (n, n) or not np.all(np.isfinite(W)):
        raise ValueError(f"{name} must be a scalar, ({n},) or ({n}, {n}), finite; got shape {W.shape}")
    if not np.allclose(W, W.T) or np.linalg.eigvalsh(0.5 * (W + W.T)).min() < -1e-12:
        raise ValueError(f"{name} must be symmetric positive semidefinite")
    return None if not np.any(W) else W


def build_stage_ocp(model, horizon, Q, R, target_weight, target_cost, terminal,
                    ingredients=None, norm_epsilon=1e-5, margin=1e-7, cell_rows=0,
                    rate_weight=None, steady_weight=None, forward_weight=0.0, path_weight=0.0,
                    target_tolerance=0.0):
    """Transcribe problem (4)-(5) for ``model``; see the module docstring.

    Every constraint is imposed with a back-off ``margin``: interior-point solvers
    relax bounds by ~1e-8 and meet the dynamics to ~1e-10, and the back-off keeps the
    applied trajectory (recomputed exactly with ``model.step``) inside the true
    constraints instead of on the wrong side of them by round-off.

    The parameters are ``p = [x0, r, u_prev, w_prev, applied, (vec(A) row-major, b)]``:
    ``u_prev`` (nu,) the input applied at the previous step, ``w_prev`` (nw,) the
    previous solve's steady-state variables and ``applied`` (a scalar, 1 or 0) whether
    ``u_prev`` is an input actually applied.  With ``rate_weight`` ((nu, nu) or None) every
    stage carries a state ``v_l = u_{l-1}`` (``v_0 = u_prev``) and the cost
    ``sum_{l=0}^{N} |u_l - v_l|_Rd^2`` with ``u_N = u_bar`` (stage-wise, so fatrop's
    structure detection still applies), its l = 0 term times ``applied`` (the first solve
    of a run has no applied input to be smooth against); ``steady_weight`` ((nw, nw) or None) adds
    ``|w - w_prev|_S^2``; ``forward_weight`` adds ``w_f min(u_l[0], 0)^2`` per stage;
    ``path_weight`` adds ``w_p (sqrt(|C (x_{l+1} - x_l)|^2 + eps^2) - eps)`` per stage (the
    distance driven, smoothed with ``eps = norm_epsilon``; written with the dynamics).

    ``cell_rows > 0`` adds a position cell ``{q : A q <= b}`` with ``cell_rows``
    rows as *parameters* (unused rows padded as ``0 q <= 1``), imposed as general
    path rows on ``C x_l`` at the stages that carry state constraints and on
    ``r_bar`` (tightened by the terminal ellipsoid's support, so the whole terminal
    set lies in the cell).
    """
    N, nx, nu = horizon, model.nx, model.nu
    B = _Builder()
    x0p, rp, up = ca.SX.sym("x0", nx), ca.SX.sym("r", model.n_pos), ca.SX.sym("u_prev", nu)
    applied = ca.SX.sym("u_prev_applied")
    wsym, xb_e, ub_e, rb_e, ss_res = _steady_map(model)
    nw = wsym.numel()
    wp = ca.SX.sym("w_prev", nw)
    steady = ca.Function("steady", [wsym], [xb_e, ub_e, rb_e], ["w"], ["x_bar", "u_bar", "r_bar"])
    cell_A = ca.SX.sym("cell_A", cell_rows, 2) if cell_rows else None
    cell_b = ca.SX.sym("cell_b", cell_rows) if cell_rows else None
    tight_x, tight_u, P, alpha = _terminal_tightening(model, terminal, ingredients)
    pb = _Problem(model, B, terminal, model.b_x - margin, model.b_u - margin, tight_x, tight_u, P, alpha,
                  cell_A, cell_b, margin, ss_res, wsym, Q, R, rate_weight, steady_weight, forward_weight,
                  float(path_weight), float(norm_epsilon))
    xs, ws, us, idx_x, idx_w, idx_u, idx_v, g_stage = [], [], [], [], [], [], [], []
    cost = 0
    # Row order is what fatrop's automatic structure detection (CasADi's
    # fatrop_interface.cpp) requires: the rows of stage l are the gap-closing
    # equalities (x_{l+1} - f(x_l, u_l), v_{l+1} - u_l, w_{l+1} - w_l) first, THEN its
    # path constraints (on x_l, w_l, u_l only); a path row after the gap that defines
    # x_l would be read as the start of a new stage.  The first block, x_0 = x0, is
    # the gap of an empty stage -1.  Path rows wait in ``pending`` for the next gap.
    pending, start = [], 0
    rated = (np.flatnonzero(np.any(np.asarray(rate_weight) != 0, axis=0)) if rate_weight is not None
             else np.zeros(0, dtype=int))
    pb.rated, nv, ur = rated, rated.size, rated.tolist()
    for k in range(N + 1):
        # fatrop reads the states of a stage (x, v: fixed by the rows into the stage) first
        xk, ix = B.var(f"x{k}", nx)
        vk, iv = B.var(f"v{k}", nv)           # the previous input, a state: v_{l+1} = u_l
        wk, iw = B.var(f"w{k}", nw)
        xs.append(xk), ws.append(wk), idx_x.append(ix), idx_w.append(iw), idx_v.append(iv)
        xb, ub, rb = steady(wk)
        if k == 0:
            B.equal(ca.vertcat(xk - x0p, vk - up[ur] if nv else ca.SX(0, 1)))   # (4c), the "gap" into stage 0
        else:
            # dynamics of the previous stage (4d), the previous input and the constant steady state
            B.equal(ca.vertcat(xk - model.function(xs[k - 1], us[k - 1]), vk - us[k - 1][ur] if nv else ca.SX(0, 1)))
            B.equal(wk - ws[k - 1])
            for row in pending:                                 # path rows of stage k-1
                row()
            g_stage.append((start, B.rows()))
        start = B.rows() if k > 0 else 0
        if k == 0:
            pending = _steady_rows(pb, wk, iw, xb, ub)
            cost += target_cost_term(rb - rp, target_weight, target_cost, norm_epsilon, target_tolerance)
        elif k < N or terminal == "none":
            pending = _state_rows(pb, k, xk, ix)
        else:
            pending = []
        if k < N:
            uk, iu = B.var(f"u{k}", nu)
            us.append(uk), idx_u.append(iu)
            if model.A_u.shape[0]:                              # (4e), input part
                pending.append(lambda uk=uk, iu=iu, k=k: B.upper_linear(
                    model.A_u, uk, iu, pb.bu, f"input constraint at stage {k}"))
            cost += _stage_cost(pb, k, xk, uk, vk, wk, xb, ub, wp, applied)
        else:                                                   # (4f)
            rows, terminal_cost = _terminal_rows(pb, xk, wk, ix, iw, xk - xb)
            pending += rows
            # the terminal law's first input is u_bar (x_N = x_bar): its rate closes the sum
            cost += terminal_cost + _rate_cost(pb, ub, vk)
    for row in pending:                                         # path rows of stage N
        row()
    g_stage.append((start, B.rows()))

    lbx, ubx = np.concatenate(B.lbx), np.concatenate(B.ubx)
    _check_bounds(lbx, ubx, idx_w[0], terminal)
    params = [x0p, rp, up, wp, applied] + ([ca.vec(cell_A.T), cell_b] if cell_rows else [])
    nlp = {"x": ca.vertcat(*B.z), "p": ca.vertcat(*params), "f": cost,
           "g": ca.vertcat(*B.g) if B.g else ca.SX(0, 1)}
    return StageOCP(nlp=nlp, lbx=lbx, ubx=ubx,
                    lbg=np.concatenate(B.lbg), ubg=np.concatenate(B.ubg), equality=B.eq,
                    idx_x=np.array(idx_x), idx_w=np.array(idx_w), idx_u=np.array(idx_u),
                    g_stage=g_stage, xbar=steady, nw=nw, tightening_x=tight_x, tightening_u=tight_u,
                    idx_v=np.array(idx_v, dtype=int).reshape(N + 1, nv), rated=rated)
