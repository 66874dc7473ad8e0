"""The exact NLP solves of problem (4): the solvers' options, builds, buffers and the solve strategy.

:class:`ExactNLP` is the strategy of :class:`mpcc.TrackingMPC` that solves the NLP to
convergence (IPOPT or fatrop, a failed fatrop solve rescued by IPOPT, retries from a
cold and a perturbed start); :class:`NLPSolvers` builds IPOPT (the reference) and fatrop (a structure-exploiting
interior-point solver shipped as a CasADi plugin) for one transcription
(:mod:`mpcc.control.ocp`) on first use and binds each to a CasADi buffer, so a
solve evaluates on preallocated NumPy arrays; :func:`solver_options` holds their
settings and the measurements behind them.  A backend that cannot take the problem
(fatrop's structure detection) is replaced by IPOPT with one warning.  What is known
about the solvers' failure modes is in the documentation's backend notes
(``docs/backend_notes.md``).
"""

from __future__ import annotations

import contextlib
import io
import time
import warnings

import casadi as ca
import numpy as np

from .._casadi import Buffered

__all__ = ["ExactNLP", "FATROP_LU_TOL", "FEASIBILITY_TOL", "NLPSolvers", "casadi_reason", "jit_options",
           "solver_options"]

FEASIBILITY_TOL = 1e-6
"""A converged point that breaks a constraint of the NLP by more than this is rejected."""

FATROP_LU_TOL = 1e-4
"""fatrop's rank threshold of the stage-equality LU (``linsol_lu_fact_tol``); see
:func:`solver_options` and the backend notes."""
FATROP_LU_TOL_PATH = 1e-3
"""The same threshold for a problem with the path cost on (``path_weight > 0``), whose plans
creep to rest (docs/backend_notes.md)."""


def jit_options():
    """CasADi's options compiling an NLP's functions with the C compiler on PATH (``jit=True``).

    Returns
    -------
    dict

    Raises
    ------
    ValueError
        No C compiler (``gcc`` or ``cc``) on PATH.
    """
    import shutil

    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        raise ValueError("jit=True needs a C compiler (gcc or cc on PATH); none was found. "
                         "jit is optional: build without it")
    return {"jit": True, "compiler": "shell", "jit_options": {"compiler": cc, "flags": ["-O3"]}}


def casadi_reason(exc):
    """The informative line of a CasADi error (its assertion text, not the call chain).

    Parameters
    ----------
    exc : Exception

    Returns
    -------
    str
    """
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    for ln in lines:
        if not ln.startswith(".../") and "Error calling" not in ln:
            return ln[:300]
    return lines[-1][:300] if lines else type(exc).__name__


def solver_options(backend, ocp, model, options):
    """The option dict of ``nlpsol(backend)`` for a transcription of problem (4).

    Parameters
    ----------
    backend : {"ipopt", "fatrop"}
    ocp : mpcc.control.ocp.StageOCP
    model : Model
    options : MPCOptions
        Its ``max_solver_iterations``, ``jit`` and ``solver_options`` (``"ipopt.<name>"``,
        ``"fatrop.<name>"`` or a plain CasADi option) enter.

    Returns
    -------
    dict
    """
    cap = options.max_solver_iterations
    if backend == "ipopt":
        # warm-start settings also serve cold starts from the hold guess: measured
        # on the bicycle, mu_init = 1e-3 converged more often than IPOPT's default 0.1
        opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                "ipopt.max_iter": cap or 300,
                "ipopt.warm_start_init_point": "yes",
                "ipopt.warm_start_bound_push": 1e-6,
                "ipopt.warm_start_mult_bound_push": 1e-6,
                "ipopt.mu_init": 1e-3,
                "ipopt.tol": 1e-9}
        if model.steady_function is None:
            # the implicit (4h) x_bar = f(x_bar, u_bar) is rank-deficient for a robot at
            # rest (a differential drive's px and py rows both point along its heading):
            # with IPOPT's on-demand regularisation its cold starts ended in
            # Error_In_Step_Computation / Search_Direction_Becomes_Too_Small (6 of 2400
            # solves of the issue-10 pentagon fleet); regularising every step fixed them
            opts["ipopt.perturb_always_cd"] = "yes"
    else:
        # fatrop detects the OCP structure from the stage-ordered problem.  It has
        # no warm_start_init_point option (casadi 3.8.2 rejects it at the first
        # call); a small initial barrier makes a warm start count: measured on the
        # bicycle closed loop, mu_init = 1e-6 takes 2-3 iterations near convergence
        # against 3-4 for 1e-4.  A failed fatrop solve is retried by IPOPT.
        #
        # linsol_lu_fact_tol is the pivot threshold of the LU that decides the rank
        # of each stage's equality Jacobian (x_0 = x0, and the terminal
        # x_N = x_bar(w) propagated backwards through the dynamics) before fatrop
        # projects the Hessian onto its null space.  With the default threshold
        # some warm starts make fatrop 1.1.8 loop forever in the inertia
        # correction of its first iteration (see
        # docs/backend_notes.md); 1e-4 lets it classify that block as rank-deficient and
        # regularise it (delta_c).  Measured: the 25-robot case hangs with
        # <= 1e-5, the 100-robot case with <= 1e-4; >= 2e-4 makes fatrop part
        # from IPOPT's local optimum in the unit tests, hence 1e-4 (a partial
        # mitigation, documented as such).  With the path cost on, whose plans creep
        # to rest (the mechanism of the hang), 1e-3: with 1e-4 a random 5-bicycle
        # fleet of the property tests hung on the warm start of a creeping robot.
        opts = {"structure_detection": "auto", "equality": ocp.equality,
                "print_time": False, "expand": True,
                "fatrop": {"print_level": 0, "max_iter": cap or 300, "tol": 1e-8,
                           "mu_init": 1e-6, "linsol_lu_fact_tol": _lu_tol(options)}}
    if options.jit:
        opts.update(jit_options())
    prefix = backend + "."
    for key, val in (options.solver_options or {}).items():
        if backend == "fatrop" and key.startswith(prefix):
            opts["fatrop"][key[len(prefix):]] = val
        elif key.startswith(prefix) or "." not in key:
            opts[key] = val
    return opts



def _lu_tol(options):
    """fatrop's ``linsol_lu_fact_tol`` for ``options``: larger with the path cost on."""
    return FATROP_LU_TOL_PATH if options.path_weight_value() > 0 else FATROP_LU_TOL


class NLPSolvers:
    """The NLP solvers of one transcription, built on first use, each bound to a buffer.

    Parameters
    ----------
    ocp : mpcc.control.ocp.StageOCP
    model : Model
    options : MPCOptions

    Attributes
    ----------
    solvers : dict of str -> casadi.Function
        The solvers built so far, by backend name.
    buffers : dict of str -> Buffered
        Each bound to NumPy arrays, the bounds of the transcription filled in.
    fallback : str or None
        Why the requested backend was replaced by IPOPT, if it was.
    """

    def __init__(self, ocp, model, options):
        self.ocp, self.model, self.options = ocp, model, options
        self.solvers, self.buffers = {}, {}
        self.fallback = None

    def buffer(self, name, stacklevel=2):
        """The solver ``name`` with its evaluation buffer, built on first use.

        CasADi's buffer interface evaluates on preallocated NumPy arrays:
        converting NumPy inputs to DM costs ~50 us each, a third of a warm
        fatrop solve.

        Parameters
        ----------
        name : {"ipopt", "fatrop"}
        stacklevel : int
            Of the warning when ``name`` cannot take the problem (then IPOPT is
            built and returned, under ``"ipopt"``).

        Returns
        -------
        Buffered
        """
        if name not in self.buffers:
            solver = self._build(name, stacklevel + 1)
            if name != "ipopt" and self.fallback is not None:
                name = "ipopt"   # the backend could not take the problem; IPOPT replaced it
            o = self.ocp
            self.solvers[name] = solver
            self.buffers[name] = Buffered(solver, {"lbx": o.lbx, "ubx": o.ubx, "lbg": o.lbg, "ubg": o.ubg})
        return self.buffers[name]

    def _build(self, backend, stacklevel):
        # CasADi reports fatrop's structure detection row by row on sys.stderr; the
        # outcome is summarised in one warning instead (a flood helps nobody)
        log = io.StringIO()
        try:
            with contextlib.redirect_stderr(log), contextlib.redirect_stdout(log):
                return ca.nlpsol(f"mpc_{backend}", backend, self.ocp.nlp,
                                 solver_options(backend, self.ocp, self.model, self.options))
        except RuntimeError as exc:
            if backend == "ipopt":
                raise ValueError(f"could not build the {backend} solver: {exc}") from exc
            reason = casadi_reason(exc)
        self.fallback = (f"backend {backend!r} cannot take this problem ({reason}); "
                         f"solving with IPOPT instead")
        warnings.warn(self.fallback, RuntimeWarning, stacklevel=stacklevel + 1)
        return self._build("ipopt", stacklevel)


class ExactNLP:
    """The exact solve of problem (4): a strategy of :class:`mpcc.TrackingMPC`.

    Solves the NLP to convergence with the controller's NLP backend (fatrop or
    IPOPT), IPOPT rescuing a failed fatrop solve; every converged point is checked
    against the NLP's constraints (:data:`FEASIBILITY_TOL`).  It uses only the
    controller's public interface (:meth:`TrackingMPC.initial_guess`,
    :meth:`~TrackingMPC.solution_from`, :meth:`~TrackingMPC.fallback`, its
    ``warm_starts``) and its own solvers.

    Parameters
    ----------
    controller : TrackingMPC
        The controller whose transcription (``controller.ocp``) is solved.
    name : {"fatrop", "ipopt"}
        The NLP solver (one that cannot take the problem is replaced by IPOPT, with a
        warning, see :class:`NLPSolvers`).

    Attributes
    ----------
    solvers : NLPSolvers
    name : str
        The NLP solver in use (after any replacement).
    """

    def __init__(self, controller, name, stacklevel=2):
        self.controller = controller
        self.solvers = NLPSolvers(controller.ocp, controller.model, controller.options)
        self.solvers.buffer(name, stacklevel=stacklevel + 1)   # a backend that cannot take it: IPOPT
        self.name = "ipopt" if self.solvers.fallback is not None else name

    @property
    def fallback(self):
        """str or None: why the requested NLP solver was replaced by IPOPT, if it was."""
        return self.solvers.fallback

    def solve(self, x0, reference, warm_start, parameters):
        """Solve (4) from the warm start, retrying from a cold and a perturbed start when needed.

        Besides the warm start, at most two more starts are tried, each only when
        needed: the robot held at rest (when the warm-started solve fails, e.g. after
        a large reference jump) and a small deterministic input wiggle (when the
        solution leaves the robot parked at its position while the reference is
        elsewhere, a stationary point of the nonholonomic problem).  The lowest-cost
        successful solution is returned; ``solve_time`` and ``iterations`` add up all
        attempts.

        Parameters
        ----------
        x0 : (nx,) ndarray
            Validated state.
        reference : (p,) ndarray
            Validated reference.
        warm_start : MPCSolution or None
        parameters : (np,) ndarray
            The NLP's parameter vector (:meth:`TrackingMPC.parameters`).

        Returns
        -------
        MPCSolution
            The controller's fallback plan when every attempt fails.
        """
        ctl = self.controller
        z0, lam_g, lam_x = ctl.initial_guess(x0, warm_start)
        sol, status, total_time, total_iter = self.attempt(z0, lam_g, lam_x, parameters, x0, reference)
        first_status = status
        retries = []
        if sol is None and warm_start is not None:
            # after a large reference jump the shifted plan can be a poor start; the
            # robot held at rest is the cold start that the solver handles best
            retries.append(ctl.initial_guess(x0, None)[0])
        if sol is None or self.stalled(sol, x0):
            # at rest with the reference elsewhere the NLP has a stationary point where
            # no input moves the robot to first order (a bicycle facing perpendicular to
            # its reference); a perturbed start escapes it
            w = sol.w if sol is not None else ctl.warm_starts.hold_steady(x0)
            retries.append(ctl.warm_starts.perturbed_guess(x0, w))
            retries.append(ctl.warm_starts.perturbed_guess(x0, w, ctl.warm_starts.wide_wiggle()))
        best = sol
        for z_init in retries:
            if best is not None and not self.stalled(best, x0):
                break
            cand, status, dt, its = self.attempt(z_init, None, None, parameters, x0, reference)
            total_time += dt
            total_iter += its
            if cand is not None and (best is None or cand.cost < best.cost - 1e-12):
                best = cand
        if best is not None:
            best.solve_time, best.iterations = total_time, total_iter
            return best
        # the status is the word of the main (warm-started) solve; retries only add time
        return ctl.fallback(x0, reference, warm_start, first_status, total_time, total_iter,
                            parameters=parameters)

    def attempt(self, z_init, lam_g, lam_x, parameters, x0, reference):
        """One solve from ``z_init``, IPOPT rescuing a failed fatrop solve.

        Parameters
        ----------
        z_init : (n_z,) ndarray
            Primal start.
        lam_g, lam_x : ndarray or None
            Dual start (None: zeros).
        parameters : (np,) ndarray
        x0, reference : ndarray
            The data (stored with the solution).

        Returns
        -------
        solution : MPCSolution or None
            None when no solver converged to a feasible point.
        status : str
        solve_time : float
        iterations : int
        """
        first = self.name
        order = [first] + (["ipopt"] if first != "ipopt" else [])
        total_time, total_iter, words = 0.0, 0, []
        for name in order:
            buf = self.solvers.buffer(name)
            ins, outs = buf.inputs, buf.outputs
            np.copyto(ins["x0"], z_init)
            np.copyto(ins["p"], parameters)
            if lam_g is None:
                ins["lam_g0"].fill(0.0)
                ins["lam_x0"].fill(0.0)
            else:
                np.copyto(ins["lam_g0"], lam_g)
                np.copyto(ins["lam_x0"], lam_x)
            t0 = time.perf_counter()
            try:
                buf.run()
                stats = buf.stats()  # the buffer evaluates in its own solver memory
                ok = bool(stats.get("success", False))
                word = str(stats.get("unified_return_status" if name == "fatrop" else "return_status",
                                     "unknown"))
                crashed = False
            except RuntimeError as exc:  # a solver crash is an outcome too
                stats, ok, crashed = {}, False, True
                word = "solver_error: " + str(exc).splitlines()[0]
            total_time += time.perf_counter() - t0
            total_iter += int(stats.get("iter_count", 0))
            words.append(word if name == first else f"{name}: {word}")
            if name != order[-1]:       # a backend with a rescue: failing on most solves warns
                self._health(name).record(ok and not crashed)
            if crashed or not ok:
                continue
            z, g = outs["x"].copy(), outs["g"].copy()
            problem = self.check(z, g)
            if problem is None:
                sol = self.controller.solution_from(z, x0, reference, ", ".join(words), float(outs["f"][0]),
                                                    outs["lam_g"].copy(), outs["lam_x"].copy())
                return sol, sol.status, total_time, total_iter
            words[-1] += f" -> rejected: {problem}"
        return None, ", ".join(words), total_time, total_iter

    def _health(self, name):
        health = getattr(self, "_health_of", None)
        if health is None or health.backend != name:
            from .backend_health import BackendHealth

            health = self._health_of = BackendHealth(name, "ipopt")
        return health

    def check(self, z, g):
        """Why a 'converged' point ``z`` (constraint values ``g``) is rejected, or None.

        Rejected: a non-finite entry, or a constraint broken by more than
        :data:`FEASIBILITY_TOL`.  The NLP's own residuals are used: its dynamics rows
        are ``model.function``, the very function ``model.step`` evaluates, and its
        bounds are the true constraints tightened by the back-off margin.
        """
        v = np.concatenate((g, z))
        if not np.isfinite(v).all():
            return "non_finite_solution"
        lo, hi = self._bounds()
        viol = max(float(np.max(v - hi)), float(np.max(lo - v)))
        if viol > FEASIBILITY_TOL:
            return f"infeasible_point(max residual {viol:.2g})"
        return None

    def _bounds(self):
        """The NLP's ``(lbg, lbx)`` and ``(ubg, ubx)``, concatenated once."""
        both = getattr(self, "_both_bounds", None)
        if both is None:
            o = self.controller.ocp
            both = self._both_bounds = (np.concatenate((o.lbg, o.lbx)), np.concatenate((o.ubg, o.ubx)))
        return both

    def stalled(self, sol, x0):
        """The plan does not move the robot although its target is elsewhere (bool)."""
        # cheapest first: the target is almost always where r_bar is, or the robot is moving
        if not np.linalg.norm(sol.reference - sol.r_bar) > 1e-3:
            return False
        if not np.linalg.norm(sol.r_bar - self.controller.model.C @ x0) < 1e-6:
            return False
        return bool(np.max(np.abs(sol.u_pred - sol.u_bar)) < 1e-6)
