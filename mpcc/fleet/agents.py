"""Lines 3-7 of Algorithm 1: the robots, each with its model, its MPC and its memory.

:func:`build_controllers` builds one :class:`mpcc.TrackingMPC` per distinct
(model, options, worker) triple, so robots that share a model share a controller
(build once, solve many); :class:`Agent` runs lines 4-6 for one robot on local
information only; :class:`LocalFleet` steps every agent, serially or in threads.
"""

from __future__ import annotations

import json

import numpy as np

from .io import jsonable
from .steps import plan_step

__all__ = ["Agent", "LocalFleet", "build_controllers", "controller_key"]


class Agent:
    """One robot of Algorithm 1: its model, its MPC and its local memory.

    Lines 4-6 run here and only here, on local information: the robot's own
    state, its own reference and its own previous plan (the warm start).

    Parameters
    ----------
    index : int
        The robot's index in the fleet (0-based, as everywhere in mpcc).
    model : Model
        The robot's model with the region added.
    controller : TrackingMPC
    x0 : (nx,) array_like
    """

    def __init__(self, index, model, controller, x0):
        self.index = index
        self.model = model
        self.controller = controller
        self.x = np.array(x0, dtype=float)
        self.previous = None  # last MPCSolution: warm start, and fallback on failure

    def act(self, reference, cell=None):
        """Measure, solve (4), apply u_0 (lines 4-6).

        Parameters
        ----------
        reference : (2,) ndarray
        cell : tuple, optional
            ``(padded rows or None, BufferedCell, tol)``: the robot's buffered cell;
            the applied input then keeps it inside (:func:`mpcc.fleet.safety.safe_step`).

        Returns
        -------
        solution : MPCSolution
        x_next : (nx,) ndarray
            ``model.step(x, solution.u0)``, the applied successor.
        """
        return self.apply(self.plan(reference, cell))

    def plan(self, reference, cell=None):
        """Lines 4-5: measure the state and solve (4); nothing is applied.

        Parameters
        ----------
        reference : (2,) ndarray
        cell : tuple, optional
            As for :meth:`act`.

        Returns
        -------
        MPCSolution
        """
        # line 4: measure the state; line 5: solve (4)
        return plan_step(self.controller, self.model, self.x, reference, self.previous, cell)

    def apply(self, sol):
        """Line 6: apply the first input of ``sol`` (solved here or in a worker process).

        Parameters
        ----------
        sol : MPCSolution
            The solution of (4) for this robot's current state.

        Returns
        -------
        solution : MPCSolution
        x_next : (nx,) ndarray
        """
        x = self.x
        u0 = np.asarray(sol.u0, dtype=float).reshape(-1)
        if not np.isfinite(u0).all():
            raise RuntimeError(f"robot {self.index}: the MPC returned a non-finite input {u0} "
                               f"(status {sol.status!r}); this is a bug in the controller")
        x_next = np.asarray(self.model.step(x, u0), dtype=float)  # line 6: apply u_0
        self.previous = sol
        self.x = x_next
        return sol, x_next


def controller_key(model, options):
    """What makes two robots share a controller: the same model object and equal options.

    Parameters
    ----------
    model : Model
        The model as given to :func:`mpcc.simulate_mpcc`.
    options : MPCOptions

    Returns
    -------
    tuple
        Hashable.
    """
    return id(model), json.dumps(jsonable(options.to_dict()), sort_keys=True)


def build_controllers(models, robot_models, options, groups, factory=None, cell_rows=0):
    """One TrackingMPC per (model object, per-robot options, worker group).

    Parameters
    ----------
    models : list of M Model
        The models as given (robots given the same object share a controller).
    robot_models : list of M Model
        The same models with the region added.
    options : list of M MPCOptions
        Each robot's options.
    groups : list of list of int
        Robots per worker thread: one CasADi solver must not be called from two
        threads at once, so each group gets its own controllers.
    factory : callable, optional
        Called as ``factory(model, options, cell_rows=...)`` instead of ``TrackingMPC``
        (a cache of controllers built once per process, see :func:`mpcc.sweep`).
    cell_rows : int
        Half-planes of the position cell (0: no cell), see :class:`mpcc.TrackingMPC`.

    Returns
    -------
    list of M TrackingMPC
    """
    from ..control.mpc import TrackingMPC

    group_of = {i: gi for gi, g in enumerate(groups) for i in g}
    built, out = {}, []
    for i, m in enumerate(models):
        key = (*controller_key(m, options[i]), group_of[i])
        if key not in built:
            built[key] = (factory or TrackingMPC)(robot_models[i], options[i], cell_rows=cell_rows)
        out.append(built[key])
    return out


class LocalFleet:
    """Every robot's lines 4-6, in this process, each solve bounded in time.

    Parameters
    ----------
    agents : list of M Agent
    groups : list of list of int
        Robots per thread (the groups are solved in parallel threads).
    time_limit : float
        Seconds one solve may take; ``inf`` solves in the calling thread (one
        group) or a plain thread pool, unbounded.  A finite limit runs the solves
        in daemon threads (:class:`mpcc.fleet.watchdog.SolverThreads`): a solve past
        it is abandoned, its robot applies its fallback plan and the event is
        recorded; without such an event the result is the unbounded run's bit for bit.
    start : int
        Index of the first iteration (a resumed run's).
    """

    def __init__(self, agents, groups, time_limit=float("inf"), start=0):
        self.agents = agents
        self.groups = groups
        self.time_limit = float(time_limit)
        self.k = int(start)
        self._pool = self._threads = None
        if self.time_limit != float("inf"):
            from .watchdog import SolverThreads

            self._threads = SolverThreads(agents, groups, self.time_limit, self._replace_controller)
        elif len(groups) > 1:
            from concurrent.futures import ThreadPoolExecutor

            self._pool = ThreadPoolExecutor(max_workers=len(groups))

    @property
    def events(self):
        """list of dict: the solves abandoned past the time limit (see :class:`SolverThreads`)."""
        return [] if self._threads is None else list(self._threads.events)

    def act(self, references, cells=None):
        """Step every agent towards its reference.

        Parameters
        ----------
        references : (M, 2) ndarray
        cells : list of M tuples, optional
            Each robot's buffered cell (see :meth:`Agent.act`).

        Returns
        -------
        list of M (MPCSolution, x_next)
        """
        cells = [None] * len(self.agents) if cells is None else cells
        self.k += 1
        if self._threads is not None:
            plans = self._threads.plans(references, cells, self.k - 1)
            return [ag.apply(sol) for ag, sol in zip(self.agents, plans)]
        if self._pool is None:
            return [ag.act(references[i], cells[i]) for i, ag in enumerate(self.agents)]

        def run(group):
            return [self.agents[i].act(references[i], cells[i]) for i in group]

        return [o for part in self._pool.map(run, self.groups) for o in part]

    def _replace_controller(self, robot):
        """A fresh controller for ``robot`` and every robot sharing its controller."""
        old = self.agents[robot].controller
        new = old.rebuild()
        for ag in self.agents:
            if ag.controller is old:
                ag.controller = new

    def metadata(self):
        """What the FleetResult records of this fleet (no worker processes; abandoned solves)."""
        return {"workers": None, "worker_events": list(self.events),
                "execution": {"mode": "threads" if len(self.groups) > 1 else "serial",
                              "workers": len(self.groups), "time_limit": self.time_limit},
                "backend": self.agents[0].controller.backend if self.agents else None}

    def close(self):
        """Shut the threads down."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
        if self._threads is not None:
            self._threads.close()
