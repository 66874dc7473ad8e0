"""A density Φ learned from point measurements: Gaussian-process regression (:class:`GPDensity`).

The paper assumes Φ known.  Here Φ is modelled as a Gaussian process
``f ~ GP(m0, k)`` observed through ``y = f(x) + ε``, ``ε ~ N(0, σ²)``
(Rasmussen & Williams 2006, eq. (2.25)-(2.26)); the coverage layer integrates
the posterior like any other density (:mod:`mpcc.coverage.density`).

Choices (see ``docs/learning.md``):

* **Non-negative density.**  A GP is not non-negative; the density used for
  coverage is the posterior mean clipped from below at a small floor,
  ``Φ̂(q) = max(μ(q), floor · s)`` with ``s`` the largest observed ``|y|``
  (1 before any sample).  The floor keeps every cell's mass positive, so an
  unexplored cell has a centroid (the floor is uniform).  :meth:`GPDensity.ucb`
  clips ``μ + β σ`` the same way.
* **Hyperparameters** s², ℓ by maximum marginal likelihood (analytic gradient,
  L-BFGS-B; on at most ``fit_max`` samples, refitted when the sample count has
  grown by ``refit_growth``), or fixed (``fit="fixed"``).
* **Own code, numpy/scipy.**  The posterior and the fit are this module's, not
  scikit-learn's (the tests check both against ``GaussianProcessRegressor``):
  importing scikit-learn costs seconds, and the posterior is updated incrementally: a
  batch of b new samples extends the Cholesky factor and its inverse in
  O(n² b) instead of refitting in O(n³), and the variance at the quadrature's
  K nodes is one matrix product (O(K n²), BLAS) instead of K triangular solves.
* **Sparse above** ``max_exact`` samples: the deterministic training
  conditional (DTC; Quiñonero-Candela & Rasmussen 2005) on a grid of
  inducing points (spacing half the length scale, at most ``max_inducing``);
  an update costs O(b m²) and a prediction O(K m²), whatever n.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.linalg import cho_factor, cho_solve, solve_triangular

from .._validate import ArgumentTypeError, as_points, check_int, check_nonnegative, check_real

__all__ = ["GPDensity", "Kernel", "UCBDensity", "default_kernel", "negative_log_marginal_likelihood"]

# Rows of a query evaluated at once (bounds the (rows, n) kernel block in memory).
_CHUNK = 4096


class Kernel:
    """A stationary prior covariance of Φ: squared-exponential or Matérn-5/2.

    ``rbf``: ``k(q, q') = s² exp(-r² / (2 ℓ²))``; ``matern52``:
    ``s² (1 + √5 r/ℓ + 5 r²/(3 ℓ²)) exp(-√5 r/ℓ)``, with ``r = ||q - q'||``.

    Parameters
    ----------
    kind : {"rbf", "matern52"}
    variance : float
        s² > 0.
    length_scale : float
        ℓ > 0.
    variance_bounds, length_scale_bounds : (2,) tuple of float
        Bounds of a marginal-likelihood fit.
    """

    def __init__(self, kind="rbf", variance=1.0, length_scale=0.1, variance_bounds=(1e-6, 1e6),
                 length_scale_bounds=(1e-3, 10.0)):
        if kind not in ("rbf", "matern52"):
            raise ValueError(f"kernel kind must be 'rbf' or 'matern52', got {kind!r}")
        self.kind = kind
        self.variance = check_real(variance, "variance", 0.0, strict=True)
        self.length_scale = check_real(length_scale, "length_scale", 0.0, strict=True)
        for name, (lo, hi) in (("variance_bounds", variance_bounds), ("length_scale_bounds", length_scale_bounds)):
            if not (0 < lo <= hi < np.inf):
                raise ValueError(f"{name} must satisfy 0 < low <= high < inf, got {(lo, hi)}")
        self.variance_bounds = tuple(float(v) for v in variance_bounds)
        self.length_scale_bounds = tuple(float(v) for v in length_scale_bounds)

    @property
    def theta(self):
        """(2,) ndarray: ``(log s², log ℓ)``."""
        return np.log([self.variance, self.length_scale])

    @property
    def bounds(self):
        """(2, 2) ndarray: the bounds of :attr:`theta`."""
        return np.log([self.variance_bounds, self.length_scale_bounds])

    def clone_with_theta(self, theta):
        """A copy with the log-hyperparameters ``theta`` (2,).

        Parameters
        ----------
        theta : (2,) array_like
            ``(log s², log length_scale)``.

        Returns
        -------
        Kernel
        """
        s2, ell = np.exp(np.asarray(theta, float))
        return Kernel(self.kind, s2, ell, self.variance_bounds, self.length_scale_bounds)

    @staticmethod
    def _sq_dist(X, Y):
        d2 = (X * X).sum(1)[:, None] + (Y * Y).sum(1)[None, :] - 2.0 * X @ Y.T
        return np.maximum(d2, 0.0)

    def correlation(self, d2):
        """The correlation ``k / s²`` at squared distances ``d2`` (any shape).

        Parameters
        ----------
        d2 : ndarray
            Squared distances, any shape.

        Returns
        -------
        ndarray
            The same shape as ``d2``.
        """
        if self.kind == "rbf":
            return np.exp(-0.5 * d2 / self.length_scale ** 2)
        a = self._matern_distance(d2)
        return (1.0 + a + a * a / 3.0) * np.exp(-a)

    def _matern_distance(self, d2):
        return np.sqrt(5.0 * d2) / self.length_scale

    def _gram_sq_dist(self, X, Y=None):
        """Squared distances between X and Y (= X: the diagonal exactly 0)."""
        d2 = self._sq_dist(X, X if Y is None else Y)
        if Y is None:
            d2[np.diag_indices_from(d2)] = 0.0
        return d2

    def __call__(self, X, Y=None):
        """The (n, m) covariance matrix ``k(X_i, Y_j)`` (``Y = X`` by default)."""
        return self.variance * self.correlation(self._gram_sq_dist(X, Y))

    def diag(self, X):
        """(n,) ``k(X_i, X_i) = s²``.

        Parameters
        ----------
        X : (n, 2) ndarray
            Points.

        Returns
        -------
        (n,) ndarray
        """
        return np.full(len(X), self.variance)

    def with_gradient(self, X):
        """(K (n, n), dK/dθ (2, n, n)) at X.

        Parameters
        ----------
        X : (n, 2) ndarray
            The points of the Gram matrix.

        Returns
        -------
        K : (n, n) ndarray
        dK : (2, n, n) ndarray
            Derivatives with respect to the log-hyperparameters.
        """
        d2 = self._gram_sq_dist(X)
        K = self.variance * self.correlation(d2)
        if self.kind == "rbf":
            dl = K * d2 / self.length_scale ** 2
        else:
            a = self._matern_distance(d2)
            dl = self.variance * (a * a / 3.0) * (1.0 + a) * np.exp(-a)
        return K, np.stack([K, dl])

    def __repr__(self):
        return f"Kernel({self.kind!r}, variance={self.variance:.4g}, length_scale={self.length_scale:.4g})"


def default_kernel(diameter=1.0, kind="rbf"):
    """The default prior covariance: ℓ = 0.1 D, bounded to [0.03 D, D]; s² = 1 in [1e-6, 1e6].

    Features narrower than 0.03 D are not resolved by the coverage quadrature either.

    Parameters
    ----------
    diameter : float
        Region diameter D.
    kind : {"rbf", "matern52"}

    Returns
    -------
    Kernel
    """
    D = float(diameter)
    return Kernel(kind, 1.0, 0.1 * D, (1e-6, 1e6), (0.03 * D, D))


class GPDensity:
    """A non-negative density learned by Gaussian-process regression of Φ.

    Parameters
    ----------
    kernel : {None, "rbf", "matern52"} or Kernel
        Prior covariance k of Φ.  A name is :func:`default_kernel` of that kind
        for the region's diameter (1 without a region); None is ``"rbf"``.
    noise_std : float, default 0
        Standard deviation σ >= 0 of the measurement noise (known).  0 is exact
        measurements (a jitter of ``1e-8 s²`` keeps the factorisation stable).
    region : ConvexPolygon, optional
        Where measurements may be taken; points outside raise ``ValueError``.
        It also places the inducing points of the sparse mode.
    prior_mean : float, default 0
        Constant prior mean m0 of Φ.
    fit : {"mle", "fixed"}
        ``"mle"``: s² and ℓ by maximum marginal likelihood (L-BFGS-B within the kernel's bounds);
        ``"fixed"``: the kernel as given.
    floor : float, default 1e-6
        Relative floor of the density (times the largest ``|y|`` observed).
    max_exact : int, default 600
        Above this many samples the posterior is the sparse DTC approximation.
    max_inducing : int, default 400
        Largest number of inducing points of the sparse mode.
    fit_max : int, default 150
        Largest number of samples a marginal-likelihood fit uses (a seeded subset).
    refit_growth : float, default 1.5
        Refit the hyperparameters once the sample count has grown by this factor.
    seed : int, default 0
        Seed of the fit's subset and restarts.

    Examples
    --------
    >>> import numpy as np
    >>> from mpcc import ConvexPolygon, GPDensity
    >>> Q = ConvexPolygon.box(0, 0, 1, 1)
    >>> gp = GPDensity(noise_std=0.0, region=Q, fit="fixed")
    >>> x = np.array([[0.2, 0.2], [0.8, 0.5]])
    >>> gp.observe(x, [1.0, 2.0])
    >>> np.round(gp.mean(x), 6).tolist(), bool(gp.std(x).max() < 1e-3)
    ([1.0, 2.0], True)
    """

    def __init__(self, kernel=None, noise_std=0.0, *, region=None, prior_mean=0.0, fit="mle", floor=1e-6,
                 max_exact=600, max_inducing=400, fit_max=150, refit_growth=1.5, seed=0):
        from .geometry import ConvexPolygon

        if region is not None and not isinstance(region, ConvexPolygon):
            raise ArgumentTypeError(f"region must be a ConvexPolygon or None, got {type(region).__name__}")
        self.region = region
        diameter = 1.0 if region is None else float(region.diameter)
        if kernel is None or isinstance(kernel, str):
            kernel = default_kernel(diameter, kernel or "rbf")
        elif not isinstance(kernel, Kernel):
            raise ArgumentTypeError(f"kernel must be None, 'rbf', 'matern52' or a Kernel, got {type(kernel).__name__}")
        self.kernel = kernel
        self.noise_std = check_nonnegative(noise_std, "noise_std")
        self.prior_mean = check_real(prior_mean, "prior_mean")
        if fit not in ("mle", "fixed"):
            raise ValueError(f"fit must be 'mle' or 'fixed', got {fit!r}")
        self.fit = fit
        self.floor = check_nonnegative(floor, "floor")
        self.max_exact = check_int(max_exact, "max_exact", 1)
        self.max_inducing = check_int(max_inducing, "max_inducing", 4)
        self.fit_max = check_int(fit_max, "fit_max", 2)
        self.refit_growth = check_real(refit_growth, "refit_growth", minimum=1.0, strict=True)
        self.seed = check_int(seed, "seed", 0)
        self._x = np.zeros((0, 2))
        self._y = np.zeros(0)
        self._fitted_at = 0          # sample count at the last hyperparameter fit
        self._state = None           # the posterior's factors (exact or sparse), None before data
        self._scale = 1.0

    # -- data -----------------------------------------------------------------
    @property
    def n_samples(self):
        """int: the number of measurements n observed."""
        return len(self._y)

    @property
    def samples(self):
        """(points (n, 2), values (n,)): copies of the measurements observed."""
        return self._x.copy(), self._y.copy()

    @property
    def sparse(self):
        """bool: the posterior is the sparse (DTC) approximation (n > ``max_exact``)."""
        return self.n_samples > self.max_exact

    @property
    def theta(self):
        """(2,) ndarray: the kernel's log-hyperparameters ``(log s², log ℓ)``."""
        return np.array(self.kernel.theta, dtype=float)

    def set_theta(self, theta):
        """Set the kernel's log-hyperparameters (e.g. a recorded step's) and refactor.

        Parameters
        ----------
        theta : (2,) array_like
            As :attr:`theta`.
        """
        theta = np.asarray(theta, dtype=float)
        if theta.shape != self.kernel.theta.shape or not np.all(np.isfinite(theta)):
            raise ValueError(f"theta must be 2 finite numbers (log s², log ℓ), got {theta.tolist()}")
        self.kernel = self.kernel.clone_with_theta(theta)
        self._refactor()

    def observe(self, points, values):
        """Add measurements ``y_j = Φ(x_j) + ε_j`` and update the posterior.

        Parameters
        ----------
        points : (n, 2) array_like
            Where Φ was measured (inside the region when one was given).
        values : (n,) array_like
            The measured values (finite).

        Raises
        ------
        ValueError
            A point or value not finite, a shape mismatch, a point outside the region.
        """
        x = as_points(points, "points", "point")
        try:
            y = np.array(values, dtype=float).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise ArgumentTypeError(f"values must be numeric: {exc}") from None
        if np.ndim(values) > 1 or len(y) != len(x):
            raise ValueError(f"values must have shape ({len(x)},) for {len(x)} points, got {np.shape(values)}")
        bad = ~np.isfinite(y)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"values[{i}] (measured at {x[i].tolist()}) is not finite: {y[i]}")
        if self.region is not None and len(x):
            inside = self.region.contains(x)
            if not inside.all():
                i = int(np.flatnonzero(~inside)[0])
                raise ValueError(f"points[{i}] = {x[i].tolist()} lies outside the region")
        if not len(x):
            return
        n_old = self.n_samples
        self._x = np.concatenate([self._x, x])
        self._y = np.concatenate([self._y, y])
        self._scale = max(float(np.abs(self._y).max()), 0.0) or 1.0
        if self.fit == "mle" and self.n_samples >= 3 and self.n_samples >= self.refit_growth * max(self._fitted_at, 1):
            self._fit_hyperparameters()
            self._refactor()
        elif self._state is None or self.sparse != (self._state[0] == "sparse"):
            self._refactor()
        else:
            self._extend(n_old)

    def _fit_hyperparameters(self):
        """Maximise the log marginal likelihood over (log s², log ℓ) on at most ``fit_max`` samples."""
        from scipy.optimize import minimize

        n = self.n_samples
        rng = np.random.default_rng(self.seed + n)
        idx = np.sort(rng.choice(n, self.fit_max, replace=False)) if n > self.fit_max else np.arange(n)
        x, y = self._x[idx], self._y[idx] - self.prior_mean
        kernel = self.kernel

        def objective(theta):
            return negative_log_marginal_likelihood(kernel.clone_with_theta(theta), x, y, self.noise_std)

        best = minimize(objective, kernel.theta, jac=True, method="L-BFGS-B", bounds=kernel.bounds)
        if np.all(np.isfinite(best.x)) and best.fun <= objective(kernel.theta)[0]:
            self.kernel = kernel.clone_with_theta(best.x)
        self._fitted_at = n

    def _noise_var(self, s2):
        """σ² plus the jitter (1e-8 s²; 1e-6 s² in the sparse mode)."""
        return self.noise_std ** 2 + (1e-6 if self.sparse else 1e-8) * s2

    # -- factorisations ---------------------------------------------------------
    def _refactor(self):
        if self.n_samples == 0:
            self._state = None
        elif self.sparse:
            self._state = self._sparse_state()
        else:
            self._state = self._exact_state(self._x, self._y)

    def _exact_state(self, x, y):
        """("exact", L, L⁻¹, α) of K + σ² I = L Lᵀ, α = (K + σ² I)⁻¹ (y - m0)."""
        K = self.kernel(x)
        K[np.diag_indices_from(K)] += self._noise_var(float(np.mean(np.diag(K))))
        L = np.linalg.cholesky(K)
        Linv = solve_triangular(L, np.eye(len(x)), lower=True)
        alpha = Linv.T @ (Linv @ (y - self.prior_mean))
        return ["exact", L, Linv, alpha]

    def _extend(self, n_old):
        """Add samples n_old.. to the current factorisation (block Cholesky)."""
        if self._state[0] == "sparse":
            xb, yb = self._x[n_old:], self._y[n_old:]
            _, Z, G, B, c, _ = self._state
            U = G.T @ self.kernel(Z, xb)
            self._state = self._sparse_finish(Z, G, B + U @ U.T, c + U @ (yb - self.prior_mean))
            return
        _, L, Linv, _ = self._state
        xa, xb = self._x[:n_old], self._x[n_old:]
        Kab = self.kernel(xa, xb)
        Kbb = self.kernel(xb)
        Kbb[np.diag_indices_from(Kbb)] += self._noise_var(float(np.mean(np.diag(Kbb))))
        L21 = (Linv @ Kab).T                              # (b, n_old)
        L22 = np.linalg.cholesky(Kbb - L21 @ L21.T)
        L22inv = solve_triangular(L22, np.eye(len(xb)), lower=True)
        n = self.n_samples
        Ln, Lninv = np.zeros((n, n)), np.zeros((n, n))
        Ln[:n_old, :n_old], Ln[n_old:, :n_old], Ln[n_old:, n_old:] = L, L21, L22
        Lninv[:n_old, :n_old] = Linv
        Lninv[n_old:, :n_old] = -L22inv @ (L21 @ Linv)
        Lninv[n_old:, n_old:] = L22inv
        alpha = Lninv.T @ (Lninv @ (self._y - self.prior_mean))
        self._state = ["exact", Ln, Lninv, alpha]

    def inducing_points(self):
        """The sparse mode's inducing points: a grid of spacing ℓ/2 (at most ``max_inducing``).

        Returns
        -------
        (m, 2) ndarray
            Grid points of the region's bounding box within one spacing of the
            region (of the samples' bounding box without a region).
        """
        if self.region is not None:
            x0, y0, x1, y1 = self.region.bounds
        else:
            (x0, y0), (x1, y1) = self._x.min(axis=0), self._x.max(axis=0)
        span = max(x1 - x0, y1 - y0, 1e-12)
        h = max(0.5 * self.kernel.length_scale, span / (np.sqrt(self.max_inducing) - 1))
        while True:
            gx = np.arange(x0, x1 + 0.5 * h, h)
            gy = np.arange(y0, y1 + 0.5 * h, h)
            Z = np.stack(np.meshgrid(gx, gy), -1).reshape(-1, 2)
            if self.region is not None:
                A, bvec = self.region.halfspaces()
                Z = Z[(Z @ A.T - bvec).max(axis=1) <= h]
            if len(Z) <= self.max_inducing:
                return Z
            h *= 1.05

    def _sparse_state(self):
        Z = self.inducing_points()
        Kzz = self.kernel(Z)
        Kzz[np.diag_indices_from(Kzz)] += 1e-6 * float(np.mean(np.diag(Kzz)))
        G = solve_triangular(np.linalg.cholesky(Kzz), np.eye(len(Z)), lower=True).T   # Kzz⁻¹ = G Gᵀ
        B, c = np.zeros((len(Z), len(Z))), np.zeros(len(Z))
        for s in range(0, self.n_samples, _CHUNK):
            U = G.T @ self.kernel(Z, self._x[s:s + _CHUNK])
            B += U @ U.T
            c += U @ (self._y[s:s + _CHUNK] - self.prior_mean)
        return self._sparse_finish(Z, G, B, c)

    def _sparse_finish(self, Z, G, B, c):
        """DTC in whitened form, U = Lzz⁻¹ Kzn: μ(q) = k_qᵀ G (B + σ² I)⁻¹ c, B = U Uᵀ, c = U (y - m0),
        σ²(q) = k(q, q) - k_qᵀ G (I - σ² (B + σ² I)⁻¹) Gᵀ k_q."""
        sig2 = self._noise_var(float(np.mean(self.kernel.diag(Z[:1]))))
        S = cho_factor(B + sig2 * np.eye(len(Z)), lower=True)
        w = G @ cho_solve(S, c)
        W = G @ (G.T - sig2 * cho_solve(S, G.T))
        return ["sparse", Z, G, B, c, (w, 0.5 * (W + W.T))]

    # -- posterior ----------------------------------------------------------------
    def _query(self, q):
        q = as_points(q, "q", "point")
        return q

    def _moments(self, q, want_var):
        q = self._query(q)
        mu = np.full(len(q), self.prior_mean)
        var = self.kernel.diag(q) if want_var else None
        if self._state is None:
            return mu, var
        for s in range(0, len(q), _CHUNK):
            sl = slice(s, s + _CHUNK)
            if self._state[0] == "exact":
                _, _, Linv, alpha = self._state
                Kqn = self.kernel(q[sl], self._x)
                mu[sl] += Kqn @ alpha
                if want_var:
                    V = Kqn @ Linv.T
                    var[sl] -= np.einsum("ij,ij->i", V, V)
            else:
                Z, (w, W) = self._state[1], self._state[5]
                Kqz = self.kernel(q[sl], Z)
                mu[sl] += Kqz @ w
                if want_var:
                    var[sl] -= np.einsum("ij,ij->i", Kqz @ W, Kqz)
        if want_var:
            var = np.maximum(var, 0.0)
        return mu, var

    def mean(self, q):
        """Posterior mean μ(q) of Φ.

        Parameters
        ----------
        q : (K, 2) array_like
            Query points.

        Returns
        -------
        (K,) ndarray
            μ at each point (the prior mean before any sample).
        """
        return self._moments(q, False)[0]

    def std(self, q):
        """Posterior standard deviation σ(q) of Φ (of the latent Φ, without the measurement noise).

        Parameters
        ----------
        q : (K, 2) array_like
            Query points.

        Returns
        -------
        (K,) ndarray
            σ >= 0 at each point (the prior's before any sample).
        """
        return np.sqrt(self._moments(q, True)[1])

    def mean_and_std(self, q):
        """(μ(q), σ(q)) in one pass; see :meth:`mean` and :meth:`std`.

        Parameters
        ----------
        q : (K, 2) array_like

        Returns
        -------
        mean, std : (K,) ndarray
        """
        mu, var = self._moments(q, True)
        return mu, np.sqrt(var)

    @property
    def value_scale(self):
        """float: the largest ``|y|`` observed (1 before any sample, or when every value is 0)."""
        return self._scale

    @property
    def floor_value(self):
        """float: the density's floor, ``floor`` times the largest ``|y|`` observed (1 before data)."""
        return self.floor * self._scale

    def __call__(self, q):
        """The density for coverage: ``max(μ(q), floor_value)``.

        Parameters
        ----------
        q : (K, 2) array_like

        Returns
        -------
        (K,) ndarray
            Non-negative and finite.
        """
        return np.maximum(self.mean(q), self.floor_value)

    def ucb(self, beta):
        """The upper-confidence density ``max(μ + β σ, floor_value)``.

        Parameters
        ----------
        beta : float
            β >= 0.

        Returns
        -------
        UCBDensity
            Callable on (K, 2) points; it follows this model as it learns.
        """
        return UCBDensity(self, beta)

    def __repr__(self):
        return (f"GPDensity(n={self.n_samples}, noise_std={self.noise_std:g}, kernel={self.kernel}, "
                f"{'sparse' if self.sparse else 'exact'})")


class UCBDensity:
    """The density ``max(μ(q) + β σ(q), floor)`` of a :class:`GPDensity` (see :meth:`GPDensity.ucb`).

    Parameters
    ----------
    model : GPDensity
    beta : float
        β >= 0.
    """

    def __init__(self, model, beta):
        if not isinstance(model, GPDensity):
            raise ArgumentTypeError(f"model must be a GPDensity, got {type(model).__name__}")
        self.model = model
        self.beta = check_nonnegative(beta, "beta")

    def __call__(self, q):
        """Evaluate on (K, 2) points; returns (K,) non-negative values."""
        mu, sd = self.model.mean_and_std(q)
        return np.maximum(mu + self.beta * sd, self.model.floor_value)

    def __repr__(self):
        return f"UCBDensity(beta={self.beta:g}, {self.model!r})"


def negative_log_marginal_likelihood(kernel, x, y, noise_std=0.0):
    """``-log p(y | x, θ)`` and its gradient in θ = (log s², log ℓ) (Rasmussen & Williams eq. (5.8)-(5.9)).

    Parameters
    ----------
    kernel : Kernel
    x : (n, 2) ndarray
    y : (n,) ndarray
        Values minus the prior mean.
    noise_std : float
        σ; the jitter ``1e-8 s²`` is added as in the posterior.

    Returns
    -------
    value : float
    gradient : (2,) ndarray
    """
    K, dK = kernel.with_gradient(x)
    K[np.diag_indices_from(K)] += noise_std ** 2 + 1e-8 * kernel.variance
    try:
        L = np.linalg.cholesky(K)
    except np.linalg.LinAlgError:
        return np.inf, np.zeros(2)
    Linv = solve_triangular(L, np.eye(len(x)), lower=True)
    Kinv = Linv.T @ Linv
    alpha = Kinv @ y
    value = 0.5 * y @ alpha + np.log(np.diag(L)).sum() + 0.5 * len(x) * np.log(2 * np.pi)
    inner = np.outer(alpha, alpha) - Kinv
    grad = -0.5 * np.einsum("ij,kji->k", inner, dK)
    return float(value), grad
