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
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release
	cmake --build $(BUILD) -j$(JOBS)

test: build
	cd $(BUILD) && ctest --output-on-failure -j$(JOBS)

demo: build
	@mkdir -p $(DEMO)
	$(BUILD)/uvs model --preset thesis-sim1 -o $(DEMO)/model.json
	@echo "demo: the model of thesis-sim1 (H, G, C*qdot, tool pose, pixels) is in $(DEMO)/model.json"

bench: build
	@for b in $(BUILD)/bench/bench_*; do [ -x "$$b" ] && "$$b"; done

clean:
	rm -rf $(BUILD)
