"""The messages of ``mpcc._optional.require``: the feature each call names is a current public
spelling (it resolves, and without a ``DeprecationWarning``)."""

import ast
import importlib
import pathlib
import re
import warnings

import pytest

import mpcc
from mpcc._optional import require

ROOT = pathlib.Path(mpcc.__file__).resolve().parent
NAME = re.compile(r"^mpcc(\.[A-Za-z_][A-Za-z0-9_]*)+")


def _features():
    """``(file:line, feature)`` of every ``require(module, feature)`` call in the package."""
    found = []
    for path in sorted(ROOT.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if (isinstance(node, ast.Call) and getattr(node.func, "id", None) == "require"
                    and len(node.args) == 2 and isinstance(node.args[1], ast.Constant)):
                found.append((f"{path.relative_to(ROOT.parent)}:{node.lineno}", node.args[1].value))
    return found


def _resolve(dotted):
    """The object at ``mpcc.a.b``, by attributes (submodules imported as needed)."""
    obj = mpcc
    for part in dotted.split(".")[1:]:
        try:
            obj = getattr(obj, part)
        except AttributeError:
            obj = importlib.import_module(f"{obj.__name__}.{part}")
    return obj


def test_every_call_is_found():
    assert len(_features()) >= 6


@pytest.mark.parametrize("where, feature", _features())
def test_feature_is_a_current_public_spelling(where, feature):
    name = NAME.match(feature)
    assert name, f"{where}: {feature!r} does not start with a name of mpcc"
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        _resolve(name.group(0))


def test_message_names_the_extra(monkeypatch):
    real = importlib.import_module

    def missing(name, *args):
        if name == "ipywidgets":
            raise ModuleNotFoundError("No module named 'ipywidgets'", name="ipywidgets")
        return real(name, *args)

    monkeypatch.setattr(importlib, "import_module", missing)
    with pytest.raises(ModuleNotFoundError, match=r"^mpcc.viz.rerun_panel needs ipywidgets, which is not "
                                                  r"installed: pip install 'mpcc\[lab\]'$"):
        require("ipywidgets", "mpcc.viz.rerun_panel")
