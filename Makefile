# vreact: `make demo` and `make test` are the whole quick start.
# Every target installs what it needs into .venv first (idempotent: a stamp file
# records the install; it is redone only when pyproject.toml or this file changes).

PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
export MUJOCO_GL ?= egl
# Torch is pinned: pip takes these exact wheels from this machine's local disk;
# an unpinned torch pulls several GB.
TORCH_PINS := torch==2.14.1 torchvision==0.29.1

.PHONY: all install check-system demo test lint format bench calibrate clean

all: install

check-system:
	@for pkg in libegl1 libgl1-mesa-dri; do \
	  dpkg-query -W -f='$${Status}\n' $$pkg 2>/dev/null | grep -q "install ok installed" || { \
	    echo "error: Debian package '$$pkg' is missing; MuJoCo's EGL renderer needs it."; \
	    echo "fix:   apt-get update && apt-get install -y libegl1 libgl1-mesa-dri"; exit 1; }; \
	done

$(STAMP): pyproject.toml Makefile
	@$(MAKE) --no-print-directory check-system
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q $(TORCH_PINS)
	$(PY) -m pip install -q -e '.[dev,ray]'
	touch $(STAMP)

install: $(STAMP)

demo: install
	$(VENV)/bin/vreact demo --out runs/demo

test: install
	$(PY) -m pytest

lint: install
	$(VENV)/bin/ruff check src tests benchmarks
	$(VENV)/bin/ruff format --check src tests benchmarks

format: install
	$(VENV)/bin/ruff format src tests benchmarks
	$(VENV)/bin/ruff check --fix src tests benchmarks

bench: install
	$(PY) benchmarks/env_throughput.py
	$(PY) benchmarks/mpc_latency.py

calibrate: install
	$(VENV)/bin/vreact calibrate --split test --throws 1000 --out runs/calibration

clean:
	rm -rf $(VENV) runs .pytest_cache
