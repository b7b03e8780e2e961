# CORHDA: the two commands of the README are `make demo` and `make test`; both set up and
# build what is missing first.
SHELL := /bin/bash
ROOT := $(abspath $(dir $(lastword $(MAKEFILE_LIST))))
SETUP_STAMP := .venv/.corhda-setup-stamp
BUILD_STAMP := install/.corhda-build-stamp
BUILD_INPUTS := $(shell find src \( -name package.xml -o -name CMakeLists.txt -o -name 'setup.py' \
	-o -name setup.cfg -o -name '*.msg' -o -name '*.srv' -o -path '*/config/*' -o -path '*/resource/*' \) -type f)

.PHONY: setup build test test-fast demo validate bench lint clean help

help:
	@echo "make demo      full graph in simulation: pick poses in, MCAP bag + report out"
	@echo "make test      all unit and integration tests (what CI runs)"
	@echo "make test-fast the tests that start no DDS participant and are quick (-m 'not ros and not slow')"
	@echo "make setup     venv with the pinned ROS 2 Jazzy wheels (idempotent)"
	@echo "make build     colcon build (incremental)"
	@echo "make validate  long validation suite against the thesis (docs/validation.md)"
	@echo "make bench     benchmarks (print numbers)"
	@echo "make lint      ruff"

setup: $(SETUP_STAMP)
$(SETUP_STAMP): requirements.lock tools/setup.sh
	bash tools/setup.sh

build: $(BUILD_STAMP)
$(BUILD_STAMP): $(SETUP_STAMP) $(BUILD_INPUTS)
	bash tools/build.sh
	@touch $@

test: build
	bash tools/run_tests.sh $(PYTEST_ARGS)

# the edit-test loop: no DDS participant, nothing marked slow (pytest.ini; the root conftest.py
# checks the `ros` marker); make test stays the full suite
test-fast: build
	bash -c '. tools/env.sh && python -m pytest -m "not ros and not slow" $(PYTEST_ARGS)'

demo: build
	bash tools/run_demo.sh $(DEMO_ARGS)

validate: build
	bash -c '. tools/env.sh && corhda validate $(VALIDATE_ARGS)'

bench: build
	bash -c '. tools/env.sh && for b in bench/bench_*.py; do echo "== $$b"; python $$b || exit 1; done'

lint: setup
	.venv/bin/ruff check src bench tests tools conftest.py

clean:
	rm -rf build install log
