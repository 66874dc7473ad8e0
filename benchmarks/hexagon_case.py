"""The issue-12 "general case": six bicycles in an irregular hexagon under a Gaussian mixture.

The hexagon is notebook 01's; the mixture has three components inside it; the
bicycles start at seeded uniform positions in a small box near one corner
(heading and steering zero).  Used by ``bench_speed.py`` and its profile.
"""

from __future__ import annotations

import numpy as np

import mpcc

HEXAGON = [[0, 0], [2, -0.4], [3, 0.8], [2.6, 2.2], [1.0, 2.6], [-0.4, 1.4]]


def hexagon_case(M=6, seed=0):
    """(model, x0 (M, 4), region, density) of the hexagon case."""
    region = mpcc.ConvexPolygon(np.asarray(HEXAGON, float))
    density = mpcc.GaussianMixture(means=[[0.8, 0.6], [2.2, 1.6], [1.2, 1.9]],
                                   covariances=[np.diag([0.15, 0.1]), np.diag([0.1, 0.2]),
                                                np.diag([0.2, 0.08])],
                                   weights=[0.5, 0.3, 0.2])
    rng = np.random.default_rng(seed)
    x0 = np.zeros((M, 4))
    x0[:, :2] = rng.uniform([0.4, 0.4], [1.2, 1.2], (M, 2))
    assert np.all(region.contains(x0[:, :2]))
    return mpcc.Bicycle(), x0, region, density
