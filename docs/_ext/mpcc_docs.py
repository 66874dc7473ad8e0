"""Build-time pages of the mpcc documentation: the API reference and the benchmark table.

Both are generated when Sphinx reads its configuration (before autosummary runs), into files that
are not committed:

* ``api/<group>.rst``: one page per section of the paper (coverage, control, fleet, experiments,
  viz), listing every name of ``mpcc.__all__`` as ``mpcc.<Name>`` and then the rest of
  ``mpcc.<group>.__all__`` as ``mpcc.<group>.<Name>`` (autosummary tables whose stub
  pages autodoc and numpydoc fill from the docstrings).  The group of a name is the first package
  under ``mpcc`` of the module that defines it, so the page set follows the code, not a list kept
  by hand; a public name that fits no group fails the build.
* ``_generated/run_specs.md``: the run-spec and sweep schema, from ``mpcc.experiments.schema``
  (the same source as ``python -m mpcc run --help``).
* ``_generated/bench.md``: the table of ``results/bench/bench.json`` (the ``targets`` that
  ``make bench`` gathers), or a note saying that there is no such file yet.  Never numbers of its
  own.
"""

from __future__ import annotations

import inspect
import json
import math
import os
import pathlib
import re

try:  # importable without Sphinx too (the unit tests of the table and the grouping)
    from sphinx.errors import ConfigError
    from sphinx.util import logging

    logger = logging.getLogger(__name__)
except ImportError:  # pragma: no cover - only without the docs extra
    import logging

    ConfigError = ValueError
    logger = logging.getLogger(__name__)

DOCS = pathlib.Path(__file__).resolve().parent.parent
ROOT = DOCS.parent

# group -> (title, one-line description); the order is the paper's
GROUPS = {
    "coverage": ("Coverage (Section 2)",
                 ("Exact Voronoi geometry on convex regions, densities, the coverage cost H of eq. (1), "
                  "Lloyd descent and the conditions of Proposition 1.")),
    "control": ("Control (Sections 3-5)",
                ("Robot models (eq. (2), (3), the bicycle (7)), the tracking MPC of problem (4) and its "
                 "options, and the terminal ingredients of Lemma 4 and Algorithm 2.")),
    "fleet": ("Fleet (Algorithm 1)",
              "The reference gate of Algorithm 1, the fleet simulation and its result."),
    "experiments": ("Experiments (Section 6, sweeps)",
                    "The paper's Section 6 experiment, run specifications and sweeps."),
    "viz": ("Visualisation",
            "Plots (each takes ``ax=None`` and returns the Axes), widgets and animations."),
}

# Modules of the flat layout (before the split into subpackages) -> group.
FLAT = {
    "geometry": "coverage", "density": "coverage", "coverage": "coverage", "proposition1": "coverage",
    "models": "control", "terminal": "control", "mpc": "control", "_ocp": "control",
    "fleet": "fleet", "paper": "experiments",
    "plotting": "viz", "fleet_plots": "viz", "widgets": "viz", "widgets_mpc": "viz",
}
# In the flat layout the plots lived beside the code they draw.
FLAT_PLOTS = ("plot_",)


def _defining_module(name):
    """Dotted path below ``mpcc`` of the module that defines ``mpcc.<name>``."""
    import mpcc

    exports = getattr(mpcc, "_EXPORTS", {})
    obj = getattr(mpcc, name)
    module = getattr(obj, "__module__", None)
    if not (isinstance(module, str) and module.startswith("mpcc.")) and name in exports:
        module = str(exports[name])
    if not isinstance(module, str):
        raise ConfigError(f"mpcc.{name}: cannot tell which module defines it")
    module = module.removeprefix("mpcc.").lstrip(".")
    return module


def group_of(name):
    """``(group, subsection)`` of a public name; raises ConfigError when none fits."""
    module = _defining_module(name)
    parts = module.split(".")
    if parts[0] in GROUPS and len(parts) > 1:
        return parts[0], parts[1]
    if len(parts) == 1 and parts[0] in FLAT:
        if name.startswith(FLAT_PLOTS):
            return "viz", parts[0]
        return FLAT[parts[0]], parts[0]
    if parts[0] in GROUPS:
        return parts[0], ""
    raise ConfigError(
        f"mpcc.{name} is defined in mpcc.{module}, which belongs to no section of the API reference "
        f"({', '.join(GROUPS)}); add its package to GROUPS in docs/_ext/mpcc_docs.py")


def public_names():
    import mpcc

    return sorted(n for n in mpcc.__all__ if not n.startswith("_"))


def subpackage_names(group):
    """Public names of ``mpcc.<group>`` that are not at the top level (``mpcc.<group>.__all__``)."""
    import importlib

    import mpcc

    module = importlib.import_module(f"mpcc.{group}")
    return sorted(n for n in getattr(module, "__all__", ()) if n not in mpcc.__all__)


def write_api_pages(outdir=DOCS / "api"):
    """Write ``api/<group>.rst`` for every group; returns {group: [top-level names]}.

    A page lists the group's top-level names (``mpcc.<Name>``, by defining module) and then the
    rest of its subpackage (``mpcc.<group>.<Name>``).
    """
    outdir = pathlib.Path(outdir)
    outdir.mkdir(exist_ok=True)
    table = {g: {} for g in GROUPS}
    for name in public_names():
        group, sub = group_of(name)
        table[group].setdefault(sub, []).append(name)
    stubs = set()
    for group, (title, blurb) in GROUPS.items():
        lines = [".. This page is generated by docs/_ext/mpcc_docs.py at build time; do not edit.", "",
                 title, "=" * len(title), "", blurb, "", ".. currentmodule:: mpcc", ""]
        subs = table[group]
        if not subs:
            lines += ["No public names yet.", ""]
        for sub in sorted(subs):
            if sub:
                heading = sub.replace("_", " ")
                lines += [heading, "-" * len(heading), ""]
            lines += [".. autosummary::", "   :toctree: generated", "   :nosignatures:", ""]
            lines += [f"   {name}" for name in subs[sub]] + [""]
            stubs.update(f"mpcc.{name}" for name in subs[sub])
        rest = subpackage_names(group)
        if rest:
            heading = f"More in mpcc.{group}"
            lines += [heading, "-" * len(heading), "",
                      f"Importable from ``mpcc.{group}`` (not from the top level).", "",
                      f".. currentmodule:: mpcc.{group}", "",
                      ".. autosummary::", "   :toctree: generated", "   :nosignatures:", ""]
            lines += [f"   {name}" for name in rest] + [""]
            stubs.update(f"mpcc.{group}.{name}" for name in rest)
        text = "\n".join(lines)
        path = outdir / f"{group}.rst"
        if not path.exists() or path.read_text() != text:   # unchanged pages keep their mtime
            path.write_text(text)
    # stub pages of names that are gone (renamed, removed, moved) would fail the build: drop them
    for stub in (outdir / "generated").glob("mpcc.*.rst"):
        if stub.stem not in stubs:
            stub.unlink()
    return {g: sorted(n for names in table[g].values() for n in names) for g in GROUPS}


# ---------------------------------------------------------------- benchmarks
def _fmt(value):
    if isinstance(value, bool):
        return "yes" if value else "**no**"
    if isinstance(value, float):
        if not math.isfinite(value):
            return str(value)
        return f"{value:.4g}"
    if isinstance(value, (list, tuple)):
        return ", ".join(_fmt(v) for v in value) if value else "none"
    if value is None:
        return "n/a"
    if isinstance(value, dict):
        return "; ".join(f"{k} = {_fmt(v)}" for k, v in value.items())
    return str(value).replace("|", "\\|")


def bench_markdown(path):
    """The Markdown of the benchmark table for ``bench.json`` at ``path`` (or the 'run make bench' note)."""
    path = pathlib.Path(path)
    full = path.resolve()
    shown = full.relative_to(ROOT) if full.is_relative_to(ROOT) else full
    if not path.is_file():
        return (f":::{{note}}\nNo benchmark results in this build: `{shown}` does not exist.\n"
                f"Run `make bench` (it writes that file), then `make docs` again.\n:::\n")
    try:
        report = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{shown} is not valid JSON: {exc}") from exc
    if not isinstance(report, dict):
        raise ConfigError(f"{shown}: expected a JSON object at the top level")
    out = [f"Figures of `{shown}`, written by `make bench` on {report.get('date', 'an unknown date')}."]
    machine = report.get("machine")
    if machine:
        out.append(f"Machine: {_fmt(machine)}.")
    if report.get("quick"):
        out += ["", (":::{warning}\nThis file comes from a quick run (`MPCC_FAST=1`): smoke-test figures, "
                     "not comparable with the goals.\n:::")]
    targets = report.get("targets") or {}
    out.append("")
    if not targets:
        out.append("The file holds no `targets` table.")
    else:
        out += ["| target | measured | goal | met | details |", "|---|---|---|---|---|"]
        for name, fig in targets.items():
            fig = fig if isinstance(fig, dict) else {"measured": fig}
            rest = {k: v for k, v in fig.items() if k not in ("measured", "target", "met")}
            out.append(f"| `{name}` | {_fmt(fig.get('measured', ''))} | {_fmt(fig.get('target', ''))} "
                       f"| {_fmt(fig['met']) if 'met' in fig else ''} | {_fmt(rest)} |")
    failed = [k for k, v in (report.get("benchmarks") or {}).items() if isinstance(v, dict) and "error" in v]
    if failed:
        out += ["", "Scripts that failed in that run (their tracebacks are in the file): "
                + ", ".join(f"`{k}`" for k in failed) + "."]
    return "\n".join(out) + "\n"


def write_bench_page(bench_json=None, outdir=DOCS / "_generated"):
    if bench_json is None:
        bench_json = os.environ.get("MPCC_BENCH_JSON", ROOT / "results" / "bench" / "bench.json")
    outdir = pathlib.Path(outdir)
    outdir.mkdir(exist_ok=True)
    text = bench_markdown(bench_json)
    path = outdir / "bench.md"
    if not path.exists() or path.read_text() != text:
        path.write_text(text)


# ---------------------------------------------------------------- notebook map
def _first_markdown(path):
    nb = json.loads(pathlib.Path(path).read_text())
    for cell in nb.get("cells", []):
        if cell.get("cell_type") == "markdown":
            src = cell.get("source", "")
            return "".join(src) if isinstance(src, list) else src
    return ""


def _blurb(lines):
    """The first paragraph of a notebook's first cell, whole: a paragraph that ends without a
    full stop (``... does:``) goes on with the paragraph or list after it (items joined by '; ')."""
    paragraphs, current = [], []
    for ln in lines + [""]:
        if ln.strip():
            current.append(ln.strip())
        elif current:
            paragraphs.append(current)
            current = []
    if not paragraphs:
        return ""
    first = " ".join(paragraphs[0])
    if first.endswith((".", "!", "?")) or len(paragraphs) < 2:
        return first
    items, item = [], []
    for ln in paragraphs[1]:
        if re.match(r"^([*+-]|\d+[.)])\s+", ln):
            if item:
                items.append(" ".join(item))
            item = [re.sub(r"^([*+-]|\d+[.)])\s+", "", ln)]
        else:
            item.append(ln)
    if item:
        items.append(" ".join(item))
    return first + " " + "; ".join(re.sub(r"[;.,]?(\s+(and|or))?$", "", i) for i in items) + "."



def notebook_map_markdown(notebooks=ROOT / "notebooks"):
    """A table of every ``notebooks/*.ipynb``: its chapter (title) and its first paragraph."""
    rows = ["| chapter | what it teaches |", "|---|---|"]
    paths = sorted(pathlib.Path(notebooks).glob("*.ipynb"))
    for path in paths:
        text = _first_markdown(path).strip().splitlines()
        title = next((ln.lstrip("#").strip() for ln in text if ln.startswith("#")), path.stem)
        blurb = _blurb([ln for ln in text if not ln.startswith("#")]).replace("|", "\\|")
        title = title.replace("|", "-").replace("`", "").replace("<", "(").replace(">", ")")
        rows.append(f"| {{doc}}`{title} </notebooks/{path.stem}>` | {blurb} |")
    if not paths:
        return "No notebooks found in `notebooks/`.\n"
    return "\n".join(rows) + "\n"


def _write(path, text):
    path = pathlib.Path(path)
    path.parent.mkdir(exist_ok=True)
    if not path.exists() or path.read_text() != text:   # unchanged files keep their mtime
        path.write_text(text)


# ---------------------------------------------------------------- execution cache
def execution_cache(base, package):
    """The jupyter-cache folder for the current source of ``package``; stale siblings are removed.

    jupyter-cache keys a notebook by its code cells only, so a change in the package alone would
    serve outputs computed with the old code.  One folder per hash of the package's ``*.py``
    files makes any change re-execute every notebook (what CI does on its fresh clone anyway).
    """
    import hashlib
    import shutil

    digest = hashlib.sha256()
    for path in sorted(pathlib.Path(package).rglob("*.py")):
        digest.update(str(path.relative_to(package)).encode() + b"\0" + path.read_bytes() + b"\0")
    base = pathlib.Path(base)
    here = base / digest.hexdigest()[:16]
    if base.is_dir():
        for old in base.iterdir():
            if old.is_dir() and old != here:
                shutil.rmtree(old, ignore_errors=True)
    return here


# ---------------------------------------------------------------- result records
def _record_fields(obj):
    """Field names of a dataclass or NamedTuple class, else None."""
    import dataclasses

    if isinstance(obj, type) and dataclasses.is_dataclass(obj):
        return [f.name for f in dataclasses.fields(obj)]
    if isinstance(obj, type) and issubclass(obj, tuple) and hasattr(obj, "_fields"):
        return list(obj._fields)
    return None


def _sections(obj):
    from numpydoc.docscrape import NumpyDocString

    return NumpyDocString(inspect.getdoc(obj) or "")


def _documented(entries):
    return {n.strip().lstrip("*") for e in entries for n in e.name.split(",")}


def records():
    """Public dataclasses/NamedTuples documented field by field rather than with ``Parameters``.

    These are results and records (``FleetResult``, ``MPCSolution``...): their constructor's
    parameters are their fields, each documented by an attribute docstring (STYLE.md: a
    docstring per field) or under ``Attributes``.  numpydoc's PR01 would count each field as
    an undocumented parameter, so :func:`_check_record` checks them instead: every public field
    must have its docstring or an ``Attributes`` (or ``Parameters``) entry.
    """
    out = {}
    for name, obj in documented_objects():
        fields = _record_fields(obj)
        if fields is not None and not _sections(obj)["Parameters"]:
            out[name] = fields
    return out


def documented_objects():
    """``(qualified name, object)`` of every name on the API pages: ``mpcc.<Name>``, ``mpcc.<group>.<Name>``."""
    import importlib

    import mpcc

    out = [(f"mpcc.{name}", getattr(mpcc, name)) for name in public_names()]
    for group in GROUPS:
        module = importlib.import_module(f"mpcc.{group}")
        out += [(f"mpcc.{group}.{name}", getattr(module, name)) for name in subpackage_names(group)]
    return out


def _attribute_docs(obj):
    """Names of the attributes of class ``obj`` that have an attribute docstring in its source."""
    from sphinx.pycode import ModuleAnalyzer, PycodeError

    names = set()
    for klass in getattr(obj, "__mro__", (obj,)):
        try:
            docs = ModuleAnalyzer.for_module(klass.__module__).find_attr_docs()
        except (PycodeError, TypeError):
            continue
        names |= {attr for (scope, attr), lines in docs.items()
                  if scope == klass.__qualname__ and "".join(lines).strip()}
    return names


def properties():
    """``mpcc.<Class>.<name>`` of every property of a public class.

    A property takes no parameters, so PR01/PR02 cannot apply to it; and numpydoc's validator
    fails outright (StopIteration while reading the source) on ``property(lambda self: ...)``.
    """
    out = []
    for name, obj in documented_objects():
        if isinstance(obj, type):
            out += [f"{name}.{attr}" for attr, value in vars(obj).items() if isinstance(value, property)]
    return out


def _exclude_records(app, config):
    # runs before numpydoc compiles its exclusion pattern (priority 400 < 500)
    config._mpcc_records = records()
    config.numpydoc_validation_exclude = set(config.numpydoc_validation_exclude) | {
        "^" + re.escape(name) + "$" for name in list(config._mpcc_records) + properties()}


def _check_record(app, what, name, obj, options, lines):
    fields = getattr(app.config, "_mpcc_records", {}).get(name)
    if fields is None or name in _CHECKED:
        return
    _CHECKED.add(name)
    doc = _sections(obj)
    known = _documented(doc["Attributes"]) | _documented(doc["Parameters"]) | _attribute_docs(obj)
    missing = [f for f in fields if not f.startswith("_") and f not in known]
    if missing:
        logger.warning(f"[mpcc_docs] {name}: undocumented fields (no attribute docstring, no "
                       f"Attributes entry): {', '.join(missing)}")


_CHECKED = set()


def _generate(app, config):
    write_api_pages()
    write_bench_page()
    _write(DOCS / "_generated" / "notebook_map.md", notebook_map_markdown())
    _write(DOCS / "_generated" / "run_specs.md", run_specs_markdown())


def run_specs_markdown():
    """The run-spec and sweep schema (``mpcc.experiments.schema``) as Markdown."""
    from mpcc.experiments import schema

    return schema.markdown()


def _documented_suffix(objects, target):
    """The one documented object whose dotted name ends like ``target``, or None.

    ``mpcc.reference_gate`` (a name that moved to ``mpcc.fleet``), ``validate_positions``
    written inside a module's docstring and ``mpcc.coverage.geometry.ConvexPolygon`` (the
    defining module) all name one object documented once, at ``mpcc.<Name>`` or
    ``mpcc.<group>.<Name>``.  Longer suffixes first (``GPDensity.ucb`` before ``ucb``).
    """
    parts = target.split(".")
    while parts and parts[0] in ("mpcc", "~"):
        parts = parts[1:]
    for k in range(len(parts), 0, -1):
        suffix = ".".join(parts[-k:])
        found = sorted(name for name in objects if name == f"mpcc.{suffix}" or name.endswith(f".{suffix}"))
        # autodoc also registers an object under its canonical (defining) path: one place, one object
        places = {_place(objects[name]): name for name in found}
        if len(places) == 1:
            return min(found, key=len)
        if found:
            return None
    return None


def _place(entry):
    """Where an object is documented: ``(docname, anchor)`` of a Sphinx domain entry (or the entry)."""
    return (getattr(entry, "docname", None), getattr(entry, "node_id", None)) if hasattr(entry, "docname") else entry


def resolve_moved_reference(app, env, node, contnode):
    """``missing-reference``: resolve a Python reference by where its object is documented.

    Objects are documented once, at the top level or in their subpackage (see
    :func:`write_api_pages`); a docstring names them as they read best in its own module.
    A module reference to a subpackage or one of its modules lands on the group's page.
    """
    if node.get("refdomain") != "py":
        return None
    from sphinx.util.nodes import make_refnode

    target = node.get("reftarget", "")
    domain = env.get_domain("py")
    if node.get("reftype") == "mod":
        parts = target.split(".")
        if len(parts) >= 2 and parts[0] == "mpcc" and parts[1] in GROUPS:
            return make_refnode(app.builder, node["refdoc"], f"api/{parts[1]}", "", contnode, target)
        return None
    name = _documented_suffix(domain.objects, target)
    if name is None:
        return None
    docname, anchor = domain.objects[name].docname, domain.objects[name].node_id
    return make_refnode(app.builder, node["refdoc"], docname, anchor, contnode, name)


WIDGET_TEXT = re.compile(r"^(VBox|HBox|GridBox|Tab|Accordion|interactive)\(children=")


def _widget_placeholders(app, doctree, docname):
    """A widget's text (``VBox(children=...``), shown where the site has no widget manager (it
    loads no script from a CDN), becomes a sentence saying where the panel lives."""
    from docutils import nodes

    for node in list(doctree.findall(nodes.literal_block)):
        if WIDGET_TEXT.match(node.astext()):
            note = nodes.paragraph("", "", nodes.emphasis(
                text="An interactive panel (ipywidgets) is shown here when the notebook runs in "
                     "JupyterLab (make lab, or python -m mpcc notebooks DIR)."))
            node.replace_self(note)


def _lookup(path, missing=None):
    """The object at dotted ``path`` (``mpcc....``): the longest importable module prefix, then
    attributes; ``missing`` when there is none."""
    import importlib

    parts = path.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        try:
            for attr in parts[cut:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return missing
        return obj
    return missing


def _existing(target, module=None, klass=None, page=None):
    """Whether ``target`` names an object of mpcc: absolute, relative to the context (module,
    class), or relative to the module that defines the object the page documents."""
    bases = [""]
    if module:
        bases += [module + "."] + ([f"{module}.{klass}."] if klass else [])
    documented = _lookup(page) if page and page.startswith("mpcc.") else None
    home = getattr(documented, "__module__", None)
    if isinstance(home, str) and home.startswith("mpcc"):
        bases.append(home + ".")
        if isinstance(documented, type):
            bases.append(f"{home}.{documented.__qualname__}.")
    absent = object()
    return any((base + target).split(".")[0] == "mpcc" and _lookup(base + target, absent) is not absent
               for base in bases)


def _undocumented_reference(app, env, node, contnode):
    """``missing-reference`` after :func:`resolve_moved_reference`: a reference to an object of
    mpcc that exists but has no page of its own is shown as code without a link; a reference to
    a name that does not exist still fails the build."""
    if node.get("refdomain") != "py":
        return None
    target = node.get("reftarget", "").lstrip("~.")
    page = node["refdoc"].rsplit("/", 1)[-1]
    if _existing(target, node.get("py:module"), node.get("py:class"), page):
        return contnode
    return None


def setup(app):
    app.connect("missing-reference", _undocumented_reference, priority=600)
    app.connect("doctree-resolved", _widget_placeholders)
    app.connect("missing-reference", resolve_moved_reference)
    app.connect("config-inited", _exclude_records, priority=400)
    app.connect("config-inited", _generate)
    app.connect("autodoc-process-docstring", _check_record)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
