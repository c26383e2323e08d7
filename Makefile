# bilate — every set-up step lives here, so a fresh machine needs only `make demo` or
# `make test`. Targets are idempotent: a second run only redoes what changed.
SHELL := /bin/bash
.DEFAULT_GOAL := test
export CARGO_TERM_COLOR ?= never
CARGO ?= cargo

.PHONY: test demo setup rust-toolchain build lint rust-test e2e-test bench clean

include mk/python.mk
include mk/system.mk
-include mk/reliability.mk

rust-toolchain:
	@command -v $(CARGO) >/dev/null || { echo "make: cargo not found: install Rust (rustup) first" >&2; exit 2; }
	@$(CARGO) fmt --version >/dev/null 2>&1 || rustup component add rustfmt
	@$(CARGO) clippy --version >/dev/null 2>&1 || rustup component add clippy

setup: rust-toolchain venv

# Benchmarks only (cyclictest): `make bench` installs rt-tests, tests do not need it.

build: setup
	$(CARGO) build --all-targets --all-features

lint: setup
	$(CARGO) fmt --all --check
	$(CARGO) clippy --all-targets --all-features -- -D warnings
	PYO3_PYTHON=$(abspath $(PY)) $(CARGO) clippy -p py_bridge --all-targets -- -D warnings

rust-test: build
	$(CARGO) test --all-features

# Cross-crate, cross-language end-to-end tests (tests/e2e): the real bilated binary.
e2e-test: build venv
	BILATED=$(CURDIR)/target/debug/bilated $(PY) -m pytest -q tests/e2e

test: lint py-lint rust-test py-test e2e-test

bench: setup system-deps
	$(CARGO) bench -p bilateral --bench control_step
	$(CARGO) bench -p sim_touch --bench trial
	$(CARGO) bench -p recorder --bench record
	bench/loop_jitter.sh 30 80
	$(CARGO) bench -p daemon --bench roundtrip

# Until `bilate experiment --quick` lands (issue 7), the demo runs the pipeline it will
# automate, small: one recorded demonstration and its replay; 4ch demonstrations of the
# four trained foods; an SM-4CH model; its closed-loop evaluation on the paper's 12
# conditions (the Table III-shaped table is printed at the end).
DEMO := out/demo
demo: build py-bridge
	rm -rf $(DEMO) && mkdir -p $(DEMO)
	target/debug/bilated sim --scenario scenarios/salad1.toml --method teleop-4ch --seed 3 \
	    --json --out $(DEMO)/salad1.mcap
	target/debug/bilated sim --scenario scenarios/salad1.toml --method autonomous \
	    --replay $(DEMO)/salad1.mcap --seed 3 --json --out $(DEMO)/replay.mcap
	$(VENV)/bin/bilate collect --method 4ch --trials-per-food 5 --out $(DEMO)/demos-4ch
	$(VENV)/bin/bilate train --method sm-4ch --target residual --data $(DEMO)/demos-4ch \
	    --out $(DEMO)/model-sm-4ch --epochs 30 > $(DEMO)/train.json
	$(VENV)/bin/bilate eval --model $(DEMO)/model-sm-4ch --trials 5 --out $(DEMO)/eval-sm-4ch

clean:
	$(CARGO) clean
