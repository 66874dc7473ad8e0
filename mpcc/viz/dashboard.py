"""A teaching dashboard (ipywidgets; served by Voila with ``make app``): Algorithm 1 without code.

Choose a region (the unit square, a regular polygon, or typed vertices), a
density (uniform, one or two Gaussian bumps placed inside the region), the
number of robots, the robot model and the MPC horizon; run Algorithm 1 with a
progress bar; then step through the run with the iteration slider of
:func:`mpcc.viz.fleet_explorer` and watch it as an animation.
"""

from __future__ import annotations

import html

import numpy as np

from .._optional import require

__all__ = ["Dashboard", "DENSITY_CHOICES", "MODEL_CHOICES", "REGION_CHOICES"]

REGION_CHOICES = ("unit square", "regular polygon", "custom vertices")
DENSITY_CHOICES = ("uniform", "one bump", "two bumps")
MODEL_CHOICES = ("bicycle (7)", "unicycle", "double integrator with drag")


def make_region(kind, sides=6, vertices=""):
    """The region a dashboard choice describes (a :class:`mpcc.ConvexPolygon`).

    Raises
    ------
    ValueError
        For an unknown kind or vertices that are not a convex polygon.
    """
    from ..coverage.geometry import ConvexPolygon
    from .widgets import parse_positions

    if kind == "unit square":
        return ConvexPolygon.box(0, 0, 1, 1)
    if kind == "regular polygon":
        n = int(sides)
        if not 3 <= n <= 12:
            raise ValueError(f"sides must be in 3..12, got {n}")
        return ConvexPolygon.regular(n, 0.5, center=(0.5, 0.5), rotation=np.pi / 2)
    if kind == "custom vertices":
        try:
            v = parse_positions(vertices)
        except ValueError as exc:
            raise ValueError(f"vertices: {str(exc).replace('position', 'vertex')}") from None
        return ConvexPolygon(v)
    raise ValueError(f"unknown region {kind!r}; choose one of {REGION_CHOICES}")


def make_density(kind, region):
    """Uniform (None), or one or two Gaussian bumps placed inside ``region`` (scaled to its size)."""
    from ..coverage.density import GaussianMixture

    if kind == "uniform":
        return None
    c = np.asarray(region.centroid, dtype=float)
    v = np.asarray(region.vertices, dtype=float)
    far = v[np.argmax(np.linalg.norm(v - c, axis=1))]
    s2 = (0.12 * region.diameter) ** 2
    if kind == "one bump":
        return GaussianMixture([c + 0.45 * (far - c)], [s2 * np.eye(2)], [1.0])
    if kind == "two bumps":
        return GaussianMixture([c + 0.5 * (far - c), c - 0.5 * (far - c)], [s2 * np.eye(2)] * 2,
                                    [0.6, 0.4])
    raise ValueError(f"unknown density {kind!r}; choose one of {DENSITY_CHOICES}")


def make_model(kind):
    """A fresh robot model for a dashboard choice."""
    from ..control.models import Bicycle, DragDoubleIntegrator, Unicycle

    if kind == "bicycle (7)":
        return Bicycle()
    if kind == "unicycle":
        return Unicycle()
    if kind == "double integrator with drag":
        return DragDoubleIntegrator()
    raise ValueError(f"unknown model {kind!r}; choose one of {MODEL_CHOICES}")


def sample_positions(region, M, seed=0):
    """``M`` positions drawn uniformly inside ``region`` (rejection from its bounding box), 5 % away from edges."""
    rng = np.random.default_rng(int(seed))
    xmin, ymin, xmax, ymax = region.bounds
    c = np.asarray(region.centroid, dtype=float)
    out = np.empty((0, 2))
    while len(out) < M:
        q = rng.uniform([xmin, ymin], [xmax, ymax], (4 * M, 2))
        q = c + 0.95 * (q - c)  # stay off the boundary: a start on it leaves no room to brake
        out = np.vstack([out, q[region.contains(q)]])
    return out[:M]


class Dashboard:
    """The dashboard of ``app/dashboard.ipynb``.

    Parameters
    ----------
    iterations : int
        Default number of iterations of Algorithm 1.

    Attributes
    ----------
    widget : ipywidgets.VBox
        Display this (Voila shows only it).
    controls : dict
        The input widgets by name.
    message : ipywidgets.HTML
        What is wrong, or what the last run did.
    result : FleetResult or None
        The last run.
    """

    def __init__(self, iterations=30):
        w = require("ipywidgets", "mpcc.viz.Dashboard")

        style = {"description_width": "90px"}
        c = self.controls = {
            "region": w.Dropdown(options=REGION_CHOICES, value="unit square", description="region", style=style),
            "sides": w.IntSlider(value=6, min=3, max=12, description="sides", style=style),
            "vertices": w.Text(value="0, 0; 1, 0; 1.2, 0.8; 0.2, 1", description="vertices", style=style,
                               layout=w.Layout(width="420px")),
            "density": w.Dropdown(options=DENSITY_CHOICES, value="uniform", description="density", style=style),
            "robots": w.IntSlider(value=4, min=1, max=12, description="robots", style=style),
            "model": w.Dropdown(options=MODEL_CHOICES, value="bicycle (7)", description="robot model",
                                style=style),
            "horizon": w.IntSlider(value=12, min=3, max=30, description="horizon N", style=style),
            "iterations": w.IntSlider(value=int(iterations), min=1, max=200, description="iterations",
                                      style=style),
            "seed": w.IntText(value=0, description="seed", style=style),
            "run": w.Button(description="run Algorithm 1", button_style="primary"),
        }
        self.progress = w.IntProgress(value=0, min=0, max=1, description="progress", style=style)
        self.message = w.HTML("")
        self.explorer_box = w.VBox([])
        self.animation_out = w.Output()
        self.result = None
        c["run"].on_click(lambda _: self.run())
        c["region"].observe(lambda _: self._shape_controls(), names="value")
        self._shape_controls()
        form = w.VBox([w.HBox([c["region"], c["sides"], c["vertices"]]),
                       w.HBox([c["density"], c["model"]]),
                       w.HBox([c["robots"], c["horizon"]]),
                       w.HBox([c["iterations"], c["seed"], c["run"]]),
                       self.progress, self.message])
        self.widget = w.VBox([form,
                              self.explorer_box, self.animation_out])

    def _shape_controls(self):
        kind = self.controls["region"].value
        self.controls["sides"].layout.display = "" if kind == "regular polygon" else "none"
        self.controls["vertices"].layout.display = "" if kind == "custom vertices" else "none"

    def run(self):
        """Run Algorithm 1 with the current choices; shows a message instead of raising."""
        from ..fleet.simulate import simulate_mpcc
        from .animation import animate_fleet
        from .widgets import busy, fleet_explorer, set_message

        c = self.controls
        try:
            region = make_region(c["region"].value, c["sides"].value, c["vertices"].value)
            density = make_density(c["density"].value, region)
            model = make_model(c["model"].value)
            p = sample_positions(region, int(c["robots"].value), c["seed"].value)
            x0 = np.zeros((len(p), model.nx))
            x0[:] = (np.linalg.pinv(model.C) @ p.T).T  # the position states of a robot at rest
            K = int(c["iterations"].value)
            self.progress.max, self.progress.value = K, 0

            def step(k, _result):
                self.progress.value = k + 1

            with busy([c["run"]], self.message, f"running Algorithm 1: {len(p)} robots, {K} iterations …"):
                res = simulate_mpcc(model, x0, region, density=density, iterations=K,
                                    horizon=int(c["horizon"].value), backend="ipopt",
                                    progress=False, callback=step)
        except Exception as exc:  # noqa: BLE001 -- a dashboard shows what went wrong
            self.result = None
            self.explorer_box.children = ()
            self.animation_out.clear_output()
            set_message(self.message, str(exc))
            return None
        self.result = res
        s = res.summary()
        self.message.value = html.escape(
            f"M = {res.n_robots}, N = {s['horizon']}: H {s['initial_cost']:.5f} -> {s['final_cost']:.5f}, "
            f"{s['updates']} reference updates, {s['solver_failures']} solver failures, "
            f"max distance to centroid {s['max_distance_to_centroid']:.4f}")
        explorer = fleet_explorer(res, density=density)
        explorer.controls["k"].value = res.iterations
        explorer.update()
        self.explorer_box.children = (explorer.widget,)
        self.explorer = explorer
        from IPython.display import HTML, display

        with self.animation_out:
            self.animation_out.clear_output(wait=True)
            display(HTML(animate_fleet(res, density=density).to_jshtml()))
        return res
