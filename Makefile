# Every target bootstraps .venv itself; re-running is cheap once it exists.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
export OMP_NUM_THREADS ?= 1
export MPLBACKEND ?= Agg

.PHONY: venv test lab reproduce bench clean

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

clean:
	rm -rf $(VENV) results .pytest_cache .hypothesis
