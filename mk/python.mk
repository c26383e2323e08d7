# mk/python.mk — the Python environment of python/train (package `bilate`).
#
# Included from the top Makefile; also usable alone:
#     make -f mk/python.mk venv py-lint py-test
#
# `venv` is idempotent and cheap: the install is recorded in a stamp file whose name carries
# a hash of python/train/pyproject.toml, so nothing runs until that file's content changes
# (its mtime does not matter). When it runs, an existing venv is reused if its interpreter
# still works, torch is installed only when it is not importable (pip then leaves a torch that
# satisfies the pin alone), and the package is (re)installed in editable mode with its deps.

VENV ?= .venv
PY := $(VENV)/bin/python
PYTHON3 ?= python3

PY_TRAIN_DIR := python/train
PY_PYPROJECT := $(PY_TRAIN_DIR)/pyproject.toml
PY_EXTRAS ?= dev,build
# The torch requirement exactly as pyproject.toml pins it (one source of truth).
PY_TORCH_REQ := $(shell sed -n 's/^[[:space:]]*"\(torch[^"]*\)".*/\1/p' $(PY_PYPROJECT) | head -n 1)
PY_STAMP_KEY := $(shell { cat $(PY_PYPROJECT); echo "$(PY_EXTRAS)"; } | sha256sum | cut -c1-16)
PY_STAMP := $(VENV)/.bilate-install-$(PY_STAMP_KEY)
PIP := $(PY) -m pip --disable-pip-version-check

.PHONY: venv py-lint py-format py-test

venv: $(PY_STAMP)

$(PY_STAMP):
	@set -e; \
	if ! $(PYTHON3) -c 'import sys; sys.exit(sys.version_info < (3, 11))'; then \
	  echo "mk/python.mk: $(PYTHON3) is older than 3.11" >&2; exit 1; \
	fi; \
	if ! $(PY) -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2>/dev/null; then \
	  echo "venv: creating $(VENV) with $$($(PYTHON3) --version)"; \
	  rm -rf $(VENV); \
	  $(PYTHON3) -m venv $(VENV); \
	fi; \
	if $(PY) -c 'import torch' 2>/dev/null; then \
	  echo "venv: torch $$($(PY) -c 'import torch; print(torch.__version__)') already importable"; \
	else \
	  echo "venv: installing $(PY_TORCH_REQ) (large download, once)"; \
	  $(PIP) install --quiet '$(PY_TORCH_REQ)'; \
	fi; \
	echo "venv: installing $(PY_TRAIN_DIR)[$(PY_EXTRAS)] (editable)"; \
	$(PIP) install --quiet --editable '$(PY_TRAIN_DIR)[$(PY_EXTRAS)]'; \
	rm -f $(VENV)/.bilate-install-*; \
	touch $@; \
	echo "venv: ready ($(PY))"

# py_bridge: the PyO3 module `bilate_sim` (maturin, release build) installed into the venv;
# rebuilt when a Rust source it depends on changes.
PY_BRIDGE_SOURCES := $(shell find py_bridge crates -name '*.rs' -o -name 'Cargo.toml' 2>/dev/null) \
	py_bridge/pyproject.toml py_bridge/bilate_sim.pyi Cargo.toml
PY_BRIDGE_STAMP := $(VENV)/.bilate-sim-installed

.PHONY: py-bridge
py-bridge: $(PY_BRIDGE_STAMP)

$(PY_BRIDGE_STAMP): $(PY_STAMP) $(PY_BRIDGE_SOURCES)
	VIRTUAL_ENV=$(abspath $(VENV)) $(VENV)/bin/maturin develop --release -q -m py_bridge/Cargo.toml
	touch $@

py-lint: venv
	$(PY) -m ruff check python/ tests/
	$(PY) -m ruff format --check python/ tests/

py-format: venv
	$(PY) -m ruff check --fix python/
	$(PY) -m ruff format python/

py-test: venv py-bridge
	$(PY) -m pytest -q $(PY_TRAIN_DIR)/tests
