# One entry point for set-up, tests, benchmarks and the service.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
SYSTEM_PACKAGES := $(shell grep -v '^\#' system-packages.txt)
TEST_SYSTEM_PACKAGES := $(shell grep -v '^\#' test-system-packages.txt 2>/dev/null)
BENCH_SYSTEM_PACKAGES := $(shell grep -v '^\#' bench-system-packages.txt 2>/dev/null)

.PHONY: help install system-deps test-deps test lint bench demo serve openapi clean

help:
	@echo "make serve   - install and start the service with a demo scene on :8000"
	@echo "make test    - install everything the suite needs and run it"
	@echo "make bench   - print the speed tables"
	@echo "make demo    - render the demo scene to demo.png"
	@echo "make openapi - regenerate openapi/openapi.json from the app"

system-deps:
	@missing=$$(for p in $(SYSTEM_PACKAGES) $(EXTRA_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages: $$missing"; \
	  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $$missing) \
	    || { echo "could not install: $$missing (run as root or install them by hand)"; exit 1; }; \
	fi

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[test]'
	touch $(STAMP)

install: system-deps $(STAMP)

node_modules/.installed: package.json
	npm install --no-audit --no-fund --silent
	touch $@

test-deps: install node_modules/.installed
	@$(MAKE) --no-print-directory system-deps EXTRA_PACKAGES="$(TEST_SYSTEM_PACKAGES)"

test: test-deps
	$(BIN)/ruff check renderer app tests bench
	$(BIN)/mypy
	$(BIN)/python -m pytest -q

lint: install
	$(BIN)/ruff check renderer app tests bench
	$(BIN)/mypy

bench: test-deps
	@$(MAKE) --no-print-directory system-deps EXTRA_PACKAGES="$(BENCH_SYSTEM_PACKAGES)"
	$(BIN)/pip install -q -e '.[test,bench]'  # pyrender + trimesh for the glTF comparison
	$(BIN)/python -m bench

demo: install
	$(BIN)/cubeprobe render --demo -o demo.png

# examples/demo.json is the demo request the README's curl examples send.
serve: install
	@test -f examples/demo.json || $(BIN)/cubeprobe demo-request > examples/demo.json
	$(BIN)/cubeprobe serve --host 127.0.0.1 --port 8000

openapi: install
	$(BIN)/cubeprobe openapi -o openapi/openapi.json

clean:
	rm -rf $(VENV) node_modules .pytest_cache test-output
