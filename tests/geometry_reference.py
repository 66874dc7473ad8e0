"""Independent references for the geometry tests: plain all-pairs clipping in numpy (a helper module).

Deliberately written differently from ``mpcc.coverage.geometry``: every other robot's
bisector clips the cell, in index order, with numpy arithmetic in the physical
frame. Slow (O(M^2)) and only for small M.
"""

import numpy as np
from scipy.spatial import ConvexHull


def clip_all_pairs(positions, region_vertices):
    p = np.asarray(positions, float)
    cells = []
    for i in range(len(p)):
        poly = np.asarray(region_vertices, float)
        for j in range(len(p)):
            if j == i or len(poly) == 0:
                continue
            n = p[j] - p[i]
            c = n @ (p[i] + p[j]) / 2
            d = poly @ n - c
            out = []
            for k in range(len(poly)):
                a, b = poly[k], poly[(k + 1) % len(poly)]
                da, db = d[k], d[(k + 1) % len(poly)]
                if da <= 0:
                    out.append(a)
                if (da < 0 < db) or (db < 0 < da):
                    out.append(a + da / (da - db) * (b - a))
            poly = np.array(out).reshape(-1, 2)
        cells.append(poly)
    return cells


def polygon_area_centroid(v):
    x, y = v[:, 0], v[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cr = x * yn - xn * y
    a = cr.sum() / 2
    return a, np.array([((x + xn) * cr).sum(), ((y + yn) * cr).sum()]) / (6 * a)


def random_convex_polygon(rng, n=8, scale=1.0, offset=(0.0, 0.0)):
    """The convex hull of n random points, as CCW vertices."""
    while True:
        pts = rng.random((n, 2))
        hull = ConvexHull(pts)
        if hull.volume > 0.05:
            return pts[hull.vertices] * scale + np.asarray(offset)


def random_points_in(rng, vertices, m):
    """m random points inside a convex polygon (Dirichlet combinations of its vertices)."""
    w = rng.dirichlet(np.full(len(vertices), 0.7), size=m)
    return w @ vertices
