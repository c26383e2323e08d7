# bilate — every set-up step lives here, so a fresh machine needs only `make demo` or
# `make test`. Targets are idempotent: a second run only redoes what changed.
SHELL := /bin/bash
.DEFAULT_GOAL := test
export CARGO_TERM_COLOR ?= never
CARGO ?= cargo

.PHONY: test demo setup rust-toolchain build lint rust-test bench clean

include mk/python.mk

rust-toolchain:
	@command -v $(CARGO) >/dev/null || { echo "make: cargo not found: install Rust (rustup) first" >&2; exit 2; }
	@$(CARGO) fmt --version >/dev/null 2>&1 || rustup component add rustfmt
	@$(CARGO) clippy --version >/dev/null 2>&1 || rustup component add clippy

setup: rust-toolchain venv

build: setup
	$(CARGO) build --workspace --all-targets

lint: setup
	$(CARGO) fmt --all --check
	$(CARGO) clippy --workspace --all-targets -- -D warnings

rust-test: build
	$(CARGO) test --workspace

test: lint py-lint rust-test py-test

bench: setup
	$(CARGO) bench -p bilateral --bench control_step

demo: build
	@echo "bilate: the end-to-end experiment (bilate experiment --quick) is not built yet;"
	@echo "        for now make demo builds the workspace and runs the core benchmark."
	$(CARGO) bench -p bilateral --bench control_step -- --warm-up-time 1 --measurement-time 3

clean:
	$(CARGO) clean
