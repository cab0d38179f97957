# Two commands set everything up on a fresh machine: `make demo` and `make test`.
VENV ?= .venv
PYTHON ?= python3
BIN := $(VENV)/bin
PLUGINS := $(sort $(patsubst %/pyproject.toml,%,$(wildcard plugins/*/pyproject.toml)))
# A plugin's install steps that pip cannot express live in its own install.sh (run after pip).
INSTALL_HOOKS := $(sort $(wildcard plugins/*/install.sh))
STAMP := $(VENV)/.robossl-installed
export MUJOCO_GL ?= egl

.PHONY: install demo test test-fast lint format bench clean

install: $(STAMP)

# torch is pinned to the CPU wheel this machine carries; everything else installs editable.
$(STAMP): pyproject.toml $(wildcard plugins/*/pyproject.toml) $(INSTALL_HOOKS)
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet torch==2.13.0
	$(BIN)/python -m pip install --quiet -e ".[dev]" $(foreach p,$(PLUGINS),-e $(p))
	$(foreach hook,$(INSTALL_HOOKS),bash $(hook) $(BIN)/python &&) true
	touch $@

demo: install
	bash scripts/demo.sh

test: install
	$(BIN)/python -m pytest -n 2 -q --durations=15

# The inner loop: every test but the `slow` ones (conftest.py: the CLI, a fresh interpreter,
# wheels, whole runs, long simulations); under 3 minutes on 2 cores.
test-fast: install
	$(BIN)/python -m pytest -n 2 -q -m "not slow" --durations=10

lint: install
	$(BIN)/ruff check platform plugins tests benchmarks
	$(BIN)/ruff format --check platform plugins tests benchmarks

format: install
	$(BIN)/ruff format platform plugins tests benchmarks
	$(BIN)/ruff check --fix platform plugins tests benchmarks

clean:
	rm -rf $(VENV) outputs build *.egg-info
