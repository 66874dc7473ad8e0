"""Sections 3-5 of the paper: robot models, the tracking MPC (4)-(5) and its terminal ingredients.

- :mod:`.models`: discrete-time models (2) with polytopic constraints (3), the bicycle (7);
- :mod:`.constraints`: the polytopes of (3): boxes, rows, violations, position bounds;
- :mod:`.discretise`: continuous dynamics to the discrete map of (2) (Euler, RK4);
- :mod:`.turning`: which inputs of a model steer (the default input weight's turning inputs);
- :mod:`.ocp`: problem (4) transcribed as a stage-ordered CasADi NLP;
- :mod:`.options`: :class:`MPCOptions`, the MPC's settings;
- :mod:`.mpc`: :class:`TrackingMPC` (build once, solve many; the controller interface) and a
  one-robot closed loop;
- :mod:`.warmstart`: warm starts, shifted plans, fallback and hold plans;
- :mod:`.backends`: the exact NLP solve (IPOPT, fatrop) and the solvers' options;
- :mod:`.backend_health`: a backend that fails on most solves warns, once;
- :mod:`.rti`, :mod:`.rti_settings`, :mod:`.rti_layout`: the real-time iteration, its settings
  and its QP layout;
- :mod:`.terminal`: Lemma 4 and Algorithm 2 (a subpackage).
"""

from .models import (
                       Bicycle,
                       DragDoubleIntegrator,
                       Model,
                       Unicycle,
                       box_polytope,
                       check_position_invariance,
)
from .mpc import ClosedLoop, MPCSolution, TrackingMPC, available_backends, closed_loop
from .options import MPCOptions, default_backend
from .rti import RealTimeIteration

# Lemma 4 and Algorithm 2 import cvxpy and scipy.stats (about 2.5 s): loaded on first
# use, so that a TrackingMPC (e.g. in a worker process) does not pay for them.
_TERMINAL = ("NotStabilizableError", "TerminalCertificate", "TerminalIngredients",
             "closed_loop_trajectories", "linearise", "remainder_bounds", "terminal_ingredients",
             "verify_terminal_set")


def __getattr__(name):
    if name in _TERMINAL:
        from . import terminal

        return getattr(terminal, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["Bicycle", "ClosedLoop", "DragDoubleIntegrator", "MPCOptions", "MPCSolution", "Model", "RealTimeIteration",
           "NotStabilizableError", "TerminalCertificate", "TerminalIngredients", "TrackingMPC", "Unicycle",
           "available_backends", "box_polytope", "check_position_invariance", "closed_loop", "default_backend",
           "closed_loop_trajectories", "linearise", "remainder_bounds", "terminal_ingredients",
           "verify_terminal_set"]
