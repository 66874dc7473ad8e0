"""Every notebook, Run All in a real JupyterLab: figures shown, no error, widgets rendered.

Screenshots of each notebook after Run All go to ``results/browser/``.
"""

from __future__ import annotations

import pytest

from _lab import (BAD_TEXT, FIGURE_AS_TEXT, NOTEBOOKS, STDERR, WIDGET_VIEW, displays_panel,
                  expects_figure, _code)

ALL = sorted(p.name for p in NOTEBOOKS.glob("*.ipynb"))
#: notebooks whose live page the interaction tests (test_panels.py) use afterwards
KEEP = {"04_mpc_tuning.ipynb", "05_bicycle_fleet.ipynb"}


def test_rule_for_figure_cells():
    """The rule that decides which cells must show an image, on cells of known kind."""
    cell = lambda src, tags=(): {"cell_type": "code", "source": src, "metadata": {"tags": list(tags)}}
    assert expects_figure(cell("fig, ax = plt.subplots()\nax.plot([1, 2])"))
    assert expects_figure(cell("mpcc.plot_partition(p0, square, labels=True);"))
    assert expects_figure(cell("fig1, fig2, fig3 = fleet_plots.paper_figures(result)"))
    assert expects_figure(cell("panel = P()\npanel.update()\npanel.widget"))
    assert expects_figure(cell("x = 1", tags=["figure"]))
    assert not expects_figure(cell("plt.subplots()", tags=["no-figure"]))
    assert not expects_figure(cell("print(plot_count)\n# plt.subplots() in a comment"))
    assert not expects_figure(cell("panel.widget"))  # shown but not drawn by this cell
    assert not displays_panel("panel.update()\nprint(panel.message.value)")


@pytest.mark.parametrize("name", ALL)
def test_run_all(executed, name):
    nb = executed(name)
    try:
        cells = nb.dom_cells()
        assert cells.count() == len(nb.cells), "the page shows another number of cells than the file holds"
        errors = [i for i in range(len(nb.cells)) if cells.nth(i).locator(STDERR).count()]
        assert not errors, f"stderr/traceback in cells {errors}: " + "\n".join(
            cells.nth(i).locator(STDERR).first.inner_text()[:1500] for i in errors[:2])
        text = nb.text()
        for bad in BAD_TEXT:
            assert bad not in text, f"{bad!r} shown in the notebook"
        as_text = FIGURE_AS_TEXT.findall(text)
        assert not as_text, f"figures printed as text (non-interactive backend): {as_text[:3]}"

        wanted = [i for i, c in enumerate(nb.cells) if c["cell_type"] == "code" and expects_figure(c)]
        missing = [i for i in wanted if nb.images(i).count() == 0]
        assert not missing, f"cells {missing} should show a figure and show none"
        total = nb.page.locator(".jp-NotebookPanel:not(.lm-mod-hidden) .jp-OutputArea-output img").count()
        assert total >= len(wanted)
        print(f"{name}: {total} images, {len(wanted)} figure cells, Run All {executed.times[name]:.0f} s")

        # every widget output is a rendered view (not the "Loading widget..." placeholder)
        panels = [i for i, c in enumerate(nb.cells) if c["cell_type"] == "code" and _code(c).strip()
                  .splitlines()[-1].strip().endswith(".widget")]
        for i in panels:
            views = cells.nth(i).locator(WIDGET_VIEW)
            assert views.count() >= 1, f"cell {i} displays a widget and shows no widget view"
            assert views.first.locator(".widget-label, button, input, select, img").count() >= 1, \
                f"cell {i}: widget view has no controls"
        severe = [m for m in nb.console if "widget" in m.lower() or "pageerror" in m]
        assert not severe, f"browser console: {severe[:5]}"
    finally:
        if name not in KEEP:
            executed.release(name)
