"""Issue 6: geometry fuzzing. Degenerate fleets and extreme scales give a correct
partition (cells tile the region) or a clear ValueError, never NaN or a crash."""

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from mpcc import ConvexPolygon, centroids, coverage_cost, voronoi_cells
from mpcc.coverage.geometry import COINCIDENCE_TOL

from geometry_reference import random_convex_polygon, random_points_in


def _assert_partition(p, region, rel=1e-8):
    """Cells tile the region, contain their robots, centroids are finite and inside."""
    cells = voronoi_cells(p, region)
    areas = np.array([c.area for c in cells])
    assert np.isfinite(areas).all() and (areas >= 0).all()
    assert abs(areas.sum() - region.area) <= rel * region.area
    for c, q in zip(cells, p):
        assert np.isfinite(c.vertices).all()
        assert c.contains(q, tol=rel) or c.area <= rel * region.area
    # nearest-robot ownership on sample points
    rng = np.random.default_rng(0)
    s = random_points_in(rng, region.vertices, 60)
    d = np.linalg.norm(s[:, None] - p[None], axis=2)
    for k, i in enumerate(np.argmin(d, axis=1)):
        assert cells[i].contains(s[k], tol=rel)
    c = centroids(p, region)
    assert np.isfinite(c).all()
    assert region.contains(c, tol=rel).all()
    h = coverage_cost(p, region)
    assert np.isfinite(h) and h >= 0
    return cells


def _partition_or_clear_error(p, region):
    try:
        return _assert_partition(p, region)
    except ValueError as exc:
        msg = str(exc)
        assert "coincident" in msg or "outside" in msg, msg
        return None


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(2, 40),
       jitter=st.sampled_from([0.0, 1e-16, 1e-15, 1e-14, 1e-12, 1e-9, 1e-6]))
# found by a random run: Qhull's triangulation lacked the edge between robots 0 and 1
# (merged facets), so cell 0 was not cut by their bisector and the areas summed to 1.351
@example(seed=18, m=18, jitter=1e-14)
def test_nearly_collinear_robots(seed, m, jitter):
    rng = np.random.default_rng(seed)
    region = ConvexPolygon.box(0, 0, 1, 1)
    a, b = rng.random(2), rng.random(2)
    t = np.sort(rng.random(m))
    p = a + t[:, None] * (b - a)
    p += jitter * rng.standard_normal((m, 2))
    p = np.clip(p, 0, 1)
    _partition_or_clear_error(p, region)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(2, 50), gap=st.sampled_from([1e-14, 1e-12, 1e-11, 1e-9, 1e-7]))
def test_nearly_coincident_robots(seed, m, gap):
    rng = np.random.default_rng(seed)
    region = ConvexPolygon(random_convex_polygon(rng, 7))
    p = random_points_in(rng, region.vertices, m)
    direction = rng.standard_normal(2)
    p[-1] = p[0] + gap * region.diameter * direction / np.linalg.norm(direction)
    if not region.contains(p[-1]):
        p[-1] = p[0] - (p[-1] - p[0])
    if gap * 0.999 <= COINCIDENCE_TOL:
        with pytest.raises(ValueError, match=rf"robots 0 and {m - 1} are coincident"):
            voronoi_cells(p, region)
    else:
        assert _assert_partition(p, region) is not None


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(1, 60), exponent=st.integers(-6, 6),
       offset=st.floats(-1, 1))
def test_scales_from_1e_minus_6_to_1e6(seed, m, exponent, offset):
    rng = np.random.default_rng(seed)
    s = 10.0 ** exponent
    verts = random_convex_polygon(rng, 8) * s + offset * s * 10
    region = ConvexPolygon(verts)
    p = random_points_in(rng, region.vertices, m)
    cells = _partition_or_clear_error(p, region)
    assert cells is not None


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(1, 40), thin=st.sampled_from([1e-2, 1e-4, 1e-6, 1e-8]),
       angle=st.floats(0, np.pi))
def test_thin_regions(seed, m, thin, angle):
    rng = np.random.default_rng(seed)
    R = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    verts = np.array([[0, 0], [1, 0], [1.0, thin], [0.3, 1.5 * thin]]) @ R.T
    region = ConvexPolygon(verts)
    p = random_points_in(rng, region.vertices, m)
    _partition_or_clear_error(p, region)


@pytest.mark.parametrize("positions", [
    [[0.5, 0.5]],
    [[0, 0], [1, 1]],
    [[0, 0], [1, 0], [1, 1], [0, 1]],
    [[0.5, 0], [0.5, 1], [0, 0.5], [1, 0.5], [0.5, 0.5]],   # cocircular about the centre
])
def test_corner_cases_on_the_unit_square(positions):
    _assert_partition(np.array(positions, float), ConvexPolygon.box(0, 0, 1, 1))


def test_ten_thousand_collinear_robots():
    x = np.linspace(0.0, 1.0, 10000)
    p = np.column_stack([x, 0.5 + 0 * x])
    cells = voronoi_cells(p, ConvexPolygon.box(0, 0, 1, 1))
    assert sum(c.area for c in cells) == pytest.approx(1.0, rel=1e-12)


@pytest.mark.parametrize("offset, size", [(1e6, 1.0), (1e6, 1e-3), (-1e6, 1e-6), (0.0, 1e-6), (0.0, 1e6)])
def test_regions_far_from_the_origin(offset, size):
    region = ConvexPolygon.box(offset, offset, offset + size, offset + size)
    p = offset + size * np.random.default_rng(4).random((50, 2))
    _assert_partition(p, region)


def test_polygon_with_many_vertices():
    t = np.linspace(0, 2 * np.pi, 5000, endpoint=False)
    disc = ConvexPolygon(np.column_stack([np.cos(t), np.sin(t)]))
    assert disc.area == pytest.approx(np.pi, rel=1e-6)
    assert disc.diameter == pytest.approx(2.0, rel=1e-12)
    _assert_partition(np.random.default_rng(5).random((30, 2)) - 0.5, disc)


def test_nearly_collinear_four_robots_where_qhull_reports_its_point_at_infinity():
    # found by notebook 02: Qhull lists its Qz point at infinity as "coplanar" here
    p = np.array([[0.12343750000000005, 0.5000000000000006], [0.36953125000000003, 0.49999999999999833],
                  [0.6171875, 0.5000000000000002], [0.879296875, 0.4999999999999997]])
    cells = _assert_partition(p, ConvexPolygon.box(0, 0, 1, 1))
    np.testing.assert_allclose([c.bounds[0] for c in cells], [0, (p[0, 0] + p[1, 0]) / 2,
                                                              (p[1, 0] + p[2, 0]) / 2, (p[2, 0] + p[3, 0]) / 2],
                               atol=1e-12)


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(2, 8), horizontal=st.booleans())
def test_lloyd_and_one_at_a_time_from_collinear_starts(seed, m, horizontal):
    from mpcc import check_proposition1, lloyd
    from mpcc.coverage import one_at_a_time_map

    rng = np.random.default_rng(seed)
    region = ConvexPolygon.box(0, 0, 1, 1)
    t = np.sort(rng.uniform(0.02, 0.98, m))
    t[np.diff(t, prepend=-1) < 1e-3] += 1e-3 * np.arange(m)[np.diff(t, prepend=-1) < 1e-3]
    t = np.clip(t, 0, 1)
    line = np.column_stack([t, np.full(m, 0.5)]) if horizontal else np.column_stack([t, t])
    res = lloyd(line, region, iterations=15, tol=0)
    assert np.isfinite(res.costs).all() and np.all(np.diff(res.costs) <= 1e-12)
    rep = check_proposition1(one_at_a_time_map(region), line, region, iterations=3 * m)
    assert {cond for _, _, cond in rep.violations} <= {2}


def test_exact_clipping_with_tied_distances():
    # 16 robots on a circle about a 17th (found by a scan against the exact clipping):
    # several are at the same rounded distance from the centre, and the nearest-first
    # clipping's second query (k = 17) returned them in another order than its first
    # (k = 16), so one neighbour never cut the centre's cell (its area 0.1528, not 0.1511)
    from mpcc.coverage.cost import diagram_moments
    from mpcc.coverage.geometry import _clip_cell, _diagram_by_clipping

    p = np.array([
                  [0.9277647777919793, 0.43678880211421967],
                  [0.5282880579573848, 0.9251483121393995],
                  [0.21793897001134155, 0.8161433270265657],
                  [0.12389440923610301, 0.3010749280419854],
                  [0.9226403733611219, 0.5874210742937681],
                  [0.8833350688133603, 0.6962587666057092],
                  [0.4342027719875766, 0.07546503917676811],
                  [0.9045363441676074, 0.3465720728042687],
                  [0.9002064471343196, 0.6599899561493148],
                  [0.12093547274874183, 0.3069024453866692],
                  [0.15653112093883342, 0.24789261825547892],
                  [0.6235127899472422, 0.08672357381463619],
                  [0.09582441289778854, 0.3690892258882231],
                  [0.15991017070786606, 0.24325878553008562],
                  [0.3043567777864942, 0.8763851158014764],
                  [0.7736743196286286, 0.8302666944263117],
                  [0.5040769799832259, 0.4977785403027951]])
    region = ConvexPolygon.box(0, 0, 1, 1)
    o, s = region.centroid, region.diameter
    pts, poly = (p - o) / s, [tuple(v) for v in ((region.vertices - o) / s).tolist()]
    every = ConvexPolygon._trusted(np.array(_clip_cell(16, pts.tolist(), range(16), poly)))   # all 16 bisectors
    dg = _diagram_by_clipping(p, pts, o, s, poly)
    assert diagram_moments(dg, None).mass[16] == pytest.approx(every.area * s**2, rel=1e-12)
    assert voronoi_cells(p, region)[16].area == pytest.approx(every.area * s**2, rel=1e-12)
    _assert_partition(p, region)
