# mm_casadi — every target creates .venv and installs from pyproject.toml first.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: install test run readme-figures bench codegen clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet -e ".[test,bench]"
	touch $(STAMP)

install: $(STAMP)

test: $(STAMP)
	MPLBACKEND=Agg $(PY) -m pytest

run: $(STAMP)
	MPLBACKEND=Agg $(VENV)/bin/mm-casadi simulate --out results/paper

readme-figures: $(STAMP)
	MPLBACKEND=Agg $(VENV)/bin/mm-casadi simulate --out notebooks/figures
	rm -f notebooks/figures/trajectory.csv notebooks/figures/summary.json

bench: $(STAMP)
	$(PY) benchmarks/run.py --out benchmarks/results.json

codegen: $(STAMP)
	$(VENV)/bin/mm-casadi codegen --out codegen

clean:
	rm -rf $(VENV) results c_build/out .pytest_cache
