"""mpcc: Model Predictive Coverage Control (Carron & Zeilinger, IFAC 2020).

The public names are imported lazily, so ``import mpcc`` is fast and a
notebook that only needs the geometry never loads CasADi.
"""

from importlib import import_module

__version__ = "0.1.0"

# public name -> module that defines it
_EXPORTS = {
    # geometry, densities, coverage (Section 2)
    "ConvexPolygon": "geometry",
    "voronoi_cells": "geometry",
    "GaussianMixture": "density",
    "UniformDensity": "density",
    "cell_masses": "coverage",
    "cell_moments": "coverage",
    "centroids": "coverage",
    "coverage_cost": "coverage",
    "lloyd": "coverage",
    "LloydResult": "coverage",
    "partition": "coverage",
    "Partition": "coverage",
    "CellMoments": "coverage",
    "validate_positions": "geometry",
    # beyond the paper: time-varying densities, buffered cells (Eberhard et al. 2025)
    "TimeVaryingDensity": "coverage.time_varying",
    "MovingGaussianMixture": "coverage.time_varying",
    "tracking_lloyd": "coverage.time_varying",
    "coverage_cost_over_time": "coverage.time_varying",
    "BufferedCell": "coverage.buffered",
    "buffered_voronoi_cells": "coverage.buffered",
    "check_separation": "coverage.buffered",
    "plot_partition": "plotting",
    "plot_cost": "plotting",
    "plot_density": "plotting",
    "plot_proposition1": "plotting",
    # Proposition 1
    "check_proposition1": "proposition1",
    "Proposition1Report": "proposition1",
    "lloyd_map": "proposition1",
    "damped_lloyd_map": "proposition1",
    "speed_limited_map": "proposition1",
    "one_at_a_time_map": "proposition1",
    # robots (eq. (2), (3), (7))
    "Model": "models",
    "Bicycle": "models",
    "Unicycle": "models",
    "DragDoubleIntegrator": "models",
    "check_position_invariance": "models",
    # terminal ingredients (Lemma 4, Algorithm 2)
    "terminal_ingredients": "terminal",
    "TerminalIngredients": "terminal",
    "NotStabilizableError": "terminal",
    "verify_terminal_set": "terminal",
    "TerminalCertificate": "terminal",
    "closed_loop_trajectories": "terminal",
    "plot_terminal_set": "terminal",
    "linearise": "terminal",
    "remainder_bounds": "terminal",
    # tracking MPC (4)
    "TrackingMPC": "mpc",
    "MPCSolution": "mpc",
    # Algorithm 1, Section 6
    "simulate_mpcc": "fleet",
    "FleetResult": "fleet",
    "reference_gate": "fleet",
    "reproduce_paper": "paper",
    "compare_hotspot": "experiments.hotspot",
    "hotspot_density": "experiments.hotspot",
    "hotspot_fleet": "experiments.hotspot",
    "periodic_plan": "experiments.planner",
    "PeriodicPlan": "experiments.planner",
    "paper_setup": "paper",
}

__all__ = sorted(_EXPORTS) + ["__version__"]


def __getattr__(name):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'mpcc' has no attribute {name!r}")
    value = getattr(import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return __all__
