# Two commands do everything on a fresh Debian 12 machine (as root):
#   make demo   install what is missing, build, run the main job on a built-in scenario
#   make test   install what is missing, build, run the whole test suite
BUILD ?= build
JOBS  ?= $(shell nproc 2>/dev/null || echo 2)
DEMO  ?= results/demo

.PHONY: all deps build test demo bench clean

all: build

deps:
	@bash scripts/install-deps

build: deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release -DUVS_BUILD_TESTS=ON -DUVS_BUILD_BENCH=ON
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

bench: build
	@for b in $(BUILD)/bench/bench_*; do [ -x "$$b" ] && "$$b"; done

clean:
	rm -rf $(BUILD)
