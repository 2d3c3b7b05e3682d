# Two commands do everything on a fresh Debian 12 machine (as root):
#   make demo   install what is missing, build, run the main job on a built-in scenario
#   make test   install what is missing, build, run the whole test suite
#   make asan   a clang ASan+UBSan tree (build-asan): the unit tests and a few CLI runs
#   make fuzz   the same tree's libFuzzer targets, each for FUZZ_SECONDS (README "Fuzzing")
BUILD ?= build
JOBS  ?= $(shell nproc 2>/dev/null || echo 2)
DEMO  ?= results/demo
# One clang tree for the sanitizers and the fuzzers. -O1 -g with assertions on (no NDEBUG:
# Eigen's index checks and nlohmann's JSON_ASSERT stay), _GLIBCXX_ASSERTIONS for std::vector
# bounds; every UBSan report is fatal. The CLI's own sources at -O0 (UVS_CLI_OPTIMIZATION,
# CMakeLists.txt says why).
ASAN_BUILD   ?= build-asan
# Two UBSan checks are left out, each 8-9 % of the tree's build (measured on sim/jacobian.cpp:
# 48 s -> 39.5 s without both) for little the tree would not catch otherwise: alignment (Eigen's
# own assertion, on here, checks the aligned fixed-size objects; x86-64 loads the rest) and
# pointer-overflow (arithmetic that wraps the address space: an access through such a pointer
# lands outside every object, where ASan or the MMU stops it).
SAN_FLAGS    := -fsanitize=address,undefined -fno-sanitize=alignment,pointer-overflow \
                -fno-sanitize-recover=undefined -fno-omit-frame-pointer
FUZZ_SECONDS ?= 60
FUZZ_TIMEOUT ?= 10
FUZZ_RSS_MB  ?= 2048
FUZZ_TARGETS ?= scenario log stream_log trajectory evaluations report_json
# ASan+UBSan test runs: the sanitizer tests skip what is too slow under ASan (README).
# Within CI's budget the sanitizer tree builds the libraries, the uvs executable, the fuzz and
# replay targets and the light unit tests; the integrator-heavy suites (sim, verify, tune,
# reports, the CLI suite) run in the release tree only (make asan-all builds everything).
ASAN_TARGETS ?= uvs test_core test_io test_identify $(foreach t,$(FUZZ_TARGETS),fuzz_$(t))
ASAN_CTEST_EXCLUDE ?= _NOT_BUILT|install_consumer|example_
export ASAN_OPTIONS  ?= detect_leaks=1:abort_on_error=1:strict_string_checks=1
export UBSAN_OPTIONS ?= print_stacktrace=1:halt_on_error=1

.PHONY: all deps build test demo bench clean asan-build asan asan-all fuzz

all: build

deps:
	@bash scripts/install-deps

# The benchmarks are built by `make bench` only: make test and make demo (and CI) skip them.
BENCH ?= OFF
build: deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release -DUVS_BUILD_TESTS=ON -DUVS_BUILD_BENCH=$(BENCH)
	cmake --build $(BUILD) -j$(JOBS)

test: build
	cd $(BUILD) && ctest --output-on-failure -j$(JOBS)

demo: build
	@mkdir -p $(DEMO)
	$(BUILD)/uvs model --preset thesis-sim2 -o $(DEMO)/model.json
	$(BUILD)/uvs simulate --preset thesis-sim2 --verify -o $(DEMO)/thesis-sim2
	$(BUILD)/uvs report $(DEMO)/thesis-sim2 -o $(DEMO)/report
	@echo "demo: thesis-sim2 simulated (80 s, CVODES) and verified; results in $(DEMO)/thesis-sim2"
	@echo "      (trajectory.csv, summary.json, scenario.toml); the model at q0 in $(DEMO)/model.json"
	@echo "      the report: $(CURDIR)/$(DEMO)/report/index.html"

bench:
	$(MAKE) build BENCH=ON
	@for b in $(BUILD)/bench/bench_*; do [ -x "$$b" ] && "$$b"; done

asan-build: deps
	cmake -S . -B $(ASAN_BUILD) -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
	  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only" \
	  -DCMAKE_CXX_FLAGS="$(SAN_FLAGS) -D_GLIBCXX_ASSERTIONS" -DCMAKE_EXE_LINKER_FLAGS="$(SAN_FLAGS)" \
	  -DCMAKE_SHARED_LINKER_FLAGS="$(SAN_FLAGS)" \
	  -DUVS_BUILD_TESTS=ON -DUVS_BUILD_BENCH=OFF -DUVS_BUILD_FUZZ=ON -DUVS_BUILD_PYTHON=OFF \
	  -DUVS_CLI_OPTIMIZATION=-O0
	cmake --build $(ASAN_BUILD) -j$(JOBS) --target $(ASAN_TARGETS)

# The unit tests and the replayed corpora under ASan+UBSan, then a few whole CLI runs.
asan: asan-build
	cd $(ASAN_BUILD) && ctest --output-on-failure -j$(JOBS) $(if $(ASAN_CTEST_EXCLUDE),-E '$(ASAN_CTEST_EXCLUDE)')
	@bash scripts/asan-cli-runs $(ASAN_BUILD)

# Every test under the sanitizers (long: the integrator suites are slow under ASan).
asan-all:
	$(MAKE) asan ASAN_TARGETS=all ASAN_CTEST_EXCLUDE='_NOT_BUILT|install_consumer'

# Each target for FUZZ_SECONDS from its seed corpus (copied: the committed corpus stays as it
# is); new crashes land in $(ASAN_BUILD)/fuzz-out/NAME/ and fail the run.
fuzz: asan-build
	@bash scripts/run-fuzzers $(ASAN_BUILD) $(FUZZ_SECONDS) $(FUZZ_TIMEOUT) $(FUZZ_RSS_MB) $(FUZZ_TARGETS)

clean:
	rm -rf $(BUILD) $(ASAN_BUILD)
