"""``benchmarks/solver_work.py``: the paper run's fatrop solves recorded and replayed (issue 19).

The replay is what the measurements in ``docs/backend_notes.md`` rest on: re-solving a recorded
problem from its recorded start with the backend's own options must give the recorded
iterations and the recorded point bit for bit, and the split into jumps and still solves must
account for every solve.
"""

import importlib.util
import os

import numpy as np
import pytest

from mpcc.control.mpc import available_backends

_BENCH = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "benchmarks", "solver_work.py")
_spec = importlib.util.spec_from_file_location("_bench_solver_work", _BENCH)
solver_work = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(solver_work)

pytestmark = pytest.mark.skipif("fatrop" not in available_backends(), reason="this CasADi build has no fatrop")


@pytest.fixture(scope="module")
def recorded():
    return solver_work.record(iterations=3)


def test_every_solve_is_recorded_and_split(recorded):
    result, records, controller, _ = recorded
    iterations = np.asarray(result.solver_iterations)
    assert len(records) >= iterations.size                     # retries are attempts too
    s = solver_work.summary(records)
    assert s["iterations"] == sum(r["iterations"] for r in records) == int(iterations.sum())
    assert s["first"] + s["jumps"]["iterations"] + s["still"]["iterations"] == s["iterations"]
    assert sum(s["histogram"]) == len(records)
    assert s["still_far"] <= s["still"]["solves"]
    assert sum(r["previous"] is None for r in records) == iterations.shape[1]   # one cold start per robot


def test_the_replay_reproduces_the_run_bit_for_bit(recorded):
    _, records, controller, _ = recorded
    out = solver_work.replay(records, controller)
    assert out["iterations"] == [r["iterations"] for r in records if r["backend"] == "fatrop"]
    assert out["moved"] == 0 and out["failed"] == 0
    assert out["calls"]["n_call_nlp_hess_l"] == sum(out["iterations"])   # one Hessian per iteration


def test_a_tighter_tolerance_changes_the_replay(recorded):
    _, records, controller, _ = recorded
    base = solver_work.replay(records, controller)
    tight = solver_work.replay(records, controller, fatrop={"tol": 1e-11})
    assert sum(tight["iterations"]) > sum(base["iterations"])
