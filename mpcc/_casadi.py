"""CasADi functions evaluated in place on preallocated NumPy arrays.

Calling a small CasADi ``Function`` with NumPy arguments converts every argument
to ``DM`` and every result back, about 0.05-0.2 ms per call: more than the
evaluation of a robot's dynamics, and a third of a warm fatrop solve.  CasADi's
buffer interface (``Function.buffer``) evaluates on memory the caller owns
instead.  :class:`Buffered` wraps it once for the whole package (model steps,
steady-state maps, NLP solvers).

A buffer holds the function's working memory, so one buffer must not be used
from two threads at once: :class:`ThreadLocalBuffered` gives each thread its own.
"""

from __future__ import annotations

import threading

import numpy as np

__all__ = ["Buffered", "ThreadLocalBuffered"]


class Buffered:
    """A CasADi Function bound to NumPy input and output arrays.

    Parameters
    ----------
    function : casadi.Function
    fixed : dict of str -> array_like, optional
        Initial values of named inputs (e.g. an NLP's bounds), kept between calls.

    Attributes
    ----------
    inputs, outputs : dict of str -> (nnz,) ndarray
        The bound arrays, by the function's input and output names; write inputs
        in place, call :meth:`run`, read outputs (copy them to keep them).
    """

    def __init__(self, function, fixed=None):
        self.function = function
        self._buf, self._trigger = function.buffer()
        fixed = fixed or {}
        self.inputs = {}
        for i, name in enumerate(function.name_in()):
            value = fixed.get(name)
            arr = np.zeros(function.nnz_in(i)) if value is None else np.array(value, dtype=float).ravel()
            self.inputs[name] = arr
            self._buf.set_arg(i, memoryview(arr))
        self.outputs = {}
        for i, name in enumerate(function.name_out()):
            arr = np.zeros(function.nnz_out(i))
            self.outputs[name] = arr
            self._buf.set_res(i, memoryview(arr))
        self._in_list = list(self.inputs.values())
        self._out_list = list(self.outputs.values())

    def run(self):
        """Evaluate on the current inputs (results land in :attr:`outputs`)."""
        self._trigger()

    def stats(self):
        """The function's statistics of the last evaluation (solvers: success, status, iterations)."""
        return self._buf.stats()

    def __call__(self, *args):
        """Set the inputs positionally, evaluate, and return copies of every output (a list)."""
        for arr, value in zip(self._in_list, args):
            arr[:] = np.ravel(value)
        self._trigger()
        return [o.copy() for o in self._out_list]


class ThreadLocalBuffered:
    """One :class:`Buffered` per thread, built on first use in that thread.

    Parameters
    ----------
    function : casadi.Function

    Notes
    -----
    Picklable: the buffers are dropped and rebuilt in the receiving process.
    """

    def __init__(self, function):
        self.function = function
        self._local = threading.local()

    def get(self):
        """This thread's :class:`Buffered`."""
        buf = getattr(self._local, "buffered", None)
        if buf is None:
            buf = self._local.buffered = Buffered(self.function)
        return buf

    def __call__(self, *args):
        return self.get()(*args)

    def __getstate__(self):
        return {"function": self.function}

    def __setstate__(self, state):
        self.function = state["function"]
        self._local = threading.local()
