# mm_casadi — every target creates .venv and installs from pyproject.toml first.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: install test run readme-figures bench c-example codegen clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet -e ".[test,bench,cluster]"
	touch $(STAMP)

install: $(STAMP)

test: $(STAMP)
	MPLBACKEND=Agg $(PY) -m pytest

run: $(STAMP)
	MPLBACKEND=Agg $(VENV)/bin/mm-casadi simulate --out results/paper

readme-figures: $(STAMP)
	MPLBACKEND=Agg $(VENV)/bin/mm-casadi simulate --out notebooks/figures
	MPLBACKEND=Agg $(VENV)/bin/mm-casadi sweep --out notebooks/figures
	MPLBACKEND=Agg $(VENV)/bin/mm-casadi gallery --out notebooks/figures
	rm -f notebooks/figures/trajectory.csv notebooks/figures/scenario.toml notebooks/figures/summary.json notebooks/figures/sweep.npz notebooks/figures/gallery.json

bench: $(STAMP)
	$(PY) benchmarks/run.py --out benchmarks/results.json

c-example:
	$(MAKE) -C c_build run

codegen: $(STAMP)
	$(VENV)/bin/mm-casadi codegen --out codegen

clean:
	rm -rf $(VENV) results c_build/out .pytest_cache
