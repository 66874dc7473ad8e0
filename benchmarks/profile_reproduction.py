"""Profiles behind the fleet benchmark (issue 5: "profile before optimising").

Two profiles, each printed as the top lines of cProfile sorted by cumulative
time (or, with ``--pyinstrument``, as a pyinstrument call tree):

* ``reproduction``: one whole ``mpcc.reproduce_paper(iterations=100)`` with the
  fast backend (solver build included, imports done before), the run that
  target 2 times;
* ``fleet``: the warm iterations 1..n (``--fleet-iterations n``, default 1: exactly
  one iteration) of Algorithm 1 for the M = 100 fleet of ``bench_fleet.py``.  The
  profiler is switched on and off from ``simulate_mpcc``'s callback at the ends
  of iterations 0 and n, so neither the solver build nor the cold iteration 0
  is in it.

``python benchmarks/profile_reproduction.py [--which reproduction|fleet|both]
[--lines 15] [--pyinstrument]``.  Not part of ``make bench`` (it is not a
``bench_*.py``): profiling slows the code it measures.
"""

from __future__ import annotations

import argparse
import copy
import cProfile
import io
import os
import pstats
import sys

import mpcc
from mpcc.control.options import default_backend
from mpcc.experiments.paper import PAPER_MPC_OPTIONS

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_fleet import fleet_setup  # sibling script, not a package


class _Profiler:
    """cProfile or pyinstrument behind one start/stop/report interface."""

    def __init__(self, use_pyinstrument):
        if use_pyinstrument:
            from pyinstrument import Profiler

            self._p, self._kind = Profiler(interval=0.0005), "pyinstrument"
        else:
            self._p, self._kind = cProfile.Profile(), "cprofile"

    def start(self):
        if self._kind == "pyinstrument":
            self._p.start()
        else:
            self._p.enable()

    def stop(self):
        if self._kind == "pyinstrument":
            self._p.stop()
        else:
            self._p.disable()

    def report(self, lines):
        if self._kind == "pyinstrument":
            return self._p.output_text(unicode=False, color=False, show_all=False)
        buf = io.StringIO()
        pstats.Stats(self._p, stream=buf).strip_dirs().sort_stats("cumulative").print_stats(lines)
        return buf.getvalue()


def profile_reproduction(lines=15, use_pyinstrument=False, iterations=100):
    """Profile of one fast-backend reproduction; returns the report text."""
    backend = default_backend()
    mpcc.reproduce_paper(iterations=2, backend=backend, progress=False)  # imports, plugins
    prof = _Profiler(use_pyinstrument)
    prof.start()
    mpcc.reproduce_paper(iterations=iterations, backend=backend, progress=False)
    prof.stop()
    return f"# reproduce_paper(iterations={iterations}, backend={backend!r})\n" + prof.report(lines)


def profile_fleet_iteration(M=100, lines=15, use_pyinstrument=False, seed=0, iterations=1):
    """Profile of iterations 1..``iterations`` (warm) of the M-robot fleet; returns the report text."""
    backend = default_backend()
    region, x0 = fleet_setup(M, seed)
    prof = _Profiler(use_pyinstrument)

    def callback(k, view):
        if k == 0:
            prof.start()
        elif k == iterations:
            prof.stop()

    mpcc.simulate_mpcc(mpcc.Bicycle(), x0, region, iterations=iterations + 1, horizon=20, backend=backend,
                       progress=False, callback=callback, **copy.deepcopy(PAPER_MPC_OPTIONS))
    return (f"# iterations k = 1..{iterations} of Algorithm 1, M = {M}, backend={backend!r}\n"
            + prof.report(lines))


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--which", choices=("reproduction", "fleet", "both"), default="both")
    ap.add_argument("--lines", type=int, default=15)
    ap.add_argument("--M", type=int, default=100)
    ap.add_argument("--fleet-iterations", type=int, default=1)
    ap.add_argument("--pyinstrument", action="store_true")
    args = ap.parse_args()
    if args.which in ("reproduction", "both"):
        print(profile_reproduction(args.lines, args.pyinstrument))
    if args.which in ("fleet", "both"):
        print(profile_fleet_iteration(args.M, args.lines, args.pyinstrument,
                                      iterations=args.fleet_iterations))
