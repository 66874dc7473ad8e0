"""Worker processes for the fleet's local solves, bounded in time.

A :class:`WorkerPool` runs the robots' tracking-MPC solves (lines 4-5 of
Algorithm 1) in separate Python processes.  Each worker builds its own
:class:`mpcc.TrackingMPC` objects once, from plain data (the pickled
:class:`mpcc.Model` and the controller's keyword options), and then receives
one message per iteration: for each of its robots the state, the reference and
the warm start (the previous :class:`mpcc.MPCSolution`, plain arrays).  It
answers with one solution per robot as soon as that robot is solved.

Why processes and not threads: a solver call holds the GIL, and fatrop 1.1.8
can fail to *return* from a solve (see the backend notes of
:class:`mpcc.TrackingMPC`); nothing inside the process can stop such a call.
A worker process can be killed.  A worker that has not answered within
``time_limit`` seconds of its last answer (or of the message) is killed and
restarted; the robots it had not answered for apply their fallback plan
(exactly :meth:`TrackingMPC.solve`'s fallback: the shifted previous plan
closed with the terminal law, or the hold input), their status starts with
``"timeout"`` and the event is recorded (:attr:`WorkerPool.events`).  So no
run can hang, and a run without such an event is bit for bit the serial run
(the workers solve the same problems from the same bits; tested).

Workers are started with :class:`subprocess.Popen` (``python -c`` importing
this module) and talk over two pipes wrapped as
:class:`multiprocessing.connection.Connection`, so nothing depends on the
caller's ``__main__`` module (no ``if __name__ == "__main__"`` guard needed,
works in notebooks).  POSIX only.
"""

from __future__ import annotations

import dataclasses
import os
import pickle
import subprocess
import sys
import time
import traceback
from multiprocessing.connection import Connection, wait

import numpy as np

__all__ = ["WorkerPool", "WorkerEvent", "resolve_workers"]

DEFAULT_TIME_LIMIT = 10.0
"""Seconds a worker may take for one robot's solve before it is killed."""
DEFAULT_START_TIMEOUT = 300.0
"""Seconds a worker may take to start (import mpcc, build its solvers)."""


@dataclasses.dataclass
class WorkerEvent:
    """A worker that was killed (timeout) or died.

    Attributes
    ----------
    iteration : int
        The iteration whose message it did not finish.
    worker : int
        Its index.
    kind : str
        ``"timeout"`` or ``"died"``.
    robot : int
        The robot whose solve did not return.
    robots : list of int
        Every robot of the worker left without an answer (they applied their fallback).
    seconds : float
        Time waited for the robot's answer.
    """

    iteration: int
    worker: int
    kind: str
    robot: int
    robots: list
    seconds: float

    def as_dict(self):
        return dataclasses.asdict(self)


def resolve_workers(workers, M):
    """Number of worker processes for ``workers`` (None, int >= 1 or ``"auto"``) and M robots.

    Returns None for the serial in-process path.
    """
    if workers is None:
        return None
    if isinstance(workers, str):
        if workers != "auto":
            raise ValueError(f"workers must be None, a positive integer or 'auto', got {workers!r}")
        n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
        return max(1, min(n, M))
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)):
        raise TypeError(f"workers must be None, a positive integer or 'auto', got {type(workers).__name__}")
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    return int(min(workers, M))


# ----------------------------------------------------------------------------
# child side
# ----------------------------------------------------------------------------
def _child_main():
    """Entry point of a worker process: ``python -c ... <read fd> <write fd>``."""
    rfd, wfd = int(sys.argv[1]), int(sys.argv[2])
    inbox, outbox = Connection(rfd, writable=False), Connection(wfd, readable=False)
    try:
        specs, robots = pickle.loads(inbox.recv_bytes())
        import mpcc

        controllers = {}
        for i, s in robots.items():
            if s not in controllers:
                model, kwargs = specs[s]
                controllers[s] = mpcc.TrackingMPC(model, **kwargs)
        outbox.send(("ready", os.getpid()))
    except BaseException:  # noqa: BLE001 -- reported to the parent, then exit
        outbox.send(("error", -1, traceback.format_exc()))
        return
    while True:
        try:
            msg = inbox.recv()
        except EOFError:
            return
        if msg is None:
            return
        k, jobs = msg
        for i, x, r, warm, delay in jobs:
            if delay:
                time.sleep(delay)  # test hook: a solve that exceeds the time limit
            try:
                sol = controllers[robots[i]].solve(x, r, warm_start=warm)
            except BaseException:  # noqa: BLE001
                outbox.send(("error", i, traceback.format_exc()))
                continue
            outbox.send(("sol", k, i, sol))
        outbox.send(("done", k))


# ----------------------------------------------------------------------------
# parent side
# ----------------------------------------------------------------------------
class _Worker:
    def __init__(self, index, payload, env):
        self.index = index
        r_child, w_parent = os.pipe()
        r_parent, w_child = os.pipe()
        code = f"from {__name__} import _child_main; _child_main()"
        self.proc = subprocess.Popen([sys.executable, "-c", code, str(r_child), str(w_child)],
                                     pass_fds=(r_child, w_child), env=env, stdin=subprocess.DEVNULL)
        os.close(r_child)
        os.close(w_child)
        self.send = Connection(w_parent, readable=False)
        self.recv = Connection(r_parent, writable=False)
        self.send.send_bytes(payload)
        self.ready = False

    def wait_ready(self, timeout):
        if self.ready:
            return
        if not self.recv.poll(timeout):
            self.kill()
            raise RuntimeError(f"worker {self.index} did not start within {timeout:.0f} s")
        try:
            msg = self.recv.recv()
        except EOFError:
            self.kill()
            raise RuntimeError(f"worker {self.index} exited while starting "
                               f"(exit code {self.proc.poll()})") from None
        if msg[0] != "ready":
            self.kill()
            raise RuntimeError(f"worker {self.index} could not build its controllers:\n{msg[2]}")
        self.ready = True

    def kill(self):
        for c in (self.send, self.recv):
            try:
                c.close()
            except OSError:
                pass
        if self.proc.poll() is None:
            self.proc.kill()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            pass

    def close(self):
        try:
            self.send.send(None)
        except (OSError, ValueError):
            pass
        try:
            self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            pass
        self.kill()


class WorkerPool:
    """Robots' solves partitioned over worker processes, each bounded in time.

    Parameters
    ----------
    specs : list of (Model, dict)
        Controller specifications: the model (with the region already added)
        and the keyword options of :class:`mpcc.TrackingMPC`.  Must pickle.
    spec_of : sequence of int, length M
        The spec of each robot.
    workers : int
        Number of processes; the robots are split into that many contiguous groups.
    time_limit : float
        Seconds a worker may take to answer one robot (counted from the message or
        from its previous answer) before it is killed and restarted.
    start_timeout : float
        Seconds a worker may take to start and build its controllers.
    delays : dict of (iteration, robot) -> seconds, optional
        Test hook: the worker sleeps that long before that robot's solve.

    Notes
    -----
    Use as a context manager or call :meth:`close`; worker processes are also
    killed when the pool is garbage-collected.
    """

    def __init__(self, specs, spec_of, workers, time_limit=DEFAULT_TIME_LIMIT,
                 start_timeout=DEFAULT_START_TIMEOUT, delays=None):
        spec_of = [int(s) for s in spec_of]
        M = len(spec_of)
        if M < 1:
            raise ValueError("spec_of must name the spec of at least one robot")
        for i, s in enumerate(spec_of):
            if not 0 <= s < len(specs):
                raise ValueError(f"spec_of[{i}] (robot {i}) = {s} is not an index into specs")
        if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
            raise ValueError(f"workers must be a positive integer, got {workers!r}")
        for name, v in (("time_limit", time_limit), ("start_timeout", start_timeout)):
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
                raise TypeError(f"{name} must be a number of seconds, got {type(v).__name__}")
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be positive and finite, got {v!r}")
        self.specs = list(specs)
        self.spec_of = spec_of
        self.time_limit = float(time_limit)
        self.start_timeout = float(start_timeout)
        self.delays = dict(delays or {})
        self.groups = [g.tolist() for g in np.array_split(np.arange(M), min(int(workers), M))]
        self.events: list[WorkerEvent] = []
        self._local = {}  # spec -> TrackingMPC built in this process for fallbacks only
        pickle.dumps(self.specs)  # fail here, not in a child, when a spec does not pickle
        env = dict(os.environ)
        env.setdefault("OMP_NUM_THREADS", "1")
        root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
        top = __name__.split(".")[0]
        if top == "mpcc":  # make the package importable in the child even when not installed
            env["PYTHONPATH"] = os.pathsep.join([root] + [p for p in [env.get("PYTHONPATH")] if p])
        else:  # module loaded outside the package (development)
            here = os.path.dirname(os.path.abspath(__file__))
            env["PYTHONPATH"] = os.pathsep.join([here] + [p for p in [env.get("PYTHONPATH")] if p])
        self._env = env
        self._workers = []
        try:
            for w in range(len(self.groups)):
                self._workers.append(self._start(w))
            for wk in self._workers:
                wk.wait_ready(self.start_timeout)
        except BaseException:
            self.close()
            raise

    def _start(self, w):
        robots = {i: self.spec_of[i] for i in self.groups[w]}
        payload = pickle.dumps((self.specs, robots))
        return _Worker(w, payload, self._env)

    @property
    def n_workers(self):
        return len(self.groups)

    @property
    def pids(self):
        """Process ids of the current workers."""
        return [wk.proc.pid for wk in self._workers]

    def solve(self, iteration, states, references, warm_starts):
        """Solve every robot's problem (4) once.

        Parameters
        ----------
        iteration : int
            Iteration index k (recorded with events, used by ``delays``).
        states : (M, nx) array_like
        references : (M, p) array_like
        warm_starts : list of MPCSolution or None, length M

        Returns
        -------
        list of MPCSolution
            One per robot; robots of a killed worker get their fallback plan with
            a status starting with ``"timeout"`` (or ``"worker died"``).
        """
        M = len(self.spec_of)
        states = np.asarray(states, dtype=float)
        references = np.asarray(references, dtype=float)
        if len(states) != M or len(references) != M or len(warm_starts) != M:
            raise ValueError(f"states, references and warm_starts need one entry per robot ({M})")
        for wk in self._workers:
            wk.wait_ready(self.start_timeout)
        out = [None] * M
        pending = {}
        now = time.perf_counter()
        for w, wk in enumerate(self._workers):
            jobs = [(i, states[i], references[i], warm_starts[i],
                     float(self.delays.get((int(iteration), i), 0.0))) for i in self.groups[w]]
            wk.send.send((int(iteration), jobs))
            pending[w] = {"left": list(self.groups[w]), "since": now}
        while pending:
            now = time.perf_counter()
            deadline = min(p["since"] + self.time_limit for p in pending.values())
            ready = wait([self._workers[w].recv for w in pending], timeout=max(0.0, deadline - now))
            by_conn = {id(self._workers[w].recv): w for w in pending}
            for conn in ready:
                w = by_conn[id(conn)]
                try:
                    msg = conn.recv()
                except (EOFError, OSError):
                    self._lost(w, iteration, pending.pop(w), "died", out, states, references,
                               warm_starts)
                    continue
                if msg[0] == "sol":
                    _, k, i, sol = msg
                    out[i] = sol
                    pending[w]["left"].remove(i)
                    pending[w]["since"] = time.perf_counter()
                elif msg[0] == "done":
                    pending.pop(w)
                else:  # a Python exception in the solve: the serial run would raise it too
                    raise RuntimeError(f"robot {msg[1]}: the solve raised in worker {w}:\n{msg[2]}")
            now = time.perf_counter()
            for w in [w for w, p in pending.items() if now - p["since"] >= self.time_limit]:
                self._lost(w, iteration, pending.pop(w), "timeout", out, states, references,
                           warm_starts)
        return out

    def _lost(self, w, iteration, pend, kind, out, states, references, warm_starts):
        waited = time.perf_counter() - pend["since"]
        left = pend["left"]
        self._workers[w].kill()
        self._workers[w] = self._start(w)  # starts building now; waited for at the next solve
        if not left:
            return
        self.events.append(WorkerEvent(int(iteration), w, kind, left[0], list(left), waited))
        for n, i in enumerate(left):
            if kind == "timeout":
                word = (f"timeout: solve did not return within {self.time_limit:g} s, worker {w} killed"
                        if n == 0 else f"timeout: not solved, worker {w} was killed (robot {left[0]})")
            else:
                word = f"worker died: worker {w} exited during robot {left[0]}'s solve"
            out[i] = self._controller(self.spec_of[i])._fallback(
                states[i], references[i], warm_starts[i], word, waited if n == 0 else 0.0, 0)

    def _controller(self, s):
        """A TrackingMPC of spec s in this process, built on first need (fallback plans)."""
        if s not in self._local:
            import mpcc

            model, kwargs = self.specs[s]
            self._local[s] = mpcc.TrackingMPC(model, **kwargs)
        return self._local[s]

    def close(self):
        """Stop every worker (politely, then by kill)."""
        for wk in getattr(self, "_workers", []):
            wk.close()
        self._workers = []

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            for wk in getattr(self, "_workers", []):
                wk.kill()
        except Exception:  # noqa: BLE001,S110 -- interpreter shutdown
            pass


if __name__ == "__main__":  # pragma: no cover
    _child_main()
