"""The paper's Section 6 experiment: four bicycles (7) covering the unit square.

:func:`paper_setup` returns the set-up as data (region, density, model, initial
states, horizon, MPC weights, the known optimum), :func:`reproduce_paper` runs
Algorithm 1 on it through :func:`mpcc.simulate_mpcc`.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np

PAPER_POSITIONS = ((0.05, 0.15), (0.1, 0.15), (0.25, 0.35), (0.3, 0.1))
"""Section 6 initial positions p1..p4."""

PAPER_ITERATIONS = 100


@dataclass
class PaperSetup:
    """The Section 6 set-up of Carron & Zeilinger (2020)."""

    region: object
    """Q = [0, 1] x [0, 1] as a ConvexPolygon."""
    density: object
    """Phi = 1 (None: the uniform density)."""
    model: object
    """Bicycle(Ts=0.1, L=0.005): ``|gamma| <= pi/2.1, |theta| <= pi, |v| <= 1, |delta| <= 1``."""
    x0: np.ndarray
    """(4, 4) initial states: the paper's positions, zero heading and steering."""
    iterations: int
    """100 iterations of Algorithm 1."""
    horizon: int
    """MPC horizon N."""
    mpc_options: object = None
    """The tracking MPC's settings (:class:`mpcc.MPCOptions`: those of ``PAPER_MPC_OPTIONS``);
    pass them as ``simulate_mpcc(..., mpc_options=setup.mpc_options)``."""
    optimal_positions: np.ndarray = None
    """(4, 2) the centroidal configuration reached in the paper: the 2 x 2 grid of cell centres."""
    optimal_cost: float = None
    """H at the 2 x 2 grid, computed with :func:`mpcc.coverage_cost` (= 1/24)."""


def paper_setup(horizon=20):
    """The Section 6 experiment as data.

    Model and constraints are the paper's; horizon and weights are not given
    in the paper and are chosen here:

    * horizon N = 20 (2 s at Ts = 0.1): long enough for a bicycle with
      ``|v| <= 1`` to cross a quarter of the square and turn, short enough for
      sub-millisecond solves with a structure-exploiting backend.
    * MPC weights: those of ``PAPER_MPC_OPTIONS`` (documented there).

    Parameters
    ----------
    horizon : int
        MPC horizon N (>= 1).

    Returns
    -------
    PaperSetup
    """
    from ..control.models import Bicycle
    from ..control.options import MPCOptions
    from ..coverage.cost import coverage_cost
    from ..coverage.geometry import ConvexPolygon

    region = ConvexPolygon.box(0.0, 0.0, 1.0, 1.0)
    x0 = np.array([[px, py, 0.0, 0.0] for px, py in PAPER_POSITIONS])
    grid = np.array([[0.25, 0.25], [0.75, 0.25], [0.25, 0.75], [0.75, 0.75]])
    return PaperSetup(
        region=region,
        density=None,
        model=Bicycle(Ts=0.1, L=0.005, gamma_max=math.pi / 2.1, theta_max=math.pi,
                      v_max=1.0, delta_max=1.0),
        x0=x0,
        iterations=PAPER_ITERATIONS,
        horizon=int(horizon),
        mpc_options=MPCOptions(**copy.deepcopy(PAPER_MPC_OPTIONS)),
        optimal_positions=grid,
        optimal_cost=float(coverage_cost(grid, region)),
    )


PAPER_MPC_OPTIONS = {"norm_epsilon": 1e-3, "solver_options": {"ipopt.bound_relax_factor": 0.0}}
"""TrackingMPC options of the reproduction.

TrackingMPC's default weights are kept (Q = 10 on the position, 0.01 on heading
and steering; R = 0.1 on the speed, 0.003 on the steering rate; target weight 100 with the norm target cost, the
exact-penalty offset cost of Ferramosca et al. so that the artificial reference
reaches the centroid exactly).  Only the smoothing of the norm is widened from
1e-5 to 1e-3: with L = 0.005 the bicycle's turn rate tan(gamma) v / L is very
nonlinear, and the near-kink of a 1e-5-smoothed norm made IPOPT stall at its
iteration limit in 16 of 400 solves; with 1e-3 every solve converges and the
run ends closer to the centroidal configuration.  A quadratic target cost of
weight 100 is no substitute: its offset keeps the robots short of their
centroids, the gate stalls and H stays at 0.0446 instead of 1/24.

The motion terms of :class:`mpcc.MPCOptions` keep their defaults (the input-rate cost on the
speed and the steady-state continuity: H(100) = 1.0004 x 1/24, docs/motion.md); the paper's
cost (5) exactly is ``setup.mpc_options.replace(**MPCOptions.PAPER)``.

IPOPT (the reference backend, and the rescue of a failed fatrop solve) relaxes
every simple bound by ``bound_relax_factor`` (1e-8 relative by default); the
heading bound |theta| <= pi then lets an applied state reach
-pi - 3e-8, which the next solve rejects as an infeasible initial state.  With
0 the bounds are exact.
"""


def reproduce_paper(iterations=PAPER_ITERATIONS, backend=None, max_solver_iterations=None,
                    progress=True, checkpoint=None, horizon=20, checkpoint_every=10,
                    reference_update="gate"):
    """Run the Section 6 experiment (Algorithm 1, four bicycles, unit square).

    The references are updated by the paper's gate (lines 8-10 of Algorithm 1), not by
    :func:`mpcc.simulate_mpcc`'s default for a static density (``"fixed-point"``).

    Parameters
    ----------
    iterations : int
        Iterations of Algorithm 1 (100 in the paper).
    backend : str, optional
        MPC backend; None picks :func:`mpcc.control.default_backend` (fatrop where
        this CasADi build has it: it reaches the same end, ``tests/test_paper.py``).
    max_solver_iterations : int, optional
        Cap on the solver's iterations (fault injection: a starved solver
        fails, the robot applies its shifted previous plan and the run goes on).
    progress : bool
        tqdm progress bar.
    checkpoint : path, optional
        Checkpoint/resume file, see :func:`mpcc.simulate_mpcc`.
    horizon : int
        MPC horizon N (20).
    checkpoint_every : int
        Iterations between checkpoints (with ``checkpoint``).
    reference_update : str, optional
        The reference rule (``"gate"``, the paper's; any rule of :func:`mpcc.simulate_mpcc`).

    Returns
    -------
    FleetResult
        With ``metadata["optimal_cost"]`` = H at the 2 x 2 grid.
    """
    from ..fleet.simulate import simulate_mpcc

    setup = paper_setup(horizon=horizon)
    options = setup.mpc_options
    if max_solver_iterations is not None:
        options = options.replace(max_solver_iterations=max_solver_iterations)
    result = simulate_mpcc(
        setup.model, setup.x0, setup.region, density=setup.density, iterations=iterations,
        horizon=setup.horizon, backend=backend, progress=progress, checkpoint=checkpoint,
        checkpoint_every=checkpoint_every, optimal_cost=setup.optimal_cost, mpc_options=options,
        reference_update=reference_update,
    )
    result.metadata["experiment"] = "Carron & Zeilinger (2020), Section 6"
    result.metadata["optimal_positions"] = setup.optimal_positions.tolist()
    return result


# ----------------------------------------------------------------------------
# What plain Lloyd would demand of a bicycle
# ----------------------------------------------------------------------------
@dataclass
class BicycleDemands:
    """Inputs a bicycle (7) would need to follow a given position sequence exactly.

    Each step k must move the robot by ``p(k+1) - p(k)`` in one sampling time,
    which fixes the speed and, up to reversing, the heading; the heading change
    between steps fixes the steering angle and its rate.  Of the two headings
    (forward or reverse) the one closer to the previous heading is used, the
    least demanding motion.  A step that needs a turn while standing still
    (v = 0) cannot be done at all: its steering is reported as pi/2.
    """

    speed: np.ndarray
    """(K, M) ``|v| = ||p(k+1) - p(k)|| / Ts``."""
    turn_rate: np.ndarray
    """(K, M) ``|theta(k+1) - theta(k)| / Ts``, heading change per second [rad/s]."""
    steering: np.ndarray
    """(K, M) ``|gamma| = atan(|dtheta| L / (Ts |v|))`` needed to turn to the heading of step
    k; by (7) that turn happens during step k-1 at its speed, so pi/2 (impossible) where
    that speed is 0, e.g. at k = 0 when the first move is not along the initial heading."""
    steering_rate: np.ndarray
    """(K-1, M) ``|delta| = |gamma(k+1) - gamma(k)| / Ts`` (signed steering angles)."""

    def maxima(self):
        """Largest speed, turn rate, steering angle and steering rate over the run."""
        return {"speed": float(self.speed.max(initial=0.0)),
                "turn_rate": float(self.turn_rate.max(initial=0.0)),
                "steering": float(self.steering.max(initial=0.0)),
                "steering_rate": float(self.steering_rate.max(initial=0.0))}


def bicycle_demands(positions, bicycle=None, theta0=None):
    """What following ``positions`` exactly would demand of the bicycle (7).

    Parameters
    ----------
    positions : (K+1, M, 2) array_like
        A position sequence, e.g. Lloyd iterates ``LloydResult.positions``
        (single integrators that jump to their centroid in one step).
    bicycle : Bicycle, optional
        The robot (its sampling time and wheelbase); default the paper's ``Bicycle()``.
    theta0 : (M,) array_like, optional
        Initial headings (default 0, as in Section 6).

    Returns
    -------
    BicycleDemands
    """
    p = np.asarray(positions, dtype=float)
    if p.ndim != 3 or p.shape[2] != 2 or p.shape[0] < 2 or not np.all(np.isfinite(p)):
        raise ValueError(f"positions must be a finite (K+1, M, 2) array with K >= 1, got {p.shape}")
    Ts, L = _bicycle(bicycle)
    K, M = p.shape[0] - 1, p.shape[1]
    th = np.zeros(M) if theta0 is None else np.asarray(theta0, float).reshape(M)
    step = np.diff(p, axis=0)
    speed = np.linalg.norm(step, axis=2) / Ts
    turn = np.zeros((K, M))
    gamma = np.zeros((K, M))
    for k in range(K):
        moving = speed[k] > 0
        heading = np.where(moving, np.arctan2(step[k, :, 1], step[k, :, 0]), th)
        # forward or reverse, whichever needs the smaller turn
        d_fwd = np.angle(np.exp(1j * (heading - th)))
        d_rev = np.angle(np.exp(1j * (heading + np.pi - th)))
        dth = np.where(np.abs(d_fwd) <= np.abs(d_rev), d_fwd, d_rev)
        # this heading must already hold during step k: it was turned to during step k-1
        # (for k = 0 from the initial heading), at the speed of that step
        v_prev = speed[k - 1] if k > 0 else np.zeros(M)
        turn[k] = np.abs(dth) / Ts
        with np.errstate(divide="ignore", invalid="ignore"):
            g = np.where(dth == 0, 0.0,
                         np.where(v_prev > 0, np.arctan(dth * L / (Ts * np.maximum(v_prev, 1e-300))),
                                  np.sign(dth) * np.pi / 2))
        gamma[k] = g
        th = th + dth
    return BicycleDemands(speed=speed, turn_rate=turn, steering=np.abs(gamma),
                          steering_rate=np.abs(np.diff(gamma, axis=0)) / Ts)


def applied_demands(result, bicycle=None):
    """Largest speed, turn rate, steering angle and steering rate a bicycle run used.

    Parameters
    ----------
    result : FleetResult
        A run of bicycles (7): states ``(px, py, theta, gamma)``, inputs ``(v, delta)``.
    bicycle : Bicycle, optional
        The robot (its sampling time); default the paper's ``Bicycle()``.

    Returns
    -------
    dict
        The keys of :meth:`BicycleDemands.maxima`, measured on the applied
        states and inputs.
    """
    Ts, _ = _bicycle(bicycle)
    s, u = np.asarray(result.states), np.asarray(result.inputs)
    if s.shape[-1] != 4 or u.shape[-1] != 2:
        raise ValueError(f"expects bicycle states (.., 4) and inputs (.., 2), got {s.shape}, {u.shape}")
    return {"speed": float(np.abs(u[..., 0]).max(initial=0.0)),
            "turn_rate": float((np.abs(np.diff(s[..., 2], axis=0)) / Ts).max(initial=0.0)),
            "steering": float(np.abs(s[..., 3]).max(initial=0.0)),
            "steering_rate": float(np.abs(u[..., 1]).max(initial=0.0))}


def _bicycle(bicycle):
    """(Ts, L) of a Bicycle (the paper's by default)."""
    from ..control.models import Bicycle

    if bicycle is None:
        bicycle = Bicycle()
    if not isinstance(bicycle, Bicycle):
        raise ValueError(f"bicycle must be an mpcc.Bicycle, got {type(bicycle).__name__}")
    return bicycle.Ts, bicycle.L
