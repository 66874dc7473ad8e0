# Every target bootstraps .venv itself; re-running is cheap once it exists.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
export OMP_NUM_THREADS ?= 1
export MPLBACKEND ?= Agg

.PHONY: venv test lab reproduce bench docs clean

venv: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test,dev]'
	touch $(STAMP)

test: $(STAMP)
	MPCC_FAST=1 $(PY) -m pytest -n 2 --dist loadfile --doctest-modules mpcc tests --nbmake notebooks

lab: $(STAMP)
	$(VENV)/bin/jupyter lab notebooks

reproduce: $(STAMP)
	$(PY) -m mpcc reproduce --out results/paper

bench: $(STAMP)
	$(PY) -m mpcc bench --out results/bench
	$(PY) benchmarks/report.py results/bench/bench.json README.md

# The documentation site: notebooks executed under MPCC_FAST=1 (cached in docs/_build/.jupyter_cache),
# warnings are errors (-W), broken references too (-n), every page re-read (-E: warnings of unchanged
# pages are not lost; the executed notebooks come from the cache); then the internal links of the HTML.
DOCS_STAMP := $(VENV)/.installed-docs
$(DOCS_STAMP): $(STAMP) pyproject.toml
	$(PY) -m pip install --quiet -e '.[test,dev,docs]'
	touch $(DOCS_STAMP)

docs: $(DOCS_STAMP)
	MPCC_FAST=1 $(VENV)/bin/sphinx-build -E -W --keep-going -n -b html docs docs/_build/html
	$(PY) docs/check_links.py docs/_build/html

clean:
	rm -rf $(VENV) results .pytest_cache .hypothesis docs/_build docs/_generated docs/api/generated
