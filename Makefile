# `make run` and `make test` are the whole quick start; both install what they need first.
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
CHROMIUM ?= /usr/bin/chromium

.PHONY: install run lint test test-fast docs docs-serve screenshots bench bench-agents bench-3d \
        bench-trajectory browser clean

install: $(STAMP)

EXTRAS  := test,dask,figures,ros,docs
# uv: the one on the PATH, else one pip puts in the venv first (from empty caches here uv
# took 29 s against pip's 157 s at load 20, and 17 s against 57 s quiet, 25 Dec), with the
# bytecode compiled as pip does; UV=0 forces plain pip.
UV      ?= $(shell command -v uv 2>/dev/null)

$(STAMP): pyproject.toml
ifeq ($(UV),0)
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[$(EXTRAS)]'
else ifeq ($(UV),)
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check uv
	$(BIN)/uv pip install --quiet --compile-bytecode --python $(BIN)/python -e '.[$(EXTRAS)]'
else
	test -x $(BIN)/python || $(UV) venv --quiet --python $(PY) $(VENV)
	$(UV) pip install --quiet --compile-bytecode --python $(BIN)/python -e '.[$(EXTRAS)]'
endif
	touch $(STAMP)

# Debian's chromium for the browser tests; Playwright's own browser download cannot work offline.
browser:
	@test -x $(CHROMIUM) || { \
	  if [ "$$(id -u)" = 0 ]; then apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; \
	  else sudo apt-get update -qq && sudo DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; fi; }

# Viewer flags go in ARGS: make run ARGS="--port 8090 --scenario static_scenarios/door.json"
ARGS ?=
run: install
	$(BIN)/sfc-viewer $(ARGS)

# ruff and mypy, configured in pyproject.toml; both test targets run it first (mypy: 12 s cold,
# under a second from its cache).
lint: install
	$(BIN)/ruff check .
	$(BIN)/mypy

# Four workers on 2 cores (the suite's tests are independent: ports are 0, files under
# tmp_path), since the browser tests spend most of their time waiting on Chromium's frames: a
# clean CI with three used 0.8 of a core on average (12.2 CPU-minutes in 15:16).  A test file
# per worker, so module fixtures are built once; the longest files go first
# (tests/conftest.py, tests/durations.json): without --no-loadscope-reorder xdist would
# reorder them by their number of tests, which ran the long browser files last.
# tests/warm_numba.py first fills numba's cache: on a clean clone each worker and each CLI
# test's child compiled the same kernels side by side (27 s of CPU a process).  Two parts,
# the team loop (35 s of compile alone) and the rest, side by side (55 -> 43 s cold), beside
# the lint and the docs build.
test: install browser
	@rm -f $(VENV)/.warm-team; \
	  $(BIN)/python tests/warm_numba.py team $(VENV)/.warm-team & team=$$!; \
	  $(BIN)/python tests/warm_numba.py rest $(VENV)/.warm-team & rest=$$!; \
	  $(MAKE) --no-print-directory lint docs; done=$$?; wait $$team; wait $$rest; exit $$done
	$(BIN)/python -m pytest -q -n 4 --dist loadfile --no-loadscope-reorder -m "not soak"

# The edit-test loop: everything but the browser tests and the few that start other programs
# (sfc-viewer itself: entry points, exit codes, signals; a Dask cluster); make test stays the
# whole suite.
test-fast: install lint
	$(BIN)/python -m pytest -q -m "not browser and not subprocess and not soak"

# The live server for 10 minutes (issue 25): 8 scripted websocket tabs and a random driver;
# RSS, the log, every tab's last frame (and a Chromium tab's scene) and the autosave checked;
# -s prints its figures.  SFC_SOAK_SECONDS shortens it.
soak: install browser
	SFC_SOAK=1 $(BIN)/python -m pytest -q -s -m soak tests/gui/test_soak.py

# The docs site (mkdocs-material): --strict, so a broken link, anchor or missing page fails.
docs: install
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

docs-serve: install
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs serve --dev-addr 127.0.0.1:8000

# The PNGs and the GIF under docs/screenshots, and the shared Example 1 the docs link, made by the browser tests that take them (marked
# `screenshots`; make test runs them too, writing to a temporary folder instead).
screenshots: install browser
	SFC_DOCS_SHOTS=1 $(BIN)/python -m pytest -q -m screenshots
	$(BIN)/sfc-viewer record static_scenarios/example1.json -o docs/screenshots/example1.gif \
	  --numbers --size 480 --fps 8
	$(BIN)/sfc-viewer share example1 -o docs/share/example1.html --quiet

bench: install
	$(BIN)/sfc-viewer bench

# Several agents (issue 11): the K table, the speed-up bars and planning time at iteration 10.
bench-agents: install
	$(BIN)/python benchmarks/bench_agents.py --repeat 3

# Voxels (issue 13): plan time at iterations 6 and 7, per-move time, the revisits table.
bench-3d: install
	$(BIN)/python benchmarks/bench_3d.py --repeat 3

# Trajectories (issue 14): arc and dubins at iteration 8 against their bars, and the README's
# table of each method on Example 1 and sparse_100.
bench-trajectory: install
	$(BIN)/python benchmarks/bench_trajectory.py --repeat 3

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache site
