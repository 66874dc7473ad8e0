"""The public surface: the top-level names, the subpackages and the deprecated spellings.

The top level holds what a notebook needs (DESIGN.md's public names and the core of each
section); everything else lives in its subpackage, whose ``__all__`` is complete and whose
docstring lists its modules. A name that left the top level, and every synonym of one
spelling, still works for one release with a ``DeprecationWarning`` that names the new place.
"""

import importlib
import json
import pathlib
import re

import numpy as np
import pytest

import mpcc

ROOT = pathlib.Path(__file__).resolve().parents[1]

TOP_LEVEL = {
    # coverage (Section 2)
    "ConvexPolygon", "voronoi_cells", "GaussianMixture", "UniformDensity", "centroids", "coverage_cost",
    "partition", "lloyd", "check_proposition1", "TimeVaryingDensity", "MovingGaussianMixture",
    "buffered_voronoi_cells",
    # control (Sections 3-5)
    "Model", "Bicycle", "Unicycle", "DragDoubleIntegrator", "MPCOptions", "TrackingMPC", "closed_loop",
    "terminal_ingredients", "NotStabilizableError", "verify_terminal_set",
    # fleet (Algorithm 1)
    "simulate_mpcc", "Execution", "FleetResult",
    # experiments (Section 6, studies)
    "reproduce_paper", "paper_setup", "RunSpec", "sweep",
    # viz
    "plot_partition", "plot_cost", "plot_density", "plot_proposition1", "plot_terminal_set", "plot_closed_loop",
    "plot_snapshots", "plot_cost_history", "plot_trajectories", "animate_fleet",
}
# DESIGN.md's active-learning names, added to the top level by their own change
LEARNING = {"GPDensity", "ActiveLearning"}
SUBPACKAGES = ("coverage", "control", "fleet", "experiments", "viz")
DEPRECATED = sorted(set(mpcc._MOVED) | set(mpcc._SYNONYMS))


def test_the_top_level_is_the_notebook_surface():
    names = set(mpcc.__all__) - {"__version__"}
    assert names - LEARNING == TOP_LEVEL
    assert len(names) <= 42
    for name in names:
        assert getattr(mpcc, name) is not None


def test_every_top_level_name_belongs_to_its_subpackage():
    for name in sorted(set(mpcc.__all__) - {"__version__"}):
        sub = mpcc._EXPORTS[name].split(".")[0]
        package = importlib.import_module(f"mpcc.{sub}")
        if name != "sweep":   # mpcc.experiments.sweep is the module of that name
            assert name in package.__all__, f"mpcc.{name} is not in mpcc.{sub}.__all__"


@pytest.mark.parametrize("name", DEPRECATED)
def test_a_removed_name_warns_and_names_its_new_place(name):
    with pytest.warns(DeprecationWarning, match=rf"mpcc\.{name} is deprecated") as record:
        value = getattr(mpcc, name)
    message = str(record[0].message)
    if name in mpcc._MOVED:
        module = mpcc._MOVED[name]
        assert f"mpcc.{module}.{name}" in message
        assert value is getattr(importlib.import_module(f"mpcc.{module}"), name)
        sub = module.split(".")[0]
        assert name in importlib.import_module(f"mpcc.{sub}").__all__   # also mpcc.<sub>.<name>
    else:
        assert "mpcc.partition" in message
    assert name not in mpcc.__all__ and name not in dir(mpcc)


def test_the_brief_example_warns():
    with pytest.warns(DeprecationWarning, match=r"mpcc\.fleet\.workers\.WorkerPool"):
        pool = mpcc.WorkerPool
    from mpcc.fleet.workers import WorkerPool

    assert pool is WorkerPool


def test_unknown_names_are_attribute_errors():
    with pytest.raises(AttributeError, match="no_such_name"):
        mpcc.no_such_name  # noqa: B018
    with pytest.raises(AttributeError):
        mpcc.viz.no_such_plot  # noqa: B018


@pytest.mark.parametrize("sub", SUBPACKAGES)
def test_a_subpackage_lists_every_module_and_exports_its_all(sub):
    package = importlib.import_module(f"mpcc.{sub}")
    folder = ROOT / "mpcc" / sub
    modules = sorted(p.stem for p in folder.glob("*.py") if p.stem != "__init__")
    modules += sorted(p.name for p in folder.iterdir() if (p / "__init__.py").is_file())
    missing = [m for m in modules if f":mod:`.{m}`" not in package.__doc__]
    assert not missing, f"mpcc.{sub}'s docstring does not list {missing}"
    assert len(package.__all__) == len(set(package.__all__))
    for name in package.__all__:
        assert getattr(package, name) is not None, f"mpcc.{sub}.{name}"


def test_partition_synonyms_warn_and_agree():
    Q = mpcc.ConvexPolygon.box(0, 0, 1, 1)
    p = np.random.default_rng(0).random((7, 2))
    part = mpcc.partition(p, Q)
    from mpcc.coverage import cost

    with pytest.warns(DeprecationWarning, match=r"partition\(positions, region, density\)\.masses"):
        masses = cost.cell_masses(p, Q)
    with pytest.warns(DeprecationWarning, match="partition"):
        mom = cost.cell_moments(p, Q)
    np.testing.assert_array_equal(masses, part.masses)
    np.testing.assert_allclose(mom.first, part.masses[:, None] * (part.centroids - p), atol=1e-15)
    np.testing.assert_array_equal(mom.second, part.cell_costs)


@pytest.mark.parametrize("method, function", [("plot_snapshots", "plot_snapshots"),
                                              ("plot_cost_history", "plot_cost_history"),
                                              ("plot_trajectories", "plot_trajectories"),
                                              ("plot_speed", "viz.plot_speed")])
def test_result_plot_methods_warn_and_draw_what_the_function_draws(method, function, lloyd_result):
    import matplotlib.pyplot as plt

    res = lloyd_result(M=3, K=3)
    k = res.iterations
    kwargs = {"iterations": (0, k)} if method == "plot_snapshots" else {}
    with pytest.warns(DeprecationWarning, match=rf"FleetResult\.{method} .* mpcc\.{function}"):
        got = getattr(res, method)(**kwargs)
    import operator

    want = operator.attrgetter(function)(mpcc)(res, **kwargs)
    assert type(got) is type(want)
    plt.close("all")


# a deprecated spelling used in the repository's own notebooks, docs or examples
# (FleetResult.animate is public, DESIGN.md; its plot_* methods are deprecated)
_OLD = re.compile(r"\bmpcc\.(" + "|".join(DEPRECATED) + r")\b|"
                  r"\.(plot_snapshots|plot_cost_history|plot_trajectories|plot_speed)\(")
_FROM = re.compile(r"from mpcc import \(?([^)\n]*(?:\n[^)\n]*)*?)\)?\n")


def _sources():
    for path in sorted(ROOT.glob("notebooks/*.ipynb")) + sorted(ROOT.glob("app/*.ipynb")):
        cells = json.loads(path.read_text())["cells"]
        yield path, "\n".join("".join(c["source"]) for c in cells)
    for pattern in ("README.md", "docs/**/*.md", "benchmarks/*.py", "tests/**/*.py"):
        for path in sorted(ROOT.glob(pattern)):
            if path.name != "test_public_surface.py" and "_build" not in path.parts:
                yield path, path.read_text()


def test_the_repository_uses_no_deprecated_spelling():
    found = []
    for path, text in _sources():
        for m in _OLD.finditer(text):
            if not m.group(0).startswith(".") or "tests" not in path.parts and re.search(r"(result|res|fleet|run|after|paper\[[^]]*\])\s*$",
                                                           text[max(0, m.start() - 30):m.start()]):
                found.append(f"{path.relative_to(ROOT)}: {m.group(0)}")
        for m in _FROM.finditer(text):
            names = set(re.findall(r"\w+", m.group(1)))
            found += [f"{path.relative_to(ROOT)}: from mpcc import {n}" for n in sorted(names & set(DEPRECATED))]
    assert not found, found
