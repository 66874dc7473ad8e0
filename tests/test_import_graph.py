"""The import graph of the package: layers that point one way, no cycles, no reaching in.

Every module under ``mpcc/`` is parsed with ``ast`` (function-local imports included, since a
lazy import is still a dependency) and checked for

* the layering ``coverage <- control <- fleet <- experiments <- viz, examples <- cli``: a module imports
  only from its own layer or the ones below (private top-level modules such as ``_validate``
  sit at the bottom);
* no cycle between modules;
* no ``import mpcc`` (or ``from mpcc import ...``, or ``from .. import Name``) inside the
  package: a module imports what it uses from the module that defines it;
* no private name (``_x``) imported from another module: what another module needs is public.

``ALLOWED`` lists the violations that remain, each with the change that owns its fix; the
test fails when one of them is fixed and still listed, so the list only shrinks.

Run ``python tests/test_import_graph.py [ROOT]`` for a report of a checkout.
"""

from __future__ import annotations

import ast
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]

LAYERS = {"coverage": 1, "control": 2, "fleet": 3, "experiments": 4, "viz": 5, "examples": 5, "cli": 6,
          "__main__": 7}
"""Layer of each top-level part of ``mpcc``; private modules (``_validate``, ...) are layer 0.
The shipped examples (run specs, a model factory) sit beside viz: user content, read by the CLI."""

ALLOWED = {
    # (rule, importer, imported): who removes it
    ("layer", "mpcc.fleet.result", "mpcc.viz.fleet"):
        "hygiene: the deprecated FleetResult.plot_* shims (plot_speed too); removed with them in the next release",
    ("layer", "mpcc.fleet.result", "mpcc.viz.animation"):
        "public: FleetResult.animate (DESIGN.md) calls viz's animate_fleet, imported when it is called",
    ("import mpcc", "mpcc.experiments.spec", "mpcc"):
        "package (mpcc/experiments/spec.py): the spec resolves names through the facade",
    ("private", "mpcc.experiments.sweep", "mpcc.experiments.spec._read_toml"):
        "package (mpcc/experiments/spec.py): read_toml is not public yet",
    ("private", "mpcc.examples", "mpcc.experiments.spec._toml"):
        "package (mpcc/experiments/spec.py): the TOML reader is not public yet",
}


def _modules(root):
    """``{dotted name: (path, is_package)}`` of every module under ``root/mpcc``."""
    out = {}
    for path in sorted((root / "mpcc").rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        package = parts[-1] == "__init__"
        if package:
            parts = parts[:-1]
        out[".".join(parts)] = (path, package)
    return out


def _absolute(module, package, node):
    """The dotted module an ``ImportFrom`` node names, resolved against ``module``."""
    if node.level == 0:
        return node.module
    base = module.split(".")
    if not package:
        base = base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports(root=ROOT):
    """Every import inside ``mpcc``: a list of ``(importer, imported module, name or None, line)``."""
    modules = _modules(root)
    found = []
    for module, (path, package) in modules.items():
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name == "mpcc" or alias.name.startswith("mpcc."):
                        bound = alias.asname is None and "." in alias.name   # `import mpcc.x` binds mpcc
                        found.append((module, "mpcc" if bound else alias.name, None, node.lineno))
            elif isinstance(node, ast.ImportFrom):
                target = _absolute(module, package, node)
                if target and (target == "mpcc" or target.startswith("mpcc.")):
                    for alias in node.names:
                        sub = f"{target}.{alias.name}"
                        if sub in modules:
                            found.append((module, sub, None, node.lineno))
                        else:
                            found.append((module, target, alias.name, node.lineno))
    return modules, found


def _layer(module):
    part = module.split(".")[1] if "." in module else module
    if part.startswith("_") and part != "__main__":
        return 0
    if part not in LAYERS:
        raise AssertionError(f"{module}: mpcc.{part} has no layer; add it to LAYERS in {__file__}")
    return LAYERS[part]


def _cycles(modules, edges):
    """Strongly connected components with more than one module (Tarjan, iterative)."""
    graph = {m: sorted({b for a, b in edges if a == m and b in modules and b != m}) for m in modules}
    index, low, stack, on, comps, counter = {}, {}, [], set(), [], [0]
    for start in modules:
        if start in index:
            continue
        work = [(start, 0)]
        while work:
            v, i = work.pop()
            if i == 0:
                index[v] = low[v] = counter[0]
                counter[0] += 1
                stack.append(v)
                on.add(v)
            if i < len(graph[v]):
                work.append((v, i + 1))
                w = graph[v][i]
                if w not in index:
                    work.append((w, 0))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    comps.append(sorted(comp))
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[v])
    return comps


def violations(root=ROOT):
    """``{(rule, importer, imported): [lines]}`` of every broken rule in the checkout at ``root``."""
    modules, found = imports(root)
    out = {}

    def add(key, line):
        out.setdefault(key, []).append(line)

    edges = set()
    for importer, target, name, line in found:
        if target == "mpcc" and (name is None or f"mpcc.{name}" not in modules):
            add(("import mpcc", importer, "mpcc"), line)
            continue
        edges.add((importer, target))
        if _layer(target) > _layer(importer):
            add(("layer", importer, target), line)
        if name and name.startswith("_") and not name.startswith("__") and target != importer:
            add(("private", importer, f"{target}.{name}"), line)
    # a cycle is allowed by naming the one edge whose removal breaks it
    layer_allowed = {(a, b) for rule, a, b in ALLOWED if rule == "layer"}
    cycle_allowed = {(a, b) for rule, a, b in ALLOWED if rule == "cycle"}
    in_cycle = {(a, b) for comp in _cycles(modules, edges - layer_allowed)
                for a, b in edges if a in comp and b in comp}
    for a, b in sorted(in_cycle & cycle_allowed):
        add(("cycle", a, b), 0)
    for comp in _cycles(modules, edges - layer_allowed - cycle_allowed):
        for a, b in sorted(edges):
            if a in comp and b in comp:
                add(("cycle", a, b), 0)
    return out


def test_the_layers_point_one_way_and_nothing_reaches_in():
    found = violations()
    new = {k: v for k, v in found.items() if k not in ALLOWED}
    assert not new, "\n".join(
        f"{rule}: {a} -> {b} (lines {lines})" + (" -- import the public name instead" if rule == "private" else "")
        for (rule, a, b), lines in sorted(new.items()))


def test_the_allow_list_only_shrinks():
    found = violations()
    fixed = [f"{k}: {owner}" for k, owner in ALLOWED.items() if k not in found]
    assert not fixed, "fixed, remove from ALLOWED: " + "; ".join(fixed)


def test_the_checker_sees_what_it_checks(tmp_path):
    # a miniature package with one of each violation, function-local imports included
    pkg = tmp_path / "mpcc"
    for sub in ("coverage", "fleet", "viz"):
        (pkg / sub).mkdir(parents=True)
        (pkg / sub / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "coverage" / "geometry.py").write_text("def f():\n    from ..fleet.run import g\n")
    (pkg / "fleet" / "run.py").write_text("from ..coverage.geometry import _hidden\n"
                                          "def g():\n    import mpcc\n    from ..viz import plots\n")
    (pkg / "viz" / "plots.py").write_text("from ..fleet import run\n")
    found = violations(tmp_path)
    assert ("layer", "mpcc.coverage.geometry", "mpcc.fleet.run") in found
    assert ("layer", "mpcc.fleet.run", "mpcc.viz.plots") in found
    assert ("private", "mpcc.fleet.run", "mpcc.coverage.geometry._hidden") in found
    assert ("import mpcc", "mpcc.fleet.run", "mpcc") in found
    assert ("cycle", "mpcc.coverage.geometry", "mpcc.fleet.run") in found
    assert ("cycle", "mpcc.fleet.run", "mpcc.viz.plots") in found


def report(root=ROOT):
    """A plain-text summary: the violations by rule, and the cycles (allow-list ignored)."""
    modules, found = imports(root)
    edges = {(a, b) for a, b, _, _ in found if b != "mpcc"}
    lines = [f"{len(modules)} modules, {len(found)} imports inside mpcc"]
    by_rule = {}
    for (rule, a, b), ls in sorted(violations(root).items()):
        by_rule.setdefault(rule, []).append(f"  {a} -> {b} (lines {ls})")
    for rule, items in sorted(by_rule.items()):
        lines += [f"{rule}: {len(items)}"] + items
    cycles = _cycles(modules, edges)
    lines.append(f"file cycles (every edge counted): {len(cycles)}")
    lines += [f"  {' <-> '.join(c)}" for c in cycles]
    pkg = {(a.split(".")[1], b.split(".")[1]) for a, b in edges if a.count(".") and b.count(".")}
    pkg = {(a, b) for a, b in pkg if a != b and not a.startswith("_") and not b.startswith("_")}
    order = sorted({p for e in pkg for p in e}, key=lambda p: LAYERS.get(p, 0))
    graph = {p: sorted({b for a, b in pkg if a == p}) for p in order}
    lines.append("package cycles: " + (", ".join(" <-> ".join(c) for c in _cycles(graph, pkg)) or "none"))
    return "\n".join(lines)


if __name__ == "__main__":
    print(report(pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT))
