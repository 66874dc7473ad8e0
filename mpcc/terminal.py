r"""Terminal ingredients of the tracking MPC: Lemma 4 and Algorithm 2 of the paper.

Given a discrete-time model ``x+ = f(x, u)`` (written with CasADi operations) and
an equilibrium ``(x_eq, u_eq)``, :func:`terminal_ingredients` computes

1. the linearisation ``A = df/dx``, ``B = df/du`` at the equilibrium, the PBH
   stabilisability test and the LQR gain ``K`` (Section 5.1; terminal law
   ``u = u_eq + K (x - x_eq)``, closed loop ``A_K = A + B K``);
2. the Lyapunov matrix ``P`` of eq. (6),
   ``(A_K / sqrt(1-c))' P (A_K / sqrt(1-c)) - P = -Q*``, ``Q* = Q + K' R K``,
   for ``c`` in the admissible range ``(0, 1 - rho(A_K)^2)`` (Lemma 4(1));
3. ``alpha_1``: the largest level of ``V(x) = x' P x`` whose ellipsoid keeps the
   terminal law inside the input polytope and the state inside the state
   polytope (Algorithm 2, step 3; Lemma 4(2a));
4. ``alpha <= alpha_1``: the largest level on which the nonlinear remainder
   keeps the Lemma-4 decrease (Algorithm 2, step 4; Lemma 4(2b, 2c)).

and :func:`verify_terminal_set` certifies the result independently by sampling.

Step 4, restated (the paper's two inequalities in step 4 are garbled)
-------------------------------------------------------------------
Work in deviations ``x <- x - x_eq``. The closed loop under the terminal law is
``F(x) = f(x_eq + x, u_eq + K x) - x_eq = A_K x - Phi(x)``, which defines the
nonlinear remainder ``Phi(x) = A_K x - F(x)`` (``Phi = O(|x|^2)``). The target is
Lemma 4's decrease

    V(F(x)) - V(x) <= -x' Q* x    for all x with x' P x <= alpha.            (D)

Eq. (6) is ``A_K' P A_K = (1 - c) (P - Q*)``. Write ``W = P - Q* = A_K' P A_K / (1-c)``
(positive definite when ``A_K`` is nonsingular). Expanding ``V(A_K x - Phi)``:

    V(F) - V + x'Q*x = x'A_K'PA_K x - 2 x'A_K'P Phi + Phi'P Phi - x'(P - Q*)x
                     = -c x'W x - 2 x'A_K'P Phi + Phi'P Phi,

so (D) holds **if and only if** ``-2 x'A_K'P Phi(x) + Phi(x)'P Phi(x) <= c x'W x``.
The split (sufficient) condition the paper intended, used by default
(``condition="split"``): with

    c1(alpha) = sup_{0 < x'Px <= alpha}  -x'A_K'P Phi(x) / x'W x   (cross term),
    c2(alpha) = sup_{0 < x'Px <= alpha}   Phi(x)'P Phi(x) / x'W x  (quadratic term),

(D) holds on the ellipsoid whenever ``2 c1(alpha) + c2(alpha) <= c``: twice the
cross-term bound plus the quadratic-term bound is the left side of the iff condition.
(The paper normalises by ``||x||_P^2``; the slack that (6) provides is ``c x'(P - Q*)x``,
so normalising by ``x'(P - Q*)x`` is the direct, tighter form: with ``||x||_P^2`` one would
need the extra factor ``mu = lambda_min(P^-1 (P - Q*))``.)
Both suprema are non-decreasing in alpha (the ellipsoids are nested) and tend to
0 as alpha -> 0 (``Phi`` is of second order), so a bisection on alpha finds the
largest admissible level. ``condition="exact"`` bisects on the iff condition
itself, ``sup (-2 x'A_K'P Phi + Phi'P Phi) / x'W x <= c``, which gives a larger alpha.
(D) implies invariance (``V(F(x)) <= V(x) - x'Q*x < alpha``) and, by telescoping,
the cost bound of Lemma 4(2c); alpha <= alpha_1 gives input and state feasibility.

The suprema are estimated, for each candidate alpha, by dense sampling of the
ellipsoid (surface and interior, fixed seed; plus the directions where ``x'(P - Q*)x``
is smallest relative to ``x'Px``, where the ratios peak) followed by a local
maximisation with CasADi/IPOPT started from the worst, mutually distinct samples. This is a numerical estimate, not a
proof; :func:`verify_terminal_set` re-checks (D), invariance and feasibility on
fresh samples of the final ellipsoid.
"""

from __future__ import annotations

import numbers
import warnings
from dataclasses import dataclass, field

import casadi as ca
import control
import cvxpy as cp
import numpy as np

__all__ = [
    "NotStabilizableError",
    "TerminalCertificate",
    "TerminalIngredients",
    "closed_loop_trajectories",
    "linearise",
    "plot_terminal_set",
    "remainder_bounds",
    "terminal_ingredients",
    "verify_terminal_set",
]

_CONDITIONS = ("split", "exact")


class NotStabilizableError(ValueError):
    """The linearisation at the equilibrium has an uncontrollable mode with |lambda| >= 1.

    Attributes
    ----------
    eigenvalues : list of complex
        The uncontrollable eigenvalues (PBH test: ``rank [A - lambda I, B] < nx``).
    directions : list of (nx,) ndarray
        For each eigenvalue, the left null vectors ``w`` of ``[A - lambda I, B]``
        (``w' A = lambda w'``, ``w' B = 0``): state directions no input can move.
    """

    def __init__(self, message, eigenvalues=(), directions=()):
        super().__init__(message)
        self.eigenvalues = list(eigenvalues)
        self.directions = list(directions)


@dataclass
class TerminalCertificate:
    """Monte-Carlo certificate of a terminal set (result of :func:`verify_terminal_set`).

    Margins are relative and positive when the property holds: input/state
    margins are ``(b_j - a_j' z) / (b_j - a_j' z_eq)`` minimised over rows and
    samples, the invariance margin is ``1 - max V(F(x)) / alpha`` and the decrease
    margin is ``min -(V(F(x)) - V(x) + x'Q*x) / V(x)``.
    """

    samples: int
    """Number of sampled deviations (surface and interior of the ellipsoid)."""
    seed: int
    """Seed of the sampler."""
    alpha: float
    """Level of the checked ellipsoid ``x'Px <= alpha``."""
    input_violations: int
    """Samples whose terminal input ``u_eq + K x`` leaves the input polytope."""
    state_violations: int
    """Samples whose state ``x_eq + x`` leaves the state polytope."""
    invariance_violations: int
    """Samples whose successor ``F(x)`` leaves the ellipsoid."""
    decrease_violations: int
    """Samples violating ``V(F(x)) - V(x) <= -x'Q*x``."""
    worst_input_margin: float
    worst_state_margin: float
    worst_invariance_margin: float
    worst_decrease_margin: float
    worst_decrease_point: np.ndarray = field(repr=False)
    """Deviation ``x - x_eq`` (nx,) with the smallest decrease margin."""
    tol: float = 1e-9
    """Relative tolerance below which a negative margin counts as a violation."""

    @property
    def holds(self) -> bool:
        """True when no sample violates any of the four properties."""
        return (self.input_violations + self.state_violations
                + self.invariance_violations + self.decrease_violations) == 0

    def summary(self) -> str:
        """One line per property: violations out of samples and worst margin."""
        rows = [
            ("input feasibility", self.input_violations, self.worst_input_margin),
            ("state feasibility", self.state_violations, self.worst_state_margin),
            ("invariance", self.invariance_violations, self.worst_invariance_margin),
            ("decrease (Lemma 4)", self.decrease_violations, self.worst_decrease_margin),
        ]
        lines = [(f"terminal set x'Px <= {self.alpha:.6g}: {self.samples} samples, seed {self.seed}, "
                  f"{'HOLDS' if self.holds else 'FAILS'}")]
        lines += [f"  {name:20s} violations {n:6d}   worst margin {m:+.4e}" for name, n, m in rows]
        return "\n".join(lines)


@dataclass
class TerminalIngredients:
    """Terminal law, cost and set of Lemma 4 (result of :func:`terminal_ingredients`).

    The terminal law is ``u = u_eq + K (x - x_eq)``, the terminal cost
    ``(x - x_eq)' P (x - x_eq)`` and the terminal set ``(x - x_eq)' P (x - x_eq) <= alpha``.
    """

    A: np.ndarray
    """(nx, nx) Jacobian df/dx at the equilibrium."""
    B: np.ndarray
    """(nx, nu) Jacobian df/du at the equilibrium."""
    K: np.ndarray
    """(nu, nx) LQR gain for u - u_eq = K (x - x_eq) (sign already flipped from dlqr)."""
    A_K: np.ndarray
    """(nx, nx) linear closed loop A + B K."""
    P: np.ndarray
    """(nx, nx) solution of eq. (6)."""
    c: float
    """Constant of eq. (6), inside (0, c_max)."""
    c_max: float
    """Upper end of the admissible range of c: 1 - rho(A_K)^2."""
    alpha_input: float
    """alpha_1 of Algorithm 2 step 3 (cvxpy); inf when no bound is active."""
    alpha_input_closed_form: float
    """alpha_1 from min_j (b_j - a_j'z_eq)^2 / (g_j' P^-1 g_j), the cross-check."""
    alpha: float
    """alpha of Algorithm 2 step 4: the terminal set level."""
    c1: float
    """Estimated sup of -x'A_K'P Phi / x'(P-Q*)x on the final ellipsoid."""
    c2: float
    """Estimated sup of Phi'P Phi / x'(P-Q*)x on the final ellipsoid."""
    exact_ratio: float
    """Estimated sup of (-2x'A_K'P Phi + Phi'P Phi) / x'(P-Q*)x on the final ellipsoid (<= c means (D))."""
    condition: str
    """Step-4 condition used: "split" (2 c1 + c2 <= c) or "exact"."""
    Q: np.ndarray
    R: np.ndarray
    Q_star: np.ndarray
    """(nx, nx) Q + K' R K."""
    x_eq: np.ndarray
    u_eq: np.ndarray
    u_polytope: tuple
    """(A_u, b_u) of the absolute input constraints (rows with finite b; possibly 0 rows)."""
    x_polytope: tuple
    """(A_x, b_x) of the absolute state constraints."""
    limited_by: str
    """What fixed alpha: "input/state constraints" or "nonlinearity"."""
    certificate: TerminalCertificate | None = None
    """Monte-Carlo certificate of the final set (None if verify=False)."""

    def __post_init__(self):
        # ingredients built or edited by hand (dataclasses.replace) get the same checks as computed ones
        A = np.atleast_2d(np.asarray(self.A, dtype=float))
        if A.ndim != 2 or A.shape[0] != A.shape[1]:
            raise ValueError(f"A must be square (nx, nx), got shape {A.shape}")
        nx = A.shape[0]
        B = np.asarray(self.B, dtype=float)
        if B.ndim != 2 or B.shape[0] != nx:
            raise ValueError(f"B must have shape ({nx}, nu), got {B.shape}")
        nu = B.shape[1]
        for name, shape in (("K", (nu, nx)), ("A_K", (nx, nx)), ("P", (nx, nx)), ("Q", (nx, nx)),
                            ("R", (nu, nu)), ("Q_star", (nx, nx)), ("x_eq", (nx,)), ("u_eq", (nu,))):
            val = np.asarray(getattr(self, name), dtype=float)
            if val.shape != shape:
                raise ValueError(f"{name} must have shape {shape}, got {val.shape}")
            if not np.all(np.isfinite(val)):
                raise ValueError(f"{name} has non-finite entries")
        _weight(self.P, nx, "P", definite=True)
        if not (np.isfinite(self.c_max) and 0.0 < self.c < self.c_max):
            raise ValueError(f"c must lie in the admissible range (0, {self.c_max:.6g}), got {self.c!r}")
        if not (self.alpha > 0 and not np.isnan(self.alpha)):
            raise ValueError(f"alpha must be positive, got {self.alpha!r}")
        for name, (Ap, bp), n in (("u_polytope", self.u_polytope, nu), ("x_polytope", self.x_polytope, nx)):
            if np.ndim(Ap) != 2 or np.shape(Ap)[1] != n or np.shape(bp) != (np.shape(Ap)[0],):
                raise ValueError(f"{name} must be (A (m, {n}), b (m,))")

    @property
    def nx(self) -> int:
        return self.A.shape[0]

    @property
    def nu(self) -> int:
        return self.B.shape[1]

    def terminal_law(self, x):
        """Terminal input ``u_eq + K (x - x_eq)`` for states x (..., nx) -> (..., nu)."""
        x = np.asarray(x, dtype=float)
        return self.u_eq + (x - self.x_eq) @ self.K.T

    def level(self, x):
        """``(x - x_eq)' P (x - x_eq)`` for states x (..., nx) -> (...)."""
        d = np.asarray(x, dtype=float) - self.x_eq
        return np.einsum("...i,ij,...j->...", d, self.P, d)

    def contains(self, x, tol=1e-12):
        """True where ``level(x) <= alpha (1 + tol)``."""
        return self.level(x) <= self.alpha * (1.0 + tol)

    def summary(self) -> str:
        """Human-readable lines with c, alpha_1, alpha and what limited alpha."""
        lines = [
            f"c = {self.c:.6g} in (0, {self.c_max:.6g}),  rho(A_K) = {np.max(np.abs(np.linalg.eigvals(self.A_K))):.6g}",
            f"alpha_1 (cvxpy) = {self.alpha_input:.6g}   closed form = {self.alpha_input_closed_form:.6g}",
            (f"alpha = {self.alpha:.6g}  ({self.condition} condition; limited by {self.limited_by}); "
             f"c1 = {self.c1:.4g}, c2 = {self.c2:.4g}, 2c1+c2 = {2 * self.c1 + self.c2:.4g}, "
             f"exact ratio = {self.exact_ratio:.4g}"),
        ]
        if self.certificate is not None:
            lines.append(self.certificate.summary())
        return "\n".join(lines)


# --------------------------------------------------------------------------- validation

def _vector(v, n, name):
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric vector, got {v!r}") from exc
    if a.ndim == 0 and n == 1:
        a = a.reshape(1)
    if a.ndim != 1 or (n is not None and a.shape[0] != n):
        want = f"({n},)" if n is not None else "1-D"
        raise ValueError(f"{name} must have shape {want}, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} has non-finite entries at indices {np.flatnonzero(~np.isfinite(a)).tolist()}")
    return a


def _weight(M, n, name, definite):
    try:
        M = np.atleast_2d(np.asarray(M, dtype=float))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric matrix") from exc
    if M.shape != (n, n):
        raise ValueError(f"{name} must be square of shape ({n}, {n}) (the size of {'x_eq' if name == 'Q' else 'u_eq'}), "
                         f"got shape {M.shape}")
    if not np.all(np.isfinite(M)):
        raise ValueError(f"{name} has non-finite entries")
    scale = max(1.0, np.max(np.abs(M)))
    asym = np.max(np.abs(M - M.T))
    if asym > 1e-10 * scale:
        i, j = np.unravel_index(np.argmax(np.abs(M - M.T)), M.shape)
        raise ValueError(f"{name} must be symmetric: {name}[{i},{j}] = {M[i, j]!r} but {name}[{j},{i}] = {M[j, i]!r}")
    M = 0.5 * (M + M.T)
    lam = np.linalg.eigvalsh(M)
    if definite and lam[0] <= 1e-12 * scale:
        raise ValueError(f"{name} must be positive definite; its smallest eigenvalue is {lam[0]:.3e}")
    if not definite and lam[0] < -1e-12 * scale:
        raise ValueError(f"{name} must be positive semidefinite; its smallest eigenvalue is {lam[0]:.3e}")
    return M


def _polytope(bounds, n, name):
    """Normalise bounds to (A, b) with finite b.

    A pair whose first entry is 2-D is a polytope ``(A (m, n), b (m,))`` meaning
    ``A z <= b``; a pair of two 1-D arrays (or scalars) is a box ``(lower (n,), upper (n,))``
    meaning ``lower <= z <= upper`` with +-inf for unbounded entries.
    """
    if bounds is None:
        return np.zeros((0, n)), np.zeros(0)
    if not isinstance(bounds, (tuple, list)) or len(bounds) != 2:
        raise ValueError(f"{name} must be a box (lower, upper) or a polytope (A, b), got {type(bounds).__name__}")
    first = np.asarray(bounds[0], dtype=float)
    if first.ndim == 2:
        A = first
        b = np.asarray(bounds[1], dtype=float).reshape(-1)
        if A.shape[1] != n or b.shape[0] != A.shape[0]:
            raise ValueError(f"{name} polytope (A, b) must have A of shape (m, {n}) and b of shape (m,), "
                             f"got {A.shape} and {b.shape}")
        if not np.all(np.isfinite(A)) or np.any(np.isnan(b)) or np.any(b == -np.inf):
            raise ValueError(f"{name} polytope has non-finite entries (only b = +inf is allowed, meaning no bound)")
        keep = np.isfinite(b)
        return A[keep], b[keep]
    lower = np.broadcast_to(first, (n,)) if first.ndim == 0 else first
    upper = np.asarray(bounds[1], dtype=float)
    upper = np.broadcast_to(upper, (n,)) if upper.ndim == 0 else upper
    if lower.shape != (n,) or upper.shape != (n,):
        raise ValueError(f"{name} box (lower, upper) must have two vectors of shape ({n},), "
                         f"got {lower.shape} and {upper.shape}")
    if np.any(np.isnan(lower)) or np.any(np.isnan(upper)) or np.any(lower == np.inf) or np.any(upper == -np.inf):
        raise ValueError(f"{name} box has NaN or empty entries")
    if np.any(lower >= upper):
        i = int(np.flatnonzero(lower >= upper)[0])
        raise ValueError(f"{name} box is empty in entry {i}: lower {lower[i]} >= upper {upper[i]}")
    eye = np.eye(n)
    A = np.vstack([eye, -eye])
    b = np.concatenate([upper, -lower])
    keep = np.isfinite(b)
    return A[keep], b[keep]


def _strict_interior(A, b, z, name, what):
    slack = b - A @ z
    if np.any(slack <= 0):
        j = int(np.argmin(slack))
        raise ValueError(f"{what} must satisfy {name} strictly: row {j} gives a_j'z - b_j = {-slack[j]:.3e} >= 0")
    return slack


def _unpack_model(f, u_bounds, x_bounds, state_names):
    """Accept an :class:`mpcc.models.Model` in place of f: its dynamics, polytopes and names."""
    from .models import Model

    if isinstance(f, Model):
        if u_bounds is None:
            u_bounds = (f.A_u, f.b_u)
        if x_bounds is None:
            x_bounds = (f.A_x, f.b_x)
        if state_names is None:
            state_names = f.state_names
        return f.f, u_bounds, x_bounds, state_names
    if not callable(f):
        raise ValueError(f"f must be a callable f(x, u) or an mpcc Model, got {type(f).__name__}")
    return f, u_bounds, x_bounds, state_names


def _symbolic_model(f, nx, nu):
    """CasADi Function F(x, u) -> x+ built by calling f on SX symbols."""
    x = ca.SX.sym("x", nx)
    u = ca.SX.sym("u", nu)
    try:
        out = f(x, u)
    except Exception as exc:  # any failure means f is not CasADi-compatible
        raise ValueError(f"f(x, u) must be written with CasADi operations and accept x of size nx={nx} "
                         f"(from x_eq) and u of size nu={nu} (from u_eq); calling it on SX symbols failed: {exc}") from exc
    if isinstance(out, (list, tuple)):
        out = ca.vertcat(*out)
    try:
        out = ca.SX(out)
    except Exception as exc:
        raise ValueError(f"f(x, u) must return a CasADi expression, got {type(out).__name__}") from exc
    if out.shape not in ((nx, 1), (1, nx)):
        raise ValueError(f"f(x, u) must return nx = {nx} values (the size of x_eq), got shape {out.shape}")
    out = ca.reshape(out, nx, 1)
    return ca.Function("f", [x, u], [out]), x, u, out


# --------------------------------------------------------------------------- steps 1-3

def _linearise(F, xs, us, F_sym, x_eq, u_eq, equilibrium_tol):
    """(A, B) at an equilibrium, with the equilibrium and finiteness checks."""
    x_next = np.asarray(F(x_eq, u_eq), dtype=float).ravel()
    resid = x_next - x_eq
    if not np.all(np.isfinite(x_next)):
        raise ValueError(f"f(x_eq, u_eq) is not finite: {x_next}")
    if np.max(np.abs(resid)) > equilibrium_tol * (1.0 + np.max(np.abs(x_eq))):
        i = int(np.argmax(np.abs(resid)))
        raise ValueError(f"(x_eq, u_eq) is not an equilibrium: f(x_eq, u_eq) - x_eq = {resid.tolist()} "
                         f"(largest in state {i}: {resid[i]:.3e})")
    jac = ca.Function("linearisation", [xs, us], [ca.jacobian(F_sym, xs), ca.jacobian(F_sym, us)])
    A, B = (np.asarray(M, dtype=float) for M in jac(x_eq, u_eq))
    for name, M in (("A = df/dx", A), ("B = df/du", B)):
        if not np.all(np.isfinite(M)):
            i, j = np.argwhere(~np.isfinite(M))[0]
            raise ValueError(f"the Jacobian {name} at the equilibrium is not finite (entry [{i},{j}] = {M[i, j]}); "
                             "CasADi's derivative of a non-smooth operation (e.g. sqrt(v'v) at v = 0) is NaN there: "
                             "write f with smooth operations at (x_eq, u_eq)")
    return A, B


def linearise(f, x_eq, u_eq, equilibrium_tol=1e-8):
    """Jacobians ``A = df/dx``, ``B = df/du`` at an equilibrium (Section 5.1), by CasADi.

    Parameters
    ----------
    f : callable or mpcc.Model
        ``f(x, u)`` written with CasADi operations.
    x_eq : (nx,) array_like
    u_eq : (nu,) array_like
    equilibrium_tol : float
        Allowed ``||f(x_eq, u_eq) - x_eq||_inf / (1 + ||x_eq||_inf)``.

    Returns
    -------
    A : (nx, nx) ndarray
    B : (nx, nu) ndarray
    """
    f = _unpack_model(f, None, None, None)[0]
    x_eq = _vector(x_eq, None, "x_eq")
    u_eq = _vector(u_eq, None, "u_eq")
    F, xs, us, F_sym = _symbolic_model(f, len(x_eq), len(u_eq))
    return _linearise(F, xs, us, F_sym, x_eq, u_eq, equilibrium_tol)


def _pbh(A, B, state_names):
    """Uncontrollable eigenvalues with |lambda| >= 1 and their left null directions."""
    nx = A.shape[0]
    scale = max(1.0, np.linalg.norm(np.hstack([A, B]), 2))
    bad_eigs, bad_dirs = [], []
    seen = []
    for lam in np.linalg.eigvals(A):
        if abs(lam) < 1.0 - 1e-9 or any(abs(lam - s) < 1e-7 for s in seen):
            continue
        seen.append(lam)
        M = np.hstack([A - lam * np.eye(nx), B])
        U, s, _ = np.linalg.svd(M)
        rank = int(np.sum(s > 1e-9 * scale))
        if rank < nx:
            bad_eigs.append(complex(lam))
            bad_dirs.append(np.real_if_close(U[:, rank:].conj().T))
    if not bad_eigs:
        return
    names = state_names or [f"x{i}" for i in range(nx)]
    parts = []
    for lam, W in zip(bad_eigs, bad_dirs):
        lam_s = f"{lam.real:.6g}" if abs(lam.imag) < 1e-12 else f"{lam:.6g}"
        vecs = []
        for w in W:
            w = np.real_if_close(w / w[np.argmax(np.abs(w))])
            terms = [f"{'-' if np.real(c) < 0 else '+'} {abs(c):.3g}*{n}" for c, n in zip(w, names) if abs(c) > 1e-9]
            vecs.append("[" + " ".join(terms).lstrip("+ ") + "]")
        rank = nx - len(W)
        parts.append(f"eigenvalue {lam_s} (|lambda| = {abs(lam):.6g} >= 1): rank [A - lambda I, B] = {rank} < nx = {nx}; "
                     f"the uncontrollable left directions w (w'A = lambda w', w'B = 0, a basis of a "
                     f"{len(W)}-dimensional space) are " + ", ".join(vecs)
                     + ": no input moves the state along them, and they do not decay")
    msg = ("the linearisation (A, B) at the equilibrium is not stabilisable (PBH test), so no linear "
           "terminal law u = u_eq + K (x - x_eq) stabilises it: " + " | ".join(parts)
           + f". rank B = {np.linalg.matrix_rank(B)}. For a nonholonomic robot at rest use a steady-state "
           "terminal constraint instead.")
    raise NotStabilizableError(msg, bad_eigs, [np.atleast_2d(W) for W in bad_dirs])


def _lqr(A, B, Q, R):
    try:
        K_ctrl, S, _ = control.dlqr(A, B, Q, R)
    except Exception as exc:  # dlqr raises several types
        raise ValueError(f"LQR (control.dlqr) failed for the linearisation: {exc} "
                         "(the Riccati equation needs (Q, A) detectable, e.g. Q positive definite)") from exc
    K = -np.asarray(K_ctrl, dtype=float)  # dlqr's u = -K x; our law is u = K x
    return K, np.asarray(S, dtype=float)


def _solve_eq6(A_K, Q_star, c):
    """P of eq. (6): Abar' P Abar - P = -Q* with Abar = A_K / sqrt(1 - c)."""
    Abar = A_K / np.sqrt(1.0 - c)
    # dlyap(A, Q) solves A X A' - X + Q = 0; pass Abar' to get Abar' P Abar - P + Q* = 0.
    P = np.asarray(control.dlyap(Abar.T, Q_star), dtype=float)
    return 0.5 * (P + P.T)


def _constraint_directions(K, u_poly, x_poly, u_eq, x_eq):
    """Rows (g_j, h_j): sup over the ellipsoid of g_j' dx must stay <= h_j."""
    Au, bu = u_poly
    Ax, bx = x_poly
    G = np.vstack([Au @ K, Ax])
    h = np.concatenate([bu - Au @ u_eq, bx - Ax @ x_eq])
    labels = [f"input row {j}" for j in range(len(bu))] + [f"state row {j}" for j in range(len(bx))]
    keep = np.linalg.norm(G, axis=1) > 1e-14 * max(1.0, np.max(np.abs(G), initial=0.0))
    return G[keep], h[keep], [lab for lab, k in zip(labels, keep) if k]


def _alpha_input_cvxpy(P, G, h):
    r"""alpha_1 as a semidefinite program.

    ``{x'Px <= alpha}`` lies in ``{g'x <= h}`` iff ``alpha g'P^-1 g <= h^2`` iff (Schur
    complement, P > 0) ``[[P, g/h], [g'/h, tau]] >= 0`` with ``tau = 1/alpha``. Minimising
    tau over all rows is a convex SDP that never forms P^-1, so it checks the closed form
    independently.
    """
    if G.shape[0] == 0:
        return np.inf
    n = P.shape[0]
    s = np.linalg.norm(P, 2)  # scale P to O(1) for the solver; tau scales with it
    tau = cp.Variable(nonneg=True)
    cons = []
    for g, hj in zip(G, h):
        gt = (g / hj).reshape(n, 1) / np.sqrt(s)
        M = cp.bmat([[P / s, gt], [gt.T, cp.reshape(tau, (1, 1), order="F")]])
        cons.append(0.5 * (M + M.T) >> 0)
    prob = cp.Problem(cp.Minimize(tau), cons)
    # default tolerances leave ~1e-7 relative error in alpha_1; at 1e-11 it is ~1e-10, though Clarabel
    # then sometimes reports "optimal_inaccurate" (the caller cross-checks against the closed form)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Solution may be inaccurate")
        prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-11, tol_gap_rel=1e-11, tol_feas=1e-11)
    if prob.status not in ("optimal", "optimal_inaccurate") or tau.value is None or tau.value <= 0:
        raise RuntimeError(f"alpha_1 SDP did not solve: status {prob.status}")
    return 1.0 / float(tau.value)


def _alpha_input_closed_form(P, G, h):
    if G.shape[0] == 0:
        return np.inf
    Pinv_G = np.linalg.solve(P, G.T)
    return float(np.min(h ** 2 / np.einsum("ij,ji->i", G, Pinv_G)))


# --------------------------------------------------------------------------- step 4

class _RemainderBound:
    """Sampled + IPOPT-refined suprema of the step-4 ratios over {x'Px <= alpha}."""

    _RHO_MIN = 1e-3  # ratios are 0/0 at x = 0; IPOPT stays outside this fraction of the radius

    def __init__(self, F_sym, x_sym, u_sym, x_eq, u_eq, K, A_K, P, W, samples, seed):
        nx = len(x_eq)
        z = ca.SX.sym("z", nx)
        a = ca.SX.sym("alpha")
        L = np.linalg.cholesky(P)
        T = np.linalg.inv(L).T  # dx = sqrt(alpha) T z gives dx'P dx = alpha z'z
        dx = ca.sqrt(a) * ca.mtimes(ca.DM(T), z)
        Fdev = ca.substitute(F_sym, ca.vertcat(x_sym, u_sym),
                             ca.vertcat(ca.DM(x_eq) + dx, ca.DM(u_eq) + ca.mtimes(ca.DM(K), dx))) - ca.DM(x_eq)
        Phi = ca.mtimes(ca.DM(A_K), dx) - Fdev
        Pd, Wd = ca.DM(P), ca.DM(W)
        xWx = ca.mtimes([dx.T, Wd, dx])
        cross = -ca.mtimes([dx.T, ca.DM(A_K.T @ P), Phi]) / xWx
        quad = ca.mtimes([Phi.T, Pd, Phi]) / xWx
        ratios = {"cross": cross, "quad": quad, "exact": 2 * cross + quad}
        self._eval = ca.Function("ratios", [z, a], [ca.vertcat(cross, quad, 2 * cross + quad)])
        self._solvers = {}
        opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.max_iter": 200,
                "ipopt.tol": 1e-10}
        for key, r in ratios.items():
            nlp = {"x": z, "p": a, "f": -r, "g": ca.dot(z, z)}
            self._solvers[key] = ca.nlpsol(f"sup_{key}", "ipopt", nlp, opts)
        rng = np.random.default_rng(seed)
        dirs = rng.standard_normal((samples, nx))
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        radii = np.ones(samples)
        third = samples // 3
        # a third on the surface, a third uniform in volume, a third uniform in radius
        radii[third:2 * third] = rng.random(third) ** (1.0 / nx)
        radii[2 * third:] = rng.uniform(self._RHO_MIN, 1.0, samples - 2 * third)
        Z = dirs * radii[:, None]
        # The ratios divide by x'Wx, so they peak where x'Wx is small against x'Px = alpha z'z: along the
        # eigenvectors of T'WT with small eigenvalues (A_K close to singular). Random samples hit such
        # a narrow peak rarely; seed those directions and their neighbourhood explicitly.
        lam, E = np.linalg.eigh(T.T @ W @ T)
        e_min = E[:, 0]
        eig_pts = np.vstack([s * r * E.T for s in (1.0, -1.0) for r in (1.0, 0.5, 0.25)])
        near = e_min + 0.05 * rng.standard_normal((max(samples // 10, 10), nx))
        near /= np.linalg.norm(near, axis=1, keepdims=True)
        near *= np.sign(rng.standard_normal((len(near), 1)))
        near[len(near) // 2:] *= rng.random((len(near) - len(near) // 2, 1)) ** (1.0 / nx)
        self._Z = np.vstack([Z, eig_pts, near]).T  # (nx, n_points)
        self._fixed_starts = [e_min, -e_min]

    def _value(self, z, alpha):
        return np.asarray(self._eval(z, alpha)).reshape(3, -1)

    def _starts(self, values, starts):
        """The best samples, skipping near-duplicates of directions already chosen (diverse local maxima)."""
        chosen = []
        for k in np.argsort(values)[::-1]:
            z = self._Z[:, k] / np.linalg.norm(self._Z[:, k])
            if all(abs(z @ c) < 0.95 for c in chosen):
                chosen.append(z)
                if len(chosen) == starts:
                    break
        return [self._Z[:, k] for k in np.argsort(values)[-1:]] + chosen[1:] + self._fixed_starts

    def suprema(self, alpha, condition=None, starts=4):
        """(c1, c2, exact) estimated sups at level alpha.

        With ``condition`` given, only the sups that condition needs are refined by IPOPT (the
        others keep their sampled value); bisection uses this, the final level gets all three.
        """
        vals = self._value(self._Z, alpha)
        refine = {"split": ("cross", "quad"), "exact": ("exact",), None: ("cross", "quad", "exact")}[condition]
        out = []
        for row, key in enumerate(("cross", "quad", "exact")):
            if not np.all(np.isfinite(vals[row])):
                return (np.inf, np.inf, np.inf)  # f overflows on this ellipsoid: the level is not admissible
            best = float(np.max(vals[row]))
            if key not in refine:
                out.append(best)
                continue
            for z0 in self._starts(vals[row], starts):
                sol = self._solvers[key](x0=z0, p=alpha, lbg=self._RHO_MIN ** 2, ubg=1.0)
                zs = np.asarray(sol["x"]).ravel()
                nz = np.linalg.norm(zs)
                if not np.all(np.isfinite(zs)) or nz < self._RHO_MIN / 2:
                    continue
                if nz > 1.0:
                    zs = zs / nz  # pull back into the set: the value there is a valid lower bound on the sup
                v = float(self._value(zs, alpha)[row, 0])
                if np.isfinite(v):
                    best = max(best, v)
            out.append(best)
        return tuple(out)


def _holds(sups, c, condition):
    c1, c2, ex = sups
    return (2 * c1 + c2 <= c) if condition == "split" else (ex <= c)


def _bisect_alpha(bound, alpha_1, c, condition, rtol, max_halvings=80):
    """Largest alpha <= alpha_1 passing the step-4 condition (log bisection)."""
    if np.isfinite(alpha_1):
        hi = alpha_1
        sups = bound.suprema(hi, condition)
        if _holds(sups, c, condition):
            return hi, sups, "input/state constraints"
    else:
        hi = 1.0
        for _ in range(30):  # up to 4^30 ~ 1e18
            sups = bound.suprema(hi, condition)
            if not _holds(sups, c, condition):
                break
            hi *= 4.0
        else:
            # a linear model without bounds: every level satisfies Lemma 4
            return np.inf, sups, "nothing (the condition held at every level tried)"
    lo = hi
    for _ in range(max_halvings):
        lo /= 4.0
        lo_sups = bound.suprema(lo, condition)
        if _holds(lo_sups, c, condition):
            break
        hi = lo
    else:
        raise RuntimeError(f"step 4 found no alpha > {lo:.3e} satisfying the {condition} condition "
                           f"(c = {c}); is f twice differentiable at the equilibrium?")
    while hi / lo > 1.0 + rtol:
        mid = np.sqrt(lo * hi)
        s = bound.suprema(mid, condition)
        if _holds(s, c, condition):
            lo, lo_sups = mid, s
        else:
            hi = mid
    return lo, lo_sups, "nonlinearity"


# --------------------------------------------------------------------------- public API

def terminal_ingredients(f, x_eq, u_eq, Q, R, u_bounds=None, x_bounds=None, c=None, *,
                         condition="split", samples=3000, seed=0, rtol=1e-3, verify=True,
                         verify_samples=20000, state_names=None, equilibrium_tol=1e-8):
    r"""Terminal law, cost and set for ``x+ = f(x, u)`` at ``(x_eq, u_eq)`` (Algorithm 2).

    Parameters
    ----------
    f : callable or mpcc.Model
        ``f(x, u)`` written with CasADi operations (it is called on ``casadi.SX`` symbols);
        returns the successor state (nx values). A :class:`mpcc.Model` is accepted too: its
        ``f``, its state names and (where ``u_bounds``/``x_bounds`` are None) its polytopes
        ``A_u u <= b_u``, ``A_x x <= b_x`` are used.
    x_eq : (nx,) array_like
        Equilibrium state, ``f(x_eq, u_eq) = x_eq``.
    u_eq : (nu,) array_like
        Equilibrium input.
    Q : (nx, nx) array_like
        Symmetric positive semidefinite state weight (Q + K'RK must be positive definite).
    R : (nu, nu) array_like
        Symmetric positive definite input weight.
    u_bounds, x_bounds : tuple, optional
        Constraints on the absolute input ``u`` and state ``x``, either a box
        ``(lower (n,), upper (n,))`` (scalars broadcast, +-inf = unbounded) or a polytope
        ``(A (m, n), b (m,))`` meaning ``A z <= b``. They are told apart by the first entry:
        2-D means polytope, 1-D or scalar means box. The equilibrium must satisfy them strictly.
    c : float, optional
        Constant of eq. (6) inside ``(0, 1 - rho(A_K)^2)``. Default: half the upper end.
        Larger c gives more slack for the nonlinearity in step 4 but a larger P.
    condition : {"split", "exact"}
        Step-4 condition (see the module docstring): ``2 c1 + c2 <= c`` (the paper's split
        bound, default) or the exact iff condition of the decrease.
    samples : int
        Ellipsoid samples per candidate alpha in step 4 (surface and interior).
    seed : int
        Seed of the step-4 sampler (the certificate uses ``seed + 1``).
    rtol : float
        Relative accuracy of the alpha bisection.
    verify : bool
        Attach :func:`verify_terminal_set` with ``verify_samples`` samples as ``.certificate``
        (skipped when alpha is infinite: a model without bounds whose remainder never breaks
        the condition, e.g. a linear one, has the whole space as terminal set).
    state_names : list of str, optional
        Names used in the NotStabilizableError message.
    equilibrium_tol : float
        Allowed ``||f(x_eq, u_eq) - x_eq||_inf / (1 + ||x_eq||_inf)``.

    Returns
    -------
    TerminalIngredients

    Raises
    ------
    NotStabilizableError
        If (A, B) has an uncontrollable eigenvalue with |lambda| >= 1 (PBH test).
    ValueError
        For bad shapes or weights, a non-equilibrium, an equilibrium on or outside the bounds,
        or c outside its range.

    Examples
    --------
    >>> import casadi as ca, mpcc
    >>> f = lambda x, u: ca.vertcat(x[0] + 0.1 * x[1], x[1] + 0.1 * (u[0] - x[1] * ca.fabs(x[1])))
    >>> ti = mpcc.terminal_ingredients(f, [0, 0], [0], [[1, 0], [0, 1]], [[1]], u_bounds=(-1, 1), verify=False)
    >>> bool(0 < ti.alpha <= ti.alpha_input)
    True
    """
    f, u_bounds, x_bounds, state_names = _unpack_model(f, u_bounds, x_bounds, state_names)
    if condition not in _CONDITIONS:
        raise ValueError(f"condition must be one of {_CONDITIONS}, got {condition!r}")
    for name, v in (("samples", samples), ("verify_samples", verify_samples)):
        if not isinstance(v, (int, np.integer)) or v < 10:
            raise ValueError(f"{name} must be an integer >= 10, got {v!r}")
    if not (np.isfinite(rtol) and 0 < rtol < 1):
        raise ValueError(f"rtol must be in (0, 1), got {rtol!r}")
    x_eq = _vector(x_eq, None, "x_eq")
    nx = x_eq.shape[0]
    u_eq = _vector(u_eq, None, "u_eq")
    nu = u_eq.shape[0]
    if state_names is not None and len(state_names) != nx:
        raise ValueError(f"state_names must have {nx} entries, got {len(state_names)}")
    # trace f first: a size mismatch between f and x_eq/u_eq is the likeliest mistake
    F, xs, us, F_sym = _symbolic_model(f, nx, nu)
    Q = _weight(Q, nx, "Q", definite=False)
    R = _weight(R, nu, "R", definite=True)
    u_poly = _polytope(u_bounds, nu, "u_bounds")
    x_poly = _polytope(x_bounds, nx, "x_bounds")
    _strict_interior(*u_poly, u_eq, "u_bounds", "u_eq")
    _strict_interior(*x_poly, x_eq, "x_bounds", "x_eq")

    # step 1: linearisation, PBH, LQR
    A, B = _linearise(F, xs, us, F_sym, x_eq, u_eq, equilibrium_tol)
    _pbh(A, B, state_names)
    K, _ = _lqr(A, B, Q, R)
    A_K = A + B @ K
    rho = float(np.max(np.abs(np.linalg.eigvals(A_K))))
    if rho >= 1.0:
        raise ValueError(f"the LQR closed loop A + B K is not stable (spectral radius {rho}); "
                         "check that (Q, A) is detectable")
    Q_star = Q + K.T @ R @ K
    Q_star = 0.5 * (Q_star + Q_star.T)  # dlyap insists on exact symmetry
    if np.linalg.eigvalsh(Q_star)[0] <= 1e-12 * max(1.0, np.linalg.norm(Q_star, 2)):
        raise ValueError("Q* = Q + K'RK must be positive definite (Lemma 4); make Q positive definite")

    # step 2: c and eq. (6)
    c_max = 1.0 - rho ** 2
    if c is None:
        c = 0.5 * c_max
    else:
        is_real = isinstance(c, (numbers.Real, np.ndarray)) and not isinstance(c, bool) and np.ndim(c) == 0
        if not (is_real and np.isfinite(c) and 0.0 < float(c) < c_max):
            raise ValueError(f"c must lie in the admissible range (0, 1 - rho(A_K)^2) = (0, {c_max:.6g}), got {c!r}")
    c = float(c)
    P = _solve_eq6(A_K, Q_star, c)
    W = P - Q_star  # = A_K'PA_K / (1 - c)
    if np.linalg.eigvalsh(W)[0] <= 1e-12 * np.linalg.norm(P, 2):
        raise ValueError("A_K = A + B K is (nearly) singular, so P - Q* = A_K'PA_K/(1-c) is not positive "
                         "definite and the step-4 slack c x'(P - Q*)x vanishes along ker A_K")

    # step 3: alpha_1
    G, h, _ = _constraint_directions(K, u_poly, x_poly, u_eq, x_eq)
    alpha_1 = _alpha_input_cvxpy(P, G, h)
    alpha_1_cf = _alpha_input_closed_form(P, G, h)

    # step 4: alpha
    bound = _RemainderBound(F_sym, xs, us, x_eq, u_eq, K, A_K, P, W, samples, seed)
    # the SDP optimum can exceed the exact alpha_1 by the solver tolerance: cap with the smaller value
    cap = min(alpha_1, alpha_1_cf)
    if np.isfinite(cap) and abs(alpha_1 - alpha_1_cf) > 1e-6 * cap:
        raise RuntimeError(f"alpha_1 from the SDP ({alpha_1!r}) and the closed form ({alpha_1_cf!r}) disagree")
    alpha, _, limited = _bisect_alpha(bound, cap, c, condition, rtol)
    c1, c2, ex = bound.suprema(alpha) if np.isfinite(alpha) else (0.0, 0.0, 0.0)

    ti = TerminalIngredients(A=A, B=B, K=K, A_K=A_K, P=P, c=c, c_max=c_max, alpha_input=alpha_1,
                             alpha_input_closed_form=alpha_1_cf, alpha=float(alpha), c1=c1, c2=c2,
                             exact_ratio=ex, condition=condition, Q=Q, R=R, Q_star=Q_star,
                             x_eq=x_eq, u_eq=u_eq, u_polytope=u_poly, x_polytope=x_poly, limited_by=limited)
    if verify and np.isfinite(ti.alpha):
        ti.certificate = verify_terminal_set(f, ti, samples=verify_samples, seed=seed + 1)
    return ti


def remainder_bounds(f, ingredients, alphas, samples=3000, seed=0):
    """Step-4 suprema ``(c1, c2, exact)`` of the module docstring at several levels alpha.

    The same estimator terminal_ingredients bisects on (sampling plus IPOPT), exposed to
    plot how the nonlinear remainder grows with the size of the terminal set.

    Parameters
    ----------
    f : callable or mpcc.Model
    ingredients : TerminalIngredients
    alphas : (L,) array_like
        Positive levels.
    samples, seed : int
        Sampler size and seed.

    Returns
    -------
    (L, 3) ndarray
        Columns c1(alpha), c2(alpha) and the exact ratio; the split condition holds where
        ``2 c1 + c2 <= c``, the decrease (D) where ``exact <= c``.
    """
    ti = _check_ingredients(ingredients)
    f = _unpack_model(f, None, None, None)[0]
    alphas = np.atleast_1d(np.asarray(alphas, dtype=float))
    if alphas.ndim != 1 or not np.all(np.isfinite(alphas)) or np.any(alphas <= 0):
        raise ValueError("alphas must be a 1-D array of finite positive levels")
    _, xs, us, F_sym = _symbolic_model(f, ti.nx, ti.nu)
    bound = _RemainderBound(F_sym, xs, us, ti.x_eq, ti.u_eq, ti.K, ti.A_K, ti.P, ti.P - ti.Q_star, samples, seed)
    return np.array([bound.suprema(a) for a in alphas])


def _check_ingredients(ingredients):
    if not isinstance(ingredients, TerminalIngredients):
        raise ValueError(f"ingredients must be a TerminalIngredients, got {type(ingredients).__name__}")
    return ingredients


def _sample_ellipsoid(P, alpha, samples, seed):
    """(samples, nx) deviations: half on the surface x'Px = alpha, half uniform inside."""
    nx = P.shape[0]
    rng = np.random.default_rng(seed)
    d = rng.standard_normal((samples, nx))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    r = np.ones(samples)
    half = samples // 2
    r[half:] = rng.random(samples - half) ** (1.0 / nx)
    T = np.linalg.inv(np.linalg.cholesky(P)).T
    return np.sqrt(alpha) * (d * r[:, None]) @ T.T


def verify_terminal_set(f, ingredients, samples=20000, seed=0, alpha=None, tol=1e-9):
    """Monte-Carlo certificate of Lemma 4(2) for a terminal set.

    Samples the ellipsoid ``(x - x_eq)' P (x - x_eq) <= alpha`` (half on its surface, half
    uniformly inside) and checks at every sample, with f evaluated afresh:
    input feasibility of ``u_eq + K (x - x_eq)``, state feasibility of x, invariance
    (``f(x, u)`` stays in the ellipsoid) and the decrease ``V(f) - V(x) <= -(x-x_eq)'Q*(x-x_eq)``.

    Parameters
    ----------
    f : callable
        The model ``f(x, u)`` (CasADi operations), the same one given to
        :func:`terminal_ingredients`.
    ingredients : TerminalIngredients
    samples : int
        Number of sampled states.
    seed : int
        Seed of the sampler.
    alpha : float, optional
        Level to check instead of ``ingredients.alpha`` (e.g. to show that a larger set fails).
    tol : float
        Relative tolerance: a margin below ``-tol`` is a violation.

    Returns
    -------
    TerminalCertificate
    """
    _check_ingredients(ingredients)
    if not isinstance(samples, (int, np.integer)) or samples < 2:
        raise ValueError(f"samples must be an integer >= 2, got {samples!r}")
    alpha = ingredients.alpha if alpha is None else alpha
    if not (isinstance(alpha, (int, float, np.floating)) and np.isfinite(alpha) and alpha > 0):
        raise ValueError(f"alpha must be a finite positive number, got {alpha!r}")
    ti = ingredients
    f = _unpack_model(f, None, None, None)[0]
    F, *_ = _symbolic_model(f, ti.nx, ti.nu)
    dx = _sample_ellipsoid(ti.P, alpha, samples, seed)
    x = ti.x_eq + dx
    u = ti.terminal_law(x)
    x_next = np.asarray(F(x.T, u.T), dtype=float).T
    if not np.all(np.isfinite(x_next)):
        raise ValueError("f returned non-finite successors on the sampled terminal set")

    def margins(poly, z, z_eq):
        A, b = poly
        if len(b) == 0:
            return np.full(len(z), np.inf)
        return np.min((b - z @ A.T) / (b - A @ z_eq), axis=1)

    m_u = margins(ti.u_polytope, u, ti.u_eq)
    m_x = margins(ti.x_polytope, x, ti.x_eq)
    V = ti.level(x)
    V_next = ti.level(x_next)
    m_inv = 1.0 - V_next / alpha
    m_dec = -(V_next - V + np.einsum("ij,jk,ik->i", dx, ti.Q_star, dx)) / V
    k = int(np.argmin(m_dec))
    return TerminalCertificate(
        samples=int(samples), seed=int(seed), alpha=float(alpha),
        input_violations=int(np.sum(m_u < -tol)), state_violations=int(np.sum(m_x < -tol)),
        invariance_violations=int(np.sum(m_inv < -tol)), decrease_violations=int(np.sum(m_dec < -tol)),
        worst_input_margin=float(np.min(m_u)), worst_state_margin=float(np.min(m_x)),
        worst_invariance_margin=float(np.min(m_inv)), worst_decrease_margin=float(m_dec[k]),
        worst_decrease_point=dx[k].copy(), tol=tol)


def closed_loop_trajectories(f, ingredients, x0, steps):
    """Simulate ``x+ = f(x, u_eq + K (x - x_eq))`` from several initial states.

    Parameters
    ----------
    f : callable
        Model ``f(x, u)`` (CasADi operations).
    ingredients : TerminalIngredients
    x0 : (S, nx) array_like
        Initial states (absolute).
    steps : int
        Number of steps.

    Returns
    -------
    (steps + 1, S, nx) ndarray
    """
    ti = _check_ingredients(ingredients)
    x0 = np.atleast_2d(np.asarray(x0, dtype=float))
    if x0.ndim != 2 or x0.shape[1] != ti.nx:
        raise ValueError(f"x0 must have shape (S, {ti.nx}), got {x0.shape}")
    if not isinstance(steps, (int, np.integer)) or steps < 0:
        raise ValueError(f"steps must be a non-negative integer, got {steps!r}")
    f = _unpack_model(f, None, None, None)[0]
    F, *_ = _symbolic_model(f, ti.nx, ti.nu)
    out = np.empty((steps + 1,) + x0.shape)
    out[0] = x0
    for k in range(steps):
        u = ti.terminal_law(out[k])
        out[k + 1] = np.asarray(F(out[k].T, u.T), dtype=float).T
    return out


def plot_terminal_set(ingredients, dims=(0, 1), alpha=None, trajectories=None, ax=None, labels=None,
                      space="state", show_bounds=True, **kwargs):
    """Projection of the terminal ellipsoid onto two coordinates, optionally with trajectories.

    In ``space="state"`` the projection of ``{x : (x-x_eq)'P(x-x_eq) <= alpha}`` onto
    coordinates ``dims`` is the ellipse ``y' (E P^-1 E')^-1 y <= alpha`` around ``x_eq[dims]``;
    in ``space="input"`` the image of the set under the terminal law ``u_eq + K (x - x_eq)``
    (``E K P^-1 K' E'`` in place of ``E P^-1 E'``).

    Parameters
    ----------
    ingredients : TerminalIngredients
    dims : (2,) tuple of int
        State (or input) coordinates to plot.
    alpha : float, optional
        Level (default ``ingredients.alpha``).
    trajectories : (T, S, nx) ndarray, optional
        Closed-loop state trajectories (e.g. from :func:`closed_loop_trajectories`); in input
        space their terminal inputs are drawn.
    ax : matplotlib Axes, optional
    labels : (2,) tuple of str, optional
        Axis labels.
    space : {"state", "input"}
    show_bounds : bool
        Draw the constraint rows whose normal lies in the plotted plane (dashed).
    **kwargs
        Passed to the ellipse's ``ax.plot``.

    Returns
    -------
    matplotlib Axes
    """
    import matplotlib.pyplot as plt

    ti = _check_ingredients(ingredients)
    if space not in ("state", "input"):
        raise ValueError(f"space must be 'state' or 'input', got {space!r}")
    n = ti.nx if space == "state" else ti.nu
    i, j = dims
    if not (0 <= i < n and 0 <= j < n and i != j):
        raise ValueError(f"dims must be two different {space} indices in [0, {n}), got {dims}")
    alpha = ti.alpha if alpha is None else alpha
    if not (np.isfinite(alpha) and alpha > 0):
        raise ValueError(f"alpha must be finite and positive, got {alpha!r}")
    if ax is None:
        _, ax = plt.subplots()
    Pinv = np.linalg.inv(ti.P)
    S, center, (A, b) = ((Pinv, ti.x_eq, ti.x_polytope) if space == "state"
                         else (ti.K @ Pinv @ ti.K.T, ti.u_eq, ti.u_polytope))
    S2 = S[np.ix_([i, j], [i, j])]
    t = np.linspace(0, 2 * np.pi, 400)
    w, V = np.linalg.eigh(S2)  # eigh, not Cholesky: the image under K may be a degenerate ellipse
    pts = np.sqrt(alpha) * (V @ (np.sqrt(np.clip(w, 0, None))[:, None] * np.vstack([np.cos(t), np.sin(t)])))
    pts += center[[i, j], None]
    kwargs.setdefault("color", "k")
    kwargs.setdefault("label", f"level {alpha:.3g}")
    ax.plot(pts[0], pts[1], **kwargs)
    if trajectories is not None:
        tr = np.asarray(trajectories, dtype=float)
        if tr.ndim != 3 or tr.shape[2] != ti.nx:
            raise ValueError(f"trajectories must have shape (T, S, {ti.nx}), got {tr.shape}")
        if space == "input":
            tr = ti.terminal_law(tr)
        ax.plot(tr[:, :, i], tr[:, :, j], lw=0.7, alpha=0.6)
        ax.plot(tr[0, :, i], tr[0, :, j], ".", ms=3, color="tab:red")
    if show_bounds:
        others = np.delete(np.arange(n), [i, j])
        for a, bj in zip(A, b):
            if np.any(a[others] != 0) or not np.any(a[[i, j]]):
                continue
            ai, aj = a[i], a[j]
            p0 = np.array([ai, aj]) * bj / (ai ** 2 + aj ** 2)  # closest point of the line to 0
            ax.axline(p0, p0 + np.array([-aj, ai]), ls="--", lw=0.8, color="tab:gray")
    ax.set_xlabel(labels[0] if labels else f"{'x' if space == 'state' else 'u'}[{i}]")
    ax.set_ylabel(labels[1] if labels else f"{'x' if space == 'state' else 'u'}[{j}]")
    ax.set_aspect("equal", adjustable="datalim")
    return ax
