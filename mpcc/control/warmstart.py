"""Initial points and fallback plans of the tracking MPC (4): warm starts, shifts, holds.

:class:`WarmStarts` works on one transcription (:mod:`mpcc.control.ocp`) in NumPy:
the previous plan shifted one stage and closed with the terminal law (the warm
start of the next solve, and the plan a robot applies when a solve fails), its
multipliers shifted alike, the robot held at its steady state (the cold start and
the hold plan), and a small deterministic input wiggle (the start that escapes the
stationary point of a nonholonomic robot at rest).  Every solver strategy of
:class:`mpcc.TrackingMPC` starts from these points.
"""

from __future__ import annotations

import numpy as np

from .._casadi import Buffered
from .models import input_bounds

__all__ = ["WarmStarts"]


class WarmStarts:
    """Starts and fallback plans of one transcription of problem (4).

    Parameters
    ----------
    ocp : mpcc.control.ocp.StageOCP
        The transcription.
    model : Model
        The model it was built for (region included).
    terminal_gain : (nu, nx) ndarray or None
        K of the terminal law ``u = u_bar + K (x - x_bar)`` (``terminal="ellipsoid"``);
        None: ``u = u_bar``.
    """

    def __init__(self, ocp, model, terminal_gain=None):
        self.ocp, self.model = ocp, model
        self.horizon = int(ocp.idx_u.shape[0])
        self.terminal_gain = None if terminal_gain is None else np.asarray(terminal_gain, dtype=float)
        self._step_eval = Buffered(model.function)
        self._perm_g, self._perm_x = self._dual_shift_maps()

    @property
    def n_z(self):
        """int: size of the NLP's decision vector."""
        return int(self.ocp.lbx.size)

    def terminal_law(self, x, x_bar, u_bar):
        """The terminal law at ``x``: ``u_bar (+ K (x - x_bar))``, (nu,) ndarray."""
        if self.terminal_gain is not None:
            return u_bar + self.terminal_gain @ (x - x_bar)
        return u_bar

    def steady(self, w):
        """``(x_bar (nx,), u_bar (nu,), r_bar (p,))`` of steady-state variables ``w (nw,)``."""
        return tuple(np.asarray(v, dtype=float).ravel() for v in self.ocp.xbar(w))

    def hold_steady(self, x0):
        """Steady-state variables w (nw,) of the steady state at the robot's position ``C x0``.

        ``(C x0, s0)`` with ``s0`` = 0 clipped to the s box for a model with a
        steady-state map, else ``(x0, 0)``.
        """
        m = self.model
        if m.steady_function is not None:
            s = np.clip(np.zeros(m.n_steady), m.steady_lower, m.steady_upper)
            return np.concatenate([m.C @ x0, s])
        return np.concatenate([x0, np.zeros(m.nu)])

    def shift(self, sol):
        """The plan of ``sol`` moved one step ahead, closed with the terminal law.

        Parameters
        ----------
        sol : MPCSolution

        Returns
        -------
        xs : (N+1, nx) ndarray
        us : (N, nu) ndarray
        w : (nw,) ndarray
        """
        x_pred, u_pred = sol.x_pred, sol.u_pred
        x_last = x_pred[-1]
        u_last = self.terminal_law(x_last, sol.x_bar, sol.u_bar)
        us = np.empty(u_pred.shape)
        us[:-1], us[-1] = u_pred[1:], u_last
        # model.function is what model.step evaluates, minus the argument checks
        xs = np.empty(x_pred.shape)
        xs[:-1], xs[-1] = x_pred[1:], self._step_eval(x_last, u_last)[0]
        return xs, us, sol.w

    def shift_duals(self, lam_g, lam_x):
        """Multipliers ``(lam_g, lam_x)`` shifted by one stage, like the primal plan."""
        return lam_g[self._perm_g], lam_x[self._perm_x]

    def _dual_shift_maps(self):
        """Index maps moving multipliers one stage ahead (stages 1..N-1 share one layout)."""
        o, N = self.ocp, self.horizon
        perm_g = np.arange(o.lbg.size)
        perm_x = np.arange(o.lbx.size)
        for k in range(1, N - 1):
            a, b = o.g_stage[k]
            c, d = o.g_stage[k + 1]
            if b - a == d - c:
                perm_g[a:b] = np.arange(c, d)
            perm_x[o.idx_x[k]] = o.idx_x[k + 1]
            perm_x[o.idx_u[k]] = o.idx_u[k + 1]
            perm_x[o.idx_v[k]] = o.idx_v[k + 1]
        return perm_g, perm_x

    def pack(self, xs, us, w, u_prev=None):
        """The decision vector (n_z,) of states ``(N+1, nx)``, inputs ``(N, nu)`` and w ``(nw,)``.

        ``u_prev`` (nu,) is the input applied before the plan: with an input-rate cost the
        transcription carries the previous inputs ``v_l = u_{l-1}`` (``v_0 = u_prev``) as
        states; None: ``us[0]``.
        """
        o = self.ocp
        z = np.zeros(self.n_z)
        z[o.idx_x], z[o.idx_w], z[o.idx_u] = xs, w, us
        if o.idx_v.size:
            first = us[0] if u_prev is None else np.ravel(u_prev)
            z[o.idx_v[0]] = first[o.rated]
            z[o.idx_v[1:]] = us[:, o.rated]
        return z

    def initial_guess(self, x0, warm_start=None):
        """Primal (and dual) initial point: the shifted previous plan, or the robot held at x0.

        Parameters
        ----------
        x0 : (nx,) ndarray
            Current state (the first predicted state of the guess).
        warm_start : MPCSolution, optional
            The previous solution; None: the robot held at ``x0`` (its steady state
            at its position, :meth:`hold_steady`).

        Returns
        -------
        z : (n_z,) ndarray
        lam_g, lam_x : ndarray or None
            The shifted multipliers of ``warm_start`` (None without them).
        """
        lam_g = lam_x = None
        u_prev = None
        if warm_start is not None:
            u_prev = warm_start.u0
            xs, us, w = self.shift(warm_start)     # new arrays: x_0 may be overwritten
            xs[0] = x0
            if warm_start.lam_g is not None:
                lam_g, lam_x = self.shift_duals(warm_start.lam_g, warm_start.lam_x)
        else:
            w = self.hold_steady(x0)
            xs = np.tile(x0, (self.horizon + 1, 1))
            us = np.tile(self.steady(w)[1], (self.horizon, 1))
        return self.pack(xs, us, w, u_prev), lam_g, lam_x

    def perturbed_guess(self, x0, w, amplitude=0.01):
        """Rollout of a small deterministic input wiggle around u_bar of ``w`` (breaks symmetric stalls).

        Parameters
        ----------
        x0 : (nx,) ndarray
        w : (nw,) ndarray
        amplitude : float or (nu,) ndarray
            Of the wiggle, per input.

        Returns
        -------
        z : (n_z,) ndarray
        """
        N, m = self.horizon, self.model
        u_bar = self.steady(w)[1]
        l, j = np.arange(N)[:, None], np.arange(m.nu)[None, :]
        us = u_bar + np.asarray(amplitude, dtype=float) * np.cos(0.7 * l * (j + 1) + j)
        return self.pack(m.simulate(x0, us), us, w)

    def wide_wiggle(self):
        """(nu,) a tenth of each input's bound (0.01 where an input has no box of its own).

        The amplitude of the second perturbed start: with an input-rate cost the stall of
        a robot at rest is a strict local minimum that a 0.01 wiggle falls back into.
        """
        b = input_bounds(self.model)
        return np.where(np.isfinite(b), 0.1 * b, 0.01)

    def fallback_plan(self, x0, warm_start=None):
        """The plan applied when a solve fails: the shifted previous plan, or the hold plan.

        Parameters
        ----------
        x0 : (nx,) ndarray
        warm_start : MPCSolution, optional

        Returns
        -------
        xs : (N+1, nx) ndarray
            Simulated exactly from ``x0`` through the model.
        us : (N, nu) ndarray
        w : (nw,) ndarray
        """
        if warm_start is None:
            return self.hold_plan(x0)
        _, us, w = self.shift(warm_start)
        return self.model.simulate(x0, us), us, w

    def hold_plan(self, x0):
        """The steady state at the robot's position held: u_bar repeated (see :meth:`hold_steady`).

        For the bicycle and the unicycle ``u = 0`` keeps every state exactly where it is.

        Returns
        -------
        xs : (N+1, nx) ndarray
        us : (N, nu) ndarray
        w : (nw,) ndarray
        """
        w = self.hold_steady(x0)
        us = np.tile(self.steady(w)[1], (self.horizon, 1))
        return self.model.simulate(x0, us), us, w
