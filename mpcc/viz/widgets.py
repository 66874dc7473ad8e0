"""Interactive panels (ipywidgets) for Algorithm 1 runs.

:func:`fleet_explorer` steps through a :class:`mpcc.FleetResult` with an
iteration slider: positions, Voronoi cells, centroids, references and each
robot's predicted MPC horizon at iteration k, next to the coverage cost H of
eq. (1) with the reference updates (Algorithm 1, line 9) marked.
:func:`rerun_panel` reruns Algorithm 1 with other initial positions, number of
robots, horizon or density.

Every panel is an object with ``.widget`` (display it) and ``.update()``
(redraw from the current widget values; what a notebook run under test calls
once).  No widget value raises: an invalid value shows a message in the panel.
"""

from __future__ import annotations

import html
from dataclasses import dataclass, field

import numpy as np

from .._optional import require


@dataclass
class Panel:
    """An ipywidgets panel: ``widget`` to display, ``update()`` to redraw."""

    widget: object
    """The ipywidgets container."""
    update: object
    """Callable redrawing the panel from its current values; never raises."""
    controls: dict = field(default_factory=dict)
    """The panel's input widgets by name (for scripted use and tests)."""
    message: object = None
    """HTML widget holding the last error message ('' when fine)."""
    state: dict = field(default_factory=dict)
    """Last outputs (e.g. the last FleetResult under ``"result"``)."""


def _show_figure(out, fig):
    import matplotlib.pyplot as plt
    from IPython.display import display

    with out:
        out.clear_output(wait=True)
        display(fig)
    plt.close(fig)


def set_message(widget, text, kind="error"):
    """Show ``text`` (plain text, escaped here) in an HTML widget; '' clears it."""
    color = {"error": "#b00020", "busy": "#555", "stale": "#8a6d00"}[kind]
    widget.value = "" if not text else (
        f"<span style='color:{color}'>{html.escape(text)}</span>")


class busy:
    """Context manager: while a panel runs, its buttons are disabled and its message says so.

    ipywidgets sends each change to the browser at once, so a person sees the
    disabled button and the "running" message during the run; both are
    restored afterwards, also when the run raises.
    """

    def __init__(self, buttons, message, text):
        self.buttons = list(buttons)
        self.message, self.text = message, text

    def __enter__(self):
        self.saved = [(b.description, b.disabled) for b in self.buttons]
        set_message(self.message, self.text, kind="busy")
        for b in self.buttons:
            b.description = "running…"
            b.disabled = True
        return self

    def __exit__(self, *exc):
        for b, (description, disabled) in zip(self.buttons, self.saved):
            b.description, b.disabled = description, disabled
        if self.message.value and self.text in html.unescape(self.message.value):
            set_message(self.message, "")
        return False


def mark_stale(controls, message, button_label):
    """When a control changes after an error, the message says the error was about older values."""

    def changed(_):
        if message.value and "#b00020" in message.value:
            set_message(message, f"settings changed: press '{button_label}' to run with them",
                         kind="stale")

    for ctl in controls:
        ctl.observe(changed, names="value")


def fleet_explorer(result, density=None):
    """Step through a fleet run with an iteration slider.

    Parameters
    ----------
    result : FleetResult
    density : callable, optional
        The run's density (for the centroids drawn with the cells).

    Returns
    -------
    Panel
        Controls ``"k"`` (IntSlider over 0..K), ``"predictions"`` and
        ``"references"`` (Checkboxes).
    """
    w = require("ipywidgets", "mpcc.viz.fleet_explorer")
    import matplotlib.pyplot as plt

    from .coverage import legend_below
    from .fleet import plot_cost_history, plot_snapshot

    K = result.iterations
    k_slider = w.IntSlider(value=min(1, K), min=0, max=K, step=1, description="iteration k",
                           continuous_update=False, layout=w.Layout(width="60%"))
    show_pred = w.Checkbox(value=True, description="predicted horizons")
    show_ref = w.Checkbox(value=True, description="references r_i")
    message = w.HTML("")
    info = w.HTML("")
    out = w.Output()

    def update(*_):
        try:
            k = int(k_slider.value)
            if not 0 <= k <= K:
                raise ValueError(f"k must be in [0, {K}], got {k}")
            fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4.3),
                                           gridspec_kw={"width_ratios": [1, 1.3]})
            plot_snapshot(result, k, ax=ax1, density=density, references=show_ref.value,
                          predictions=show_pred.value)
            legend_below(ax1, ncol=2)
            plot_cost_history(result, ax=ax2)
            ax2.axvline(k, color="0.2", lw=1, ls=":")
            ax2.plot([k], [result.costs[k]], "o", color="k", ms=5)
            fig.subplots_adjust(left=0.06, right=0.98, bottom=0.12, top=0.92, wspace=0.25)
            _show_figure(out, fig)
            rows = []
            if k < K:
                ok = result.success[k]
                rows.append(f"solves at k = {k}: {int(ok.sum())}/{ok.size} succeeded"
                            + ("" if ok.all() else f" (failed: robots {np.flatnonzero(~ok).tolist()})"))
                rows.append("gate after this iteration: "
                            + ("references updated" if result.updated[k] else "no update"))
            rows.append(f"H(p({k})) = {result.costs[k]:.6f}")
            info.value = "<br>".join(html.escape(r) for r in rows)
            set_message(message, "")
        except Exception as exc:  # noqa: BLE001 -- a panel shows errors, it does not raise
            set_message(message, f"cannot show iteration: {exc}")

    for c in (k_slider, show_pred, show_ref):
        c.observe(update, names="value")
    box = w.VBox([w.HBox([k_slider, show_pred, show_ref]), message, info, out])
    return Panel(widget=box, update=update, message=message,
                 controls={"k": k_slider, "predictions": show_pred, "references": show_ref})


def parse_positions(text):
    """Parse ``"x1, y1; x2, y2; ..."`` into an (M, 2) array.

    Raises
    ------
    ValueError
        Naming the bad entry.
    """
    rows = [r for r in str(text).replace("\n", ";").split(";") if r.strip()]
    if not rows:
        raise ValueError("no positions given (format: 'x1, y1; x2, y2; ...')")
    out = []
    for i, row in enumerate(rows):
        parts = [t for t in row.replace(",", " ").split() if t]
        if len(parts) != 2:
            raise ValueError(f"position {i} ({row.strip()!r}) must be two numbers 'x, y'")
        try:
            xy = [float(t) for t in parts]
        except ValueError:
            raise ValueError(f"position {i} ({row.strip()!r}) is not numeric") from None
        if not np.all(np.isfinite(xy)):
            raise ValueError(f"position {i} ({row.strip()!r}) is not finite")
        out.append(xy)
    return np.array(out)


DENSITIES = ("uniform", "bump at (0.7, 0.7)", "two bumps")
"""Densities offered by :func:`rerun_panel` (on the unit square)."""


def _density(name):
    from ..coverage.density import GaussianMixture

    if name == "uniform":
        return None
    if name == "bump at (0.7, 0.7)":
        return GaussianMixture([[0.7, 0.7]], [0.03 * np.eye(2)], [1.0])
    if name == "two bumps":
        return GaussianMixture([[0.25, 0.7], [0.75, 0.3]], [0.02 * np.eye(2)] * 2, [0.5, 0.5])
    raise ValueError(f"unknown density {name!r}; choose one of {DENSITIES}")


def _rerun_controls(positions, robots, horizon, iterations, density, seed):
    """The widgets of :func:`rerun_panel`, by name."""
    import ipywidgets as w

    text = "" if positions is None else "; ".join(
        f"{x:g}, {y:g}" for x, y in np.asarray(positions, float).reshape(-1, 2))
    return {
        "positions": w.Textarea(value=text, placeholder="x1, y1; x2, y2; ...  (empty: random)",
                                description="positions", layout=w.Layout(width="55%")),
        "robots": w.IntText(value=robots, description="robots"),
        "horizon": w.IntText(value=horizon, description="horizon N"),
        "iterations": w.IntText(value=iterations, description="iterations"),
        "seed": w.IntText(value=seed, description="seed"),
        "density": w.Dropdown(options=DENSITIES, value=density, description="density"),
        "run": w.Button(description="run Algorithm 1", button_style="primary"),
    }


def _rerun_inputs(c):
    """``(positions (M, 2), N, K, density)`` read from the controls ``c``; ``ValueError`` says what is wrong."""
    M = int(c["robots"].value)
    N = int(c["horizon"].value)
    K = int(c["iterations"].value)
    if not 1 <= N <= 60:
        raise ValueError(f"horizon must be in 1..60, got {N}")
    if not 0 <= K <= 500:
        raise ValueError(f"iterations must be in 0..500, got {K}")
    if c["positions"].value.strip():
        p = parse_positions(c["positions"].value)
    else:
        if not 1 <= M <= 50:
            raise ValueError(f"robots must be in 1..50, got {M}")
        rng = np.random.default_rng(int(c["seed"].value))
        p = rng.uniform(0.05, 0.95, (M, 2))
    return p, N, K, _density(c["density"].value)


def rerun_panel(positions=None, robots=4, horizon=20, iterations=40, density="uniform",
                backend="ipopt", seed=0, run=False):
    """Rerun Algorithm 1 (the paper's gate) on the unit square with bicycles (7) from other start data.

    Parameters
    ----------
    positions : (M, 2) array_like, optional
        Initial positions (zero heading and steering); None draws ``robots``
        positions at random (``seed``).
    robots : int
        Number of robots when positions are drawn.
    horizon, iterations : int
        MPC horizon N and iterations of Algorithm 1.
    density : str
        One of the keys of ``DENSITIES`` (``mpcc.viz.widgets``).
    backend : str
        MPC backend.  IPOPT by default: arbitrary start data reach problems
        the paper's run never poses, and on one of them (N = 8, a cold start
        from (0.087, 0.065) towards (0.122, 0.477)) fatrop 1.1.8 did not return
        at all; an interactive panel must not hang.
    seed : int
        Seed of the random positions.
    run : bool
        Run once immediately.

    Returns
    -------
    Panel
        Controls ``"positions"`` (Textarea; empty: random), ``"robots"``,
        ``"horizon"``, ``"iterations"``, ``"seed"`` (IntText), ``"density"``
        (Dropdown) and ``"run"`` (Button).  ``state["result"]`` holds the last
        FleetResult.
    """
    w = require("ipywidgets", "mpcc.viz.rerun_panel")
    import matplotlib.pyplot as plt

    from ..experiments.paper import PAPER_MPC_OPTIONS, paper_setup
    from ..fleet.simulate import simulate_mpcc
    from .fleet import plot_cost_history, plot_trajectories

    c = _rerun_controls(positions, robots, horizon, iterations, density, seed)
    message = w.HTML("")
    info = w.HTML("")
    out = w.Output()
    state = {}
    setup = paper_setup()

    def sync_robots(_=None):
        """With positions typed in, the number of robots is theirs (shown, not editable)."""
        text = c["positions"].value
        if not text.strip():
            c["robots"].disabled = False
            return
        try:
            c["robots"].value = len(parse_positions(text))
        except ValueError:
            pass  # reported when run
        c["robots"].disabled = True

    c["positions"].observe(sync_robots, names="value")
    sync_robots()

    def update(*_):
        try:
            p, N, K, dens = _rerun_inputs(c)
            x0 = np.hstack([p, np.zeros((len(p), 2))])
            with busy([c["run"]], message, f"running Algorithm 1: {len(p)} robots, {K} iterations, N = {N} …"):
                res = simulate_mpcc(setup.model, x0, setup.region, density=dens, iterations=K,
                                    horizon=N, backend=backend, progress=False,
                                    mpc_options=PAPER_MPC_OPTIONS, reference_update="gate")
        except Exception as exc:  # noqa: BLE001 -- invalid input (or a failed run) is a message
            state.pop("result", None)
            info.value = ""
            out.clear_output()
            set_message(message, str(exc))
            return
        state["result"] = res
        set_message(message, "")
        s = res.summary()
        info.value = html.escape(
            f"M = {res.n_robots}, N = {N}: H {s['initial_cost']:.5f} -> {s['final_cost']:.5f}, "
            f"{s['updates']} reference updates, {s['solver_failures']} solver failures, "
            f"max distance to centroid {s['max_distance_to_centroid']:.4f}")
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4.3))
        plot_trajectories(res, ax=ax1, density=dens)
        plot_cost_history(res, ax=ax2)
        fig.subplots_adjust(left=0.06, right=0.98, bottom=0.12, top=0.92, wspace=0.25)
        _show_figure(out, fig)

    c["run"].on_click(update)
    mark_stale([v for k, v in c.items() if k != "run"], message, c["run"].description)
    grid = w.VBox([c["positions"], w.HBox([c["robots"], c["seed"], c["density"]]),
                   w.HBox([c["horizon"], c["iterations"], c["run"]])])
    panel = Panel(widget=w.VBox([grid, message, info, out]), update=update, controls=c,
                  message=message, state=state)
    if run:
        update()
    return panel
