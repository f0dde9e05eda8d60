# One entry point for set-up, tests, benchmarks and the service.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
SYSTEM_PACKAGES := $(shell grep -v '^\#' system-packages.txt)
TEST_SYSTEM_PACKAGES := $(shell grep -v '^\#' test-system-packages.txt 2>/dev/null)
BENCH_SYSTEM_PACKAGES := $(shell grep -v '^\#' bench-system-packages.txt 2>/dev/null)

.PHONY: help install system-deps test-deps bench-deps test lint bench docs demo serve openapi clean

help:
	@echo "make serve   - install and start the service with a demo scene on :8000"
	@echo "make test    - install everything the suite needs and run it"
	@echo "make bench   - print the speed tables"
	@echo "make mutants - apply each deliberate bug to a copy of the tree; its tests must fail"
	@echo "make docs    - build the manual (docs/) into site/, offline"
	@echo "make demo    - render the demo scene to demo.png"
	@echo "make openapi - regenerate openapi/openapi.json from the app"

# A package counts as present when dpkg has it or its program is on PATH: a machine whose
# Node comes from elsewhere (NodeSource's nodejs bundles npm) must not get Debian's npm,
# which conflicts with it.
system-deps:
	@missing=$$(for p in $(SYSTEM_PACKAGES) $(EXTRA_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || command -v $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages:" $$missing; \
	  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $$missing) \
	    || { echo "could not install: $$missing (run as root or install them by hand)"; exit 1; }; \
	fi

# One virtual environment, four sets of Python packages: serving needs only the package
# itself, the suite adds the `test` extra, the bench the `bench` extra, the manual `docs`.
$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip

$(VENV)/.installed-serve: pyproject.toml | $(BIN)/python
	$(BIN)/pip install -q -e .
	touch $@

$(VENV)/.installed-test: pyproject.toml | $(BIN)/python
	$(BIN)/pip install -q -e '.[test]'
	touch $@

$(VENV)/.installed-docs: pyproject.toml | $(BIN)/python
	$(BIN)/pip install -q -e '.[docs]'
	touch $@

$(VENV)/.installed-bench: pyproject.toml | $(BIN)/python
	$(BIN)/pip install -q -e '.[bench]'
	touch $@

install: system-deps $(VENV)/.installed-serve

node_modules/.installed: package.json
	npm install --no-audit --no-fund --silent
	touch $@

# Debian packages first (they bring node and npm), then the Python and npm packages.
test-deps:
	@$(MAKE) --no-print-directory system-deps EXTRA_PACKAGES="$(TEST_SYSTEM_PACKAGES)"
	@$(MAKE) --no-print-directory $(VENV)/.installed-test node_modules/.installed

bench-deps:
	@$(MAKE) --no-print-directory system-deps EXTRA_PACKAGES="$(BENCH_SYSTEM_PACKAGES)"
	@$(MAKE) --no-print-directory $(VENV)/.installed-bench

# pytest runs on two processes (pytest-xdist, -n 2; each file, and the browser package, stays
# on one: tests/conftest.py). PYTEST_FLAGS= (empty) runs it on one, e.g. to debug.
PYTEST_FLAGS ?= -n 2 --dist loadgroup
test: test-deps
	$(BIN)/ruff check renderer app tests bench
	$(BIN)/mypy
	$(BIN)/python -m pytest -q --durations=20 $(PYTEST_FLAGS)

lint: test-deps
	$(BIN)/ruff check renderer app tests bench
	$(BIN)/mypy

bench: bench-deps
	$(BIN)/python -m bench

# The manual (mkdocs.yml, docs/) into site/; MkDocs' built-in theme, nothing fetched. The
# test extra pulls in the docs extra too, so a tree set up for tests builds it as well.
docs: $(VENV)/.installed-docs
	$(BIN)/mkdocs build --strict --site-dir site

demo: install
	$(BIN)/cubeprobe render --demo -o demo.png

# examples/demo.json is the demo request the curl examples of docs/service.md send.
serve: install
	@test -f examples/demo.json || $(BIN)/cubeprobe demo-request > examples/demo.json
	$(BIN)/cubeprobe serve --host 127.0.0.1 --port 8000

openapi: install
	$(BIN)/cubeprobe openapi -o openapi/openapi.json

clean:
	rm -rf $(VENV) node_modules .pytest_cache test-output site

# Deliberate bugs (tests/mutants/mutants.toml), each applied alone to a copy of the tree; the
# tests named for it must fail. Not part of `make test`; .ci/run runs it after the suite.
.PHONY: mutants
mutants: test-deps
	$(BIN)/python -m tests.mutants
