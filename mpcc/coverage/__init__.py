"""Section 2 of the paper: the region, Voronoi partitions, densities, the cost H and Proposition 1.

- :mod:`.geometry`: :class:`ConvexPolygon` and the exact bounded Voronoi partition;
- :mod:`.density`: densities Φ and the triangle quadrature that integrates them;
- :mod:`.cost`: cell masses, centroids, the coverage cost H of eq. (1), Lloyd descent;
- :mod:`.proposition1`: Proposition 1 (Cortés et al. 2004) checked along a map's iterates.
"""

from .cost import (
                   CellMoments,
                   LloydResult,
                   Partition,
                   cell_masses,
                   cell_moments,
                   centroids,
                   coverage_cost,
                   lloyd,
                   partition,
)
from .density import GaussianMixture, UniformDensity
from .geometry import ConvexPolygon, validate_positions, voronoi_cells
from .proposition1 import (
                   Proposition1Report,
                   check_proposition1,
                   damped_lloyd_map,
                   lloyd_map,
                   one_at_a_time_map,
                   speed_limited_map,
)

__all__ = ["CellMoments", "ConvexPolygon", "GaussianMixture", "LloydResult", "Partition", "Proposition1Report",
           "UniformDensity", "cell_masses", "cell_moments", "centroids", "check_proposition1", "coverage_cost",
           "damped_lloyd_map", "lloyd", "lloyd_map", "one_at_a_time_map", "partition", "speed_limited_map",
           "validate_positions", "voronoi_cells"]
