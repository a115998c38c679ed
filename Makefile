# vreact: `make demo` and `make test` are the whole quick start.
# Every target installs what it needs into .venv first (idempotent: a stamp file
# records the install; it is redone only when pyproject.toml or this file changes).

PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
export MUJOCO_GL ?= egl
# Torch is pinned (in the lock too; `make lock` keeps these): pip takes these exact wheels from
# this machine's local disk;
# an unpinned torch pulls several GB.
TORCH_PINS := torch==2.14.1 torchvision==0.29.1

.PHONY: all install lock check-system demo test test-fast lint format bench calibrate clean

all: install

check-system:
	@for pkg in libegl1 libgl1-mesa-dri; do \
	  dpkg-query -W -f='$${Status}\n' $$pkg 2>/dev/null | grep -q "install ok installed" || { \
	    echo "error: Debian package '$$pkg' is missing; MuJoCo's EGL renderer needs it."; \
	    echo "fix:   apt-get update && apt-get install -y libegl1 libgl1-mesa-dri"; exit 1; }; \
	done

# The lock decides what is installed (tools/lock.py; docs/reproducibility.md): every package
# at an exact version with its hashes, then the project itself with --no-deps, then the
# check that the lock satisfies pyproject.toml and is what the venv holds.
LOCKS := requirements.lock requirements-nodeps.lock

EXAMPLE := examples/vreact_servo

$(STAMP): pyproject.toml Makefile $(LOCKS) $(EXAMPLE)/pyproject.toml
	@$(MAKE) --no-print-directory check-system
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --require-hashes --no-deps -r requirements.lock
	$(PY) -m pip install -q --require-hashes --no-deps -r requirements-nodeps.lock
	$(PY) -m pip install -q --no-deps --no-build-isolation -e .
	# the agent from outside the project (docs/benchmark.md), through its entry point
	$(PY) -m pip install -q --no-deps --no-build-isolation -e $(EXAMPLE)
	$(PY) tools/lock.py check --installed
	touch $(STAMP)

install: $(STAMP)

# Rewrite requirements.lock from pyproject.toml (pip-tools), keeping every pin that still
# satisfies it; UPGRADE="NAME==VERSION ..." moves those packages on purpose. A changed lock
# is committed together with the records that `vreact report results --check` then calls
# stale, re-recorded.
UPGRADE ?=
# (not after `install`: its check refuses a lock that no longer matches pyproject.toml,
# which is what `make lock` mends; a changed lock then reinstalls at the next target);
# pip-tools itself is installed at the lock's versions (its pins, without hashes, as constraints)
lock:
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	sed -e '/--hash/d' -e 's/ \\$$//' requirements.lock > $(VENV)/lock-constraints.txt
	$(PY) -m pip install -q -c $(VENV)/lock-constraints.txt pip-tools
	CUSTOM_COMPILE_COMMAND="make lock" $(VENV)/bin/pip-compile --quiet --extra train \
	  --extra ray --extra dev --generate-hashes --allow-unsafe --strip-extras \
	  --no-emit-index-url --no-emit-find-links --no-emit-trusted-host \
	  $(foreach p,$(TORCH_PINS) $(UPGRADE),-P $(p)) -o requirements.lock pyproject.toml
	$(PY) tools/lock.py nodeps
	$(PY) tools/lock.py check

demo: install
	$(VENV)/bin/vreact demo --out runs/demo

# both cores (pytest-xdist); Ray and kill tests each on one worker (loadgroup)
XDIST := -n 2 --dist loadgroup
test: install
	$(PY) -m pytest $(XDIST)

# the inner loop: everything but the slow, Ray, packaging and kill tests (tests/conftest.py)
test-fast: install
	$(PY) -m pytest $(XDIST) -m "not slow and not ray and not packaging and not kill"

lint: install
	$(VENV)/bin/ruff check src tests benchmarks tools examples
	$(VENV)/bin/ruff format --check src tests benchmarks tools examples

format: install
	$(VENV)/bin/ruff format src tests benchmarks tools examples
	$(VENV)/bin/ruff check --fix src tests benchmarks tools examples

bench: install
	$(PY) benchmarks/env_throughput.py
	$(PY) benchmarks/mpc_latency.py

calibrate: install
	$(VENV)/bin/vreact calibrate --split val --throws 1000 --out runs/calibration

clean:
	rm -rf $(VENV) runs .pytest_cache
