# mm_casadi — every target creates .venv and installs from pyproject.toml first, each only
# what it needs: the core for run/codegen/figures, the test extras for test, and so on.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python

.PHONY: install lint docs test test-quick run readme-figures notebooks bench c-example codegen clean

# $(VENV)/.installed-<extras> records an install of .[<extras>] ("core" = no extras), with the
# exact versions of constraints.txt (the CasADi that generated codegen/); --no-compile: Python
# compiles what is imported when it is imported (byte-compiling every installed file took 20 s)
$(VENV)/.installed-%: pyproject.toml constraints.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --no-compile -c constraints.txt -e ".$(if $(filter core,$*),,[$*])"
	touch $@

CORE := $(VENV)/.installed-core
TESTS := $(VENV)/.installed-test,cluster

install: $(VENV)/.installed-test,bench,cluster,docs,notebooks,urdf

RUFF := $(VENV)/bin/ruff check mm_casadi tests benchmarks docs/hooks.py
# the documentation site, strict: a broken link, reference or docstring section fails the build
MKDOCS := MPLBACKEND=Agg NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict --quiet

lint: $(TESTS)
	$(RUFF)

docs: $(VENV)/.installed-docs
	$(MKDOCS)

# pytest-xdist: one worker per core, each test sent to whichever is free (the longest tests take a
# worker each); WORKERS=0 runs the suite in this process
WORKERS ?= auto
PYTEST := MPLBACKEND=Agg $(PY) -m pytest -n $(WORKERS) --dist worksteal

# lint, the strict docs build and the whole suite, from one install of what they need
test: $(VENV)/.installed-test,cluster,docs
	$(RUFF)
	$(MKDOCS)
	$(PYTEST)

test-quick: lint
	$(PYTEST) -m "not slow"

run: $(CORE)
	MPLBACKEND=Agg $(VENV)/bin/mm-casadi simulate --out results/paper

# executes the notebooks in place, storing their outputs (what a reader browsing them sees); cell
# tags stay (the tests run a light variant after the cell tagged "parameters")
notebooks: $(VENV)/.installed-notebooks
	MPLBACKEND=module://matplotlib_inline.backend_inline $(VENV)/bin/jupyter nbconvert --to notebook --execute --inplace \
		--ExecutePreprocessor.record_timing=False --ClearMetadataPreprocessor.enabled=True \
		--ClearMetadataPreprocessor.clear_notebook_metadata=False \
		--ClearMetadataPreprocessor.preserve_cell_metadata_mask=tags notebooks/*.ipynb
	$(VENV)/bin/jupyter nbconvert --to notebook --inplace --coalesce-streams notebooks/*.ipynb  # prints split by timing

readme-figures: $(VENV)/.installed-urdf  # the gallery reads a URDF
	MPLBACKEND=Agg $(VENV)/bin/mm-casadi simulate --out notebooks/figures
	MPLBACKEND=Agg $(VENV)/bin/mm-casadi sweep --out notebooks/figures
	MPLBACKEND=Agg $(VENV)/bin/mm-casadi gallery --out notebooks/figures
	MPLBACKEND=Agg $(VENV)/bin/mm-casadi plan --out notebooks/figures
	MPLBACKEND=Agg $(PY) -m mm_casadi.optimize.figures notebooks/figures
	rm -f notebooks/figures/trajectory.csv notebooks/figures/scenario.toml notebooks/figures/summary.json notebooks/figures/sweep.npz notebooks/figures/gallery.json
	rm -f notebooks/figures/plan_*.csv notebooks/figures/plan_*.json

bench: $(VENV)/.installed-bench
	$(PY) benchmarks/run.py --out benchmarks/results.json
	$(PY) benchmarks/limits.py --out benchmarks/limits.json

c-example:
	$(MAKE) -C c_build run

codegen: $(CORE)
	$(VENV)/bin/mm-casadi codegen --out codegen

clean:
	rm -rf $(VENV) results c_build/out .pytest_cache site
