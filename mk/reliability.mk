# mk/reliability.mk — the long reliability runs (issue 8, RELIABILITY.md). Included from the
# top Makefile. The short versions run in every `make test`: the 60 s soak is
# tests/e2e/test_soak.py (e2e-test), the fault tests and the property/fuzz tests run with
# their CI case counts in rust-test and e2e-test.
#
#   make soak   10 min autonomous soak with the policy host; prints the figures
#               (out/soak.json); SOAK_S=... for another length
#   make fuzz   every property/fuzz test with FUZZ_CASES cases each (default 2000; CI runs
#               48-2000 per test), release build, seed fixed

SOAK_S ?= 600
FUZZ_CASES ?= 2000
SOAK_FIGURES := out/soak.json

.PHONY: soak fuzz

soak: build venv py-bridge policy-host
	@mkdir -p $(dir $(SOAK_FIGURES))
	BILATED=$(or $(CARGO_TARGET_DIR),$(CURDIR)/target)/debug/bilated BILATE_SOAK_S=$(SOAK_S) \
	    BILATE_SOAK_FIGURES=$(CURDIR)/$(SOAK_FIGURES) \
	    $(PY) -m pytest -q -s tests/e2e/test_soak.py
	@echo "soak figures ($(SOAK_FIGURES)):" && cat $(SOAK_FIGURES)

fuzz: setup
	set -o pipefail; BILATE_FUZZ_CASES=$(FUZZ_CASES) $(CARGO) test --release --no-fail-fast \
	    -p bilateral --test prop_command \
	    -p recorder --test fuzz_read \
	    -p daemon --test fuzz_config --test prop_safety_envelope \
	    -p sim_touch --test fuzz_scenario \
	    -- --nocapture 2>&1 | grep -E '^(fuzz|prop)_|test result|panicked|minimal failing'
