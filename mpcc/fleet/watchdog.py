"""Time-bounded solves in this process: a hung solver call cannot stall the fleet.

fatrop 1.1.8 can fail to return from a solve (``docs/backend_notes.md``).  The
call runs in C with the GIL released (measured: a Python thread keeps running
while the recorded 100-robot hang spins), so the calling process is not stuck
if the solve runs in another thread.  :func:`bounded_plans` runs each group's
solves in a daemon thread and waits for them, at most ``time_limit`` seconds per
solve.  A solve that takes longer is *abandoned*: its robot applies its fallback
plan (status ``"timeout: ..."``), the controllers it was using are replaced by
fresh ones (its solver memory stays with the abandoned thread), and the group's
other robots are solved in a new thread.  An abandoned thread that ever returns
writes nothing; one that never returns keeps a core busy until the process ends
(a warning says so): worker processes (``workers=``) kill such a solve instead.

Without a timeout the plans are those of the plain loop bit for bit: the same
calls on the same data in the same order, only in another thread.
"""

from __future__ import annotations

import threading
import time
import warnings

__all__ = ["bounded_plans"]


class _Group:
    """One group's solves in a daemon thread; ``out`` maps robot -> MPCSolution."""

    def __init__(self, agents, robots, references, cells):
        self.robots = list(robots)
        self.out = {}
        self.error = None
        self.stale = False
        self.progress = (None, time.perf_counter())  # (robot being solved, its start)
        self.lock = threading.Lock()
        self.done = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(agents, references, cells),
                                        name="mpcc-solves", daemon=True)
        self._thread.start()

    def _run(self, agents, references, cells):
        try:
            for i in self.robots:
                with self.lock:
                    if self.stale:
                        return
                    self.progress = (i, time.perf_counter())
                sol = agents[i].plan(references[i], cells[i])
                with self.lock:
                    if self.stale:   # abandoned meanwhile: write nothing
                        return
                    self.out[i] = sol
        except BaseException as exc:  # noqa: BLE001 -- re-raised in the caller's thread
            self.error = exc
        finally:
            self.done.set()

    def hung(self, time_limit):
        """The robot whose solve has run past ``time_limit`` (the group is then abandoned), or None."""
        with self.lock:
            robot, t0 = self.progress
            waited = time.perf_counter() - t0
            if robot is None or robot in self.out or waited <= time_limit or self.done.is_set():
                return None
            self.stale = True
            return robot, waited

    def wait(self, time_limit):
        """Wait until done or until the current solve may have run past the limit."""
        _, t0 = self.progress
        return self.done.wait(max(0.0, time_limit - (time.perf_counter() - t0)) + 1e-3)


def bounded_plans(agents, groups, references, cells, time_limit, iteration, replace):
    """Every agent's plan (lines 4-5 of Algorithm 1), each solve bounded by ``time_limit``.

    Parameters
    ----------
    agents : list of M Agent
    groups : list of list of int
        Robots per thread (one thread per group, the groups in parallel).
    references : (M, 2) ndarray
    cells : list of M
        Each robot's buffered cell or None (see :meth:`mpcc.fleet.agents.Agent.plan`).
    time_limit : float
        Seconds one solve may take (> 0).
    iteration : int
        The iteration (recorded with events).
    replace : callable(robot)
        Gives the robot's controller, and every robot sharing it, a fresh copy (the
        abandoned thread keeps the old one's solver memory).

    Returns
    -------
    plans : list of M MPCSolution
    events : list of dict
        One per abandoned solve: ``iteration``, ``worker`` (the group), ``kind``
        (``"timeout"``), ``robot``, ``robots`` (that robot) and ``seconds`` waited,
        as in ``FleetResult.metadata["worker_events"]``.
    """
    plans, events = [None] * len(agents), []
    running = [(g, _Group(agents, robots, references, cells)) for g, robots in enumerate(groups) if robots]
    try:
        while running:
            g, grp = running[0]
            if grp.wait(time_limit):
                if grp.error is not None:
                    raise grp.error
                for i, sol in grp.out.items():
                    plans[i] = sol
                running.pop(0)
                continue
            lost = grp.hung(time_limit)
            if lost is None:
                continue
            robot, waited = lost
            for i, sol in grp.out.items():
                plans[i] = sol
            replace(robot)   # first: the abandoned thread keeps the old controller's memory
            ag = agents[robot]
            word = f"timeout: solve did not return within {time_limit:g} s, abandoned in its thread"
            plans[robot] = ag.controller._fallback(ag.x, references[robot], ag.previous, word, waited, 0)
            events.append({"iteration": int(iteration), "worker": g, "kind": "timeout", "robot": int(robot),
                           "robots": [int(robot)], "seconds": float(waited)})
            warnings.warn(f"robot {robot}'s solve did not return within {time_limit:g} s (iteration "
                          f"{iteration}); it applies its fallback plan and the solve is abandoned in a "
                          "background thread, which keeps a core busy if it never returns "
                          "(workers= kills such solves instead)", RuntimeWarning, stacklevel=4)
            rest = [i for i in grp.robots if i not in grp.out and i != robot]
            running[0] = (g, _Group(agents, rest, references, cells))
    finally:
        for _, grp in running:   # an exception or Ctrl-C here: the threads write nothing more
            with grp.lock:
                grp.stale = True
    return plans, events
