"""Real-time iteration (RTI) for the tracking MPC: a fixed number of SQP steps per solve.

:class:`RealTimeIteration` is the strategy of :class:`mpcc.TrackingMPC` for
``backend="rti"``: from the shifted previous plan it takes ``sqp_steps``
sequential-quadratic-programming steps, each one structured QP solved by HPIPM (a
Riccati-based interior-point QP solver that ships with CasADi), with a
Gauss-Newton Hessian (or, ``hessian="convexified"``, plus the dynamics' curvature
made positive semidefinite) and Levenberg-Marquardt damping.  A fixed point of
such steps is a KKT point of (4).

Safety does not rest on the QP: the candidate inputs are rolled out through the
true model (``model.function``, what ``model.step`` evaluates) and checked
exactly against every state and input constraint (the terminal and steady-state
rows to 1e-6); a plan that fails is not applied (the shifted previous plan is, as
on a solver failure), and the plan returned is the rollout.  A solve without a
warm start, or whose previous plan lags its reference (``lag_ratio``), is the
controller's exact NLP solve.  The settings are :class:`RTISettings`; what the
method gives up against the exact solve, measured, is in ``docs/backend_notes.md``
(real-time iteration).
"""

from __future__ import annotations

import dataclasses
import time

import casadi as ca
import numpy as np

from .._casadi import Buffered
from .ocp import target_cost_term, target_profile
from .rti_layout import QPLayout
from .rti_settings import RTISettings, rti_settings

__all__ = ["RTISettings", "RealTimeIteration", "rti_settings"]


class _ConicBuffer:
    """A CasADi QP solver (conic) evaluated in place, its inputs bound to given arrays.

    CasADi 3.8.2's HPIPM conic, evaluated twice through one FunctionBuffer, leaves
    the second call's solution unwritten (measured: the output array keeps the
    first solution, which breaks the second QP's constraints): the evaluation
    consumes the bound result pointers.  Re-binding the outputs before every
    evaluation (4 ``set_res``, ~3 us) fixes it; re-binding the inputs is not
    needed (measured, and checked against a new buffer per call in
    ``tests/test_rti.py``).
    """

    def __init__(self, fn, arrays):
        self.fn = fn
        self.ins = [arrays[name] if name in arrays else np.zeros(fn.nnz_in(i))
                    for i, name in enumerate(fn.name_in())]
        self.outs = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
        self._res = [memoryview(a) for a in self.outs]
        self._buf, self._trigger = fn.buffer()
        for i, a in enumerate(self.ins):
            self._buf.set_arg(i, memoryview(a))
        self.named = dict(zip(fn.name_out(), self.outs))
        self.x = self.named["x"]

    def run(self):
        """Solve on the current contents of the input arrays; the step lands in :attr:`x`."""
        for i, r in enumerate(self._res):
            self._buf.set_res(i, r)
        self._trigger()

    def stats(self):
        """The solver's statistics of the last solve (``iter_count``, ``return_status``...)."""
        return self._buf.stats()


def _diagonally_dominant(M):
    """``M + D``, D diagonal and >= 0, made diagonally dominant: positive semidefinite.

    ``D_ii = max(0, sum_{j != i} |M_ij| - M_ii)`` (Gershgorin's discs of M + D lie in
    [0, inf)).  For the indefinite 2 x 2 block ``[[0, a], [a, 0]]`` of a dynamics
    curvature it gives ``[[|a|, a], [a, |a|]]``: the negative eigenvalue clipped to 0,
    the positive one doubled.  Symbolic and cheap, unlike an eigenvalue projection.
    """
    off = ca.sum2(ca.fabs(M)) - ca.fabs(ca.diag(M))
    return M + ca.diag(ca.fmax(0, off - ca.diag(M)))


class RealTimeIteration:
    """Fixed-step SQP solve of a TrackingMPC's problem (4): a strategy of :class:`mpcc.TrackingMPC`.

    It uses only the controller's public interface (its transcription ``ocp``,
    :meth:`~mpcc.TrackingMPC.initial_guess`, :meth:`~mpcc.TrackingMPC.fallback`,
    :meth:`~mpcc.TrackingMPC.solution_from`, the exact solve ``exact``, the
    parameter layout); the controller builds it for ``backend="rti"``.

    Parameters
    ----------
    mpc : TrackingMPC
        The controller whose transcription (``mpc.ocp``) is solved; its exact NLP
        solve serves the cold and lagging starts.
    settings : RTISettings, optional
        The settings (default ``RTISettings()``).
    **overrides
        Fields of :class:`mpcc.control.rti_settings.RTISettings` to change
        (``sqp_steps``, ``damping``, ``terminal_tol``, ``exact_fallback``,
        ``step_tol``, ``qp_solver``, ``qp_options``, ``hessian``, ``stop_tol``,
        ``damping_w``, ``lag_ratio``).
    """

    def __init__(self, mpc, settings=None, **overrides):
        settings = RTISettings() if settings is None else settings
        if overrides:
            settings = dataclasses.replace(settings, **overrides)
        self.settings = settings
        for f in dataclasses.fields(settings):
            setattr(self, f.name, getattr(settings, f.name))
        damping, damping_w, qp_solver, qp_options = (settings.damping, settings.damping_w, settings.qp_solver,
                                                     settings.qp_options)
        self.keep_iterate = True
        self._steps_taken, self._last_step, self._last_lam = 0, 0.0, None  # of the last _sqp
        self.mpc = mpc
        o = mpc.ocp
        z, p, f, g = o.nlp["x"], o.nlp["p"], o.nlp["f"], o.nlp["g"]
        L = self.layout = QPLayout(o)
        stage_of, gq = L.stage_of, L.g
        self._terminal_row = L.terminal_row
        self._brow, self._bcol, self._bcoef = L.bound_rows, L.bound_cols, L.bound_coef
        self._blo, self._bhi = L.bound_lo, L.bound_hi
        self._lba, self._uba = L.lba, L.uba
        self._order, self._sign = L.order, L.sign
        self._qgap, self._qstage = L.gap, L.stage
        self._lam_perm = L.lam_perm
        self._mu = np.full(z.numel(), damping)
        if damping_w is not None:
            self._mu[o.idx_w.ravel()] = damping_w
        self._build_qp(z, p, f, g, gq, qp_solver, qp_options)
        if self.hessian == "convexified":
            self._build_dual(z, gq, stage_of)
        self._build_shift()
        self._build_check(z, p, f, g)

    def _build_qp(self, z, p, f, g, gq, qp_solver, qp_options):
        """The QP of one SQP step: its data in one Function, solved in place by the conic.

        ``rti_prep(z, p, mu)`` returns every QP input at the linearisation point z
        (``mu``: the damping of each variable); its output arrays are the conic's
        input arrays, so a step is two evaluations and no copy.  The two are not
        composed into one MX Function: calling the HPIPM conic from an MX graph
        segfaults in CasADi 3.8.2.
        """
        o, n = self.mpc.ocp, z.numel()
        mu, lam = ca.SX.sym("mu", n), ca.SX.sym("lam", gq.numel())
        H = ca.hessian(self._gauss_newton_cost(f, z, p), z)[0] + ca.diag(mu)
        if self.hessian == "convexified":
            H = H + _diagonally_dominant(ca.hessian(ca.dot(lam, gq), z)[0])
        J = ca.jacobian(gq, z)
        big = 1e8  # HPIPM replaces infinities by its own 1e8 as well
        lbx = ca.DM(np.maximum(o.lbx, -big)) - z
        ubx = ca.DM(np.minimum(o.ubx, big)) - z
        for i, c, a, lo, hi in zip(self._brow, self._bcol, self._bcoef, self._blo, self._bhi):
            c = int(c)  # lb <= g_i + a dz_c <= ub, a row that became a bound
            lbx[c] = ca.fmax(lbx[c], (lo - g[int(i)]) / a)
            ubx[c] = ca.fmin(ubx[c], (hi - g[int(i)]) / a)
        names = ["h", "g", "a", "lba", "uba", "lbx", "ubx"]
        prep = ca.Function("rti_prep", [z, p, mu, lam],
                           [H, ca.gradient(f, z), J, ca.DM(self._lba) - gq, ca.DM(self._uba) - gq, lbx, ubx],
                           ["z", "p", "mu", "lam"], names)
        opts = {"print_time": False, "error_on_fail": False}
        if qp_solver == "hpipm":
            opts["hpipm"] = {"mode": "speed_abs", **(qp_options or {})}
            opts["print_problem"] = False
        elif qp_options:
            opts.update(qp_options)
        qp = ca.conic("rti_qp", qp_solver, {"h": H.sparsity(), "a": J.sparsity()}, opts)
        self._prep_fn, self._qp_fn = prep, qp
        self._prep = Buffered(prep)
        self._qp = _ConicBuffer(qp, self._prep.outputs)

    def _build_dual(self, z, gq, stage_of):
        """``rti_dual(h, g, a, x, lam_x, lam_a) -> lam``: the multipliers of the QP's rows.

        HPIPM in ``speed_abs`` mode does not compute the multipliers of the dynamics
        rows (``lam_a`` is 0 there; computing them, ``comp_dual_sol_eq``, made each QP
        ~40 % slower).  They follow from the QP's stationarity
        ``H dz + g + A' lam + lam_x = 0`` by back-substitution: the row of the
        dynamics of stage k holds exactly one variable of stage k+1 (x_{k+1} or
        w_{k+1}, coefficient -1), whose stationarity row involves only that row and
        rows of stage k+1.
        """
        n, na = z.numel(), gq.numel()
        Jsp = ca.jacobian(gq, z).sparsity()
        Hsp = self._qp_fn.sparsity_in("h")
        h, gg, a = ca.SX.sym("h", Hsp.nnz()), ca.SX.sym("g", n), ca.SX.sym("a", Jsp.nnz())
        x, lam_x, lam_a = ca.SX.sym("x", n), ca.SX.sym("lam_x", n), ca.SX.sym("lam_a", na)
        Hm = ca.SX(Hsp, h)
        r = ca.mtimes(Hm, x) + gg + lam_x
        rows, cols = (np.asarray(v) for v in Jsp.get_triplet())
        nz = np.arange(rows.size)
        lam = [lam_a[i] for i in range(na)]
        for j in sorted(np.flatnonzero(self._qgap), key=lambda j: -self._qstage[j]):
            later = cols[(rows == j) & (stage_of[cols] == self._qstage[j] + 1)]
            if later.size != 1:
                raise ValueError("hessian='convexified' needs dynamics rows with one next-stage variable each")
            v = int(later[0])
            col = nz[cols == v]
            acc = r[v]
            for e in col:
                if rows[e] != j:
                    acc = acc + a[int(e)] * lam[int(rows[e])]
            pivot = int(col[rows[col] == j][0])
            lam[j] = -acc / a[pivot]
        dual = ca.Function("rti_dual", [h, gg, a, x, lam_x, lam_a], [ca.vertcat(*lam)],
                           ["h", "g", "a", "x", "lam_x", "lam_a"], ["lam"])
        self._dual = Buffered(dual)

    def _build_shift(self):
        """``rti_shift(z_prev, x0)``: the previous iterate one stage ahead, x_0 = x0."""
        mpc, o, m = self.mpc, self.mpc.ocp, self.mpc.model
        N = o.idx_u.shape[0]
        zp, x0 = ca.SX.sym("z", o.lbx.size), ca.SX.sym("x0", m.nx)
        xs = [zp[o.idx_x[k].tolist()] for k in range(N + 1)]
        us = [zp[o.idx_u[k].tolist()] for k in range(N)]
        xb, ub, _ = o.xbar(zp[o.idx_w[0].tolist()])
        u_last = ub
        if mpc.terminal == "ellipsoid":
            u_last = ub + ca.mtimes(ca.DM(mpc.terminal_gain), xs[-1] - xb)
        x_next = m.function(xs[-1], u_last)
        z = ca.SX(zp)
        for k, xk in enumerate([x0] + xs[2:] + [x_next]):
            z[o.idx_x[k].tolist()] = xk
        for k, uk in enumerate(us[1:] + [u_last]):
            z[o.idx_u[k].tolist()] = uk
        if o.idx_v.size:   # v_l = u_{l-1}: v_0 is the input applied now, the old u_0
            for k, uk in enumerate(us + [u_last]):
                z[o.idx_v[k].tolist()] = uk[o.rated.tolist()]
        self._shift = Buffered(ca.Function("rti_shift", [zp, x0], [z]))

    def _build_check(self, z, p, f, g):
        """``rti_check(z, x0, p)``: z with its states rolled out from x0, g, f, worst excess.

        The rollout is ``model.function`` chained N times (the Function
        ``model.step`` evaluates, so the same bits; tests/test_rti.py checks it).
        ``excess > 0`` when a constraint row misses its tolerance (``terminal_tol``
        for the terminal rows, 1e-6 for the others and the bounds; the terminal
        state is checked through its rows).
        """
        o, m = self.mpc.ocp, self.mpc.model
        N, n = o.idx_u.shape[0], z.numel()
        zm, x0, pm = ca.MX.sym("z", n), ca.MX.sym("x0", m.nx), ca.MX.sym("p", p.numel())
        us = ca.reshape(zm[o.idx_u.ravel().tolist()], m.nu, N)    # column k = u_k
        tail = m.function.mapaccum("rollout", N)(x0, us)           # column k = x_{k+1}
        parts = [x0, ca.vec(tail), zm[np.concatenate([o.idx_w.ravel(), o.idx_u.ravel()]).tolist()]]
        where = np.concatenate([o.idx_x.ravel(), o.idx_w.ravel(), o.idx_u.ravel(), o.idx_v.ravel()])
        if o.idx_v.size:   # v_0 = u_prev (a parameter), v_{l+1} = u_l
            u_prev = pm[self.mpc.parameter_layout["u_prev"]]
            parts.append(ca.vec(ca.horzcat(u_prev, us)[o.rated.tolist(), :]))
        zr = ca.vertcat(*parts)[np.argsort(where).tolist()]
        gr, fr = ca.Function("rti_g", [z, p], [g, f])(zr, pm)
        tol = np.where(self._terminal_row, self.terminal_tol, 1e-6)
        lbx, ubx = o.lbx.copy(), o.ubx.copy()
        lbx[o.idx_x[-1]], ubx[o.idx_x[-1]] = -np.inf, np.inf
        total = ca.sum1(zm) + ca.sum1(zr) + (ca.sum1(gr) if o.lbg.size else 0)  # non-finite if any entry is
        excess = ca.fmax(ca.mmax(ca.fmax(gr - ca.DM(o.ubg), ca.DM(o.lbg) - gr) - ca.DM(tol)) if o.lbg.size else -1.0,
                         ca.mmax(ca.fmax(zr - ca.DM(ubx), ca.DM(lbx) - zr)) - 1e-6)
        self._inner_x, self._all_u = o.idx_x[1:-1].ravel(), o.idx_u.ravel()
        self._AxT, self._AuT = m.A_x.T, m.A_u.T  # the views Model._residual multiplies by
        self._check = Buffered(ca.Function("rti_check", [zm, x0, pm], [zr, gr, fr, excess, total],
                                           ["z", "x0", "p"], ["zr", "g", "f", "excess", "total"]))

    def _sqp(self, z, p, lam=None):
        """``sqp_steps`` damped SQP steps from z (lam: the rows' multipliers, for the
        convexified Hessian); the new iterate, its multipliers kept in ``_last_lam``."""
        z = z.copy()
        prep, qp = self._prep, self._qp
        prep.inputs["p"][:] = p
        prep.inputs["mu"][:] = self._mu
        lam_in = prep.inputs["lam"]
        lam_in[:] = 0.0 if lam is None else lam
        zin, dz = prep.inputs["z"], qp.x
        self._steps_taken = 0
        for _ in range(self.sqp_steps):
            zin[:] = z
            prep.run()
            qp.run()
            z += dz
            self._steps_taken += 1
            if self.hessian == "convexified":
                lam_in[:] = self._multipliers()
            self._last_step = float(np.max(np.abs(dz)))
            if self._last_step <= self.stop_tol:
                break
        self._last_lam = lam_in.copy()
        return z

    def _multipliers(self):
        """The multipliers of the QP just solved (dynamics rows by back-substitution)."""
        d, po, qo = self._dual.inputs, self._prep.outputs, self._qp.named
        d["h"][:], d["g"][:], d["a"][:] = po["h"], po["g"], po["a"]
        d["x"][:], d["lam_x"][:], d["lam_a"][:] = qo["x"], qo["lam_x"], qo["lam_a"]
        self._dual.run()
        return self._dual.outputs["lam"]

    def _gauss_newton_cost(self, f, z, p):
        """The cost whose Hessian the QP uses.

        The stage costs are quadratic; the norm target cost ``w_t phi(|d|^2)`` (with
        ``phi(t) = sqrt(t + eps^2) - eps``, or its dead-band form for
        ``target_tolerance``) has almost no curvature along d away from its kink, so its
        exact Hessian lets a QP step run off along d.  It is replaced by the quadratic
        ``w_t phi'(t_k) |d|^2`` at the linearisation point d_k (``t_k = |d_k|^2``; for
        the plain norm ``w_t |d|^2 / (2 s_k)``, ``s_k = sqrt(t_k + eps^2)``, the IRLS
        majoriser), which has the cost's gradient there and an isotropic curvature
        ``2 w_t phi'(t_k)``: the step then decreases the cost, not only its model.
        """
        mpc = self.mpc
        if mpc.target_cost != "norm" or mpc.target_weight == 0:
            return f
        o = mpc.ocp
        w0 = z[o.idx_w[0].tolist()]
        rb = o.xbar(w0)[2]
        r = p[mpc.parameter_layout["reference"]]
        d = rb - r
        eps, tau = mpc.norm_epsilon, mpc.options.target_tolerance
        zk = ca.SX.sym("zk", z.numel())     # the linearisation point: a constant of the Hessian
        tk = ca.sumsqr(o.xbar(zk[o.idx_w[0].tolist()])[2] - r)
        exact = target_cost_term(d, mpc.target_weight, "norm", eps, tau)     # the term of f
        if not tau:
            major = mpc.target_weight * ca.sumsqr(d) / (2 * ca.sqrt(tk + eps ** 2))
        else:
            t = ca.SX.sym("t")
            slope = ca.Function("slope", [t], [ca.jacobian(target_profile(t, "norm", eps, tau), t)])
            major = mpc.target_weight * slope(tk) * ca.sumsqr(d)
        gn = f - exact + major
        return ca.substitute(gn, zk, z)

    def _guess(self, x0, warm_start):
        """Linearisation point: the previous SQP iterate (or plan) shifted one stage."""
        zp = warm_start.rti_z if self.keep_iterate else None
        if zp is None:
            return self.mpc.initial_guess(x0, warm_start)[0]
        return self._shift(zp, x0)[0]

    def _lagging(self, x0, reference, warm_start):
        """The previous plan's artificial reference is nearer the robot than ``lag_ratio`` x its
        distance to the reference (and that distance > 1e-3)."""
        gap = float(np.linalg.norm(reference - warm_start.r_bar))
        near = float(np.linalg.norm(warm_start.r_bar - self.mpc.model.C @ x0))
        return gap > 1e-3 and near < self.lag_ratio * gap

    def _unlag(self, x0, reference, warm_start, p):
        """The exact solve of a lagging plan, or None if it fails.

        First :meth:`TrackingMPC.solve` from the previous plan; if its plan lags too
        (it converged back to the stationary point of a robot at rest beside its
        reference, which its own stall test, at 1e-6, does not catch), also a solve
        from a wiggled start (:meth:`WarmStarts.perturbed_guess`; with the input-rate
        cost a wider wiggle when the small one falls back into the parked point), the
        cheapest plan kept.  Measured: on the hexagon case the warm solve alone escapes
        where the wiggle alone does not, at M = 100 the wiggle where the warm solve
        does not (78 exact solves in 6 iterations against 3).
        """
        mpc, ws = self.mpc, self.mpc.warm_starts
        sol = self._exact(x0, reference, warm_start, p)
        sol = None if sol.fallback else sol
        # with the input-rate cost the parked point is a strict local minimum that the
        # 0.01 wiggle can fall back into: then a wiggle of a tenth of the input bounds
        for amplitude in (0.01, ws.wide_wiggle()):
            if sol is not None and not self._lagging(x0, reference, sol):
                break
            other, status, dt, its = mpc.exact.attempt(ws.perturbed_guess(x0, warm_start.w, amplitude),
                                                       None, None, p, x0, reference)
            if other is not None and (sol is None or other.cost < sol.cost):
                other.status = status
                other.solve_time = dt + (sol.solve_time if sol is not None else 0.0)
                other.iterations = its + (sol.iterations if sol is not None else 0)
                sol = other
        if sol is not None:
            sol.status = f"rti: plan lags its reference -> exact solve: {sol.status}"
        return sol

    def _exact(self, x0, reference, warm_start, p):
        """The controller's exact NLP solve (warm start, retries, IPOPT rescue)."""
        return self.mpc.exact.solve(x0, reference, warm_start, p)

    def _guess_multipliers(self, warm_start):
        """The previous solve's QP multipliers shifted one stage (the NLP's, signed as
        the QP's rows, after a full solve), or None."""
        if self.hessian != "convexified":
            return None
        lam = warm_start.rti_lam
        if lam is None and warm_start.lam_g is not None:
            lam = self._sign * warm_start.lam_g[self._order]
        return None if lam is None else lam[self._lam_perm]

    def _verify(self, z, x0, p):
        """Roll the plan's inputs out through the true model; (rolled-out z, cost, problem or None)."""
        o, m = self.mpc.ocp, self.mpc.model
        c = self._check
        c.inputs["z"][:], c.inputs["x0"][:], c.inputs["p"][:] = z, x0, p
        c.run()
        out = c.outputs
        zr, g, f, excess = out["zr"].copy(), out["g"], out["f"][0], out["excess"][0]
        if not np.isfinite(out["total"][0]):
            what = "QP step" if not np.all(np.isfinite(z)) else "rollout"
            return zr, np.inf, f"non-finite {what}"
        # exact: the states of stages 1..N-1 and every input in the true constraints,
        # the residual A v - b of Model.state_violation / input_violation
        xs, us = zr[self._inner_x].reshape(-1, m.nx), zr[self._all_u].reshape(-1, m.nu)
        worst = max(float(np.max(xs @ self._AxT - m.b_x, initial=0.0)),
                    float(np.max(us @ self._AuT - m.b_u, initial=0.0)))
        if worst > 0.0:
            return zr, f, f"rollout violates a state/input constraint by {worst:.2g}"
        if excess > 0.0:
            viol = np.maximum(g - o.ubg, o.lbg - g)
            tol = np.where(self._terminal_row, self.terminal_tol, 1e-6)
            bviol = np.maximum(zr - o.ubx, o.lbx - zr)
            bviol[o.idx_x[-1]] = 0.0  # the terminal state is checked through its own rows
            what = "terminal" if viol.size and self._terminal_row[int(np.argmax(viol - tol))] else "path"
            return zr, f, f"rollout misses a {what} constraint by {max(viol.max(initial=0), bviol.max()):.2g}"
        return zr, f, None

    def solve(self, x0, reference, warm_start, parameters):
        """One real-time solve of problem (4): the strategy behind :meth:`TrackingMPC.solve`.

        Parameters
        ----------
        x0 : (nx,) ndarray
            Current state (validated).
        reference : (p,) ndarray
            Reference position r (validated).
        warm_start : MPCSolution or None
            The previous solution: its plan is the linearisation point of the SQP
            step.  Without it, and when its plan lags the reference (``lag_ratio``),
            the controller's exact NLP solve runs instead (status ``"rti: plan lags its
            reference -> exact solve: ..."`` in the second case).
        parameters : (np,) ndarray
            The NLP parameter vector (:meth:`TrackingMPC.parameters`: state,
            reference, the cell's rows).

        Returns
        -------
        MPCSolution
            ``success`` is True when the rolled-out plan passed every check;
            else the shifted previous plan with ``fallback=True``.  Either way the
            new SQP iterate is kept (``rti_z``, ``rti_lam``) as the next linearisation
            point, so a rejected step still makes progress.
        """
        mpc, p = self.mpc, parameters
        if warm_start is None:
            return self._exact(x0, reference, None, p)
        t0 = time.perf_counter()
        if self.lag_ratio > 0 and self._lagging(x0, reference, warm_start):
            # after a reference update, or parked beside the reference (a bicycle at
            # rest facing away from it: a stationary point the SQP step cannot leave)
            sol = self._unlag(x0, reference, warm_start, p)
            if sol is not None:
                return sol
        z = self._sqp(self._guess(x0, warm_start), p, self._guess_multipliers(warm_start))
        zr, cost, problem = self._verify(z, x0, p)
        if problem is None and self._last_step > self.step_tol:
            problem = f"SQP step {self._last_step:.2g} > step_tol"
        elapsed = time.perf_counter() - t0
        word = f"rti: {self._steps_taken} SQP step(s)"
        if problem is not None and self.exact_fallback:
            # an exact solve of the NLP backend instead of the shifted plan
            sol = self._exact(x0, reference, warm_start, p)
            sol.status = f"{word} -> rejected: {problem}; exact: {sol.status}"
            sol.solve_time += elapsed
            sol.iterations += self._steps_taken
            return sol
        if problem is not None:
            sol = mpc.fallback(x0, reference, warm_start, f"{word} -> rejected: {problem}",
                               elapsed, self._steps_taken, parameters=p)
        else:
            sol = mpc.solution_from(zr, x0, reference, word, float(cost))
            sol.solve_time, sol.iterations = elapsed, self._steps_taken
        sol.rti_z, sol.rti_lam = z, self._last_lam
        return sol
