# rewardc: `make demo` shows it working, `make test` runs every test.
# Both set up what they need on a fresh machine: the Rust build, and a
# Python virtual environment in .venv/ with pinned packages and the
# extension built by maturin.

CARGO ?= cargo
PYTHON ?= python3
# Python's bytecode cache, on (an environment may turn it off with
# PYTHONDONTWRITEBYTECODE=1, as this machine's does) and under target/: pip
# installs with --no-compile, so without it every process of the tests (each
# training run a sweep starts, each xdist worker's collection) compiles every
# module it imports again. Importing SB3, gymnasium-robotics and torch took
# 9.2 CPU s without the cache and 5.3 s with it (measured here, under load).
unexport PYTHONDONTWRITEBYTECODE
export PYTHONPYCACHEPREFIX := $(abspath target/pycache)
VENV := .venv
PY := $(VENV)/bin/python
REWARDC := target/release/rewardc
DEMO_TIMESTEPS ?= 5000
PAPER := rewards/paper/vanilla.reward rewards/paper/z_priority.reward \
         rewards/paper/axes_priority.reward rewards/paper/manhattan.reward
# Everything the extension is built from: rebuild it when any of it changes.
NATIVE_SOURCES := $(shell find crates -type f \( -name '*.rs' -o -name '*.toml' -o -name '*.pest' \)) \
                  Cargo.toml Cargo.lock pyproject.toml $(wildcard crates/rewardc-diagnostics/errors/*.md)

.PHONY: all build venv demo test setup-system test-rust test-python test-python-fast lint lint-rust lint-python package-check bench bench-python fmt-check clean fuzz

all: build

build:
	$(CARGO) build --release -p rewardc

# pip for the pinned environment (and each fragment's layer of pins), with no
# bytecode compiled up front: the environment has about 25,000 .py files, and
# Python compiles each module a run imports when it first imports it.
PIP_INSTALL := $(VENV)/bin/pip install --disable-pip-version-check -q --no-compile

# The pinned environment (torch from PyPI brings its CUDA libraries: ~6 GB, ~2 min).
$(VENV)/.installed: python/requirements.txt python/requirements-ray.txt python/requirements-nodeps.txt \
                   python/requirements-bench.txt
	$(PYTHON) -m venv $(VENV)
	$(PIP_INSTALL) -r python/requirements.txt
	$(PIP_INSTALL) -r python/requirements-ray.txt -c python/requirements.txt
	$(PIP_INSTALL) --no-deps -r python/requirements-nodeps.txt
	$(PIP_INSTALL) -r python/requirements-bench.txt -c python/requirements.txt
	touch $@

# The extension module, built in release mode into the venv, in the one
# target dir, carrying the CLI that `make build` already built (no second
# release build of the workspace: crates/rewardc-py/build.rs copies it).
export REWARDC_CLI_BIN := $(abspath $(REWARDC))
$(VENV)/.built: $(VENV)/.installed $(NATIVE_SOURCES) | build
	VIRTUAL_ENV=$(abspath $(VENV)) PATH=$(abspath $(VENV))/bin:$$PATH $(VENV)/bin/maturin develop --release -q
	touch $@

venv: $(VENV)/.built

# The main job: check the paper's rewards (with the lints that explain
# them), evaluate them on a small batch, then train SAC+HER on FetchReach
# with the sparse and the axes-priority reward and compare their learning.
demo: build venv
	$(REWARDC) check $(PAPER)
	@echo "== rewards/paper/vanilla.reward on examples/goal_batch.json"
	$(REWARDC) eval rewards/paper/vanilla.reward --inputs examples/goal_batch.json
	@for r in $(filter-out rewards/paper/vanilla.reward,$(PAPER)); do \
	  echo "== $$r on examples/paper_batch.json"; \
	  $(REWARDC) eval $$r --inputs examples/paper_batch.json || exit 1; \
	done
	$(PY) examples/demo_train.py --timesteps $(DEMO_TIMESTEPS) --out runs/demo

# The release profile, as `make build` and the extension: the dependencies
# (cranelift above all) are compiled once for all three. No test relies on
# debug assertions or overflow checks (none uses debug_assert or should_panic).
test-rust:
	$(CARGO) test --release --workspace

# On both cores (pytest-xdist), a test file's tests on one worker (its
# module fixtures, a wheel build or a trained run, are made once), the files
# handed out in the order python/tests/conftest.py collects them (the slow
# ones first; xdist would otherwise sort them by their number of tests).
PYTEST_WORKERS ?= 2
test-python: venv
	$(PY) -m pytest python/tests -q -n $(PYTEST_WORKERS) --dist loadfile --no-loadscope-reorder --durations=15

# Everything but the tests marked `slow` (real training, Ray): for quick iterations, not for CI.
test-python-fast: venv
	$(PY) -m pytest python/tests -q -m "not slow"

# The gates CI holds every change to (before the tests: they fail fastest).
lint: lint-rust lint-python

lint-rust: fmt-check
	$(CARGO) clippy --release --workspace --all-targets -- -D warnings
	CARGO=$(CARGO) $(PYTHON) scripts/one_build.py

lint-python: $(VENV)/.installed
	$(VENV)/bin/ruff check
	$(VENV)/bin/ruff format --check
	$(VENV)/bin/mypy --strict python/rewardc

# Every crate meant for crates.io (all but rewardc-py and rewardc-fuzzgen,
# which are `publish = false`) packages with the files it compiles in; the
# two that embed files (the grammar, the error pages) are also built from
# their packages. Building every package took 20 minutes on a shared 2-core
# machine (drop `--no-verify` to do it).
package-check:
	$(CARGO) package --workspace --exclude rewardc-py --exclude rewardc-fuzzgen --no-verify --allow-dirty --quiet
	$(CARGO) package -p rewardc-diagnostics -p rewardc-syntax --allow-dirty --quiet
	@# One command line, the binary's: the extension links none (clap is not in its graph).
	! $(CARGO) tree -p rewardc-py -e normal --prefix none | grep '^clap'

# Each fragment in mk/ adds its own targets and appends the test targets
# `make test` runs to TEST_EXTRA (editors, docs, backends).
TEST_EXTRA :=
# What the two lanes of `make test` add (see `test` below).
ENV_LANE :=
RUST_LANE :=
# System packages the tests need (fragments append to APT_PACKAGES), installed
# with one apt-get run, only when one of them is missing.
APT_PACKAGES :=
include $(wildcard mk/*.mk)

setup-system:
	@missing=""; for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "apt-get install$$missing"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $$missing; \
	fi

# `make test` runs in three lanes at once, then the rest (scripts/phases.sh
# times each phase and prints a table at the end). The first lane installs
# Debian's packages (apt waits on its mirror, 4 minutes on a fresh machine,
# and nothing before the tests needs them); the second downloads and
# installs the pinned Python environment and the extension, and lints the
# Python side as soon as its environment is there (ruff and mypy, one core,
# no cargo: they need no extension); the third compiles and tests the Rust
# side (one release build, clippy, the tests, the packages, the tools
# fragments append), so the downloads and the lint overlap the compiles.
# Then the Python tests, in the order that fails fastest. Fragments append
# to ENV_LANE, RUST_LANE, TEST_EXTRA.
ENV_LANE := $(VENV)/.installed lint-python $(ENV_LANE) venv
RUST_LANE := build lint-rust test-rust package-check $(RUST_LANE)
PHASES := test-python $(TEST_EXTRA)
test:
	@scripts/phases.sh --lane setup-system --lane "$(ENV_LANE)" --lane "$(RUST_LANE)" -- $(PHASES)

bench: build
	$(REWARDC) bench rewards/paper/axes_priority.reward --n 256 --n 1000000

# The side-by-side suite (rewardc against numpy, numba, JAX, PyTorch and the
# memory floor; HER sampling; vector environments): writes its section of
# docs/performance.md, its plot docs/performance-python.svg and every
# sample in docs/performance-python.json. 5-9 minutes.
bench-python: build venv
	$(PY) -m rewardc.bench --rewardc-bin $(REWARDC) --out docs/performance.md --json docs/performance-python.json

# A fuzzing campaign: every cargo-fuzz target in fuzz/ for FUZZ_SECONDS
# each, one after another on one core (nightly, or stable through
# RUSTC_BOOTSTRAP). Failing inputs land in fuzz/artifacts/TARGET/; copy
# each to crates/rewardc-fuzzgen/regressions/TARGET/ so `make test`
# replays it. The same targets run seeded and bounded in `make test`.
FUZZ_SECONDS ?= 600
FUZZ_TARGETS ?= parse_bytes check_generated jit_vs_interp validate_ir
fuzz:
	command -v cargo-fuzz >/dev/null || $(CARGO) install cargo-fuzz --locked
	mkdir -p fuzz/corpus/parse_bytes fuzz/corpus/check_generated fuzz/corpus/jit_vs_interp fuzz/corpus/validate_ir
	cp $$(find rewards tests/ui -name "*.reward") fuzz/corpus/parse_bytes/
	for t in $(FUZZ_TARGETS); do \
	  cp crates/rewardc-fuzzgen/regressions/$$t/* crates/rewardc-fuzzgen/corpus/$$t/* fuzz/corpus/$$t/ 2>/dev/null; \
	  (cd fuzz && RUSTC_BOOTSTRAP=1 $(CARGO) fuzz run -s none $$t corpus/$$t -- \
	    -max_total_time=$(FUZZ_SECONDS) -rss_limit_mb=4096 -timeout=30 -print_final_stats=1) || exit 1; \
	done

fmt-check:
	$(CARGO) fmt --all -- --check

clean:
	$(CARGO) clean
	rm -rf $(VENV)
