# The pen-wiggling hand: set-up, run, test, benchmarks.
#
#   make run     set up .venv if needed, then run the demo
#   make test    set up .venv if needed, then `make lint`, then the test suite (TEST_JOBS=3 workers, then the exclusive tests alone)
#   make lint    set up .venv if needed, then ruff check, ruff format --check, mypy
#   make bench   set up .venv if needed, then run every benchmarks/*.py (all of them; lists those that missed)
#   make venv    only the set-up, numba kernels compiled included (idempotent: a second run installs nothing)
#
# The set-up needs only `python3` (3.11 on this machine kind) and PyPI: it
# creates .venv, installs the pinned requirements.txt (ROS 2 Jazzy's rclpy and
# messages included, as wheels) and the six src/ packages in editable mode,
# built by the pinned setuptools (--no-build-isolation: nothing unpinned).

SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
.DEFAULT_GOAL := help

PYTHON ?= python3
VENV := .venv
VPY := $(VENV)/bin/python
PIP_VERSION := 26.3
# in dependency order: pen_lab (the lab) depends on pen_hand (the product), never the other way
PACKAGES := pen_common pen_sim_node pen_estimator_node pen_controller_node pen_hand pen_lab
SETUP_FILES := $(foreach p,$(PACKAGES),src/$(p)/setup.py src/$(p)/setup.cfg)
# tf2_msgs (/tf, /tf_static) is not on PyPI: built from its .msg into .venv by the ROS
# interface generators of the pinned wheels (cmake and gcc of the machine; ~15 s)
TF2_MSGS := interfaces/tf2_msgs
TF2_FILES := $(TF2_MSGS)/CMakeLists.txt $(TF2_MSGS)/package.xml $(TF2_MSGS)/msg/TFMessage.msg
TF2_BUILD := $(VENV)/build/tf2_msgs
# Inside .venv, so that deleting .venv also forgets the set-up.
STAMP := $(VENV)/.make-stamp
# Several people may `make test` in one work tree at once: one set-up at a time.
LOCK := .make-stamp.lock
PYTEST_ARGS ?=

.PHONY: help venv run lint test bench

help:
	@sed -n 's/^#   //p' $(firstword $(MAKEFILE_LIST))

venv: $(STAMP)

$(STAMP): requirements.txt $(SETUP_FILES) $(TF2_FILES)
	@exec 9>$(LOCK); flock 9; \
	if [ -f $@ ] && [ -z "$$(find $^ -newer $@)" ]; then \
	  echo "make venv: $(VENV) was set up meanwhile by another make"; exit 0; fi; \
	set -x; \
	[ -x $(VPY) ] || $(PYTHON) -m venv $(VENV); \
	$(VPY) -m pip install --quiet --upgrade pip==$(PIP_VERSION); \
	: "make venv: installing requirements.txt (0.5-5 min on first use; pip shows each package)"; \
	$(VPY) -m pip install --progress-bar on -r requirements.txt; \
	PYTHONWARNINGS='ignore:Editable installation' \
	  $(VPY) -m pip install --quiet --no-deps --no-build-isolation $(foreach p,$(PACKAGES),-e src/$(p)); \
	: "make venv: building tf2_msgs from $(TF2_MSGS) into $(VENV) (log: $(TF2_BUILD).log)"; \
	venv="$(CURDIR)/$(VENV)"; mkdir -p $(dir $(TF2_BUILD)); \
	if ! { PATH="$$venv/bin:$$PATH" cmake -S $(TF2_MSGS) -B $(TF2_BUILD) -DCMAKE_PREFIX_PATH="$$venv" \
	         -DCMAKE_INSTALL_PREFIX="$$venv" -DPython3_EXECUTABLE="$$venv/bin/python" -DBUILD_TESTING=OFF \
	       && PATH="$$venv/bin:$$PATH" cmake --build $(TF2_BUILD) -j2 \
	       && cmake --install $(TF2_BUILD); } >$(TF2_BUILD).log 2>&1; then \
	  tail -n 40 $(TF2_BUILD).log >&2; echo "make venv: building tf2_msgs failed (all of it: $(TF2_BUILD).log)" >&2; exit 1; fi; \
	$(VPY) -c "import tf2_msgs.msg"; \
	: "make venv: compiling the nodes' numba kernels into their cache (~10 s of CPU once; a node would otherwise compile them at its first start)"; \
	$(VPY) -m pen_hand.core.kernels; \
	touch $@

run: $(STAMP)
	$(VENV)/bin/pen-hand run

# Settings in pyproject.toml (ruff: lint rules, format; mypy: src, scripts, benchmarks).
# A few seconds; `make test` runs it first, so CI enforces it.
lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/mypy

# Two phases (tests/conftest.py): every test that may share the machine, on TEST_JOBS pytest-xdist
# workers with a whole module per worker (a module's graph run starts once); then the few marked
# `exclusive` (they measure the machine's pace or a wall-clock window) alone, on one process whatever
# PYTEST_ARGS says.  Both run, whatever the first gives, unless it was interrupted (Ctrl-C).
# pytest's exit code 5 ("no tests collected") fails only when neither phase collected a test
# (PYTEST_ARGS may select tests of one phase only): this suite always has tests.
# Three workers on this 2-core machine kind: a graph test spends much of its time waiting (DDS
# discovery, a stopped recorder, real-time runs), which a third worker's CPU work fills.  Phase 1
# alone, in turn: 302 s on 3 workers, 354 s on 2, 336 s on 4; both phases, twice in turn, x0.88 and
# x0.89 on 3 against 2 (docs/results.md, "Set-up").  TEST_JOBS=N overrides it.
TEST_JOBS ?= 3
test: $(STAMP) lint
	@export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST; \
	echo "make test: phase 1 of 2, the tests that may share the machine, on $(TEST_JOBS) workers"; \
	shared=0; $(VPY) -m pytest -n $(TEST_JOBS) --dist loadscope --exclusive=skip $(PYTEST_ARGS) || shared=$$?; \
	if [ $$shared -eq 2 ]; then echo "make test: interrupted in phase 1" >&2; exit 2; fi; \
	echo "make test: phase 2 of 2, the tests that measure the machine's pace, alone"; \
	alone=0; $(VPY) -m pytest --exclusive=only $(PYTEST_ARGS) -n 0 || alone=$$?; \
	if [ $$shared -eq 5 ] && [ $$alone -eq 5 ]; then echo "make test: pytest collected no tests: failing" >&2; exit 5; fi; \
	for rc in $$shared $$alone; do if [ $$rc -ne 0 ] && [ $$rc -ne 5 ]; then \
	  echo "make test: failed (phase 1 exit $$shared, phase 2 exit $$alone)" >&2; exit $$rc; fi; done; \
	echo "make test: both phases passed"

bench: $(STAMP)
	@shopt -s nullglob; files=(benchmarks/*.py); \
	if [ $${#files[@]} -eq 0 ]; then echo "make bench: no benchmarks/*.py" >&2; exit 1; fi; \
	missed=(); for f in "$${files[@]}"; do echo "== $$f"; $(VPY) "$$f" || missed+=("$$f"); done; \
	if [ $${#missed[@]} -gt 0 ]; then \
	  echo "make bench: $${#missed[@]} of $${#files[@]} missed their target (or failed): $${missed[*]}" >&2; exit 1; fi; \
	echo "make bench: all $${#files[@]} benchmarks met their targets"
