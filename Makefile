# RailLoMer: the README's two commands.
#   make demo   set up (Debian 12 packages), build Release, run the main job on a built-in default
#   make test   set up, build, run the whole test suite with ctest
# Set-up installs missing Debian packages with apt-get when run as root (CI, fresh machines).

BUILD_DIR ?= build
JOBS      ?= 2
CMAKE_ARGS ?=

# Debian 12 packages the build and the tests need.
DEBIAN_PACKAGES := cmake g++ make ccache pkg-config \
  libeigen3-dev libceres-dev libsuitesparse-dev libyaml-cpp-dev catch2 libbenchmark-dev \
  libgeographiclib-dev gnuplot-nox \
  libpcl-dev libopencv-dev libnanoflann-dev libgoogle-perftools-dev

.PHONY: all deps configure build test demo bench clean

all: build

deps:
	@missing=""; \
	for p in $(DEBIAN_PACKAGES); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" != "0" ]; then \
	    echo "RailLoMer needs these Debian packages:$$missing"; \
	    echo "run as root, or: sudo apt-get install$$missing"; exit 1; \
	  fi; \
	  echo "installing:$$missing"; \
	  DEBIAN_FRONTEND=noninteractive apt-get update -q && \
	  DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends $$missing; \
	fi

$(BUILD_DIR)/CMakeCache.txt: | deps
	cmake -S . -B $(BUILD_DIR) -DCMAKE_BUILD_TYPE=Release $(CMAKE_ARGS)

configure: deps $(BUILD_DIR)/CMakeCache.txt

build: configure
	cmake --build $(BUILD_DIR) -j$(JOBS)

test: build
	ctest --test-dir $(BUILD_DIR) --output-on-failure -j$(JOBS)

# OLIS (LiDAR + IMU + odometer + rail plane) on a 30 s built-in simulated run; prints the ATE.
demo: build
	$(BUILD_DIR)/examples/raillomer run --config config/olis.yaml --sim sim-test-straight --out $(BUILD_DIR)/demo-olis

bench: build
	@for b in $(BUILD_DIR)/benchmarks/bench_*; do echo "== $$b"; $$b --benchmark_repetitions=10 --benchmark_report_aggregates_only=true; done

clean:
	rm -rf $(BUILD_DIR)
