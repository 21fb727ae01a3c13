# AirExo: the two commands a new user needs are `make demo` and `make test`.
# Everything they need is installed by the targets below (a local .venv, Debian packages).
SHELL := /bin/bash
# Python 3.12 where it exists (flexivrdk ships 3.10/3.12 wheels only): a pyenv-installed 3.12 even when
# it is not pyenv's global version, else python3.12 on PATH, else python3 (3.11+).
PY_BOOT ?= $(shell ls -d $$(pyenv root 2>/dev/null || echo /nonexistent)/versions/3.12*/bin/python3.12 2>/dev/null | tail -1 \
             || true)
ifeq ($(PY_BOOT),)
PY_BOOT := $(shell command -v python3.12 || command -v python3)
endif
VENV := .venv
PY := $(VENV)/bin/python
BUILD := build
APT_PKGS := gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm cmake ninja-build clang libclang-rt-dev
# Each area adds its own targets in mk/<area>.mk and may append to these:
TEST_PREREQS :=# built before the tests run (e.g. the ARM image)

.DEFAULT_GOAL := demo
.PHONY: demo test setup deps native sim test-c test-py lint bench clean

-include mk/*.mk

# The simulated exoskeleton streamed for 5 s, then sim -> calibration -> teleop of the sim robot
# with the live view saved to an .rrd (mk/robot.mk: demo-teleop).
demo: setup native
	$(VENV)/bin/airexo-host stream --seconds 5
	@$(MAKE) --no-print-directory demo-teleop

test: setup native $(TEST_PREREQS)
	cd $(BUILD) && ctest --output-on-failure
	$(PY) -m ruff check host tests bench cad
	$(PY) -m pytest; rc=$$?; if [ $$rc -eq 5 ]; then echo "pytest: no tests collected"; exit 1; fi; exit $$rc

# Debian packages (cross compiler, emulator, build tools); skipped when already present.
deps:
	@missing=""; for p in $(APT_PKGS); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages:$$missing"; \
	  SUDO=$$( [ "$$(id -u)" -eq 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && $$SUDO apt-get install -y -qq $$missing; \
	fi

$(VENV)/.installed: host/pyproject.toml
	@test -n "$(PY_BOOT)" || { echo "error: Python 3.11+ not found; install python3.12" >&2; exit 1; }
	$(PY_BOOT) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e 'host[dev]'
	touch $@

setup: deps $(VENV)/.installed

native: deps
	cmake -S . -B $(BUILD) -G Ninja >/dev/null
	cmake --build $(BUILD)

sim: native

test-c: native
	cd $(BUILD) && ctest --output-on-failure

test-py: setup native
	$(PY) -m pytest

lint: setup
	$(PY) -m ruff check host tests bench cad

bench: setup native
	$(PY) bench/run.py

clean:
	rm -rf $(BUILD)
