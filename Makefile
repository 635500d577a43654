# The two commands of the README: `make demo` and `make test`.
# Each creates .venv when it is missing and installs the package into it.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP_RUN  := $(VENV)/.installed-run
STAMP_TEST := $(VENV)/.installed-test
STAMP_BENCH := $(VENV)/.installed-bench
STAMP_DOCS := $(VENV)/.installed-docs

.PHONY: demo test test-fast bench lint typecheck docs clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP_RUN): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(STAMP_TEST): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $@ $(STAMP_RUN)

demo: $(STAMP_RUN)
	$(BIN)/mbcdr run

# on every core (pytest-xdist), then the timing-sensitive tests alone (marked serial)
test: $(STAMP_TEST)
	$(BIN)/python -m pytest -q -n auto --dist loadgroup -m "not serial"
	$(BIN)/python -m pytest -q -m serial

# the inner loop: every module's unit-level mathematics, without the closed-loop and
# end-to-end tests (marked slow); at most a minute
test-fast: $(STAMP_TEST)
	$(BIN)/python -m pytest -q -m "not slow"

# the benchmarks also need the bench extra (MuJoCo, for bench_plant_vs_mujoco.py)
$(STAMP_BENCH): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[test,bench]"
	touch $@ $(STAMP_TEST) $(STAMP_RUN)

bench: $(STAMP_BENCH)
	@for b in benchmarks/bench_*.py; do echo "== $$b"; $(BIN)/python $$b; done

lint: $(STAMP_TEST)
	$(BIN)/ruff check .
	$(BIN)/lint-imports

typecheck: $(STAMP_TEST)
	$(BIN)/mypy mbcdr_pin

# the documentation site (docs/): Sphinx with warnings as errors; the tutorials run
$(STAMP_DOCS): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[docs]"
	touch $@ $(STAMP_RUN)

docs: $(STAMP_DOCS)
	$(BIN)/python -m sphinx -W --keep-going -b html docs docs/_build/html
	@echo "open docs/_build/html/index.html"

clean:
	rm -rf $(VENV) out out-docs out-python docs/_build docs/_generated
