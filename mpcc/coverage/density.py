"""Densities Φ on the region and the triangle quadrature that integrates them.

The paper's centroid ``c_i = (∫_{V_i} Φ)^{-1} ∫_{V_i} q Φ(q) dq`` and cost (1)
need integrals of a density over Voronoi cells. ``density=None`` (or
:class:`UniformDensity`) means Φ = const, integrated in closed form by
:mod:`mpcc.coverage`. Any other density is a callable mapping ``(K, 2)`` points
to ``(K,)`` non-negative finite values; :class:`GaussianMixture` is the one
shipped here.

Quadrature (:func:`triangle_quadrature`): each cell is split into a fan of
triangles, every triangle larger than a quarter of the region diameter ``D`` is
subdivided (midpoint split into four), and each triangle gets a collapsed
Gauss–Legendre/Gauss–Jacobi product rule (exact for polynomials of degree
``2n - 1``) whose order ``n`` (2 to 12) grows with the triangle's size.

Accuracy: for a Gaussian (or mixture) with every standard deviation >= 0.1 D,
cell masses and second moments have relative error <= 1e-8, and first moments
error <= 1e-8 x mass x cell diameter. Measured against erf closed forms over
box-shaped cells (``tests/test_density.py``, ``benchmarks/bench_geometry.py``)
the worst case is about 1e-12. Polynomial densities of degree <= 3 are
integrated exactly. Sharper densities are integrated less accurately.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.special import erf, erfc, roots_jacobi

__all__ = ["GaussianMixture", "UniformDensity", "evaluate_density", "triangle_quadrature"]


class UniformDensity:
    """The constant density Φ(q) = value (``density=None`` is ``value = 1``).

    Integrals of a uniform density are computed in closed form.

    Parameters
    ----------
    value : float
        A positive finite constant.
    """

    def __init__(self, value=1.0):
        value = float(value)
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"UniformDensity value must be positive and finite, got {value}")
        self.value = value

    def __call__(self, points):
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ValueError(f"points must have shape (K, 2), got {pts.shape}")
        return np.full(len(pts), self.value)

    def __repr__(self):
        return f"UniformDensity({self.value})"


class GaussianMixture:
    """A mixture of bivariate normal densities, Φ(q) = Σ_k w_k N(q; μ_k, Σ_k).

    Parameters
    ----------
    means : (k, 2) array_like
        Component means.
    covariances : (k, 2, 2) array_like
        Symmetric positive definite covariance matrices (a single (2, 2)
        matrix is accepted when k = 1).
    weights : (k,) array_like, optional
        Non-negative weights with a positive sum; normalised to sum to one.
        Equal weights by default.

    Examples
    --------
    >>> phi = GaussianMixture([[0.5, 0.5]], [[[0.01, 0], [0, 0.01]]])
    >>> round(float(phi([[0.5, 0.5]])[0]), 10)   # 1 / (2 pi 0.01)
    15.9154943092
    """

    def __init__(self, means, covariances, weights=None):
        try:
            mu = np.array(means, dtype=float)
            cov = np.array(covariances, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"means and covariances must be numeric arrays: {exc}") from None
        if mu.ndim == 1 and mu.shape == (2,):
            mu = mu[None]
        if mu.ndim != 2 or mu.shape[1] != 2 or len(mu) == 0:
            raise ValueError(f"means must have shape (k, 2) with k >= 1, got {mu.shape}")
        k = len(mu)
        if cov.shape == (2, 2) and k == 1:
            cov = cov[None]
        if cov.shape != (k, 2, 2):
            raise ValueError(f"covariances must have shape ({k}, 2, 2), got {cov.shape}")
        if weights is None:
            w = np.full(k, 1.0 / k)
        else:
            try:
                w = np.array(weights, dtype=float)
            except (TypeError, ValueError) as exc:
                raise ValueError(f"weights must be numeric: {exc}") from None
            if w.shape != (k,):
                raise ValueError(f"weights must have shape ({k},), got {w.shape}")
        for name, arr in (("means", mu), ("covariances", cov), ("weights", w)):
            bad = ~np.isfinite(arr.reshape(k, -1)).all(axis=1)
            if bad.any():
                raise ValueError(f"{name} of component {int(np.flatnonzero(bad)[0])} is not finite")
        for j in range(k):
            c = cov[j]
            if abs(c[0, 1] - c[1, 0]) > 1e-12 * max(abs(c).max(), 1e-300):
                raise ValueError(f"covariance {j} is not symmetric: {c.tolist()}")
            if np.linalg.eigvalsh(c).min() <= 0 or np.linalg.det(c) <= 0:
                raise ValueError(f"covariance {j} is not positive definite: eigenvalues "
                                 f"{np.linalg.eigvalsh(c).tolist()}")
            if w[j] < 0:
                raise ValueError(f"weight {j} is negative: {w[j]}")
        if w.sum() <= 0:
            raise ValueError("weights sum to zero: the mixture has no mass")
        self.means = mu
        self.covariances = 0.5 * (cov + cov.transpose(0, 2, 1))
        self.weights = w / w.sum()
        self._prec = np.linalg.inv(self.covariances)
        self._norm = self.weights / (2 * np.pi * np.sqrt(np.linalg.det(self.covariances)))

    def __call__(self, points):
        """Evaluate Φ.

        Parameters
        ----------
        points : (K, 2) array_like

        Returns
        -------
        (K,) ndarray
        """
        q = np.asarray(points, dtype=float)
        if q.ndim != 2 or q.shape[1] != 2:
            raise ValueError(f"points must have shape (K, 2), got {q.shape}")
        out = np.zeros(len(q))
        for mu, prec, c in zip(self.means, self._prec, self._norm):
            dx = q[:, 0] - mu[0]
            dy = q[:, 1] - mu[1]
            out += c * np.exp(-0.5 * (prec[0, 0] * dx * dx + 2 * prec[0, 1] * dx * dy + prec[1, 1] * dy * dy))
        return out

    def box_moments(self, box, about):
        """Closed-form moments of Φ over an axis-aligned box (erf), for diagonal covariances.

        An exact reference for the quadrature, and exact integrals when the
        cells are boxes.

        Parameters
        ----------
        box : tuple
            ``(xmin, ymin, xmax, ymax)``.
        about : (2,) array_like
            The point p the moments are taken about.

        Returns
        -------
        mass : float
            ``∫_box Φ``.
        first : (2,) ndarray
            ``∫_box (q - p) Φ(q) dq``.
        second : float
            ``∫_box ||q - p||² Φ(q) dq``.

        Raises
        ------
        ValueError
            If a component's covariance is not diagonal.
        """
        x0, y0, x1, y1 = (float(v) for v in box)
        px, py = (float(v) for v in about)
        mass, first, second = 0.0, np.zeros(2), 0.0
        for j, (mu, cov, w) in enumerate(zip(self.means, self.covariances, self.weights)):
            if cov[0, 1] != 0:
                raise ValueError(f"box_moments needs diagonal covariances; covariance {j} is not")
            mx = _normal_interval_moments(x0, x1, mu[0], np.sqrt(cov[0, 0]), px)
            my = _normal_interval_moments(y0, y1, mu[1], np.sqrt(cov[1, 1]), py)
            mass += w * mx[0] * my[0]
            first += w * np.array([mx[1] * my[0], mx[0] * my[1]])
            second += w * (mx[2] * my[0] + mx[0] * my[2])
        return mass, first, second

    @property
    def min_std(self):
        """float: the smallest standard deviation along any axis of any component."""
        return float(np.sqrt(min(np.linalg.eigvalsh(c).min() for c in self.covariances)))

    def __repr__(self):
        return f"GaussianMixture(k={len(self.means)})"


def _normal_interval_moments(a, b, mu, s, p):
    """``∫_a^b N(x; mu, s²) (x - p)^k dx`` for k = 0, 1, 2, in closed form.

    The mass is taken through erfc on the side of the tail, so an interval far
    in a tail keeps its relative accuracy.
    """
    za, zb = (a - mu) / s, (b - mu) / s
    r2 = np.sqrt(2.0)
    if za >= 0:
        m0 = 0.5 * (erfc(za / r2) - erfc(zb / r2))
    elif zb <= 0:
        m0 = 0.5 * (erfc(-zb / r2) - erfc(-za / r2))
    else:
        m0 = 0.5 * (erf(zb / r2) - erf(za / r2))
    pa, pb = np.exp(-za * za / 2) / np.sqrt(2 * np.pi), np.exp(-zb * zb / 2) / np.sqrt(2 * np.pi)
    m1 = s * (pa - pb)                      # ∫ (x - mu) N
    m2 = s * s * (m0 + za * pa - zb * pb)   # ∫ (x - mu)² N
    d = mu - p
    return m0, m1 + d * m0, m2 + 2 * d * m1 + d * d * m0


def evaluate_density(density, points, owners=None):
    """Evaluate a density and check its values.

    Parameters
    ----------
    density : callable
        Φ, mapping (K, 2) points to (K,) values.
    points : (K, 2) ndarray
    owners : (K,) int ndarray, optional
        The robot whose cell holds each point, named in error messages.

    Returns
    -------
    (K,) ndarray

    Raises
    ------
    ValueError
        If the result has the wrong shape, or a value is negative or not
        finite (the message gives the point).
    """
    if not callable(density):
        raise ValueError(f"density must be None or a callable Φ(q), got {type(density).__name__}")
    vals = np.asarray(density(points), dtype=float)
    if vals.shape != (len(points),):
        raise ValueError(f"density returned shape {vals.shape} for {len(points)} points; expected "
                         f"({len(points)},)")
    for bad, what in ((~np.isfinite(vals), "not finite"), (vals < 0, "negative")):
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            where = f" (in the cell of robot {int(owners[i])})" if owners is not None else ""
            raise ValueError(f"density is {what} at {points[i].tolist()}{where}: {vals[i]}")
    return vals


@lru_cache(maxsize=None)
def _reference_rule(n):
    """Collapsed product rule on the triangle (0,0), (1,0), (0,1).

    Returns barycentric-style coefficients ``(s, t)`` (point = v0 + s (v1 - v0)
    + t (v2 - v0)) and weights summing to the reference area 1/2. Exact for
    polynomials of total degree 2n - 1 (Gauss–Jacobi in the collapsed
    direction absorbs the Duffy Jacobian).
    """
    xj, wj = roots_jacobi(n, 1.0, 0.0)
    xl, wl = np.polynomial.legendre.leggauss(n)
    u, wu = (1 + xj) / 2, wj / 4
    v, wv = (1 + xl) / 2, wl / 2
    s = np.repeat(u, n)
    t = np.tile(v, n) * (1 - s)
    w = np.repeat(wu, n) * np.tile(wv, n)
    return s, t, w


# Triangles larger than this fraction of the region diameter are subdivided.
_MAX_TRIANGLE = 0.25


def _max_ratio(n, target=1e-13):
    from math import factorial
    return (target * factorial(2 * n) * 4.0 ** n) ** (1.0 / (2 * n))


_ORDERS = np.arange(2, 13)
_RATIO_LIMITS = np.array([_max_ratio(int(n)) for n in _ORDERS])


def _order_for(size):
    """Rule order for triangles of relative diameter ``size`` (<= _MAX_TRIANGLE).

    The smallest order for which a Gaussian with std 0.1 D has a product-Gauss
    error model (L/σ)^{2n} / ((2n)! 4^n) below 1e-13 on an edge of length
    L = size * D (the test suite checks the resulting accuracy).
    """
    idx = np.searchsorted(_RATIO_LIMITS, np.asarray(size) / 0.1)
    return _ORDERS[np.minimum(idx, len(_ORDERS) - 1)]


def _subdivide(owner, v0, v1, v2):
    """Split triangles larger than _MAX_TRIANGLE (relative) into four, repeatedly."""
    while True:
        size = np.maximum.reduce([np.linalg.norm(v1 - v0, axis=1), np.linalg.norm(v2 - v1, axis=1),
                                  np.linalg.norm(v0 - v2, axis=1)])
        big = size > _MAX_TRIANGLE
        if not big.any():
            return owner, v0, v1, v2, size
        a, b, c = v0[big], v1[big], v2[big]
        ab, bc, ca = (a + b) / 2, (b + c) / 2, (c + a) / 2
        ob = owner[big]
        owner = np.concatenate([owner[~big], ob, ob, ob, ob])
        v0 = np.concatenate([v0[~big], a, ab, ca, ab])
        v1 = np.concatenate([v1[~big], ab, b, bc, bc])
        v2 = np.concatenate([v2[~big], ca, bc, c, ca])


def triangle_quadrature(owner, v0, v1, v2):
    """Quadrature nodes and weights over a set of triangles.

    Parameters
    ----------
    owner : (T,) int ndarray
        Which cell each triangle belongs to.
    v0, v1, v2 : (T, 2) ndarray
        Triangle vertices in a frame where the region diameter is 1.

    Returns
    -------
    node_owner : (K,) int ndarray
    nodes : (K, 2) ndarray
    weights : (K,) ndarray
        ``Σ weights * f(nodes)`` over a cell approximates ``∫_cell f``.
    """
    owner, v0, v1, v2, size = _subdivide(np.asarray(owner), v0, v1, v2)
    # signed: fan triangles are counter-clockwise (see mpcc.geometry._Diagram)
    area2 = (v1[:, 0] - v0[:, 0]) * (v2[:, 1] - v0[:, 1]) - (v1[:, 1] - v0[:, 1]) * (v2[:, 0] - v0[:, 0])
    orders = _order_for(size) if len(size) else np.zeros(0, dtype=int)
    owners, nodes, weights = [], [], []
    for n in np.unique(orders):
        sel = orders == n
        s, t, w = _reference_rule(int(n))
        a, e1, e2 = v0[sel], v1[sel] - v0[sel], v2[sel] - v0[sel]
        pts = a[:, None, :] + s[None, :, None] * e1[:, None, :] + t[None, :, None] * e2[:, None, :]
        nodes.append(pts.reshape(-1, 2))
        weights.append((area2[sel][:, None] * w[None, :]).ravel())
        owners.append(np.repeat(owner[sel], len(w)))
    if not nodes:
        return np.zeros(0, dtype=np.intp), np.zeros((0, 2)), np.zeros(0)
    return np.concatenate(owners), np.concatenate(nodes), np.concatenate(weights)
