# Magpie: `make deps` once on a fresh Debian 12, then `make`, `make test`, `make run`, `make bench`.
BOARD ?= emulator
BUILD ?= build
JOBS ?= $(shell nproc 2>/dev/null || echo 2)
CMAKE_FLAGS ?= -DCMAKE_BUILD_TYPE=Release

DEB_PACKAGES = g++ cmake make pkg-config libeigen3-dev libccd-dev libpng-dev zlib1g-dev catch2 \
  libopencv-core-dev libopencv-imgproc-dev libopencv-video-dev libopencv-calib3d-dev \
  libopencv-features2d-dev libopencv-flann-dev python3 python3-serial python3-can python3-numpy

.PHONY: all deps configure test run bench clean

all: configure
	cmake --build $(BUILD) -j$(JOBS)

deps:
	@if [ "$$(id -u)" = 0 ]; then SUDO=; else SUDO=sudo; fi; \
	if ! dpkg -s $(DEB_PACKAGES) >/dev/null 2>&1; then \
	  $$SUDO env DEBIAN_FRONTEND=noninteractive apt-get update && \
	  $$SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends $(DEB_PACKAGES); \
	else echo "deps: all Debian packages present"; fi

configure:
	@if [ ! -f $(BUILD)/CMakeCache.txt ] || ! grep -q "MAGPIE_BOARD:STRING=$(BOARD)$$" $(BUILD)/CMakeCache.txt; then \
	  cmake -S . -B $(BUILD) $(CMAKE_FLAGS) -DMAGPIE_BOARD=$(BOARD); fi

test: all
	cd $(BUILD) && ctest -j$(JOBS) --output-on-failure --timeout 600

run: all
	rm -rf $(BUILD)/run-out
	./$(BUILD)/magpie run --script tools/mission.script --out $(BUILD)/run-out

bench: all
	@for b in $(BUILD)/tools/bench/bench_*; do echo "== $$b"; $$b || exit 1; done

clean:
	rm -rf $(BUILD)
