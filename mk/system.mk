# mk/system.mk — system packages the benchmarks need (Debian/Ubuntu). Idempotent: a tool
# already on PATH is not reinstalled.
#     make -f mk/system.mk system-deps
#
# rt-tests: cyclictest, the reference wake-up latency of bench/loop_jitter.sh.

.PHONY: system-deps

system-deps:
	@if command -v cyclictest >/dev/null 2>&1; then \
	  echo "system-deps: cyclictest already installed ($$(command -v cyclictest))"; \
	else \
	  echo "system-deps: installing rt-tests (cyclictest)"; \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && $$SUDO apt-get install -y -qq rt-tests; \
	fi
