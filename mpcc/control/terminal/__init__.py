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

Modules: :mod:`.lqr` (steps 1-2), :mod:`.ingredients` (step 3 and the driver),
:mod:`.remainder` (step 4), :mod:`.certificate` (the Monte-Carlo certificate),
:mod:`.result` (the result classes).  The plot is :func:`mpcc.plot_terminal_set`.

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

from .certificate import closed_loop_trajectories, verify_terminal_set
from .ingredients import terminal_ingredients
from .lqr import NotStabilizableError, linearise
from .remainder import remainder_bounds
from .result import TerminalCertificate, TerminalIngredients

__all__ = [
    "NotStabilizableError",
    "TerminalCertificate",
    "TerminalIngredients",
    "closed_loop_trajectories",
    "linearise",
    "remainder_bounds",
    "terminal_ingredients",
    "verify_terminal_set",
]
