"""Plots and an ipywidgets tuning panel for one robot under the tracking MPC (4).

Used by ``notebooks/04_mpc_tuning.ipynb``.  Every plot function takes ``ax=None``
and returns the Axes; nothing calls ``plt.show()``.  The panel
(:class:`MPCTuningPanel`) rebuilds a :class:`mpcc.TrackingMPC` from its controls,
runs a closed loop and redraws; an invalid setting shows a message in the panel
instead of raising, so it also runs non-interactively (call ``update()`` once).
"""

from __future__ import annotations

import html

import numpy as np

from .._optional import require
from ..control.mpc import ClosedLoop, TrackingMPC, closed_loop
from ._axes import closed, new_axes

__all__ = ["MPCTuningPanel", "plot_closed_loop", "plot_margins", "plot_solve_times"]


def _region_outline(ax, model):
    """Shade the region the model was constrained to by ``with_region`` (if any)."""
    region = getattr(model, "region", None)
    if region is None:
        return
    v = closed(region.vertices)
    ax.fill(v[:, 0], v[:, 1], facecolor="0.95", edgecolor="k", lw=1, zorder=0)


def plot_closed_loop(result, model, predictions_every=5, ax=None):
    """Applied trajectory, predicted trajectories and artificial references r_bar.

    Parameters
    ----------
    result : ClosedLoop
    model : Model
    predictions_every : int
        Draw the predicted trajectory ``x_pred`` of every n-th solve.
    ax : matplotlib Axes, optional

    Returns
    -------
    Axes
    """
    if not isinstance(result, ClosedLoop):
        raise ValueError("result must be a ClosedLoop (from mpcc.closed_loop)")
    ax = new_axes(ax, (5, 5))
    _region_outline(ax, model)
    C = model.C
    for k, sol in enumerate(result.solutions):
        if predictions_every and k % int(predictions_every) == 0:
            p = sol.x_pred @ C.T
            # drawn above the applied path (zorder), else the first steps, where the two
            # coincide, hide the prediction entirely
            ax.plot(p[:, 0], p[:, 1], "--", color="tab:orange", lw=1.3, alpha=0.95, zorder=4,
                    label="predicted" if k == 0 else None)
    pos = result.states @ C.T
    ax.plot(pos[:, 0], pos[:, 1], "-o", color="tab:blue", ms=2.5, lw=2.4, alpha=0.55, zorder=3,
            label="applied")
    rb = np.array([s.r_bar for s in result.solutions])
    ax.plot(rb[:, 0], rb[:, 1], "x", color="tab:green", ms=4, label="r_bar")
    ax.plot(*result.reference, "*", color="tab:red", ms=12, label="reference r")
    ax.set_aspect("equal")
    ax.set_xlabel("p_x")
    ax.set_ylabel("p_y")
    from .coverage import legend_below

    legend_below(ax, ncol=4)  # under the axes: never over the region or the paths
    return ax


def plot_margins(result, model, ax=None):
    """Smallest constraint slack ``min_j (b_j - a_j' z)`` of the applied states and inputs.

    Negative would be a violation.

    Parameters
    ----------
    result : ClosedLoop
    model : Model
        The robot's model (its constraint rows).
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib Axes
    """
    ax = new_axes(ax, (5, 5))
    xs, us = result.margins(model)
    ax.plot(np.arange(len(xs)), xs, label="state margin")
    ax.plot(np.arange(len(us)), us, label="input margin")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel("step k")
    ax.set_ylabel("min slack")
    ax.legend(fontsize=8)
    return ax


def plot_solve_times(results, ax=None):
    """Per-step solve times [ms] of several closed loops, on a log scale.

    Parameters
    ----------
    results : dict of str -> ClosedLoop
        Closed loops by label (e.g. by backend).
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib Axes
    """
    ax = new_axes(ax, (5, 5))
    for label, res in results.items():
        t = res.solve_times * 1e3
        ax.plot(np.arange(len(t)), t, ".-", lw=0.8, label=f"{label} (median {np.median(t):.2f} ms)")
    ax.set_yscale("log")
    ax.set_xlabel("step k")
    ax.set_ylabel("solve time [ms]")
    ax.legend(fontsize=8)
    return ax


class MPCTuningPanel:
    """Sliders and menus for horizon, weights, target cost, terminal set and solver.

    Parameters
    ----------
    model : Model
        Robot with its region (``Bicycle().with_region(square)``).
    x0 : (nx,) array_like
    reference : (p,) array_like
    steps : int
        Closed-loop steps per update.

    Attributes
    ----------
    widget : ipywidgets.VBox
        Display this in a notebook.
    message : ipywidgets.HTML
        Shows the outcome or what is wrong with the settings.
    result : ClosedLoop or None
        The last closed loop run.
    """

    def __init__(self, model, x0, reference, steps=40):
        w = require("ipywidgets", "mpcc.viz.MPCTuningPanel")

        self.model, self.x0 = model, np.asarray(x0, dtype=float)
        self.steps = int(steps)
        self.result = None
        style = {"description_width": "110px"}
        self.horizon = w.IntSlider(value=20, min=1, max=40, description="horizon N", style=style)
        self.q_pos = w.FloatLogSlider(value=10.0, base=10, min=-2, max=3, description="Q position", style=style)
        self.r_weight = w.FloatLogSlider(value=0.1, base=10, min=-3, max=2, description="R", style=style)
        self.target_weight = w.FloatLogSlider(value=100.0, base=10, min=-1, max=4, description="target weight",
                                              style=style)
        self.target_cost = w.Dropdown(options=["norm", "quadratic"], value="norm", description="target cost",
                                      style=style)
        self.terminal = w.Dropdown(options=["steady-state", "none"], value="steady-state",
                                   description="terminal", style=style)
        self.backend = w.Dropdown(options=["ipopt", "fatrop"], value="ipopt", description="solver", style=style)
        self.reference = w.Text(value=", ".join(f"{v:g}" for v in np.asarray(reference, dtype=float)),
                                description="reference", style=style)
        self.run = w.Button(description="run")
        self.message = w.HTML()
        self.output = w.Output()
        self.run.on_click(lambda _: self.update())
        controls = [self.horizon, self.q_pos, self.r_weight, self.target_weight, self.target_cost,
                    self.terminal, self.backend, self.reference]
        from .widgets import mark_stale

        mark_stale(controls, self.message, self.run.description)
        self.widget = w.VBox([w.HBox([w.VBox(controls[:5]), w.VBox(controls[5:] + [self.run])]),
                              self.message, self.output])

    def parse_reference(self, text):
        """The reference typed in ``text`` as a (p,) array.

        Parameters
        ----------
        text : str
            p numbers separated by commas, e.g. ``"0.7, 0.4"``.

        Raises
        ------
        ValueError
            Unless it is p finite numbers separated by commas, within one
            diameter of the model's region (farther ones are typos, and would
            squash the plot to a strip; a reference a little outside is fine:
            the MPC parks at the closest admissible point).
        """
        p = self.model.C.shape[0]
        parts = [t.strip() for t in str(text).split(",")]
        try:
            r = np.array([float(t) for t in parts])
        except ValueError:
            raise ValueError(f"reference must be {p} numbers separated by a comma, got {text!r}") from None
        if r.shape != (p,):
            raise ValueError(f"reference must be {p} numbers separated by a comma, got {len(r)} in {text!r}")
        if not np.all(np.isfinite(r)):
            raise ValueError(f"reference must be finite, got {text!r}")
        region = getattr(self.model, "region", None)
        if region is not None and p == 2:
            xmin, ymin, xmax, ymax = region.bounds
            d = float(np.hypot(xmax - xmin, ymax - ymin))
            lo, hi = np.array([xmin, ymin]) - d, np.array([xmax, ymax]) + d
            if np.any(r < lo) or np.any(r > hi):
                raise ValueError(
                    f"reference ({', '.join(f'{v:g}' for v in r)}) is far outside the region "
                    f"(x in [{xmin:g}, {xmax:g}], y in [{ymin:g}, {ymax:g}]); "
                    f"give one within [{lo[0]:g}, {hi[0]:g}] x [{lo[1]:g}, {hi[1]:g}]")
        return r

    def settings(self):
        """The TrackingMPC keyword arguments the controls describe."""
        nx, nu = self.model.nx, self.model.nu
        C = self.model.C
        Q = 0.01 * np.eye(nx) + (self.q_pos.value - 0.01) * C.T @ C
        return dict(horizon=int(self.horizon.value), Q=Q, R=self.r_weight.value * np.eye(nu),
                    target_weight=float(self.target_weight.value), target_cost=self.target_cost.value,
                    terminal=self.terminal.value, backend=self.backend.value)

    def update(self):
        """Rebuild the MPC, run the closed loop and redraw; never raises on bad settings."""
        import matplotlib.pyplot as plt

        from .widgets import busy, set_message

        try:
            reference = self.parse_reference(self.reference.value)
            with busy([self.run], self.message, f"running the closed loop ({self.steps} steps) …"):
                mpc = TrackingMPC(self.model, **self.settings())
                self.result = closed_loop(mpc, self.x0, reference, self.steps)
        except ValueError as exc:
            self.result = None
            self.output.clear_output()
            set_message(self.message, f"Invalid setting: {exc}")
            return None
        res = self.result
        reach = res.steps_to_reach()
        xs, us = res.margins(self.model)
        st = self.settings()
        self.message.value = html.escape(
                              f"N = {st['horizon']}, {st['target_cost']} target cost, {st['terminal']} terminal, "
                              f"{st['backend']}, reference ({', '.join(f'{v:g}' for v in res.reference)}): "
                              f"{int(res.success.sum())}/{len(res.success)} solves succeeded; "
                              f"steps to reach (1e-3): {reach}; final distance {res.distances[-1]:.2e}; "
                              f"worst margins: state {xs.min():.2e}, input {us.min():.2e}; "
                              f"median solve {1e3 * np.median(res.solve_times):.2f} ms")
        self.output.clear_output(wait=True)
        with self.output:
            fig, axes = plt.subplots(1, 2, figsize=(10, 4.5))
            plot_closed_loop(res, self.model, ax=axes[0])
            plot_margins(res, self.model, ax=axes[1])
            from IPython.display import display

            display(fig)
        plt.close(fig)
        return res
