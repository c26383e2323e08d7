# bilate — every set-up step lives here, so a fresh machine needs only `make demo` or
# `make test`. Targets are idempotent: a second run only redoes what changed.
SHELL := /bin/bash
.DEFAULT_GOAL := test
export CARGO_TERM_COLOR ?= never
CARGO ?= cargo

.PHONY: test demo experiment setup rust-toolchain build policy-host lint rust-test e2e-test bench clean

include mk/python.mk
include mk/system.mk
-include mk/reliability.mk

rust-toolchain:
	@command -v $(CARGO) >/dev/null || { echo "make: cargo not found: install Rust (rustup) first" >&2; exit 2; }
	@$(CARGO) fmt --version >/dev/null 2>&1 || rustup component add rustfmt
	@$(CARGO) clippy --version >/dev/null 2>&1 || rustup component add clippy

setup: rust-toolchain venv

# The model of the policy-step benchmark: paper-size (2×50), seeded random weights.
BENCH_MODEL ?= out/bench/policy-model/model.json

# Benchmarks only (cyclictest): `make bench` installs rt-tests, tests do not need it.

build: setup
	$(CARGO) build --all-targets --all-features

# The policy host `bilate-policy-host` (policy_host/, torch embedded through PyO3): linked
# against the venv's interpreter (rpath to its libpython, the venv as its default). Dev
# profile: it reuses target/debug's iceoryx2 and policy artifacts. Not a default member, so
# `build` does not make it.
policy-host: setup
	PYO3_PYTHON=$(abspath $(PY)) $(CARGO) build -p policy_host

lint: setup
	$(CARGO) fmt --all --check
	$(CARGO) clippy --all-targets --all-features -- -D warnings
	PYO3_PYTHON=$(abspath $(PY)) $(CARGO) clippy -p py_bridge --features abi3 --all-targets -- -D warnings
	PYO3_PYTHON=$(abspath $(PY)) $(CARGO) clippy -p policy_host --all-targets -- -D warnings

rust-test: build
	$(CARGO) test --all-features
	PYO3_PYTHON=$(abspath $(PY)) $(CARGO) test -p policy_host

# Cross-crate, cross-language end-to-end tests (tests/e2e): the real bilated binary.
e2e-test: build venv policy-host
	BILATED=$(CURDIR)/target/debug/bilated $(PY) -m pytest -q tests/e2e

test: lint py-lint rust-test py-test e2e-test

# `bilate policy serve` (tests/test_serve.py) runs the Rust host.
py-test: policy-host

bench: setup system-deps $(BENCH_MODEL)
	$(CARGO) bench -p bilateral --bench control_step
	$(CARGO) bench -p sim_touch --bench trial
	$(PY) -m pip --disable-pip-version-check install --quiet --editable '$(PY_TRAIN_DIR)[bench]'
	$(CARGO) build --release -p sim_touch --example demo_rate
	$(PY) bench/world_yardstick.py --pairs 5
	$(CARGO) bench -p recorder --bench record
	bench/record_overhead.sh 7
	$(CARGO) run --release -p sim_touch --features record --example record_rate -- 9
	bench/loop_jitter.sh 30 80
	$(CARGO) bench -p daemon --bench roundtrip
	PYO3_PYTHON=$(abspath $(PY)) $(CARGO) build --release -p policy_host
	target/release/bilate-policy-host bench --model $(dir $(BENCH_MODEL)) --steps 2000

$(BENCH_MODEL): bench/policy_model.py | venv
	$(PY) bench/policy_model.py $(dir $(BENCH_MODEL))

# The main job, small: `bilate experiment --quick` (protocols/quick.toml) — demonstrations
# under 4ch and position-symmetric control, the paper's three models trained to convergence,
# evaluated on the paper's 12 conditions and held-out ones, replay diagnostics, report and
# figures in out/experiment-quick; the Table III-shaped table is printed at the end. A second
# run reuses every complete stage. The full protocol: `make experiment` (≤ 90 min; 78.6 min measured, nineteenth session).
demo: build py-bridge policy-host
	$(VENV)/bin/bilate experiment --quick --out out/experiment-quick

experiment: build py-bridge
	$(VENV)/bin/bilate experiment --out out/experiment-full

clean:
	$(CARGO) clean
