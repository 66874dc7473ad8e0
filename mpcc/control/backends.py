"""The NLP solvers of problem (4): their options, their builds and their evaluation buffers.

:class:`NLPSolvers` builds IPOPT (the reference) and fatrop (a structure-exploiting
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
import warnings

import casadi as ca

from .._casadi import Buffered

__all__ = ["FATROP_LU_TOL", "NLPSolvers", "casadi_reason", "jit_options", "solver_options"]

FATROP_LU_TOL = 1e-4
"""fatrop's rank threshold of the stage-equality LU (``linsol_lu_fact_tol``); see
:func:`solver_options` and the backend notes."""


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
        # mitigation, documented as such).
        opts = {"structure_detection": "auto", "equality": ocp.equality,
                "print_time": False, "expand": True,
                "fatrop": {"print_level": 0, "max_iter": cap or 300, "tol": 1e-8,
                           "mu_init": 1e-6, "linsol_lu_fact_tol": FATROP_LU_TOL}}
    if options.jit:
        opts.update(jit_options())
    prefix = backend + "."
    for key, val in (options.solver_options or {}).items():
        if backend == "fatrop" and key.startswith(prefix):
            opts["fatrop"][key[len(prefix):]] = val
        elif key.startswith(prefix) or "." not in key:
            opts[key] = val
    return opts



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
