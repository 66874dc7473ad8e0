"""Section 2 of the paper: the region, Voronoi partitions, densities, the cost H and Proposition 1.

- :mod:`.geometry`: :class:`ConvexPolygon` and the exact bounded Voronoi partition;
- :mod:`.density`: densities Φ and the triangle quadrature that integrates them;
- :mod:`.cost`: the partition with its masses and centroids, the coverage cost H of eq. (1), Lloyd descent;
- :mod:`.proposition1`: Proposition 1 (Cortés et al. 2004) checked along a map's iterates;
- :mod:`.time_varying`: time-varying densities Φ(q, t) and tracking Lloyd;
- :mod:`.buffered`: buffered Voronoi cells (cells shrunk by a safety radius);
- :mod:`.gp`: :class:`GPDensity`, a density learned from measurements by GP regression.
"""

from .buffered import BufferedCell, buffered_voronoi_cells, check_separation
from .gp import GPDensity, Kernel, UCBDensity, default_kernel, negative_log_marginal_likelihood
from .cost import LloydResult, Partition, centroids, coverage_cost, lloyd, partition
from .density import (
    GaussianMixture,
    UniformDensity,
    evaluate_density,
    triangle_quadrature,
)
from .geometry import (
    COINCIDENCE_TOL,
    POSITION_TOL,
    ConvexPolygon,
    validate_positions,
    voronoi_cells,
)
from .proposition1 import (
    Proposition1Report,
    check_proposition1,
    damped_lloyd_map,
    lloyd_map,
    one_at_a_time_map,
    speed_limited_map,
)
from .time_varying import (
    MovingGaussianMixture,
    TimeVaryingDensity,
    coverage_cost_over_time,
    predicted_centroids,
    tracking_lloyd,
)

__all__ = ["BufferedCell", "COINCIDENCE_TOL", "ConvexPolygon", "GPDensity", "GaussianMixture", "Kernel",
           "LloydResult", "UCBDensity", "default_kernel", "negative_log_marginal_likelihood",
           "MovingGaussianMixture", "POSITION_TOL", "Partition", "Proposition1Report", "TimeVaryingDensity",
           "UniformDensity", "buffered_voronoi_cells", "centroids", "check_proposition1", "check_separation",
           "coverage_cost", "coverage_cost_over_time", "damped_lloyd_map", "evaluate_density", "lloyd",
           "lloyd_map", "one_at_a_time_map", "partition", "predicted_centroids", "speed_limited_map", "tracking_lloyd",
           "triangle_quadrature", "validate_positions", "voronoi_cells"]


def __getattr__(name):
    # deprecated synonyms of partition(): still importable from here for one release
    if name in ("cell_masses", "cell_moments", "CellMoments"):
        from . import cost

        return getattr(cost, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
