"""Every script of ``benchmarks/`` imports against this mpcc (``make bench`` is not run by CI).

A renamed or moved public name breaks a benchmark only when ``make bench`` runs;
importing each script (its top level only defines things) catches it here.
"""

import importlib.util
import os
import sys

import pytest

BENCH = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "benchmarks")
SCRIPTS = sorted(f for f in os.listdir(BENCH) if f.endswith(".py"))


@pytest.mark.parametrize("name", SCRIPTS)
def test_the_script_imports(name, monkeypatch):
    monkeypatch.syspath_prepend(BENCH)
    monkeypatch.setattr(sys, "argv", [name])
    spec = importlib.util.spec_from_file_location(f"_bench_{name[:-3]}", os.path.join(BENCH, name))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    if name.startswith("bench_"):
        assert callable(getattr(module, "run", None)), f"{name} has no run(quick) for make bench"
