"""The short paper fleet the worker and time-limit tests share (a helper, not a test module)."""

import mpcc
from mpcc.experiments.paper import PAPER_MPC_OPTIONS

K = 4
"""Iterations of the short run."""
N = 10
"""Its horizon."""


def run_paper_fleet(setup, **kw):
    """The Section 6 fleet for K iterations with fatrop, horizon N; ``kw`` to ``simulate_mpcc``."""
    return mpcc.simulate_mpcc(setup.model, setup.x0, setup.region, iterations=K, horizon=N,
                              backend="fatrop", progress=False, **PAPER_MPC_OPTIONS, **kw)
